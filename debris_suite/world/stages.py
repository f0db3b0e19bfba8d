"""The uncertain world of B episodes for one control step: sensors and estimator on the way
in, thrusters on the way out, and the target drawn about its nominal model.

`suite.control_step.ControlStep` holds a `World` when the episode's `Uncertainty` is not the
perfect world, and asks it for what the controller reads (`sense`, once per control step)
and what the thrusters deliver (`actuate`, once per control step); under `none` it holds no
`World` and reads the simulator directly, so perfect-world episodes keep their bits.
"""

from __future__ import annotations

import numpy as np

from debris_suite import geometry, portable
from debris_suite.world import estimators, noise, sensing
from debris_suite.world.actuation import Thrusters
from debris_suite.world.sensing import Layout, Sensors

_TARGET_DRAWS = 4  # The episode stream's first normals: the target's mass and 3 inertias.


class World:
  """See the module docstring.

  Attributes:
    uncertainty: The `world.settings.Uncertainty`.
    belief: (qpos, qvel), (B, nq) and (B, nv): what the controller read at the last control
      step (the simulator's arrays where nothing is sensed).

  Args:
    uncertainty: A `world.settings.Uncertainty`.
    layout: Where the readings lie (`sensing.Layout`).
    batch: B.
    timestep_s: The control step, s.
    thrust_limit_n: Each satellite's thrust limit, N.
    target_bodies: The body ids whose masses make the target, (K,).
    nominal_mass: The model's body masses, (nbody,) kg: the target's nominal model.
    nominal_inertia: The model's body inertias, (nbody, 3) kg m^2.
  """

  def __init__(self, uncertainty, layout: Layout, batch: int, timestep_s: float,
               thrust_limit_n: float, target_bodies, nominal_mass, nominal_inertia):
    self.uncertainty = uncertainty
    self.layout = layout
    self.streams = noise.Streams(batch)
    self.sensors = Sensors(uncertainty, layout, batch) if uncertainty.measures else None
    self.estimator = (estimators.ESTIMATORS[uncertainty.estimation.estimator](
        uncertainty, batch, timestep_s) if uncertainty.measures else None)
    self.thrusters = (Thrusters(uncertainty, batch, timestep_s, thrust_limit_n)
                      if uncertainty.actuates else None)
    self.thrust_limit_n = float(thrust_limit_n)
    self.target_bodies = np.asarray(target_bodies)
    self.nominal_mass = np.array(nominal_mass, dtype=float)
    self.nominal_inertia = np.array(nominal_inertia, dtype=float)
    self.belief = None
    self._acceleration = np.zeros((batch, 4, 3))  # Commanded, m/s^2, for the estimator.

  def reset(self, stepper, rows: np.ndarray, seeds) -> None:
    """New episodes in the (B,) mask `rows`, seeded with `seeds` (one integer per row in
    `rows`): the target drawn, the errors and biases drawn, the filters started."""
    index = np.flatnonzero(rows)
    self.streams.reset(index, seeds)
    draws = self.streams.normal('episode', index, (_TARGET_DRAWS + Sensors.BIASES,))
    if self.uncertainty.perturbs_target:
      self._draw_target(stepper, index, draws[:, :_TARGET_DRAWS])
    if self.thrusters is not None:
      self.thrusters.reset(rows, self.streams)
    self._acceleration[index] = 0.0
    if self.sensors is None:
      self.belief = (stepper.qpos, stepper.qvel)
      return
    truth = sensing.read(self.layout, stepper.qpos, stepper.qvel)
    first = self.sensors.reset(rows, draws[:, _TARGET_DRAWS:], self.streams, truth)
    estimate = self.estimator.reset(rows, first)
    self._believe(stepper, rows, estimate)

  def _draw_target(self, stepper, index, draws) -> None:
    model = self.uncertainty.target_model
    bodies = self.target_bodies
    # Log-normal factors exp(sigma z) (`portable.expm1`: the same bits on every CPU).
    mass = self.nominal_mass[bodies] * (1.0 + portable.expm1(model.mass_error * draws[:, :1]))
    inertia = self.nominal_inertia[bodies] * (
        1.0 + portable.expm1(model.inertia_error * draws[:, None, 1:4]))
    for i, row in enumerate(index):
      stepper.body_mass[row, bodies] = mass[i]
      stepper.body_inertia[row, bodies] = inertia[i]

  def sense(self, stepper, rows: np.ndarray):
    """This control step's reading of the rows in the (B,) mask `rows` (the others keep
    their last): (qpos, qvel) for the state machine and the tracker."""
    if self.sensors is None:
      self.belief = (stepper.qpos, stepper.qvel)
      return self.belief
    truth = sensing.read(self.layout, stepper.qpos, stepper.qvel)
    measured = self.sensors.measure(rows, self.streams, truth)
    estimate = self.estimator.update(rows, measured, self._acceleration)
    self._believe(stepper, rows, estimate)
    return self.belief

  def _believe(self, stepper, rows, estimate) -> None:
    qpos, qvel = sensing.write(self.layout, stepper.qpos, stepper.qvel, estimate)
    if self.belief is not None and self.belief[0] is not stepper.qpos:
      keep = ~rows[:, None]
      qpos = np.where(keep, self.belief[0], qpos)
      qvel = np.where(keep, self.belief[1], qvel)
    self.belief = (qpos, qvel)

  def failed_corners(self) -> np.ndarray | None:
    """(B, 4) bool, the corners whose satellite has failed and says so, or None (no
    fault is set)."""
    return None if self.thrusters is None else self.thrusters.failed_corners()

  def actuate(self, command_n: np.ndarray, rows: np.ndarray, phase, time_s,
              masses_kg: np.ndarray) -> np.ndarray:
    """What the thrusters deliver this control step for `command_n` (B, 4, 3) N (the
    command itself where actuation is perfect); `masses_kg` (B, 4) the satellites' masses,
    for the estimator's commanded acceleration (the command within the thrust limit over
    the mass)."""
    command = np.asarray(command_n, dtype=float)
    # What the controller knows it asked for: the command within the thrust limit.
    size = geometry.norm(command, keepdims=True)
    within = command * np.where(size > self.thrust_limit_n,
                                self.thrust_limit_n / np.where(size > 0, size, 1.0), 1.0)
    self._acceleration = np.where(rows[:, None, None], within / masses_kg[..., None],
                                  self._acceleration)
    if self.thrusters is None:
      return command
    return self.thrusters.deliver(command, rows, phase, time_s)


def layout_of(index, corner_rows) -> Layout:
  """The `sensing.Layout` of a scene's point masses (`physics.point_masses.PointMassIndex`)
  and its four corner rows."""
  few = np.concatenate([[0], np.asarray(corner_rows)])
  target_qpos, target_qvel = index.qpos_addresses[0, 0], index.qvel_addresses[0, 0]
  return Layout(np.asarray(index.qpos_addresses)[few],
                np.asarray(index.position_offsets_m)[few],
                np.asarray(index.qvel_addresses)[few], target_qpos + np.arange(3, 7),
                target_qvel + np.arange(3, 6))


def target_bodies_of(index) -> np.ndarray:
  """The bodies whose masses sum into the target (point mass 0)."""
  starts = np.asarray(index.member_starts)
  return np.asarray(index.member_body_ids)[starts[0]:starts[1]]
