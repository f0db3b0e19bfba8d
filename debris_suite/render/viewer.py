"""MuJoCo's interactive viewer with an agent running, for users with a display."""

from __future__ import annotations

import os
import sys
import time

from debris_suite.runners.episode import Observer, run_episode


def has_display() -> bool:
  """Whether a window can be opened (a display on Linux; always assumed on macOS/Windows)."""
  if sys.platform.startswith('linux'):
    return bool(os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY'))
  return True


NO_DISPLAY_MESSAGE = (
    'debris-suite view opens an interactive MuJoCo window and needs a display; none was '
    'found (DISPLAY and WAYLAND_DISPLAY are unset). On a headless machine render a video '
    'instead: debris-suite render TASK ... --out video.mp4')


class ViewerSync(Observer):
  """Shows each step in MuJoCo's passive viewer, in real time if asked; stops when the window
  closes."""

  def __init__(self, handle, real_time: bool = True):
    self._handle, self._real_time = handle, real_time
    self._tick = time.perf_counter()

  def begin(self, env, timestep):
    self._handle.sync()
    self._tick = time.perf_counter()

  def step(self, env, timestep, steps):
    self._handle.sync()
    if self._real_time:
      time.sleep(max(0.0, env.control_timestep() - (time.perf_counter() - self._tick)))
    self._tick = time.perf_counter()
    return not self._handle.is_running()


def view(env, agent, real_time: bool = True) -> int:
  """Runs episodes in MuJoCo's passive viewer until the window is closed.

  Returns:
    A process exit code: 0 after the window closes, 1 when there is no display.
  """
  if not has_display():
    print(NO_DISPLAY_MESSAGE, file=sys.stderr)
    return 1
  import mujoco.viewer  # Imported here: it needs a display to be useful.
  env.reset()  # Compiles the model the viewer shows (it is compiled once and kept).
  physics = env.physics
  with mujoco.viewer.launch_passive(physics.model.ptr, physics.data.ptr) as handle:
    while handle.is_running():
      run_episode(env, agent, observers=(ViewerSync(handle, real_time),))
  return 0
