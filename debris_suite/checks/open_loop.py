"""Runs a scene open loop (a thrust pattern, no controller) and summarises what happened."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from debris_suite.checks import maneuvers
from debris_suite.checks.rig import Rig
from debris_suite.physics import contacts, health
from debris_suite.suite.scene import SceneSettings

PATTERNS = ('spread', 'wrap', 'coast')


@dataclasses.dataclass(frozen=True)
class OpenLoopSummary:
  """What an open-loop run did.

  Attributes:
    simulated_s: Simulated time, s.
    wall_s: Wall-clock time of the stepping loop, s.
    steps: Physics steps taken.
    first_contact_s: Time of the first net-Envisat contact, s, or None.
    max_contacts: Largest number of contacts in one step.
    propellant_used_kg: Propellant spent per satellite, (4,) kg.
    satellite_masses_kg: Final satellite masses, (4,) kg.
    max_edge_strain: Largest edge stretch seen (length / rest length - 1).
    envisat_displacement_m: Envisat's final centre-of-mass position, (3,) m.
    net_centre_m: Final mean position of the net's nodes, (3,) m.
    sample_times_s: Times of the recorded samples, (T,) s (empty unless recorded).
    barycentre_m: The net's barycentre (nodes and satellites) at each sample, (T, 3) m.
    corners_m: The four corner satellites' positions at each sample, (T, 4, 3) m.
  """

  simulated_s: float
  wall_s: float
  steps: int
  first_contact_s: float | None
  max_contacts: int
  propellant_used_kg: np.ndarray
  satellite_masses_kg: np.ndarray
  max_edge_strain: float
  envisat_displacement_m: np.ndarray
  net_centre_m: np.ndarray
  sample_times_s: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
  barycentre_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
  corners_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 4, 3)))

  @property
  def steps_per_second(self) -> float:
    return self.steps / self.wall_s if self.wall_s > 0 else float('inf')


def run(settings: SceneSettings = SceneSettings(), duration_s: float = 60.0,
        pattern: str = 'wrap', thrust_n: float | None = None,
        sample_period_s: float | None = None) -> OpenLoopSummary:
  """Builds the scene and steps it under a thrust pattern.

  Args:
    settings: The scene.
    duration_s: Simulated time, s.
    pattern: 'spread' (corners pulled apart), 'wrap' (net driven onto Envisat and closed
      around it) or 'coast' (no thrust).
    thrust_n: Thrust per satellite, N; defaults to the satellites' limit.
    sample_period_s: If given, the net's barycentre and corners are recorded at t = 0 and
      every `sample_period_s` (a whole number of physics steps), s.

  Raises:
    ValueError: For a bad pattern or duration.
    SimulationDivergedError: If the simulation diverges.
  """
  if pattern not in PATTERNS:
    raise ValueError(f'pattern must be one of {PATTERNS}, got {pattern!r}')
  if not duration_s > 0:
    raise ValueError(f'duration_s must be > 0, got {duration_s!r}')
  thrust_n = settings.satellite.thrust_limit_n if thrust_n is None else thrust_n
  rig = Rig(settings)
  scene, physics, dynamics = rig.scene, rig.physics, rig.dynamics
  envisat_body = rig.target_body_id
  flex_id = scene.net.flex_id(physics)
  steps = int(round(duration_s / settings.physics.timestep_s))
  every = _steps_per_sample(sample_period_s, settings.physics.timestep_s)
  samples = []

  def record():
    samples.append((float(physics.data.time), rig.net_barycentre()[0], rig.corners()))

  start = time.perf_counter()
  first_contact, max_contacts, max_strain = None, 0, 0.0
  if every:
    record()
  for step in range(steps):
    corners = dynamics.index.positions(physics.data.qpos)[dynamics.corner_rows]
    if pattern == 'spread':
      command = maneuvers.spread(corners, thrust_n)
    elif pattern == 'wrap':
      command = maneuvers.wrap(corners, physics.data.qpos[:3], thrust_n)
    else:
      command = np.zeros((4, 3))
    dynamics.step(physics, command)
    ncon = int(physics.data.ncon)
    max_contacts = max(max_contacts, ncon)
    if first_contact is None and contacts.flex_body_contacts(
        physics.model.ptr, physics.data.ptr, flex_id, envisat_body):
      first_contact = float(physics.data.time)
    max_strain = max(max_strain, health.max_edge_strain(physics.model.ptr, physics.data.ptr))
    if every and (step + 1) % every == 0:
      record()
  wall = time.perf_counter() - start
  nodes = physics.bind(scene.net.node_bodies).xpos
  return OpenLoopSummary(
      simulated_s=float(physics.data.time), wall_s=wall, steps=steps,
      first_contact_s=first_contact, max_contacts=max_contacts,
      propellant_used_kg=settings.satellite.propellant_kg - dynamics.propellant_kg,
      satellite_masses_kg=dynamics.satellite_masses_kg.copy(), max_edge_strain=max_strain,
      envisat_displacement_m=physics.data.qpos[:3].copy(), net_centre_m=nodes.mean(axis=0),
      **_samples(samples))


def _steps_per_sample(sample_period_s, timestep_s) -> int:
  """Physics steps between samples (0: no samples)."""
  if sample_period_s is None:
    return 0
  every = int(round(sample_period_s / timestep_s))
  if every < 1 or abs(every * timestep_s - sample_period_s) > 1e-9 * sample_period_s:
    raise ValueError(f'sample_period_s must be a whole number of physics steps '
                     f'({timestep_s} s), got {sample_period_s!r}')
  return every


def _samples(samples) -> dict:
  if not samples:
    return {}
  times, barycentres, corners = zip(*samples)
  return dict(sample_times_s=np.array(times), barycentre_m=np.array(barycentres),
              corners_m=np.array(corners))
