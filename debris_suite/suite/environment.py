"""The capture environment: a composer environment built from a task's parameters.

`build_environment(name, seed, params)` is the one builder behind every registered factory
(`suite.registry`); `CaptureEnvironment` names the episode in its physics errors.
"""

from __future__ import annotations

import numpy as np
from dm_control import composer
from dm_control.rl import control

from debris_suite.physics import health
from debris_suite.suite.capture_task import CaptureTask
from debris_suite.suite.parameters import episode_time_limit, settings_for
from debris_suite.suite.scene import build_scene


class CaptureEnvironment(composer.Environment):
  """A composer environment whose physics errors name the episode, the time and the cause.

  dm_control raises a bare `PhysicsError` ("Physics state is invalid") when MuJoCo warns of
  an instability, after MuJoCo has already reset the state (and its clock); the task's own
  check raises `SimulationDivergedError` without knowing the episode. Both become a
  `SimulationDivergedError` (a `PhysicsError`) naming the episode (task, seed, parameters,
  episode number) and the time at which the failing physics step began.
  """

  def __init__(self, task, label: str, **kwargs):
    super().__init__(task, **kwargs)
    self._label = label
    self._episode = 0

  def reset(self):
    self._episode += 1
    return super().reset()

  def step(self, action):
    try:
      return super().step(action)
    except control.PhysicsError as error:
      cause = (error.cause if isinstance(error, health.SimulationDivergedError)
               else str(error))
      # MuJoCo may have reset the clock: the time is the start of the step that failed.
      raise health.SimulationDivergedError(
          self.task.healthy_time_s, cause,
          episode=f'{self._episode} of {self._label}') from error


def build_environment(name: str, seed=None, params: dict | None = None,
                      recompile_mjcf_every_episode: bool = False) -> composer.Environment:
  """The one builder behind every registered factory.

  Args:
    name: A registered task name.
    seed: Seed of the environment's random state.
    params: Task parameters (see the module docstring).
    recompile_mjcf_every_episode: dm_control recompiles the model at every reset by
      default; no capture task changes its MJCF between episodes, so it is compiled once
      (bench/skips.py measures the saving and checks the episodes are bit-identical).
  """
  if not (seed is None or isinstance(seed, np.random.RandomState) or (
      isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and
      0 <= seed < 2**32)):
    raise ValueError(f'seed must be None or an integer in [0, 2**32), got {seed!r}')
  scene_settings, task_settings = settings_for(name, dict(params or {}))
  task = CaptureTask(build_scene(scene_settings), task_settings)
  label = f'{name}(seed={seed}' + ''.join(f', {k}={v!r}' for k, v in sorted(
      (params or {}).items())) + ')'
  return CaptureEnvironment(task, label, time_limit=episode_time_limit(task_settings),
                              random_state=seed,
                              recompile_mjcf_every_episode=recompile_mjcf_every_episode,
                              strip_singleton_obs_buffer_dim=True, legacy_step=False)
