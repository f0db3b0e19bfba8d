"""The uncertain world's stages: streams seeded per episode whatever the batch, sensors with
their noise, bias and delay, the Kalman filter against the raw readings, the thrusters'
errors, pulses, delay and faults; and whole episodes, bit for bit the same in the composer
environment and the batch runner."""

import numpy as np
import pytest

import debris_suite
from debris_suite.runners import batch
from debris_suite.runners.episode import run_episode
from debris_suite.world import estimators, noise, sensing, settings as ws
from debris_suite.world.actuation import Thrusters


def test_a_rows_draws_depend_on_its_seed_alone_not_on_the_batch():
  alone, crowd = noise.Streams(1), noise.Streams(5)
  alone.reset(np.array([0]), [1234])
  crowd.reset(np.array([0, 3, 4]), [7, 1234, 9])
  for purpose in noise.PURPOSES:
    a = alone.normal(purpose, np.array([0]), (36,))
    b = crowd.normal(purpose, np.array([0, 3, 4]), (36,))
    assert np.array_equal(a[0], b[1])
    assert not np.array_equal(b[0], b[1])
  # Purposes are separate streams.
  fresh = noise.Streams(1)
  fresh.reset(np.array([0]), [1234])
  assert not np.array_equal(fresh.normal('sensing', np.array([0]), (8,)),
                            fresh.normal('actuation', np.array([0]), (8,)))


def test_the_normals_are_standard():
  streams = noise.Streams(1)
  streams.reset(np.array([0]), [5])
  draws = streams.normal('sensing', np.array([0]), (40001,)).ravel()
  assert abs(draws.mean()) < 0.02 and abs(draws.std() - 1.0) < 0.02
  assert abs(np.mean(np.abs(draws) < 1.96) - 0.95) < 0.005


def test_the_episode_seed_follows_the_start_draws():
  first, second = np.random.RandomState(3), np.random.RandomState(3)
  first.uniform(size=4)
  second.uniform(size=4)
  assert noise.episode_seed(first, ws.REALISTIC) == noise.episode_seed(second, ws.REALISTIC)
  untouched = np.random.RandomState(3)
  assert noise.episode_seed(untouched, ws.Uncertainty()) is None  # A perfect world draws
  assert untouched.randint(1000) == np.random.RandomState(3).randint(1000)  # nothing.


class _Stepper:
  """Five readings (target, four corners) in qpos/qvel as a `sensing.Layout` names them."""

  def __init__(self, batch=1):
    self.qpos = np.zeros((batch, 22))
    self.qpos[:, 3] = 1.0  # The target's quaternion.
    self.qvel = np.zeros((batch, 21))
    self.time = np.zeros(batch)
    self.body_mass = np.ones((batch, 3))
    self.body_inertia = np.ones((batch, 3, 3))


LAYOUT = sensing.Layout(
    position_addresses=np.array([[0, 1, 2], [7, 8, 9], [10, 11, 12], [13, 14, 15],
                                 [16, 17, 18]]),
    position_offsets_m=np.zeros((5, 3)),
    velocity_addresses=np.array([[0, 1, 2], [6, 7, 8], [9, 10, 11], [12, 13, 14],
                                 [15, 16, 17]]),
    quaternion_addresses=np.arange(3, 7), spin_addresses=np.arange(3, 6))


def _sensors(**fields):
  uncertainty = ws.Uncertainty(sensing=ws.Sensing(**fields))
  streams = noise.Streams(1)
  streams.reset(np.array([0]), [11])
  return sensing.Sensors(uncertainty, LAYOUT, 1), streams


def test_noise_and_bias_are_what_the_settings_say():
  sensors, streams = _sensors(corner_position_noise_m=0.1, corner_position_bias_m=0.5)
  stepper, rows = _Stepper(), np.array([True])
  truth = sensing.read(LAYOUT, stepper.qpos, stepper.qvel)
  bias_draws = np.random.default_rng(0).normal(size=(1, sensing.Sensors.BIASES))
  sensors.reset(rows, bias_draws, streams, truth)
  errors = np.array([sensors.measure(rows, streams, truth).corner_positions[0]
                     for _ in range(3000)])
  bias = 0.5 * bias_draws[0, :12].reshape(4, 3)
  assert np.allclose(errors.mean(axis=0), bias, atol=0.01)
  assert abs((errors - bias).std() - 0.1) < 0.005
  assert np.array_equal(sensing.read(LAYOUT, *sensing.write(LAYOUT, stepper.qpos, stepper.qvel,
                                                            truth)).corner_positions,
                        truth.corner_positions)


def test_a_delay_gives_the_reading_of_that_many_control_steps_before():
  sensors, streams = _sensors(delay_steps=3)
  stepper, rows = _Stepper(), np.array([True])
  sensors.reset(rows, np.zeros((1, 18)), streams, sensing.read(LAYOUT, stepper.qpos,
                                                               stepper.qvel))
  seen = []
  for step in range(1, 8):
    stepper.qpos[0, 7] = float(step)  # Corner 0's x.
    seen.append(sensors.measure(rows, streams, sensing.read(LAYOUT, stepper.qpos,
                                                            stepper.qvel)).corner_positions[0, 0, 0])
  assert seen == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
  # A row that does not advance keeps its last reading.
  assert sensors.measure(np.array([False]), streams, sensing.read(
      LAYOUT, stepper.qpos, stepper.qvel)).corner_positions[0, 0, 0] == 4.0


@pytest.mark.parametrize('delay_steps', [0, 5])
def test_the_kalman_filter_tracks_a_thrusting_corner_better_than_its_raw_readings(delay_steps):
  """Better than the raw readings, and unbiased now even when they are late: it predicts
  the measurements' state forward through the commands given since."""
  uncertainty = ws.Uncertainty(sensing=ws.Sensing(corner_position_noise_m=0.05,
                                                  corner_velocity_noise_m_s=0.01,
                                                  delay_steps=delay_steps),
                               estimation=ws.Estimation(estimator='kalman'))
  dt, rows = 0.02, np.array([True])
  sensors, streams = sensing.Sensors(uncertainty, LAYOUT, 1), noise.Streams(1)
  streams.reset(np.array([0]), [3])
  filter_ = estimators.ESTIMATORS['kalman'](uncertainty, 1, dt)
  stepper = _Stepper()
  acceleration = np.zeros((1, 4, 3))
  acceleration[0, :, 0] = 0.05  # 17.5 N on 350 kg, known to the filter.
  filter_.reset(rows, sensors.reset(rows, np.zeros((1, 18)), streams,
                                    sensing.read(LAYOUT, stepper.qpos, stepper.qvel)))
  raw, filtered = [], []
  for step in range(1, 1500):
    t = step * dt
    stepper.qpos[0, [7, 10, 13, 16]] = 0.5 * 0.05 * t * t
    stepper.qvel[0, [6, 9, 12, 15]] = 0.05 * t
    truth = sensing.read(LAYOUT, stepper.qpos, stepper.qvel)
    measured = sensors.measure(rows, streams, truth)
    estimate = filter_.update(rows, measured, acceleration)
    if step > 200:
      raw.append(measured.corner_positions - truth.corner_positions)
      filtered.append(estimate.corner_positions - truth.corner_positions)
  assert np.std(filtered) < 0.3 * np.std(raw)
  assert abs(np.mean(filtered)) < 0.01  # Unbiased under the known thrust, late or not.
  if delay_steps:  # The late readings lag behind the motion along x by v d dt (0.085 m).
    assert np.mean(np.array(raw)[..., 0]) < -0.05
    assert abs(np.mean(np.array(filtered)[..., 0])) < 0.01


def _thrusters(batch=1, **actuation):
  fault = actuation.pop('fault', ws.Fault())
  uncertainty = ws.Uncertainty(actuation=ws.Actuation(**actuation), fault=fault)
  streams = noise.Streams(batch)
  streams.reset(np.arange(batch), range(batch))
  thrusters = Thrusters(uncertainty, batch, 0.02, 20.0)
  thrusters.reset(np.ones(batch, bool), streams)
  return thrusters


def _deliver(thrusters, command, phase=0, time_s=0.0):
  return thrusters.deliver(np.asarray(command, float)[None], np.array([True]),
                           np.array([phase]), np.array([time_s]))[0]


def test_scale_error_and_misalignment_keep_each_satellites_own_error_for_the_episode():
  thrusters = _thrusters(thrust_scale_error=0.05, misalignment_rad=0.01)
  command = np.tile([10.0, 0.0, 0.0], (4, 1))
  first, again = _deliver(thrusters, command), _deliver(thrusters, command)
  assert np.array_equal(first, again)
  magnitude = np.linalg.norm(first, axis=-1)
  assert not np.allclose(magnitude, 10.0) and np.all(np.abs(magnitude / 10.0 - 1) < 0.25)
  angle = np.arccos(first[:, 0] / magnitude)
  assert np.all(angle > 0) and np.all(angle < 0.06)


def test_continuous_thrusters_drop_a_firing_shorter_than_the_minimum_on_time():
  thrusters = _thrusters(minimum_on_time_s=0.005)  # 5 N over a 20 ms control step.
  delivered = _deliver(thrusters, np.tile([4.0, 6.0, -4.9], (4, 1)))
  assert np.array_equal(delivered, np.tile([0.0, 6.0, 0.0], (4, 1)))


def test_on_off_thrusters_fire_whole_bits_and_deliver_the_mean_impulse():
  thrusters = _thrusters(minimum_on_time_s=0.02, on_off=True)  # One 0.4 N s bit a step.
  command = np.tile([3.0, -7.5, 0.0], (4, 1))
  delivered = np.array([_deliver(thrusters, command) for _ in range(400)])
  assert set(np.unique(delivered)) <= {-20.0, 0.0, 20.0}
  assert np.allclose(delivered.mean(axis=0), command, atol=20.0 / 400 + 1e-12)


@pytest.mark.parametrize('steps_per_bit', [2, 4])
def test_on_off_bits_longer_than_the_control_step_still_fire_and_deliver_the_mean_impulse(
    steps_per_bit):
  # The realistic bit (20 ms) at 2 and 4 times: each spans whole control steps of 20 ms.
  thrusters = _thrusters(minimum_on_time_s=0.02 * steps_per_bit, on_off=True)
  command = np.tile([3.0, -7.5, 0.0], (4, 1))
  delivered = np.array([_deliver(thrusters, command) for _ in range(800)])
  assert set(np.unique(delivered)) <= {-20.0, 0.0, 20.0}
  bit_n_s = 20.0 * 0.02 * steps_per_bit
  assert np.allclose(delivered.mean(axis=0), command, atol=bit_n_s / (800 * 0.02) + 1e-12)
  runs = np.diff(np.flatnonzero(np.diff(np.r_[0.0, delivered[:, 0, 0], 0.0] != 0.0)))[::2]
  assert set(runs) <= {steps_per_bit * k for k in range(1, 800)} and len(runs) > 0


def test_a_command_delay_delivers_each_command_that_many_control_steps_late():
  thrusters = _thrusters(delay_steps=2)
  delivered = [_deliver(thrusters, np.full((4, 3), float(k)))[0, 0] for k in range(1, 6)]
  assert delivered == [0.0, 0.0, 1.0, 2.0, 3.0]


def test_a_satellite_stuck_off_from_the_capture_phase_delivers_nothing_from_then_on():
  thrusters = _thrusters(fault=ws.Fault(satellite=2, mode='stuck_off', from_phase='capturing'))
  command = np.full((4, 3), 2.0)
  assert np.array_equal(_deliver(thrusters, command, phase=1), command)
  failed = _deliver(thrusters, command, phase=2)
  assert np.array_equal(failed[2], np.zeros(3)) and np.array_equal(failed[[0, 1, 3]],
                                                                   command[[0, 1, 3]])
  assert np.array_equal(_deliver(thrusters, command, phase=1)[2], np.zeros(3))  # Latched.


def test_a_satellite_stuck_on_fires_its_limit_along_its_command_at_the_failure():
  thrusters = _thrusters(fault=ws.Fault(satellite=0, mode='stuck_on', from_s=1.0))
  assert np.array_equal(_deliver(thrusters, np.full((4, 3), 1.0), time_s=0.5)[0], [1, 1, 1])
  stuck = _deliver(thrusters, np.tile([0.0, 3.0, 4.0], (4, 1)), time_s=1.0)[0]
  assert np.allclose(stuck, [0.0, 12.0, 16.0])
  assert np.allclose(_deliver(thrusters, np.zeros((4, 3)), time_s=2.0)[0], [0.0, 12.0, 16.0])


def _composer(spec):
  env = debris_suite.load(spec.task, seed=spec.seed, **dict(spec.params))
  return env, run_episode(env, debris_suite.make_agent(env))


UNCERTAIN = [
    batch.EpisodeSpec.make('static_capture', seed=0, net='shell', controller='pid',
                           time_limit_s=4.0, start=17, uncertainty='realistic'),
    batch.EpisodeSpec.make('static_capture', seed=1, net='shell', controller='smc',
                           time_limit_s=4.0, start=3, uncertainty='realistic',
                           guidance='improved', **{'fault.satellite': 1, 'fault.from_s': 1.0,
                                                   'fault.mode': 'stuck_on',
                                                   'fsm.capture_target': 'failed_corner'}),
    batch.EpisodeSpec.make('tumbling_capture', seed=2, net='shell', controller='pid',
                           spin_deg_s=2.0, alpha_deg=45.0, time_limit_s=4.0,
                           uncertainty='realistic', uncertainty_scale=2.0),
]


def test_an_uncertain_episode_is_the_same_in_the_composer_environment_and_the_batch():
  outcomes = {o.spec.id: o for o in batch.run(UNCERTAIN, nsim=2, nthread=2)}
  for spec in UNCERTAIN:
    env, reference = _composer(spec)
    assert outcomes[spec.id].metrics == reference.metrics, spec.id
  # The same episode in a perfect world spends otherwise (the stages act).
  perfect = dict(UNCERTAIN[0].params)
  del perfect['uncertainty']
  _, clean = _composer(batch.EpisodeSpec.make('static_capture', seed=0, **perfect))
  assert (outcomes[UNCERTAIN[0].id].metrics['total_propellant_kg'] !=
          clean.metrics['total_propellant_kg'])


def test_each_episode_draws_its_target_about_the_nominal_model_not_the_last_draw():
  env = debris_suite.load('static_capture', seed=4, net='shell', time_limit_s=0.1,
                          uncertainty='realistic_target')
  model = env.physics.model
  nominal = env.task._nominal_mass.copy()
  run_episode(env, debris_suite.make_agent(env))
  target = env.task._control.world.target_bodies
  first = model.body_mass[target].copy()
  assert not np.array_equal(first, nominal[target])
  assert np.all(np.abs(first / nominal[target] - 1) < 5 * 0.002)
  model.body_mass[target] *= 2.0  # Whatever an episode left, the next starts from nominal.
  env.reset()
  second = model.body_mass[target]
  assert np.all(np.abs(second / nominal[target] - 1) < 5 * 0.002)
  assert not np.array_equal(second, first)


def test_a_satellite_stuck_on_is_a_valve_held_open_even_among_on_off_thrusters():
  thrusters = _thrusters(minimum_on_time_s=0.02, on_off=True,
                         fault=ws.Fault(satellite=3, mode='stuck_on'))
  delivered = _deliver(thrusters, np.tile([6.0, 0.0, 8.0], (4, 1)))
  assert np.allclose(delivered[3], [12.0, 0.0, 16.0])  # Not pulsed.
  assert set(np.unique(delivered[:3])) <= {0.0, 20.0}  # The others are.
