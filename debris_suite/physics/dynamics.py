"""What happens between two physics steps: orbital force, thrust, propellant, health.

The step path, one sequence for every runner, on arrays with a leading batch axis B:
  1. `SpacecraftModel.apply_forces`: clip the thrust command, compute the orbital force,
     write both into `xfrc_applied`.
  2. `mj_step` (the runner's: `mjcf.Physics.step` or `mujoco.batch.Batch.step`).
  3. `SpacecraftModel.spend_propellant`: spend propellant, write the satellites' masses and
     inertia; then `health.step_causes` (one rule set) says which steps cannot be trusted.
The composer task runs it with B = 1 through `SpacecraftDynamics`, which wires it to one
compiled `mjcf.Physics`: call `before_step(physics, command)` before `mj_step` and
`after_step(physics)` after it (or `step`, which does all three). The batch runner
(`debris_suite.runners.batch`) calls the same `SpacecraftModel` methods and
`health.step_causes` on its (nsim, ...) arrays.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from dm_control.rl import control

from debris_suite.physics import health, orbit, propulsion
from debris_suite.physics.point_masses import PointMassIndex


def external_forces(index: PointMassIndex, orbit_settings: orbit.OrbitSettings,
                    qpos: np.ndarray, qvel: np.ndarray, body_mass: np.ndarray,
                    time_s, reference: orbit.ReferenceTable | None = None) -> np.ndarray:
  """Orbital force m a(x, v, t) on every point mass, (B, P, 3) N, from (B, nq), (B, nv).

  `reference`, a table of the reference orbit at the step's times (B,) s, spares solving
  Kepler's equation at every step; the force is the same with or without it.
  """
  if orbit_settings.model == 'none':
    return np.zeros(qpos.shape[:-1] + (len(index.body_ids), 3))
  known = None if reference is None or orbit_settings.model == 'cw' else reference.at(time_s)
  acceleration = orbit.acceleration(orbit_settings, index.positions(qpos),
                                    index.velocities(qvel), time_s, known)
  return index.masses(body_mass)[..., None] * acceleration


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

  def forces(self, qpos, qvel, body_mass, time_s, thrust_n):
    """(total force, orbital force) on every point mass, both (B, P, 3) N."""
    orbital = external_forces(self.index, self.orbit, qpos, qvel, body_mass, time_s,
                              self.reference)
    total = orbital.copy()
    total[:, self.corner_rows] += thrust_n
    return total, orbital

  def spend(self, propellant_kg: np.ndarray, thrust_n: np.ndarray) -> np.ndarray:
    """Propellant left after a step at `thrust_n`, (B, 4) kg."""
    return np.maximum(propellant_kg - propulsion.propellant_spent(
        thrust_n, self.satellite.specific_impulse_s, self.timestep_s), 0.0)

  # The step path (module docstring): before mj_step, then after it.

  def apply_forces(self, command_n, propellant_kg, qpos, qvel, body_mass, time_s,
                   xfrc_applied, rows=None):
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

    Returns:
      (thrust delivered (B, 4, 3) N, orbital force (B, P, 3) N, total force (B, P, 3) N).
    """
    thrust = self.clip(command_n, propellant_kg)
    if rows is not None:
      thrust = np.where(rows[:, None, None], thrust, 0.0)
    total, orbital = self.forces(qpos, qvel, body_mass, time_s, thrust)
    xfrc_applied[:, self.index.body_ids, :3] = total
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
    if rows is not None:
      left = np.where(rows[:, None], left, propellant_kg)
    self.write_masses(left, body_mass, body_inertia)
    return left

  def write_masses(self, propellant_kg, body_mass, body_inertia) -> None:
    """Writes the satellites' masses and inertia for the propellant left, (B, 4) kg."""
    masses = self.satellite_masses(propellant_kg)
    body_mass[:, self.satellite_body_ids] = masses
    body_inertia[:, self.satellite_body_ids] = masses[..., None] * self.inertia_per_kg


class PhysicsArrays(NamedTuple):
  """One compiled physics' arrays as batches of one: views, bound once, written through.

  Attributes:
    data: The `mujoco.MjData` (its `time` and `warning` are read at each use).
    qpos: (1, nq).
    qvel: (1, nv).
    xfrc_applied: (1, nbody, 6) N, N m.
    sensordata: (1, nsensordata).
    body_mass: (1, nbody) kg.
    body_inertia: (1, nbody, 3) kg m^2.
  """

  data: mujoco.MjData
  qpos: np.ndarray
  qvel: np.ndarray
  xfrc_applied: np.ndarray
  sensordata: np.ndarray
  body_mass: np.ndarray
  body_inertia: np.ndarray

  @classmethod
  def of(cls, physics) -> 'PhysicsArrays':
    data, model = physics.data.ptr, physics.model.ptr
    return cls(data, data.qpos[None], data.qvel[None], data.xfrc_applied[None],
               data.sensordata[None], model.body_mass[None], model.body_inertia[None])


class SpacecraftDynamics:
  """Applies orbital forces and thrust to one compiled scene and spends propellant.

  Attributes:
    spacecraft: The batched step path (`SpacecraftModel`), here with a batch of one.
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
    self._physics, self._arrays = None, None
    self.reset(physics)

  def arrays(self, physics) -> PhysicsArrays:
    """`physics`' arrays as batches of one, bound at the first call for this physics.

    Reading `physics.data.qpos` through dm_control's wrappers makes new views at every
    access, about twenty a step; these are made once per physics object.
    """
    if physics is not self._physics:
      self._physics, self._arrays = physics, PhysicsArrays.of(physics)
    return self._arrays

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
    self._propellant = self.spacecraft.initial_propellant(1)
    self._thrust = np.zeros((1, 4, 3))
    self._orbital = np.zeros((1, len(self.index.body_ids), 3))
    self._total = self._orbital
    arrays = self.arrays(physics)
    self._time_before = np.array([arrays.data.time])
    self._warnings_before = health.warning_records(arrays.data)
    self._write_masses(physics)

  @property
  def propellant_kg(self) -> np.ndarray:
    return self._propellant[0]

  @property
  def thrust_n(self) -> np.ndarray:
    return self._thrust[0]

  @property
  def orbital_force_n(self) -> np.ndarray:
    return self._orbital[0]

  @property
  def satellite_masses_kg(self) -> np.ndarray:
    """Current satellite masses, m0 minus the propellant spent, (4,) kg."""
    return self.spacecraft.satellite_masses(self._propellant)[0]

  def before_step(self, physics, command_n) -> None:
    """Clips the thrust command, computes orbital forces and writes them to xfrc_applied.

    Args:
      physics: The scene's `mjcf.Physics`.
      command_n: Commanded thrust per satellite, (4, 3) N, in the Hill frame.
    """
    command_n = np.asarray(command_n, dtype=float)
    if command_n.shape != (4, 3):
      raise ValueError(f'thrust command must have shape (4, 3), got {command_n.shape}')
    arrays = self.arrays(physics)
    self._time_before = np.array([arrays.data.time])
    self._warnings_before = health.warning_records(arrays.data)
    self._thrust, self._orbital, self._total = self.spacecraft.apply_forces(
        command_n[None], self._propellant, arrays.qpos, arrays.qvel, arrays.body_mass,
        self._time_before, arrays.xfrc_applied)

  def after_step(self, physics) -> None:
    """Spends propellant, updates the satellites' masses and checks the step's health.

    Raises:
      SimulationDivergedError: `health.step_causes` found the step untrustworthy.
    """
    arrays = self.arrays(physics)
    self._propellant = self.spacecraft.spend_propellant(
        self._propellant, self._thrust, arrays.body_mass, arrays.body_inertia)
    time_s = arrays.data.time
    cause = health.step_causes(
        arrays.qpos, arrays.qvel, np.array([time_s]), self._time_before,
        self.spacecraft.timestep_s, self._total, self._warnings_before,
        health.warning_records(arrays.data))[0]
    if cause:
      raise health.SimulationDivergedError(float(time_s), cause)

  def step(self, physics, command_n) -> None:
    """One physics step under a thrust command: before_step, MuJoCo's step, after_step.

    Raises:
      SimulationDivergedError: dm_control's own check (it raises `PhysicsError` on MuJoCo's
        instability warnings) or ours found the state untrustworthy; the error names the time.
    """
    self.before_step(physics, command_n)
    try:
      physics.step()
    except control.PhysicsError as error:
      if isinstance(error, health.SimulationDivergedError):
        raise
      raise health.SimulationDivergedError(float(physics.data.time), str(error)) from error
    self.after_step(physics)

  def _write_masses(self, physics) -> None:
    arrays = self.arrays(physics)
    self.spacecraft.write_masses(self._propellant, arrays.body_mass, arrays.body_inertia)
