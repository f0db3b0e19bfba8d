"""Accuracy checks against closed forms, shared by the tests and `benchmarks/physics_core.py`."""

from __future__ import annotations

import numpy as np

from debris_suite.checks.rig import Rig
from debris_suite.entities.net import NetSettings
from debris_suite.physics.orbit import OrbitSettings, cw_closed_form
from debris_suite.suite.scene import SceneSettings


def free_drift(model: str, offset_m: float, duration_s: float = 600.0, nodes: int = 3,
               record_every: int = 500):
  """Releases a net (no thrust, no contact) at `offset_m` from Envisat and records it.

  Returns:
    (settings, initial barycentre position (3,) m, initial velocity (3,) m/s,
    record times (T,) s, barycentre positions (T, 3) m) of the net with its satellites.
  """
  start = np.array([1.0, 0.6, 0.4]) * offset_m
  settings = SceneSettings(net=NetSettings(rows=nodes, columns=nodes, material='edges'),
                           orbit=OrbitSettings(model=model), net_position_m=tuple(start),
                           net_velocity_m_s=(0.01, -0.02, 0.015))
  rig = Rig(settings)
  physics, dynamics, barycentre = rig.physics, rig.dynamics, rig.net_barycentre

  x0, v0 = barycentre()
  trajectory = [x0]
  steps = int(round(duration_s / settings.physics.timestep_s))
  for step in range(1, steps + 1):
    dynamics.step(physics, np.zeros((4, 3)))
    if step % record_every == 0:
      trajectory.append(barycentre()[0])
  times = np.arange(len(trajectory)) * record_every * settings.physics.timestep_s
  return settings, x0, v0, times, np.array(trajectory)


def relative_error(trajectory: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
  """(largest position error m, that error / distance the reference travelled)."""
  error = float(np.max(np.linalg.norm(trajectory - reference, axis=1)))
  return error, error / float(np.linalg.norm(reference[-1] - reference[0]))


def cw_drift_error(offset_m: float = 50.0, duration_s: float = 600.0):
  """Scene drift under `cw` against the closed-form CW solution: (error m, relative)."""
  settings, x0, v0, times, trajectory = free_drift('cw', offset_m, duration_s)
  reference, _ = cw_closed_form(x0, v0, settings.orbit.mean_motion_rad_s, times)
  return relative_error(trajectory, reference)


def ya_linearisation_error(offset_m: float, duration_s: float = 600.0):
  """Scene drift under `ya` against `nonlinear` from the same start: (error m, relative)."""
  *_, linear = free_drift('ya', offset_m, duration_s)
  *_, exact = free_drift('nonlinear', offset_m, duration_s)
  return relative_error(linear, exact)


def thrown_net(material: str, duration_s: float = 8.0):
  """Throws the net at Envisat at 1 m/s with orbital forces and thrust off.

  Returns:
    (relative drift of the scene's total linear momentum, steps with net-Envisat contact,
    Envisat's final speed m/s).
  """
  from debris_suite.physics import contacts  # Local: only this check needs it.
  settings = SceneSettings(net=NetSettings(material=material), orbit=OrbitSettings(model='none'),
                           net_position_m=(0.5, 0.3, 4.0), net_velocity_m_s=(0.0, 0.0, -1.0))
  rig = Rig(settings)
  physics, dynamics, index, momentum = rig.physics, rig.dynamics, rig.index, rig.momentum
  flex_id = rig.scene.net.flex_id(physics)
  envisat = rig.target_body_id

  initial = momentum()
  touched_steps = 0
  for _ in range(int(round(duration_s / settings.physics.timestep_s))):
    dynamics.step(physics, np.zeros((4, 3)))
    touched_steps += contacts.flex_body_contacts(physics.model.ptr, physics.data.ptr,
                                                 flex_id, envisat) > 0
  drift = float(np.linalg.norm(momentum() - initial) / np.linalg.norm(initial))
  return drift, touched_steps, float(np.linalg.norm(index.velocities(physics.data.qvel)[0]))
