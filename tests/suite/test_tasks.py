"""The registered tasks through the dm_env API: smoke, determinism, phases, capture."""

import mujoco
import numpy as np
import pytest
from dm_control.composer import observation
from dm_control.rl import control

import debris_suite
from debris_suite.agents import fsm
from debris_suite.physics import health
from debris_suite.runners.episode import run_episode
from debris_suite.suite import starts


@pytest.mark.parametrize('name', debris_suite.ALL)
def test_smoke_every_registered_task(name):
  env = debris_suite.load(name, seed=1)
  spec = env.observation_spec()
  timestep = env.reset()
  assert set(timestep.observation) == set(spec)
  for key, value in timestep.observation.items():
    spec[key].validate(value)
  action_spec = env.action_spec()
  assert action_spec.shape == (12,)
  rng = np.random.default_rng(0)
  for _ in range(50):
    action = rng.uniform(action_spec.minimum, action_spec.maximum, size=action_spec.shape)
    timestep = env.step(action)
    for key, value in timestep.observation.items():
      spec[key].validate(value)
  assert np.all(np.linalg.norm(timestep.observation['thrust'], axis=1) <= 20.0 + 1e-9)
  assert timestep.observation['propellant'].max() < 200.0  # Thrust was really spent.


def _short_episode(seed, **params):
  env = debris_suite.load('static_capture', seed=seed, controller='pid', time_limit_s=4.0,
                          **params)
  agent = debris_suite.make_agent(env)
  timestep, observations = env.reset(), []
  observations.append(timestep.observation)
  while not timestep.last():
    timestep = env.step(agent(timestep))
    observations.append(timestep.observation)
  return observations, env.task.metrics()


@pytest.mark.slow
def test_same_seed_gives_bit_identical_episodes():
  first, first_metrics = _short_episode(seed=7)
  second, second_metrics = _short_episode(seed=7)
  assert len(first) == len(second) == 201
  for a, b in zip(first, second):
    for key in a:
      np.testing.assert_array_equal(a[key], b[key])
  assert first_metrics == second_metrics
  other, _ = _short_episode(seed=8)
  assert not np.array_equal(other[0]['corner_positions'], first[0]['corner_positions'])


@pytest.mark.slow
def test_a_reused_environment_compiles_once_and_repeats_its_episodes_exactly():
  env = debris_suite.load('static_capture', controller='pid', start=17, time_limit_s=4.0)
  agent = debris_suite.make_agent(env)
  episodes, models = [], []
  for _ in range(2):
    timestep = env.reset()
    models.append(env.physics.model.ptr)
    observations = [timestep.observation]
    while not timestep.last():
      timestep = env.step(agent(timestep))
      observations.append(timestep.observation)
    episodes.append((observations, env.task.metrics()))
  assert models[0] is models[1]  # Not recompiled.
  assert env.physics._contexts is None  # Nothing rendered, so no GL context was made.
  (first, first_metrics), (second, second_metrics) = episodes
  assert first_metrics == second_metrics and first_metrics['total_propellant_kg'] > 0
  for a, b in zip(first, second):  # Masses and tanks were restored, not carried over.
    for key in a:
      np.testing.assert_array_equal(a[key], b[key])


def _stock_dm_control(env):
  """`env` as dm_control builds it: compiled again at its first reset, dm_control's updater."""
  def make_updater():
    return observation.Updater(env.task.observables, env.task.physics_steps_per_control_step,
                               True, False)
  env._make_observation_updater = make_updater  # pylint: disable=protected-access
  env._mjcf_never_compiled = True  # pylint: disable=protected-access
  return env


@pytest.mark.parametrize('params', [dict(controller='smc', start=2),
                                    dict(controller='pid', start=5, control_timestep_s=0.04,
                                         physics_timestep_s=0.02)])
def test_direct_observations_and_one_compile_match_dm_controls_own_loop(params):
  envs = [debris_suite.load('static_capture', seed=3, time_limit_s=2.0, **params),
          _stock_dm_control(debris_suite.load('static_capture', seed=3, time_limit_s=2.0,
                                              **params))]
  first_model = envs[0].physics.model.ptr
  runs = []
  for env in envs:
    agent = debris_suite.make_agent(env)
    timestep = env.reset()
    observations = [timestep.observation]
    while not timestep.last():
      timestep = env.step(agent(timestep))
      observations.append(timestep.observation)
    runs.append((observations, env.task.metrics()))
  assert envs[0].physics.model.ptr is first_model  # Not compiled again at the first reset.
  assert envs[0]._observation_updater._direct  # pylint: disable=protected-access
  (ours, our_metrics), (stock, stock_metrics) = runs
  assert our_metrics == stock_metrics and len(ours) == len(stock) > 1
  for a, b in zip(ours, stock):
    assert list(a) == list(b)
    for key in a:
      assert a[key].dtype == b[key].dtype and a[key].tobytes() == b[key].tobytes(), key


def test_a_buffered_observable_falls_back_to_dm_controls_updater():
  env = debris_suite.load('static_capture', seed=3, time_limit_s=1.0)
  env.task.task_observables['corner_positions'].buffer_size = 3
  env._mjcf_never_compiled = True  # pylint: disable=protected-access  (new updater at reset)
  timestep = env.reset()
  assert not env._observation_updater._direct  # pylint: disable=protected-access
  timestep = env.step(np.zeros(12))
  assert timestep.observation['corner_positions'].shape == (3, 4, 3)
  np.testing.assert_array_equal(timestep.observation['corner_positions'][-1],
                                env.task.corner_positions(env.physics))


def test_divergence_in_the_environment_loop_names_episode_time_and_cause():
  env = debris_suite.load('static_capture', controller='pid', start=3, seed=1)
  agent = debris_suite.make_agent(env)
  for episode in (1, 2):
    timestep = env.reset()
    for _ in range(5):
      timestep = env.step(agent(timestep))
  env.physics.data.qvel[10] = np.nan
  with pytest.raises(health.SimulationDivergedError) as error:
    env.step(agent(timestep))
  assert isinstance(error.value, control.PhysicsError)
  message = str(error.value)
  assert 't = 0.100 s' in message and 'BADQVEL' in message
  assert f"episode {episode} of static_capture(seed=1, controller='pid', start=3)" in message


def test_unknown_task_lists_the_available_ones():
  with pytest.raises(ValueError, match='static_capture, tumbling_capture'):
    debris_suite.load('catch_asteroid')


@pytest.mark.parametrize('params, name', [
    (dict(colour='red'), 'colour'),
    (dict(net='rubber'), 'net.material'),
    (dict(controller='lqr'), 'controller'),
    (dict(start=200), 'start'),
    (dict(spin_deg_s=1.0), 'spin_deg_s'),  # Not a static_capture parameter.
    (dict(time_limit_s=0.0), 'time_limit_s'),
    (dict(control_timestep_s=0.03), 'control_timestep_s'),
    (dict(solver='Jacobi'), 'physics.solver'),
    (dict(physics_timestep_s=0.04), 'control_timestep_s'),  # Would be 0 substeps.
    (dict(solver_iterations=0), 'physics.iterations'),
    (dict(node_radius_m=0.0), 'net.node_radius_m'),
    (dict(disable_flags=('everything',)), 'physics.disable_flags'),
])
def test_bad_parameters_are_named(params, name):
  with pytest.raises(ValueError, match=name):
    debris_suite.load('static_capture', **params)


def test_physics_and_net_parameters_reach_the_environment():
  env = debris_suite.load('static_capture', net='edges', integrator='implicitfast',
                          solver='CG', solver_tolerance=1e-6, cone='elliptic',
                          node_radius_m=0.04, self_collision='none',
                          disable_flags=('island',))
  env.reset()
  opt = env.physics.model.opt
  assert opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
  assert opt.solver == mujoco.mjtSolver.mjSOL_CG
  assert opt.tolerance == 1e-6 and opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
  assert opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND
  assert env.physics.model.flex_radius[0] == pytest.approx(0.04)
  assert env.physics.model.flex_selfcollide[0] == mujoco.mjtFlexSelf.mjFLEXSELF_NONE


def test_tags():
  assert debris_suite.TAGS == {'static': ('static_capture',), 'tumbling': ('tumbling_capture',)}


@pytest.mark.slow
def test_no_start_point_touches_envisat():
  env = debris_suite.load('static_capture', seed=0)
  task, physics = env.task, env.physics
  random_state = np.random.RandomState(0)
  points = starts.sphere_points()
  assert points.shape == (200, 3)
  np.testing.assert_allclose(np.linalg.norm(points, axis=1), 1.0)
  assert abs(points.mean(axis=0)).max() < 0.01  # Spread evenly.
  for index in range(200):
    centre = starts.place_net(physics, task.scene, starts.StaticStart(start_index=index),
                              random_state)
    assert not starts.touching_envisat(physics, task.scene)
    surface = starts.surface_distance(physics, physics.bind(task.scene.envisat.body).element_id,
                                      points[index])
    assert np.linalg.norm(centre) >= surface + 5.0 - 1e-9


def test_tumbling_start_spins_envisat_about_its_major_axis():
  env = debris_suite.load('tumbling_capture', preset='envisat_2013', alpha_deg=60.0,
                          beta_deg=30.0, seed=0)
  timestep = env.reset()
  rate = timestep.observation['target_angular_velocity']
  np.testing.assert_allclose(rate, [0, 0, np.deg2rad(360 / 134.7)])
  quaternion = timestep.observation['target_orientation']
  w, x, y, z = quaternion
  body_z = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
  alpha, beta = np.deg2rad(60.0), np.deg2rad(30.0)
  np.testing.assert_allclose(body_z, [np.sin(alpha) * np.sin(beta),
                                      np.sin(alpha) * np.cos(beta), np.cos(alpha)], atol=1e-12)
  assert timestep.observation['corner_positions'][:, 2].min() > 5.0  # The net starts above.


def test_tumbling_start_can_spin_envisat_about_its_long_axis():
  env = debris_suite.load('tumbling_capture', spin_deg_s=2.0, alpha_deg=60.0, beta_deg=30.0,
                          spin_axis='long', seed=0)
  timestep = env.reset()
  np.testing.assert_allclose(timestep.observation['target_angular_velocity'],
                             [np.deg2rad(2.0), 0, 0])
  w, x, y, z = timestep.observation['target_orientation']
  body_x = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
  alpha, beta = np.deg2rad(60.0), np.deg2rad(30.0)
  np.testing.assert_allclose(body_x, [np.sin(alpha) * np.sin(beta),
                                      np.sin(alpha) * np.cos(beta), np.cos(alpha)], atol=1e-12)
  with pytest.raises(ValueError, match='spin_axis'):
    debris_suite.load('tumbling_capture', spin_axis='minor')


@pytest.mark.parametrize('alpha_deg', [0.0, 15.0, 90.0, 180.0])
@pytest.mark.parametrize('spin_axis', ['major', 'long'])
def test_tumbling_attitude_puts_the_spinning_axis_on_the_spin_axis(alpha_deg, spin_axis):
  start = starts.TumblingStart(alpha_deg=alpha_deg, beta_deg=45.0, spin_axis=spin_axis)
  matrix = np.zeros(9)
  mujoco.mju_quat2Mat(matrix, start.envisat_quaternion())
  np.testing.assert_allclose(matrix.reshape(3, 3) @ starts.SPIN_AXES[spin_axis],
                             start.spin_axis_vector(), atol=1e-12)
  if spin_axis == 'major':  # The committed tumbling results' attitude, to the bit.
    axis = start.spin_axis_vector()
    sine = np.linalg.norm(np.cross([0.0, 0.0, 1.0], axis))
    if sine > 1e-12:
      angle = np.arctan2(sine, axis[2])
      expected = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) *
                                 np.cross([0.0, 0.0, 1.0], axis) / sine])
    else:
      expected = [1.0, 0, 0, 0] if axis[2] > 0 else [0.0, 1.0, 0, 0]
    assert start.envisat_quaternion().tolist() == list(expected)


@pytest.mark.slow
def test_phase_sequence_orient_approach_capture():
  """From beside Envisat the net must turn first: orienting -> approaching -> capturing."""
  env = debris_suite.load('static_capture', net='edges', controller='pid',
                          start_direction=(0.0, 1.0, 0.0), seed=0)
  result = run_episode(env, debris_suite.make_agent(env), record_phases=True)
  changes = [result.phases[0]] + [b for a, b in zip(result.phases, result.phases[1:]) if a != b]
  assert changes[:3] == [fsm.ORIENTING, fsm.APPROACHING, fsm.CAPTURING]
  assert result.metrics['first_contact_s'] > 0


# The first reading (`legacy`, no longer a preset): a retry on 2 s without contact alone.
FIRST_READING = {'fsm.envelop_spread_m': None, 'fsm.envelop_speed_m_s': None,
                 'fsm.loss_distance_m': None, 'fsm.anchor_orienting': False,
                 'pid.anti_windup': False, 'capture.contact_distance_m': None}


# The `edges` net before it had its own defaults (MuJoCo's constraint at 20 ms): an episode
# known to bounce and come back, which tests the retry, not the net.
MUJOCO_EDGES = {'physics_timestep_s': 0.02, 'net.edge_timeconst_s': 0.02,
                'net.edge_impedance_min': 0.9, 'net.edge_impedance_max': 0.95}


@pytest.mark.slow
def test_a_lost_contact_is_retried():
  """From 5 m above, the edges net bounces off the bus once and comes back (a retry)."""
  env = debris_suite.load('static_capture', net='edges', controller='pid',
                          start_direction=(0.0, 0.0, 1.0), seed=0, **FIRST_READING,
                          **MUJOCO_EDGES)
  result = run_episode(env, debris_suite.make_agent(env), record_phases=True)
  changes = [b for a, b in zip(result.phases, result.phases[1:]) if a != b]
  assert changes.count(fsm.CAPTURING) >= 2  # Captured, lost, captured again.
  assert result.metrics['retries'] >= 1
  assert result.metrics['captured']


@pytest.mark.slow
@pytest.mark.parametrize('controller', ['pid', 'smc'])
@pytest.mark.parametrize('net', ['edges', 'shell', 'elasticity'])
def test_capture_from_5m_above(net, controller):
  env = debris_suite.load('static_capture', net=net, controller=controller,
                          start_direction=(0.0, 0.0, 1.0), seed=0)
  result = run_episode(env, debris_suite.make_agent(env))
  metrics = result.metrics
  assert metrics['captured'] and result.total_reward == 1.0
  assert 0 < metrics['first_contact_s'] < metrics['time_to_capture_s'] < 600.0
  assert 0 < metrics['total_propellant_kg'] < 20.0
  assert 0.5 * 144.0 < metrics['effective_area_m2'] <= 144.0 + 1e-6  # Net open at contact.


def test_the_traced_capture_conditions_are_the_ones_the_hold_counts():
  """`CaptureLogic.conditions` after a step: the hold grows exactly while all three are met."""
  env = debris_suite.load('static_capture', net='edges', controller='pid',
                          start_direction=(0.0, 0.0, 1.0), start_distance_m=0.5, seed=0,
                          time_limit_s=20.0, physics_timestep_s=0.02,  # One per control step.
                          **{'capture.contact_distance_m': None,  # MuJoCo's.
                                               'capture.max_satellite_spread_m': 30.0,
                                               'capture.max_relative_speed_m_s': 1.0,
                                               'capture.hold_s': 20.0})
  agent, timestep = debris_suite.make_agent(env), env.reset()
  logic, physics, hold, seen = env.task.logic, env.physics, 0, set()
  while not timestep.last():
    timestep = env.step(agent(timestep))
    met = logic.conditions(physics.data.qpos[None], physics.data.qvel[None],
                           physics.model.body_mass[None])
    assert bool(met.touching[0]) == bool(logic.in_contact[0])
    assert met.spread_m[0] == pytest.approx(np.max(np.linalg.norm(
        timestep.observation['corner_positions'][:, None] -
        timestep.observation['corner_positions'][None], axis=-1)))
    hold = hold + 1 if met.met[0] else 0
    assert logic.state.hold[0] == hold
    seen.add((bool(met.touching[0]), bool(met.slow[0])))
  assert (True, True) in seen and len(seen) > 1  # Met and not met, both visited.


def _episode(env):
  agent, timestep = debris_suite.make_agent(env), env.reset()
  observations = [timestep.observation]
  while not timestep.last():
    timestep = env.step(agent(timestep))
    observations.append(timestep.observation)
  return observations, env.task.metrics()


def _assert_same_episode(a, b):
  assert a[1] == b[1]
  assert len(a[0]) == len(b[0])
  for x, y in zip(a[0], b[0]):
    for key in x:
      np.testing.assert_array_equal(x[key], y[key])


@pytest.mark.parametrize('name, first, then', [
    ('static_capture', dict(start=3), dict(start=11)),
    ('static_capture', dict(seed=1), dict(seed=2)),  # A start drawn from the random state.
    ('tumbling_capture', dict(spin_deg_s=1.0, alpha_deg=30.0),
     dict(spin_deg_s=2.0, alpha_deg=60.0, replicate=1)),
])
def test_a_reused_environment_runs_another_start_as_a_new_one_would(name, first, then):
  common = dict(controller='pid', net='edges', time_limit_s=1.0)
  params = lambda given: {k: v for k, v in given.items() if k != 'seed'}  # noqa: E731
  env = debris_suite.load(name, seed=first.get('seed', 0), **common, **params(first))
  _episode(env)
  model = env.physics.model.ptr
  assert env.reuse_for(name, then.get('seed', 0), dict(common, **params(then)))
  reused = _episode(env)
  assert env.physics.model.ptr is model  # Neither rebuilt nor recompiled.
  fresh = debris_suite.load(name, seed=then.get('seed', 0), **common, **params(then))
  _assert_same_episode(reused, _episode(fresh))


def test_an_environment_is_not_reused_for_another_scene_or_task():
  env = debris_suite.load('static_capture', seed=0, net='edges', start=3)
  start = env.task.settings.start
  assert not env.reuse_for('static_capture', 0, dict(net='shell', start=4))
  assert not env.reuse_for('static_capture', 0, dict(net='edges', start=4, controller='pid'))
  assert not env.reuse_for('tumbling_capture', 0, dict(net='edges'))
  assert not env.reuse_for('static_capture', None, dict(net='edges', start=4))
  assert env.task.settings.start == start  # Nothing changed.
  with pytest.raises(ValueError, match='seed'):
    env.reuse_for('static_capture', -1, dict(net='edges', start=4))
  with pytest.raises(ValueError, match='net.rows'):
    env.reuse_for('static_capture', 0, dict(net='edges', nodes=-4))


def test_settings_that_do_not_compare_are_not_reused_and_do_not_raise():
  inertia = np.array([17023.3, 124825.7, 129112.2])  # An array in a settings field.
  env = debris_suite.load('static_capture', seed=0, start=3,
                          **{'envisat.principal_inertia_kg_m2': inertia})
  assert not env.reuse_for('static_capture', 0,
                           {'start': 4, 'envisat.principal_inertia_kg_m2': inertia.copy()})
  assert env.task.settings.start.start_index == 3
