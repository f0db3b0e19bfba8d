"""Two small example agents for `debris-suite evaluate PROTOCOL --agent module:factory`.

Both are the same proportional-derivative law on the corner targets, per unit mass,
F = m (kp (target - corner) - kd corner_velocity), written against the observations alone
(no debris_suite internals), once per kind (`runners.user_agent`):

* `make_pd_agent(env)`: a dm_env agent (TimeStep -> 12 thrust numbers, N), run in the
  composer environment: `--agent debris_suite.agents.examples:make_pd_agent`.
* `PdPolicy` (`batched = True`): a batched policy (observation arrays with a leading batch
  axis -> (B, 12) N), run on the batch runner: `--agent debris_suite.agents.examples:PdPolicy`.

With the state machine on (the default guidance) the targets are its corner targets; with
`guidance='off'` they are the corners themselves, so the law only damps the corners' motion
(a starting point for an agent that does the whole job).
"""

from __future__ import annotations

import numpy as np

KP_PER_S2 = 1e-2  # Proportional gain, 1/s^2 per unit mass.
KD_PER_S = 2e-1  # Derivative gain, 1/s per unit mass.


def _pd_thrust(corners_m, velocities_m_s, targets_m, masses_kg, kp=KP_PER_S2, kd=KD_PER_S):
  """Thrust (..., 4, 3) N from corners, velocities, targets (..., 4, 3) and masses (..., 4)."""
  accel = kp * (targets_m - corners_m) - kd * velocities_m_s
  return masses_kg[..., None] * accel


def make_pd_agent(env):
  """A dm_env agent: TimeStep -> (12,) thrust, N.

  Args:
    env: The composer environment it will act in (unused here; an agent may read its specs).
  """
  del env

  def agent(timestep):
    obs = timestep.observation
    thrust = _pd_thrust(np.asarray(obs['corner_positions']), np.asarray(obs['corner_velocities']),
                        np.asarray(obs['corner_targets']), np.asarray(obs['satellite_masses']))
    return thrust.reshape(12)
  return agent


class PdPolicy:
  """A batched policy: observations with a leading batch axis B -> (B, 12) thrust, N.

  Args:
    kp: Proportional gain, 1/s^2 per unit mass.
    kd: Derivative gain, 1/s per unit mass.
  """

  batched = True  # Tells `runners.user_agent` to run it on the batch runner.

  def __init__(self, kp: float = KP_PER_S2, kd: float = KD_PER_S):
    self.kp, self.kd = kp, kd
    self.resets = 0  # Episodes started (rows reset), for inspection.

  def reset(self, rows: np.ndarray) -> None:
    """Rows (B,) bool whose episodes start now (this policy keeps no state per row)."""
    self.resets += int(np.count_nonzero(rows))

  def __call__(self, observations: dict) -> np.ndarray:
    thrust = _pd_thrust(observations['corner_positions'], observations['corner_velocities'],
                        observations['corner_targets'], observations['satellite_masses'],
                        self.kp, self.kd)
    return thrust.reshape(len(thrust), 12)
