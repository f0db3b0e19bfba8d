"""The scene builder: structure, mass properties and input validation."""

import mujoco
import numpy as np
import pytest

from debris_suite.entities.debris import Debris, EnvisatSettings
from debris_suite.entities.net import NetSettings
from debris_suite.entities.satellite import SatelliteSettings
from debris_suite.physics import health
from debris_suite.physics.orbit import OrbitSettings
from debris_suite.checks import open_loop
from debris_suite.suite.scene import PhysicsSettings, SceneSettings, build_scene


def test_default_scene_has_the_papers_masses_and_layout():
  scene = build_scene()
  physics = scene.compile()
  model = physics.model
  envisat = physics.bind(scene.envisat.body)
  assert envisat.mass == pytest.approx(7821.0)
  np.testing.assert_allclose(envisat.inertia, [17023.3, 124825.7, 129112.2])
  nodes = physics.bind(scene.net.node_bodies)
  assert len(scene.net.node_bodies) == 100
  assert nodes.mass.sum() == pytest.approx(10.0)
  satellites = physics.bind([s.body for s in scene.satellites])
  np.testing.assert_allclose(satellites.mass, 350.0)
  # Satellites sit on the four corners of the 12 m net, 5 m above Envisat.
  mujoco.mj_kinematics(model.ptr, physics.data.ptr)
  corners = physics.bind(scene.net.corner_bodies).xpos
  np.testing.assert_allclose(satellites.xpos, corners)
  np.testing.assert_allclose(np.abs(corners[:, :2]), 6.0)
  np.testing.assert_allclose(corners[:, 2], 5.0)
  # The flex names the scoped node bodies (PyMJCF leaves this string alone).
  flex = scene.net.flex_id(physics)
  assert model.flex_vertnum[flex] == 100
  assert model.body(int(model.flex_vertbodyid[model.flex_vertadr[flex]])).name == 'net/node_0'
  # Envisat spans 26 m along x: from the solar array's tip to the bus's far end.
  geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == envisat.element_id]
  extent = [physics.data.geom_xpos[g, 0] + s * model.geom_size[g, 0]
            for g in geoms for s in (-1, 1)]
  assert max(extent) - min(extent) == pytest.approx(26.0)


@pytest.mark.parametrize('material, equality, bends, stretches', [
    ('edges', 1, False, False), ('shell', 1, True, False), ('elasticity', 0, False, True)])
def test_materials_compile_to_the_intended_flex(material, equality, bends, stretches):
  model = build_scene(SceneSettings(net=NetSettings(material=material))).compile().model
  assert model.neq == equality  # The inextensible-edge constraint.
  assert (np.abs(model.flex_bending).sum() > 0) == bends
  assert (np.abs(model.flex_stiffness).sum() > 0) == stretches


def test_self_collision_switch():
  on = build_scene(SceneSettings(net=NetSettings(self_collision=True))).compile()
  off = build_scene(SceneSettings(net=NetSettings(self_collision=False))).compile()
  assert on.model.flex_selfcollide[0] != off.model.flex_selfcollide[0]
  assert off.model.flex_selfcollide[0] == 0


def test_self_collision_modes_margin_and_flags_reach_the_model():
  settings = SceneSettings(
      net=NetSettings(self_collision='bvh', contact_margin_m=0.02),
      physics=PhysicsSettings(disable_flags=('island',), enable_flags=('energy',)))
  model = build_scene(settings).compile().model.ptr
  assert model.flex_selfcollide[0] == mujoco.mjtFlexSelf.mjFLEXSELF_BVH
  assert model.flex_margin[0] == pytest.approx(0.02)
  assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND
  assert model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_ENERGY
  default = build_scene().compile().model.ptr
  assert not default.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND
  assert default.flex_margin[0] == 0.0


BAD_INPUTS = [
    (lambda: NetSettings(rows=1), 'net.rows'),
    (lambda: NetSettings(columns=0), 'net.columns'),
    (lambda: NetSettings(mass_kg=0.0), 'net.mass_kg'),
    (lambda: NetSettings(mass_kg=-1.0), 'net.mass_kg'),
    (lambda: NetSettings(side_length_m=0.0), 'net.side_length_m'),
    (lambda: NetSettings(node_radius_m=-0.1), 'net.node_radius_m'),
    (lambda: NetSettings(material='rubber'), 'net.material'),
    (lambda: NetSettings(young_pa=-5.0), 'net.young_pa'),
    (lambda: NetSettings(poisson=0.5), 'net.poisson'),
    (lambda: NetSettings(poisson=-0.2), 'net.poisson'),
    (lambda: NetSettings(material='elasticity', poisson=0.4), 'net.poisson'),
    (lambda: NetSettings(damping=-1.0), 'net.damping'),
    (lambda: NetSettings(thickness_m=0.0), 'net.thickness_m'),
    (lambda: NetSettings(contact_margin_m=-0.01), 'net.contact_margin_m'),
    (lambda: NetSettings(self_collision='always'), 'net.self_collision'),
    (lambda: PhysicsSettings(disable_flags=('islands',)), 'physics.disable_flags'),
    (lambda: PhysicsSettings(enable_flags='sleep'), 'physics.enable_flags'),
    (lambda: SatelliteSettings(mass_kg=0.0), 'satellite.mass_kg'),
    (lambda: SatelliteSettings(propellant_kg=400.0), 'satellite.propellant_kg'),
    (lambda: SatelliteSettings(thrust_limit_n=-1.0), 'satellite.thrust_limit_n'),
    (lambda: SatelliteSettings(specific_impulse_s=0.0), 'satellite.specific_impulse_s'),
    (lambda: EnvisatSettings(mass_kg=-7821.0), 'envisat.mass_kg'),
    (lambda: EnvisatSettings(principal_inertia_kg_m2=(1.0, 1.0, 5.0)),
     'envisat.principal_inertia_kg_m2'),
    (lambda: OrbitSettings(model='kepler'), 'orbit.model'),
    (lambda: OrbitSettings(eccentricity=1.0), 'orbit.eccentricity'),
    (lambda: OrbitSettings(semi_major_axis_m=0.0), 'orbit.semi_major_axis_m'),
    (lambda: PhysicsSettings(timestep_s=0.0), 'physics.timestep_s'),
    (lambda: PhysicsSettings(timestep_s=-0.02), 'physics.timestep_s'),
    (lambda: PhysicsSettings(integrator='verlet'), 'physics.integrator'),
    (lambda: SceneSettings(physics=PhysicsSettings(integrator='implicitfast')),
     'physics.integrator'),
    (lambda: SceneSettings(net_position_m=(0.0, 1.0)), 'net_position_m'),
    (lambda: SceneSettings(net='shell'), 'net'),
]


@pytest.mark.parametrize('make, parameter', BAD_INPUTS)
def test_invalid_input_names_the_parameter(make, parameter):
  with pytest.raises(ValueError, match=parameter.replace('.', r'\.')):
    make()


def test_range_is_in_the_message():
  with pytest.raises(ValueError, match=r'\[0.0, 0.5\)'):
    NetSettings(poisson=0.7)


def test_edges_allow_the_implicit_integrators():
  settings = SceneSettings(net=NetSettings(material='edges'),
                           physics=PhysicsSettings(integrator='implicitfast'))
  build_scene(settings).compile()


def test_divergence_is_reported_with_time_and_cause():
  """A stiff membrane under explicit Euler at 20 ms blows up: it must raise, not go quiet."""
  settings = SceneSettings(net=NetSettings(material='elasticity', young_pa=1e8),
                           physics=PhysicsSettings(integrator='Euler'))
  with pytest.raises(health.SimulationDivergedError, match=r'diverged at t = .*(BADQACC|non-finite)') as error:
    open_loop.run(settings, duration_s=60.0, pattern='spread')
  assert 0 < error.value.time_s < 60.0


def test_debris_from_a_user_mesh(tmp_path):
  cube = tmp_path / 'cube.obj'
  corners = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
  faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
  cube.write_text(''.join(f'v {x} {y} {z}\n' for x, y, z in corners) +
                  ''.join('f ' + ' '.join(map(str, f)) + '\n' for f in faces))
  from dm_control import mjcf
  debris = Debris(str(cube), mass_kg=500.0, principal_inertia_kg_m2=(300.0, 300.0, 300.0))
  physics = mjcf.Physics.from_mjcf_model(debris.mjcf_model)
  assert physics.bind(debris.body).mass == pytest.approx(500.0)
  assert physics.model.ngeom == 1 and physics.model.nmesh == 1
  with pytest.raises(ValueError, match='mesh_path'):
    Debris(str(tmp_path / 'missing.obj'), mass_kg=1.0, principal_inertia_kg_m2=(1, 1, 1))
  with pytest.raises(ValueError, match='mass_kg'):
    Debris(str(cube), mass_kg=0.0, principal_inertia_kg_m2=(1, 1, 1))


@pytest.mark.slow
def test_replicates_move_the_start_by_the_shift_and_random_sets_differ_from_the_lattice():
  import debris_suite
  from debris_suite.suite import starts

  def start(**params):
    env = debris_suite.load('static_capture', seed=0, start=3, time_limit_s=1.0, **params)
    env.reset()
    return np.asarray(env.task.start_position_m)

  base = start()
  shifted = start(replicate=2)
  np.testing.assert_allclose(np.linalg.norm(shifted - base), starts.REPLICATE_SHIFT_M,
                             rtol=1e-6)
  assert np.linalg.norm(start(replicate=2, replicate_shift_m=1e-3) - base) == \
      pytest.approx(1e-3, rel=1e-6)
  points = starts.random_points()
  np.testing.assert_allclose(np.linalg.norm(points, axis=1), 1.0)
  assert np.abs(points - starts.sphere_points()).max() > 0.5
  assert abs(points.mean(axis=0)).max() < 0.15  # Spread over the sphere, not clustered.
  random_start = start(start_set='random')
  assert np.linalg.norm(random_start - base) > 1.0
  with pytest.raises(ValueError, match='start_set'):
    debris_suite.load('static_capture', start_set='grid')
  with pytest.raises(ValueError, match='replicate'):
    debris_suite.load('static_capture', replicate=-1)


def test_net_distance_to_the_target_surface_follows_its_boxes_and_attitude():
  import debris_suite
  env = debris_suite.load('static_capture', seed=0, start_direction=(0.0, 0.0, 1.0),
                          start_distance_m=2.0, time_limit_s=1.0, guidance='paper')
  env.reset()
  logic, physics = env.task.logic, env.physics
  qpos = physics.data.qpos[None].copy()
  # 2 m above the bus's top face; the solar array lies lower and farther.
  np.testing.assert_allclose(logic.net_distance(qpos), [2.0], atol=1e-9)
  np.testing.assert_array_equal(logic.off_target(qpos), [True])  # Farther than 1 m.
  # Envisat turned about x: its solar array now stands 2.5 m tall, under the net's edge.
  # MuJoCo's own geom distances (node spheres of 5 cm) give the reference.
  angle = np.deg2rad(70.0)
  qpos[0, logic.target_quaternion_addresses] = [np.cos(angle / 2), np.sin(angle / 2), 0, 0]
  physics.data.qpos[:] = qpos[0]
  physics.forward()
  data = physics.data
  envisat = physics.bind(env.task.scene.envisat.body).element_id
  nodes = env.task.dynamics.index.positions(data.qpos)[1:]
  reference = np.inf
  for geom in np.flatnonzero(physics.model.geom_bodyid == envisat):  # MuJoCo's own poses.
    local = (nodes - data.geom_xpos[geom]) @ data.geom_xmat[geom].reshape(3, 3)
    outside = np.maximum(np.abs(local) - physics.model.geom_size[geom], 0.0)
    reference = min(reference, np.linalg.norm(outside, axis=1).min())
  distance = logic.net_distance(qpos)[0]
  assert distance < 1.9  # The array came closer than the bus.
  np.testing.assert_allclose(distance, reference, atol=1e-6)


def test_a_material_s_own_defaults_are_one_table_for_load_and_for_scenes_built_by_hand():
  """`scene.MATERIAL_DEFAULTS`: `load`'s parameters and `material_scene` give one scene; the
  `edges` net takes two 10 ms physics steps per control step and the stiff edge constraint,
  the other materials the dataclasses' defaults."""
  from debris_suite.suite import parameters, scene as scene_lib
  for material in ('edges', 'shell', 'elasticity'):
    built = parameters.build('static_capture', {'net': material})
    assert built.scene == scene_lib.material_scene(material)
    assert built.canonical == ({} if material == 'shell' else {'net': material})
  edges = scene_lib.material_scene('edges')
  assert (edges.physics.timestep_s, edges.net.edge_timeconst_s,
          edges.net.edge_impedance_min, edges.net.edge_impedance_max) == (0.01, 0.001, 0.999,
                                                                          0.9999)
  assert scene_lib.material_scene('shell') == scene_lib.SceneSettings()
  # A parameter given says what it says, and names itself in the id.
  paper_step = parameters.build('static_capture', {'net': 'edges', 'physics_timestep_s': 0.02})
  assert paper_step.scene.physics.timestep_s == 0.02
  assert paper_step.scene.net.edge_timeconst_s == 0.001
  assert paper_step.canonical == {'net': 'edges', 'physics_timestep_s': 0.02}
  with pytest.raises(ValueError, match='net.material'):
    scene_lib.material_scene('rope')
