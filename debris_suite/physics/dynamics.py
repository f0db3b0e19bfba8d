"""What happens around a physics step: orbital force, thrust, propellant, health.

The step path, one sequence for every runner, on arrays with a leading batch axis B, over a
`Stepper` (the runner's simulator: B simulations' arrays and a step):
  1. `PhysicsStep.before`: clip the thrust command, compute the orbital force, write both
     into `xfrc` (`HostPropulsion`, the numpy `SpacecraftModel`; or the Warp backend's
     kernels).
  2. `Stepper.step` (`mjcf.Physics.step`, `mujoco.batch.Batch.step` or `mujoco_warp.step`).
  3. `PhysicsStep.after`: spend propellant, write the satellites' masses and inertia, and
     apply `health.step_causes` (one rule set) to say which steps cannot be trusted.
`suite.control_step.ControlStep` adds the capture logic and the control law around it for
every runner. `SpacecraftDynamics` wires the step path to one compiled `mjcf.Physics` (a
batch of one) for the open-loop rigs (`checks/`) and the composer task.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np
from dm_control.rl import control

from debris_suite.physics import health, orbit, propulsion
from debris_suite.physics.point_masses import PointMassIndex


ROW_BLOCK = 256  # Rows per block of the orbital force: its arrays stay in the caches.


def external_forces(index: PointMassIndex, orbit_settings: orbit.OrbitSettings,
                    qpos: np.ndarray, qvel: np.ndarray, body_mass: np.ndarray,
                    time_s, reference: orbit.ReferenceTable | None = None,
                    out: np.ndarray | None = None) -> np.ndarray:
  """Orbital force m a(x, v, t) on every point mass, (B, P, 3) N, from (B, nq), (B, nv).

  `reference`, a table of the reference orbit at the step's times (B,) s, spares solving
  Kepler's equation at every step; the force is the same with or without it. `out`
  (B, P, 3): written and returned instead of a new array. A large batch is best given a
  block of rows at a time (`SpacecraftModel.forces` does): each row's arithmetic is its own.
  """
  shape = qpos.shape[:-1] + (len(index.body_ids), 3)
  forces = np.empty(shape) if out is None else out
  if orbit_settings.model == 'none':
    forces[...] = 0.0
    return forces
  known = None if reference is None or orbit_settings.model == 'cw' else reference.at(time_s)
  acceleration = orbit.acceleration(orbit_settings, index.positions(qpos),
                                    index.velocities(qvel), time_s, known)
  return np.multiply(acceleration, index.masses(body_mass)[..., None], out=forces)


class SpacecraftModel:
  """Batched thrust, orbital force and propellant arithmetic of one scene layout.

  Attributes:
    reference: The reference orbit at the times the runs visit (`orbit.ReferenceTable`),
      shared by every row and episode of this layout.

  Args:
    index: The scene's point masses.
    corner_rows: Rows of the four satellites' corner nodes in `index`, (4,).
    satellite: `SatelliteSettings` (all four alike).
    orbit_settings: `OrbitSettings`.
    timestep_s: Physics step, s.
    satellite_body_ids: Body ids of the four satellites (whose mass and inertia change),
      (4,).
  """

  def __init__(self, index, corner_rows, satellite, orbit_settings, timestep_s,
               satellite_body_ids):
    self.index = index
    self.satellite_body_ids = np.asarray(satellite_body_ids)
    self.corner_rows = np.asarray(corner_rows)
    self.satellite = satellite
    self.orbit = orbit_settings
    self.timestep_s = timestep_s
    self.inertia_per_kg = satellite.inertia_per_kg()
    self.reference = orbit.ReferenceTable(orbit_settings, timestep_s)

  def initial_propellant(self, batch: int) -> np.ndarray:
    return np.full((batch, 4), float(self.satellite.propellant_kg))

  def satellite_masses(self, propellant_kg: np.ndarray) -> np.ndarray:
    """Satellite masses m0 minus the propellant spent, (B, 4) kg."""
    return self.satellite.mass_kg - (self.satellite.propellant_kg - propellant_kg)

  def clip(self, command_n: np.ndarray, propellant_kg: np.ndarray) -> np.ndarray:
    """Deliverable thrust (B, 4, 3) N for commands (B, 4, 3) N."""
    return propulsion.clip_thrust(command_n, self.satellite.thrust_limit_n, propellant_kg,
                                  self.satellite.specific_impulse_s, self.timestep_s)

  def forces(self, qpos, qvel, body_mass, time_s, thrust_n, out=None, xfrc_applied=None):
    """(total force, orbital force) on every point mass, both (B, P, 3) N.

    Args:
      qpos, qvel, body_mass, time_s: The state, (B, nq), (B, nv), (B, nbody) kg, (B,) s.
      thrust_n: Thrust of the corners, (B, 4, 3) N.
      out: (total, orbital) arrays (B, P, 3) to write and return instead of new ones.
      xfrc_applied: (B, nbody, 6): the total force also written there (`write_forces`).
        A block of `ROW_BLOCK` rows at a time: each row's arithmetic is its own (the same
        bits), and a block's arrays stay in the caches from the force to the write.
    """
    if out is None:
      shape = (len(qpos), len(self.index.body_ids), 3)
      out = np.empty(shape), np.empty(shape)
    total, orbital = out
    time_s = np.asarray(time_s)
    step = ROW_BLOCK if len(qpos) > 2 * ROW_BLOCK else max(len(qpos), 1)
    for start in range(0, len(qpos), step):
      rows = slice(start, start + step)
      external_forces(self.index, self.orbit, qpos[rows], qvel[rows], body_mass[rows],
                      time_s[rows], self.reference, out=orbital[rows])
      block = total[rows]
      np.copyto(block, orbital[rows])
      block[:, self.corner_rows] += thrust_n[rows]
      if xfrc_applied is not None:
        self.index.write_forces(xfrc_applied[rows], block)
    return total, orbital

  def spend(self, propellant_kg: np.ndarray, thrust_n: np.ndarray) -> np.ndarray:
    """Propellant left after a step at `thrust_n`, (B, 4) kg."""
    return np.maximum(propellant_kg - propulsion.propellant_spent(
        thrust_n, self.satellite.specific_impulse_s, self.timestep_s), 0.0)

  # The step path (module docstring): before mj_step, then after it.

  def apply_forces(self, command_n, propellant_kg, qpos, qvel, body_mass, time_s,
                   xfrc_applied, rows=None, out=None):
    """Before `mj_step`: clips the command and writes thrust and orbital force.

    Args:
      command_n: Commanded thrust, (B, 4, 3) N, Hill frame.
      propellant_kg: Propellant left, (B, 4) kg.
      qpos: (B, nq).
      qvel: (B, nv).
      body_mass: (B, nbody) kg.
      time_s: (B,) s.
      xfrc_applied: (B, nbody, 6), written in place (forces of the point masses' bodies).
      rows: Boolean mask (B,) of the simulations that step; the others get no thrust.
        None for all.
      out: (total, orbital) (B, P, 3) arrays to reuse (`forces`), or None for new ones.

    Returns:
      (thrust delivered (B, 4, 3) N, orbital force (B, P, 3) N, total force (B, P, 3) N).
    """
    thrust = self.clip(command_n, propellant_kg)
    if rows is not None and not rows.all():  # All rows: the mask would change nothing.
      thrust = np.where(rows[:, None, None], thrust, 0.0)
    total, orbital = self.forces(qpos, qvel, body_mass, time_s, thrust, out,
                                 xfrc_applied)
    return thrust, orbital, total

  def spend_propellant(self, propellant_kg, thrust_n, body_mass, body_inertia, rows=None):
    """After `mj_step`: the propellant left, with the satellites' masses written.

    Args:
      propellant_kg: Propellant before the step, (B, 4) kg.
      thrust_n: Thrust delivered during the step, (B, 4, 3) N.
      body_mass: (B, nbody) kg, written in place.
      body_inertia: (B, nbody, 3) kg m^2, written in place.
      rows: Boolean mask (B,) of the simulations that stepped; None for all.

    Returns:
      Propellant left, (B, 4) kg.
    """
    left = self.spend(propellant_kg, thrust_n)
    if rows is not None and not rows.all():
      left = np.where(rows[:, None], left, propellant_kg)
    self.write_masses(left, body_mass, body_inertia)
    return left

  def write_masses(self, propellant_kg, body_mass, body_inertia) -> None:
    """Writes the satellites' masses and inertia for the propellant left, (B, 4) kg."""
    masses = self.satellite_masses(propellant_kg)
    body_mass[:, self.satellite_body_ids] = masses
    body_inertia[:, self.satellite_body_ids] = masses[..., None] * self.inertia_per_kg


class Stepper(Protocol):
  """What a runner gives the step path: B simulations' arrays and a way to step them.

  The composer task's physics (`PhysicsStepper`, B = 1), `mujoco.batch` (`runners.batch`) and
  MuJoCo Warp (`runners.warp`) each implement it. The arrays have a leading batch axis B and
  are read and written in place: `qpos` (B, nq), `qvel` (B, nv), `time` (B,) s,
  `sensordata` (B, nsensordata), `body_mass` (B, nbody) kg, `body_inertia` (B, nbody, 3)
  kg m^2, `xfrc` (B, nbody, 6) N, N m.
  """

  qpos: np.ndarray
  qvel: np.ndarray
  time: np.ndarray
  sensordata: np.ndarray
  body_mass: np.ndarray
  body_inertia: np.ndarray
  xfrc: np.ndarray

  def warnings(self) -> np.ndarray | None:
    """MuJoCo's warning counters now ((B, ...) for `health.step_causes`), or None if the
    simulator keeps none."""

  def step(self, rows: np.ndarray | None) -> dict:
    """One physics step of the simulations in `rows` (a (B,) mask; None: all).

    Returns:
      {row: reason} for the simulations the simulator itself failed (MuJoCo raised, a Warp
      buffer overflowed); empty when none did.
    """

  def settle(self, rows: np.ndarray) -> None:
    """After a step's health check: only the simulations in `rows` (B,) count as stepped
    (a simulator that steps every row restores the others' last good state)."""


class PhysicsStepper:
  """One compiled `mjcf.Physics` as a `Stepper` of B = 1: its arrays as views, bound once.

  Reading `physics.data.qpos` through dm_control's wrappers makes new views at every access,
  about twenty a step; these are made once per physics object. `time` is a fresh (1,) array
  at each read (MuJoCo's clock is a scalar).
  """

  def __init__(self, physics):
    data, model = physics.data.ptr, physics.model.ptr
    self.physics, self.data = physics, data
    self.qpos, self.qvel = data.qpos[None], data.qvel[None]
    self.xfrc, self.sensordata = data.xfrc_applied[None], data.sensordata[None]
    self.body_mass, self.body_inertia = model.body_mass[None], model.body_inertia[None]

  @property
  def time(self) -> np.ndarray:
    return np.array([self.data.time])

  def warnings(self) -> np.ndarray:
    return health.warning_records(self.data)

  def step(self, rows=None) -> dict:
    """`physics.step()`; dm_control's own instability check (`PhysicsError`) is a failure."""
    try:
      self.physics.step()
    except control.PhysicsError as error:
      if isinstance(error, health.SimulationDivergedError):
        raise
      return {0: str(error)}
    return {}

  def settle(self, rows) -> None:
    """Nothing to restore: a row that did not step did not change."""


class HostPropulsion:
  """The step path's thrust, orbital force and propellant on the host (numpy): the
  `SpacecraftModel` methods, over a `Stepper`'s arrays. The Warp backend has a device twin
  (`runners.warp.DeviceSpacecraft`), tested equal to it."""

  def __init__(self, spacecraft: SpacecraftModel):
    self.spacecraft = spacecraft
    self._buffers = None  # (total, orbital) (B, P, 3) N, reused from step to step.

  def before(self, stepper, command_n, propellant_kg, time_s, rows=None):
    """Before the step: (thrust (B, 4, 3) N, orbital force (B, P, 3) N, total (B, P, 3) N),
    written into `stepper.xfrc`. The two force arrays are this object's, rewritten at the
    next call (`PhysicsStep` keeps only the last)."""
    shape = (len(stepper.qpos), len(self.spacecraft.index.body_ids), 3)
    if self._buffers is None or self._buffers[0].shape != shape:
      self._buffers = np.empty(shape), np.empty(shape)
    return self.spacecraft.apply_forces(command_n, propellant_kg, stepper.qpos, stepper.qvel,
                                        stepper.body_mass, time_s, stepper.xfrc, rows=rows,
                                        out=self._buffers)

  def after(self, stepper, propellant_kg, thrust_n, total_n, rows=None):
    """After the step: (propellant left (B, 4) kg, thrust, total force), masses written."""
    left = self.spacecraft.spend_propellant(propellant_kg, thrust_n, stepper.body_mass,
                                            stepper.body_inertia, rows=rows)
    return left, thrust_n, total_n

  @staticmethod
  def step_causes(qpos, qvel, time_s, time_before_s, timestep_s, force_n=None,
                  warnings_before=None, warnings_after=None) -> np.ndarray:
    """`health.step_causes` on the host's arrays (a device propulsion checks its own)."""
    return health.step_causes(qpos, qvel, time_s, time_before_s, timestep_s, force_n,
                              warnings_before, warnings_after)


class PhysicsStep:
  """One physics step of B simulations, written once for every runner: thrust and orbital
  force into `xfrc`, the stepper's step, propellant and masses, and `health.step_causes`.

  Attributes:
    spacecraft: The scene's `SpacecraftModel`.
    propellant: Propellant left, (B, 4) kg.
    thrust: Thrust delivered during the last step, (B, 4, 3) N.
    orbital: Orbital force on every point mass during the last step, (B, P, 3) N (not
      kept by a device propulsion, which leaves it zero).
    total: The force sent for the last step, (B, P, 3) N (health checks it is finite).

  Args:
    spacecraft: The scene's `SpacecraftModel`.
    batch: B.
    propulsion: Where thrust and propellant are computed (default `HostPropulsion`).
  """

  def __init__(self, spacecraft: SpacecraftModel, batch: int, propulsion=None):
    self.spacecraft = spacecraft
    self.propulsion = propulsion or HostPropulsion(spacecraft)
    self.propellant = spacecraft.initial_propellant(batch)
    self.thrust = np.zeros((batch, 4, 3))
    self.orbital = np.zeros((batch, len(spacecraft.index.body_ids), 3))
    self.total = self.orbital
    self._time_before = np.zeros(batch)
    self._warnings_before = None

  def reset(self, rows) -> None:
    """Refills the tanks of `rows` (mask or indices) and clears their thrust and forces (a
    new episode's first observation reads zero, as the composer task's does)."""
    self.propellant[rows] = self.spacecraft.satellite.propellant_kg
    self.thrust[rows] = 0.0
    self.orbital[rows] = 0.0

  def satellite_masses(self) -> np.ndarray:
    """Current satellite masses, (B, 4) kg."""
    return self.spacecraft.satellite_masses(self.propellant)

  def before(self, stepper, command_n, rows=None) -> None:
    """Before the simulator's step: clips `command_n` (B, 4, 3) N and writes the forces;
    `rows` (B,) mask: the simulations that step (the others get no thrust; None: all)."""
    self._time_before = stepper.time.copy()
    self._warnings_before = stepper.warnings()
    self.thrust, self.orbital, self.total = self.propulsion.before(
        stepper, command_n, self.propellant, self._time_before, rows)

  def after(self, stepper, errors: dict, rows=None):
    """After the simulator's step (whose own failures are `errors`, {row: reason}): spends
    propellant, writes the masses and applies the health rules.

    Returns:
      (failed (B,) bool, {row: (reason, time at the failing step's start, s)}).
    """
    before = self._time_before
    failed = np.zeros(len(before), bool)
    reasons = {}
    for row, reason in errors.items():
      failed[row] = True
      reasons[row] = (reason, float(before[row]))
    self.propellant, self.thrust, self.total = self.propulsion.after(
        stepper, self.propellant, self.thrust, self.total, rows)
    # The propulsion applies the one rule set where it keeps the state (host or device).
    causes = self.propulsion.step_causes(stepper.qpos, stepper.qvel, stepper.time, before,
                                         self.spacecraft.timestep_s, self.total,
                                         self._warnings_before, stepper.warnings())
    bad = ~failed & (causes != '')
    if rows is not None:
      bad &= rows
    for row in np.flatnonzero(bad):
      reasons[row] = (str(causes[row]), float(before[row]))
    return failed | bad, reasons


class SpacecraftDynamics:
  """The step path on one compiled scene (a batch of one), for rigs and the composer task.

  Attributes:
    spacecraft: The batched step path (`SpacecraftModel`), here with a batch of one.
    physics_step: Its `PhysicsStep` (B = 1).
    propellant_kg: Propellant left in each satellite, (4,) kg.
    thrust_n: Thrust delivered during the last step, (4, 3) N.
    orbital_force_n: Orbital force on every point mass during the last step, (P, 3) N.
  """

  def __init__(self, scene, physics):
    index = PointMassIndex.from_model(physics.model.ptr)
    debris_root = physics.model.body_rootid[physics.bind(scene.envisat.body).element_id]
    if index.body_ids[0] != debris_root:
      raise ValueError('the debris must be the first free body of the scene (point mass 0)')
    corner_ids = physics.bind(scene.net.corner_bodies).element_id
    # Ids bound once: a PyMJCF binding per step would cost more than the mass update itself.
    self.spacecraft = SpacecraftModel(
        index, np.searchsorted(index.body_ids, corner_ids), scene.settings.satellite,
        scene.settings.orbit, scene.settings.physics.timestep_s,
        physics.bind([s.body for s in scene.satellites]).element_id.copy())
    self._stepper = None
    self.reset(physics)

  def stepper(self, physics) -> PhysicsStepper:
    """`physics` as a `Stepper` of one, made at the first call for this physics object."""
    if self._stepper is None or self._stepper.physics is not physics:
      self._stepper = PhysicsStepper(physics)
    return self._stepper

  @property
  def index(self) -> PointMassIndex:
    return self.spacecraft.index

  @property
  def satellite_ids(self) -> np.ndarray:
    """Body ids of the four satellites, (4,)."""
    return self.spacecraft.satellite_body_ids

  @property
  def corner_rows(self) -> np.ndarray:
    """Rows of the satellites' corner nodes among the point masses, (4,)."""
    return self.spacecraft.corner_rows

  def reset(self, physics) -> None:
    """Refills the tanks and restores the satellites' initial masses."""
    self.physics_step = PhysicsStep(self.spacecraft, 1)
    stepper = self.stepper(physics)
    self.spacecraft.write_masses(self.physics_step.propellant, stepper.body_mass,
                                 stepper.body_inertia)

  @property
  def propellant_kg(self) -> np.ndarray:
    return self.physics_step.propellant[0]

  @property
  def thrust_n(self) -> np.ndarray:
    return self.physics_step.thrust[0]

  @property
  def orbital_force_n(self) -> np.ndarray:
    return self.physics_step.orbital[0]

  @property
  def satellite_masses_kg(self) -> np.ndarray:
    """Current satellite masses, m0 minus the propellant spent, (4,) kg."""
    return self.physics_step.satellite_masses()[0]

  def before_step(self, physics, command_n) -> None:
    """Clips the thrust command, computes orbital forces and writes them to xfrc_applied.

    Args:
      physics: The scene's `mjcf.Physics`.
      command_n: Commanded thrust per satellite, (4, 3) N, in the Hill frame.
    """
    command_n = np.asarray(command_n, dtype=float)
    if command_n.shape != (4, 3):
      raise ValueError(f'thrust command must have shape (4, 3), got {command_n.shape}')
    self.physics_step.before(self.stepper(physics), command_n[None])

  def after_step(self, physics, errors: dict | None = None) -> None:
    """Spends propellant, updates the satellites' masses and checks the step's health.

    Raises:
      SimulationDivergedError: `health.step_causes` (or `errors`, the simulator's own
        failures) found the step untrustworthy.
    """
    failed, reasons = self.physics_step.after(self.stepper(physics), errors or {})
    if failed[0]:
      raise health.SimulationDivergedError(float(physics.data.time), reasons[0][0])

  def step(self, physics, command_n) -> None:
    """One physics step under a thrust command: before_step, MuJoCo's step, after_step.

    Raises:
      SimulationDivergedError: dm_control's own check (it raises `PhysicsError` on MuJoCo's
        instability warnings) or ours found the state untrustworthy; the error names the time.
    """
    self.before_step(physics, command_n)
    errors = self.stepper(physics).step()
    if errors:
      raise health.SimulationDivergedError(float(physics.data.time), errors[0])
    self.after_step(physics)
