"""The capture test's reference velocity on a spinning target (`capture.reference`)."""

import mujoco
import numpy as np
import pytest

import debris_suite
from debris_suite import geometry
from debris_suite.suite import capture_criteria


def _step(env, steps):
  agent, timestep = debris_suite.make_agent(env), env.reset()
  for _ in range(steps):
    timestep = env.step(agent(timestep))
  return env


def test_the_material_point_moves_with_the_spin_mujoco_reports():
  env = _step(debris_suite.load('tumbling_capture', spin_deg_s=3.0, alpha_deg=60.0,
                                beta_deg=30.0, time_limit_s=2.0, net='edges',
                                **{'capture.reference': 'material_point'}), 20)
  physics, logic = env.physics, env.task.logic
  qpos, qvel = physics.data.qpos[None], physics.data.qvel[None]
  body = int(physics.bind(env.task.scene.target.body).element_id)
  world = np.zeros(6)
  mujoco.mj_objectVelocity(physics.model.ptr, physics.data.ptr, mujoco.mjtObj.mjOBJ_BODY, body,
                           world, 0)
  rotation = geometry.quaternion_to_matrix(qpos[:, logic.target_quaternion_addresses])
  spin = (rotation * qvel[:, logic._target_spin_addresses][:, None, :]).sum(axis=-1)
  np.testing.assert_allclose(spin[0], world[:3], rtol=1e-12, atol=1e-15)
  assert np.linalg.norm(world[:3]) == pytest.approx(np.deg2rad(3.0), rel=1e-3)
  # The reference differs from the centre of mass's velocity by omega x r.
  velocities = logic.spacecraft.index.velocities(qvel)
  masses = logic.spacecraft.index.masses(physics.model.body_mass[None])
  reference = logic._reference_velocity(qpos, qvel, velocities, masses)
  positions = logic.spacecraft.index.positions(qpos)
  point = capture_criteria.barycentre_of('system', positions, masses)
  expected = velocities[:, 0] + np.cross(spin, point - positions[:, 0])
  np.testing.assert_allclose(reference, expected, rtol=1e-12, atol=1e-15)
  assert np.linalg.norm(reference - velocities[:, 0]) > 0.1 * np.deg2rad(3.0)


def test_on_a_target_at_rest_both_references_measure_the_same_speed():
  params = dict(start=0, time_limit_s=3.0, net='edges', controller='pid')
  speeds = []
  for reference in capture_criteria.REFERENCES:
    env = _step(debris_suite.load('static_capture', **params,
                                  **{'capture.reference': reference}), 100)
    physics = env.physics
    met = env.task.logic.conditions(physics.data.qpos[None], physics.data.qvel[None],
                                    physics.model.body_mass[None])
    speeds.append(met.relative_speed_m_s[0])
  assert speeds[0] == speeds[1] and speeds[0] > 0  # Envisat does not turn: omega = 0.


def test_a_bad_reference_is_named():
  with pytest.raises(ValueError, match='capture.reference'):
    debris_suite.load('static_capture', **{'capture.reference': 'surface'})
