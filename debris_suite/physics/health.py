"""Health checks that turn a diverging simulation into a clear error.

After a NaN MuJoCo resets the state silently and only counts a warning, so a diverged run can
look like a good one. `check` is called after every physics step and raises
`SimulationDivergedError` (a dm_control `PhysicsError`) naming the time and the cause.
"""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control.rl import control

# Warnings that mean the state can no longer be trusted.
FATAL_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)


class SimulationDivergedError(control.PhysicsError):
  """The simulation produced a non-finite state or a MuJoCo instability warning."""

  def __init__(self, time_s: float, cause: str, episode: str = ''):
    where = f' in episode {episode}' if episode else ''
    super().__init__(f'simulation diverged at t = {time_s:.3f} s{where}: {cause}')
    self.time_s = time_s
    self.cause = cause
    self.episode = episode


def divergence_cause(model: mujoco.MjModel, data: mujoco.MjData) -> str | None:
  """Why the state is untrustworthy, or None when it is healthy."""
  for warning in FATAL_WARNINGS:
    info = data.warning[warning]
    if info.number > 0:
      return f'MuJoCo warning {warning.name} (count {info.number}, last info {info.lastinfo})'
  if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
    return 'non-finite qpos or qvel'
  del model
  return None


def check(model: mujoco.MjModel, data: mujoco.MjData) -> None:
  """Raises SimulationDivergedError if the state is untrustworthy."""
  cause = divergence_cause(model, data)
  if cause is not None:
    raise SimulationDivergedError(float(data.time), cause)


def max_edge_strain(model: mujoco.MjModel, data: mujoco.MjData) -> float:
  """Largest flex edge stretch, length / rest length - 1 (0 when there is no flex)."""
  if model.nflexedge == 0:
    return 0.0
  return float(np.max(data.flexedge_length / model.flexedge_length0) - 1.0)
