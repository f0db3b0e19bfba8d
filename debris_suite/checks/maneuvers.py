"""Open-loop thrust patterns for exercising a scene without a controller.

Used by the command line's `scene` job, the stability tests and the benchmark. They are not
the paper's controller (that is the state machine with PID/SMC of the agents package).
"""

from __future__ import annotations

import numpy as np

from debris_suite import geometry


def spread(corner_positions_m: np.ndarray, thrust_n: float) -> np.ndarray:
  """Pulls each corner straight away from the corners' centroid in the net's plane.

  Args:
    corner_positions_m: (4, 3) m.
    thrust_n: Thrust magnitude per satellite, N.

  Returns:
    (4, 3) thrust commands, N.
  """
  outward = corner_positions_m - corner_positions_m.mean(axis=0)
  outward[:, 2] = 0.0
  return thrust_n * geometry.unit(outward)


def wrap(corner_positions_m: np.ndarray, target_position_m: np.ndarray,
         thrust_n: float) -> np.ndarray:
  """Drives the corners onto a target and closes them around it.

  Each satellite thrusts towards the target (70 % of the thrust) and towards the corners'
  centroid across the approach direction (the rest), so the net drapes over the target.

  Args:
    corner_positions_m: (4, 3) m.
    target_position_m: (3,) m.
    thrust_n: Thrust magnitude per satellite, N.

  Returns:
    (4, 3) thrust commands, N.
  """
  centroid = corner_positions_m.mean(axis=0)
  approach = geometry.unit(np.asarray(target_position_m, dtype=float) - centroid)
  inward = centroid - corner_positions_m
  inward -= (inward @ approach)[:, None] * approach
  command = 0.7 * approach + 0.7 * geometry.unit(inward)
  return thrust_n * geometry.unit(command)
