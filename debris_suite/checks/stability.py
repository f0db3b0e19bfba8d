"""Numerical-stability stress test: runs one capture scenario and classifies it.

A *cell* is one net material with a few settings moved away from the paper's defaults (see
`PARAMETERS`). Its scenario: the net starts 5 m above Envisat moving towards it at the impact
speed, the satellites fly the open-loop 'wrap' pattern at their thrust limit for `wrap_s`
(long enough to hit Envisat and wrap it), then coast with no thrust for `coast_s`. After every
physics step four cheap checks run; the first to fail stops the cell and names the reason:

* ``diverged``: a non-finite qpos / qvel or a fatal MuJoCo warning (`health.divergence_cause`,
  raised as `SimulationDivergedError` or dm_control's `PhysicsError`);
* ``mujoco error``: MuJoCo itself raised (`mujoco.FatalError`, `mujoco.UnexpectedError`);
* ``excessive stretch``: an edge longer than (1 + `max_strain`) times its rest length;
* ``penetration``: a net-Envisat contact deeper than `penetration_radii` node radii;
* ``energy growth``: in the coast phase, with no input, the kinetic energy grew by more than
  `energy_growth_factor` (plus `energy_floor_j`) over its reference.

Kinetic energy is measured in the barycentric frame of the whole scene (point masses plus
Envisat's rotation). Without thrust the only external forces are the orbital ones, whose
tidal part is about n^2 r ~ 1e-6 m/s^2 here, so this frame is inertial over the coast and
contact, damping and the solver can only take energy out. Energy relative to Envisat is not
bounded that way: Envisat accelerates while the net pushes it, and its frame with it.

The coast phase starts with `settle_s` in which the reference is the largest energy seen: when
the thrust stops, the tension the satellites held in the net (the soft edge constraints of
`edges` and `shell`, the membrane of `elasticity`) is released into motion, which raises the
kinetic energy by up to ~70 % within about 2 s in the default scenes. A numerical
instability keeps growing past that window; the release does not.

`run_cell('shell', {'timestep_s': 0.04})` runs one cell and returns a `CellResult`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Mapping

import mujoco
import numpy as np
from dm_control.rl import control

from debris_suite import validation
from debris_suite.checks import maneuvers
from debris_suite.checks.rig import Rig
from debris_suite.entities.net import MATERIALS
from debris_suite.physics import contacts, health
from debris_suite.physics.dynamics import SpacecraftDynamics
from debris_suite.suite.scene import SceneSettings, material_scene

STABLE, UNSTABLE = 'stable', 'unstable'
DIVERGED = 'diverged'
MUJOCO_ERROR = 'mujoco error'
EXCESSIVE_STRETCH = 'excessive stretch'
PENETRATION = 'penetration'
ENERGY_GROWTH = 'energy growth'
REASONS = (DIVERGED, MUJOCO_ERROR, EXCESSIVE_STRETCH, PENETRATION, ENERGY_GROWTH)

# Settings a cell can move, with their units and which materials they affect.
PARAMETERS = {
    'young_pa': "net Young's modulus, Pa (shell and elasticity only)",
    'damping': 'net Rayleigh damping, s (shell and elasticity only)',
    'timestep_s': 'physics time step, s',
    'net_mass_kg': 'total net mass, kg (sets the node-to-satellite mass ratio)',
    'thrust_n': 'thrust limit per satellite, N',
    'impact_speed_m_s': 'start speed of the net towards Envisat, m/s',
    'nodes_per_side': 'net resolution, nodes along each side (integer >= 2)',
}
ELASTIC_ONLY = ('young_pa', 'damping')


@dataclasses.dataclass(frozen=True)
class StabilityLimits:
  """Thresholds of the checks.

  Attributes:
    max_strain: Largest allowed edge stretch, length / rest length - 1 (1.0: twice as long).
    penetration_radii: Deepest allowed net-Envisat contact penetration, in node radii.
    energy_growth_factor: In the coast phase (after `settle_s`), the kinetic energy must stay
      below this factor times its reference, plus `energy_floor_j`.
    energy_floor_j: Absolute allowance on top of the factor, J (covers a coast from rest).
    settle_s: Start of the coast phase in which the thrust-held tension is released; the
      reference energy is the largest kinetic energy seen in it, s.
  """

  max_strain: float = 1.0
  penetration_radii: float = 2.0
  energy_growth_factor: float = 1.5
  energy_floor_j: float = 1e-3
  settle_s: float = 2.0

  def __post_init__(self):
    validation.require_positive('limits.max_strain', self.max_strain)
    validation.require_positive('limits.penetration_radii', self.penetration_radii)
    if not (isinstance(self.energy_growth_factor, (int, float))
            and self.energy_growth_factor >= 1.0):
      raise ValueError('limits.energy_growth_factor must be a number >= 1, got '
                       f'{self.energy_growth_factor!r}')
    validation.require_non_negative('limits.energy_floor_j', self.energy_floor_j)
    validation.require_non_negative('limits.settle_s', self.settle_s)


@dataclasses.dataclass(frozen=True)
class Phases:
  """Durations of the scenario.

  Attributes:
    wrap_s: Simulated time flying the 'wrap' pattern at the thrust limit, s.
    coast_s: Simulated time with no thrust afterwards, s (must exceed `settle_s`).
  """

  wrap_s: float = 20.0
  coast_s: float = 10.0

  def __post_init__(self):
    validation.require_non_negative('phases.wrap_s', self.wrap_s)
    validation.require_positive('phases.coast_s', self.coast_s)


@dataclasses.dataclass(frozen=True)
class CellResult:
  """How one cell went.

  Attributes:
    material: Net material.
    parameters: The settings moved off the defaults, name -> value (units in `PARAMETERS`).
    status: `STABLE` or `UNSTABLE`.
    reason: One of `REASONS`, or None when stable.
    detail: What exactly failed (the MuJoCo warning, the measured value), or '' when stable.
    trouble_s: Simulated time of the failed check, s, or None when stable.
    simulated_s: Simulated time reached, s.
    steps: Physics steps taken.
    wall_s: Wall-clock time of the cell (build, compile and stepping), s.
    timestep_s: Physics step, s.
    node_to_satellite_mass_ratio: One net node's mass over one satellite's mass.
    first_contact_s: First net-Envisat contact, s, or None.
    max_strain: Largest edge stretch seen (length / rest length - 1).
    max_penetration_m: Deepest net-Envisat contact penetration seen, m.
    coast_reference_energy_j: Reference kinetic energy of the coast (largest in the settle
      window), barycentric frame, J; None if the coast was not reached.
    max_coast_energy_j: Largest kinetic energy after the settle window, J; None if not reached.
    coast_energy_ratio: `max_coast_energy_j / coast_reference_energy_j` (inf from a zero
      reference); None if not reached.
  """

  material: str
  parameters: dict
  status: str
  reason: str | None
  detail: str
  trouble_s: float | None
  simulated_s: float
  steps: int
  wall_s: float
  timestep_s: float
  node_to_satellite_mass_ratio: float
  first_contact_s: float | None
  max_strain: float
  max_penetration_m: float
  coast_reference_energy_j: float | None
  max_coast_energy_j: float | None
  coast_energy_ratio: float | None

  @property
  def stable(self) -> bool:
    return self.status == STABLE

  def to_dict(self) -> dict:
    """The result as JSON-ready plain values (infinities as None)."""
    row = dataclasses.asdict(self)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in row.items()}


def _require_parameter(material: str, name: str, value) -> None:
  if name not in PARAMETERS:
    raise ValueError(f'unknown stability parameter {name!r}; expected one of '
                     f'{", ".join(PARAMETERS)}')
  if name in ELASTIC_ONLY and material == 'edges':
    raise ValueError(f'parameter {name!r} has no effect on material {material!r} (inextensible '
                     'edges); vary it for shell or elasticity')
  if name == 'nodes_per_side':
    validation.require_int_at_least(name, value, 2)
  elif name in ('timestep_s', 'net_mass_kg'):
    validation.require_positive(name, value)
  else:
    validation.require_non_negative(name, value)


def cell_settings(material: str, parameters: Mapping[str, float] | None = None,
                  base: SceneSettings | None = None) -> SceneSettings:
  """The scene of one cell: `base` with the material and the moved settings.

  Args:
    material: Net material, one of `MATERIALS`.
    parameters: Settings to move, name (a key of `PARAMETERS`) -> value in its unit.
    base: Scene to start from; None: the material's defaults (`scene.material_scene`: the
      paper's, and the `edges` net's own physics step and edge constraint).

  Raises:
    ValueError: For an unknown material or parameter, a parameter that does not affect the
      material, or a value out of range; the message names the parameter.
  """
  validation.require_choice('material', material, MATERIALS)
  if base is None:
    base = material_scene(material)
  if not isinstance(base, SceneSettings):
    raise ValueError(f'base must be a SceneSettings, got {base!r}')
  parameters = dict(parameters or {})
  for name, value in parameters.items():
    _require_parameter(material, name, value)
  net = {'material': material}
  if 'young_pa' in parameters:
    net['young_pa'] = float(parameters['young_pa'])
  if 'damping' in parameters:
    net['damping'] = float(parameters['damping'])
  if 'net_mass_kg' in parameters:
    net['mass_kg'] = float(parameters['net_mass_kg'])
  if 'nodes_per_side' in parameters:
    net['rows'] = net['columns'] = parameters['nodes_per_side']
  scene = {'net': dataclasses.replace(base.net, **net)}
  if 'timestep_s' in parameters:
    scene['physics'] = dataclasses.replace(base.physics,
                                           timestep_s=float(parameters['timestep_s']))
  if 'thrust_n' in parameters:
    scene['satellite'] = dataclasses.replace(base.satellite,
                                             thrust_limit_n=float(parameters['thrust_n']))
  if 'impact_speed_m_s' in parameters:
    scene['net_velocity_m_s'] = (0.0, 0.0, -float(parameters['impact_speed_m_s']))
  return dataclasses.replace(base, **scene)


def kinetic_energy_j(dynamics: SpacecraftDynamics, physics, debris_inertia_kg_m2) -> float:
  """Kinetic energy of the scene in its barycentric frame, J.

  The translational energy of every point mass (nodes with their satellites, and Envisat)
  relative to the scene's centre-of-mass velocity, plus Envisat's rotational energy
  (its free joint's angular velocity is in its principal frame).

  Args:
    dynamics: The scene's `SpacecraftDynamics` (point-mass index; debris is row 0).
    physics: The compiled scene.
    debris_inertia_kg_m2: Envisat's principal inertia, (3,) kg m^2.
  """
  index = dynamics.index
  masses = index.masses(physics.model.body_mass)
  velocities = index.velocities(physics.data.qvel)
  centre = masses @ velocities / masses.sum()
  translation = 0.5 * float(masses @ np.sum((velocities - centre)**2, axis=1))
  spin = physics.data.qvel[index.qvel_addresses[0, 0] + 3:index.qvel_addresses[0, 0] + 6]
  return translation + 0.5 * float(np.asarray(debris_inertia_kg_m2) @ spin**2)




# Called once a step after the thrust is written and before MuJoCo steps, with the physics and
# the phase ('wrap' or 'coast'); tests use it to inject a fault.
Disturbance = Callable[[object, str], None]


def _step(dynamics, physics, command, disturbance, phase):
  """One physics step of a cell; (DIVERGED or MUJOCO_ERROR, detail) if it failed, else None."""
  try:
    dynamics.before_step(physics, command)
    if disturbance is not None:
      disturbance(physics, phase)
    physics.step()
    dynamics.after_step(physics)
  except health.SimulationDivergedError as error:
    return DIVERGED, error.cause
  except control.PhysicsError as error:  # dm_control's own check of MuJoCo's warnings.
    return DIVERGED, str(error)
  except (mujoco.FatalError, mujoco.UnexpectedError) as error:
    return MUJOCO_ERROR, str(error)
  return None


class _CellMonitor:
  """The checks after each healthy step of a cell (stretch, penetration, coast energy) and
  what they measured so far."""

  def __init__(self, limits, node_radius_m, wrap_steps, settle_steps, flex_id, target_body,
               inertia_kg_m2):
    self._limits = limits
    self._penetration_limit_m = limits.penetration_radii * node_radius_m
    self._wrap_steps, self._settle_steps = wrap_steps, settle_steps
    self._flex_id, self._target_body, self._inertia = flex_id, target_body, inertia_kg_m2
    self.first_contact = None
    self.max_strain = self.max_penetration = 0.0
    self.reference = self.max_coast = None

  def check(self, dynamics, physics, steps):
    """(reason, detail) of the first check that fails after `steps` steps, else None."""
    model, data, limits = physics.model.ptr, physics.data.ptr, self._limits
    strain = health.max_edge_strain(model, data)
    self.max_strain = max(self.max_strain, strain)
    penetration = contacts.flex_body_penetration_m(model, data, self._flex_id,
                                                   self._target_body)
    self.max_penetration = max(self.max_penetration, penetration)
    if self.first_contact is None and contacts.flex_body_contacts(
        model, data, self._flex_id, self._target_body):
      self.first_contact = float(data.time)
    if strain > limits.max_strain:
      return EXCESSIVE_STRETCH, f'edge strain {strain:.3g} > {limits.max_strain:g}'
    if penetration > self._penetration_limit_m:
      return PENETRATION, (f'net-Envisat penetration {penetration:.3g} m > '
                           f'{self._penetration_limit_m:.3g} m '
                           f'({limits.penetration_radii:g} node radii)')
    if steps >= self._wrap_steps:
      return self._check_energy(kinetic_energy_j(dynamics, physics, self._inertia), steps)
    return None

  def _check_energy(self, energy, steps):
    limits = self._limits
    if steps <= self._settle_steps or self.reference is None:
      self.reference = energy if self.reference is None else max(self.reference, energy)
      return None
    self.max_coast = energy if self.max_coast is None else max(self.max_coast, energy)
    bound = limits.energy_growth_factor * self.reference + limits.energy_floor_j
    if energy > bound:
      return ENERGY_GROWTH, (f'coast kinetic energy {energy:.4g} J > {bound:.4g} J '
                             f'({limits.energy_growth_factor:g} x reference '
                             f'{self.reference:.4g} J + {limits.energy_floor_j:g} J)')
    return None


def run_cell(material: str, parameters: Mapping[str, float] | None = None, *,
             base: SceneSettings | None = None, phases: Phases = Phases(),
             limits: StabilityLimits = StabilityLimits(),
             disturbance: Disturbance | None = None) -> CellResult:
  """Runs one cell's wrap-then-coast scenario and classifies it stable or unstable.

  Args:
    material: Net material, one of `MATERIALS`.
    parameters: Settings moved off `base`, name (a key of `PARAMETERS`) -> value.
    base: Scene to start from.
    phases: Durations of the wrap and coast phases.
    limits: Thresholds of the checks.
    disturbance: Optional fault injection, see `Disturbance`.

  Returns:
    The `CellResult`; the run stops at the first failed check.

  Raises:
    ValueError: For bad settings (see `cell_settings`) or a coast no longer than the settle
      window.
  """
  _check_run_arguments(phases, limits)
  settings = cell_settings(material, parameters, base)
  start = time.perf_counter()
  rig = Rig(settings)
  timestep = settings.physics.timestep_s
  wrap_steps = int(round(phases.wrap_s / timestep))
  settle_steps = wrap_steps + int(round(limits.settle_s / timestep))
  total_steps = wrap_steps + int(round(phases.coast_s / timestep))
  monitor = _CellMonitor(limits, settings.net.node_radius_m, wrap_steps, settle_steps,
                         rig.scene.net.flex_id(rig.physics), rig.target_body_id,
                         np.asarray(settings.envisat.principal_inertia_kg_m2, dtype=float))
  steps, reason, detail, trouble = _run_steps(
      rig, monitor, settings.satellite.thrust_limit_n, wrap_steps, total_steps, timestep,
      disturbance)
  wall = time.perf_counter() - start
  return CellResult(
      material=material, parameters=dict(parameters or {}),
      status=STABLE if reason is None else UNSTABLE, reason=reason, detail=detail,
      trouble_s=trouble, simulated_s=steps * timestep, steps=steps, wall_s=wall,
      timestep_s=timestep,
      node_to_satellite_mass_ratio=settings.net.node_mass_kg / settings.satellite.mass_kg,
      first_contact_s=monitor.first_contact, max_strain=monitor.max_strain,
      max_penetration_m=monitor.max_penetration,
      coast_reference_energy_j=monitor.reference, max_coast_energy_j=monitor.max_coast,
      coast_energy_ratio=_energy_ratio(monitor.reference, monitor.max_coast))


def _check_run_arguments(phases, limits) -> None:
  """Raises ValueError unless `phases` and `limits` have their types and the coast (s)
  outlasts the settle window (s)."""
  if not isinstance(phases, Phases):
    raise ValueError(f'phases must be a Phases, got {phases!r}')
  if not isinstance(limits, StabilityLimits):
    raise ValueError(f'limits must be a StabilityLimits, got {limits!r}')
  if not phases.coast_s > limits.settle_s:
    raise ValueError(f'phases.coast_s ({phases.coast_s}) must exceed limits.settle_s '
                     f'({limits.settle_s})')


def _run_steps(rig, monitor, thrust_n, wrap_steps, total_steps, timestep_s, disturbance):
  """Flies the wrap pattern, then coasts, until `total_steps` or the first failed check.

  Args:
    rig: The cell's `Rig`.
    monitor: Its `_CellMonitor` (keeps what the checks measured).
    thrust_n: Thrust limit of each satellite during the wrap, N.
    wrap_steps: Steps of the wrap phase; the coast follows to `total_steps`.
    total_steps: Steps of the whole scenario.
    timestep_s: Physics timestep, s.
    disturbance: Optional fault injection, see `Disturbance`.

  Returns:
    (steps taken, reason or None, detail ('' when stable), simulated time of the failure in s
    or None).
  """
  dynamics, physics = rig.dynamics, rig.physics
  data = physics.data.ptr
  steps = 0
  while steps < total_steps:
    phase = 'wrap' if steps < wrap_steps else 'coast'
    command = _command(dynamics, data, phase, thrust_n)
    failure = _step(dynamics, physics, command, disturbance, phase)
    steps += 1
    if failure is not None:
      # MuJoCo resets the state (and its clock) on a bad one, so time comes from the count.
      return (steps, *failure, steps * timestep_s)
    failure = monitor.check(dynamics, physics, steps)
    if failure is not None:
      return (steps, *failure, float(data.time))
  return steps, None, '', None


def _command(dynamics, data, phase, thrust_n):
  """(4, 3) thrust commands in N: the wrap pattern at `thrust_n` in the wrap, none after."""
  if phase != 'wrap':
    return np.zeros((4, 3))
  corners = dynamics.index.positions(data.qpos)[dynamics.corner_rows]
  return maneuvers.wrap(corners, data.qpos[:3], thrust_n)


def _energy_ratio(reference, max_coast):
  """Largest coast kinetic energy over the reference (None if either is unmeasured)."""
  if max_coast is None or reference is None:
    return None
  if reference > 0:
    return max_coast / reference
  return math.inf if max_coast > 0 else 1.0
