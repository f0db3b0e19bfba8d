"""The paper-fidelity readings of the state machine: envelop-and-hold, retry on a real loss,
anchored orienting, gain units, and the guidance presets with dotted overrides."""

import dataclasses

import numpy as np
import pytest

from debris_suite import geometry, limits
from debris_suite.agents import fsm, tracking
from debris_suite.suite import guidance

SIDE = 12.0
DT = 0.02  # The control step, s, the machine counts its times in.


def _machine(**fields):
  """State machine settings at a 20 ms control step."""
  return fsm.StateMachineSettings(**fields)


def _square(centre, side=SIDE):
  half = side / 2
  return np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]]) + \
      np.asarray(centre, dtype=float)


def _capturing(settings, corners, target, off_target=None):
  """A machine of one episode brought into CAPTURING by a contact."""
  state = fsm.MachineState.initial(1)
  fsm.step(settings, state, corners, target, np.array([True]), SIDE, DT, off_target)
  assert state.phase[0] == fsm.CAPTURING
  return state


def test_corner_targets_freeze_once_the_net_envelops_the_target_so_thrust_falls_to_zero():
  settings = _machine(envelop_spread_m=7.5)
  target = np.zeros((1, 3))
  wide = _square([0, 0, 1])[None]
  state = _capturing(settings, wide, target)
  targets = fsm.step(settings, state, wide, target, np.array([True]), SIDE, DT)
  assert not state.enveloped[0]
  np.testing.assert_allclose(targets[0], np.zeros((4, 3)))  # Still closing on the debris.
  closed = _square([0, 0, -1], side=5.0)[None]  # Spread 7.07 m <= 7.5 m.
  targets = fsm.step(settings, state, closed, target, np.array([True]), SIDE, DT)
  assert state.enveloped[0]
  np.testing.assert_allclose(targets, closed)  # Targets where the corners are.
  pid = tracking.make_tracker('pid', tracking.PidGains(ki=0.0))
  thrust = pid.command(closed, targets, np.full((1, 4), 350.0), state.phase, 0.02)
  np.testing.assert_allclose(thrust, 0.0, atol=1e-12)
  # The hold moves with the target, and ends when the attempt is lost.
  moved = target + [[0.0, 0.5, 0.0]]
  targets = fsm.step(settings, state, closed, moved, np.array([True]), SIDE, DT)
  np.testing.assert_allclose(targets, closed + [0.0, 0.5, 0.0])


def _about_z(degrees):
  t = np.deg2rad(degrees)
  return np.array([[[np.cos(t), -np.sin(t), 0.0], [np.sin(t), np.cos(t), 0.0], [0, 0, 1.0]]])


@pytest.mark.parametrize('frame', fsm.HOLD_FRAMES)
def test_the_hold_turns_with_the_target_only_in_the_target_frame(frame):
  settings = _machine(envelop_spread_m=7.5, hold_frame=frame)
  target, closed = np.zeros((1, 3)), _square([0, 0, -1], side=5.0)[None]
  lead_in = _machine(envelop_spread_m=7.5)  # Nothing is held before contact.
  state = _capturing(lead_in, _square([0, 0, 1])[None], target)
  rotation = _about_z(30.0)
  fsm.step(settings, state, closed, target, np.array([True]), SIDE, DT, target_rotation=rotation)
  assert state.enveloped[0]
  turned = fsm.step(settings, state, closed, target, np.array([True]), SIDE, DT,
                    target_rotation=_about_z(120.0))  # The target turned 90 deg about z.
  expected = closed @ _about_z(90.0)[0].T if frame == 'target' else closed
  np.testing.assert_allclose(turned, expected, atol=1e-12)
  if frame == 'target':
    with pytest.raises(ValueError, match='target_rotation'):
      fsm.step(settings, state, closed, target, np.array([True]), SIDE, DT)


def test_the_envelop_rule_measures_the_spread_as_the_capture_test_does():
  settings = _machine(envelop_spread_m=7.5)
  target = np.zeros((1, 3))
  corners = _square([0, 0, -1], side=7.0)[None]  # Sides 7 m, diagonals 9.9 m.
  for measure, enveloped in (('pairwise', False), ('adjacent', True)):
    state = _capturing(settings, corners, target)
    fsm.step(settings, state, corners, target, np.array([True]), SIDE, DT,
             spread_measure=measure)
    assert state.enveloped[0] == enveloped, measure


def test_without_the_envelop_rule_the_corners_keep_pressing_on_the_target():
  settings = _machine()
  closed = _square([0, 0, -1], side=5.0)[None]
  state = _capturing(settings, closed, np.zeros((1, 3)))
  targets = fsm.step(settings, state, closed, np.zeros((1, 3)), np.array([True]), SIDE, DT)
  np.testing.assert_allclose(targets[0], np.zeros((4, 3)))


def test_a_retry_needs_the_net_off_the_target_not_just_contact_flicker():
  settings = _machine(contact_loss_s=2 * DT, loss_distance_m=1.0)
  corners = _square([0, 0, 1])[None]
  target = np.zeros((1, 3))
  state = _capturing(settings, corners, target, np.array([False]))
  for _ in range(5):  # No contact, but the net still lies on the target.
    fsm.step(settings, state, corners, target, np.array([False]), SIDE, DT, np.array([False]))
  assert state.phase[0] == fsm.CAPTURING and state.retries[0] == 0
  fsm.step(settings, state, corners, target, np.array([False]), SIDE, DT, np.array([True]))
  assert state.retries[0] == 1 and state.phase[0] != fsm.CAPTURING
  with pytest.raises(ValueError, match='off_target'):
    fsm.step(settings, state, corners, target, np.array([False]), SIDE, DT)


def test_anchored_orienting_holds_its_centre_while_the_net_drifts():
  settings = _machine(anchor_orienting=True)
  tilted = _square([0, 0, 0])[:, [0, 2, 1]]  # Standing in the xz plane: 90 deg off.
  target = np.array([[0.0, 0.0, -20.0]])
  state = fsm.MachineState.initial(1)
  first = fsm.step(settings, state, tilted[None], target, np.array([False]), SIDE, DT)
  assert state.phase[0] == fsm.ORIENTING
  drifted = tilted + [3.0, 0.0, 0.0]
  second = fsm.step(settings, state, drifted[None], target, np.array([False]), SIDE, DT)
  np.testing.assert_allclose(second[0].mean(0), first[0].mean(0), atol=1e-9)
  free = fsm.MachineState.initial(1)
  fsm.step(_machine(), free, tilted[None], target, np.array([False]), SIDE, DT)
  unanchored = fsm.step(_machine(), free, drifted[None], target,
                        np.array([False]), SIDE, DT)
  np.testing.assert_allclose(unanchored[0].mean(0), drifted.mean(0), atol=1e-9)


@pytest.mark.parametrize('capture_target, expected', [
    ('contact_centroid', [0.0, 0.0, 1.0]),  # The corners' mean when contact began.
    ('beyond', [0.0, 0.0, -3.0]),  # 3 m past the target along the approach.
    ('debris', [0.0, 0.0, 0.0])])
def test_closing_points(capture_target, expected):
  settings = _machine(capture_target=capture_target)
  corners = _square([0, 0, 1])[None]
  state = _capturing(settings, corners, np.zeros((1, 3)))
  targets = fsm.step(settings, state, corners + [0, 0, -0.5], np.zeros((1, 3)),
                     np.array([True]), SIDE, DT)
  np.testing.assert_allclose(targets[0], np.tile(expected, (4, 1)), atol=1e-12)


def test_machine_state_rows_reset_and_keep_every_field():
  state = fsm.MachineState.initial(3)
  state.phase[:] = fsm.CAPTURING
  state.enveloped[:] = True
  state.anchor_m[:] = 1.0
  before = state.copy()
  state.reset(np.array([False, True, False]))
  assert state.phase.tolist() == [2, 0, 2] and state.enveloped.tolist() == [True, False, True]
  assert np.isnan(state.anchor_m[1]).all()
  state.phase[:] = fsm.ORIENTING
  state.keep(np.array([True, False, False]), before)
  assert state.phase.tolist() == [0, 2, 2]


def test_gain_units_per_unit_mass_or_newtons():
  error = np.ones((1, 4, 3))
  masses = np.full((1, 4), 350.0)
  phase = np.zeros(1, int)
  per_kg = tracking.make_tracker('pid', tracking.PidGains(ki=0.0, kd=0.0))
  newtons = tracking.make_tracker('pid', tracking.PidGains(ki=0.0, kd=0.0, per_unit_mass=False))
  np.testing.assert_allclose(per_kg.command(np.zeros_like(error), error, masses, phase, 0.02),
                             350.0 * 1e-2)
  np.testing.assert_allclose(newtons.command(np.zeros_like(error), error, masses, phase, 0.02),
                             1e-2)
  smc = tracking.make_tracker('smc', tracking.SmcGains(per_unit_mass=False))
  command = smc.command(np.zeros_like(error), 100 * error, masses, phase, 0.02)
  np.testing.assert_allclose(command, 3e-2)  # K tanh(.) -> K newtons at saturation.
  with pytest.raises(ValueError, match='SmcGains'):
    tracking.make_tracker('smc', tracking.PidGains())
  with pytest.raises(ValueError, match='controller'):
    tracking.make_tracker('lqr')


def test_guidance_presets_and_dotted_overrides():
  paper = guidance.resolve('paper')
  assert paper.fsm.envelop_spread_m is not None and paper.fsm.anchor_orienting
  assert guidance.DEFAULT == 'paper' and guidance.resolve() == paper
  tuned = guidance.resolve('paper', {'pid.kd': 0.2, 'fsm.capture_target': 'beyond'})
  assert tuned.gains_of('pid').kd == 0.2 and tuned.fsm.capture_target == 'beyond'
  assert tuned.gains_of('smc') == paper.gains_of('smc') == tracking.SmcGains()
  printed = guidance.resolve('paper', {'smc_printed.boundary': 0.05})
  assert printed.gains_of('smc_printed') == tracking.SmcGains(boundary=0.05)
  assert guidance.resolve('improved').fsm.closing_timeout_s == 60.0
  for bad, match in (({'pid.kx': 1}, 'pid.kx'), ({'gains.kp': 1}, 'gains.kp'),
                     ({'fsm.loss_distance_m': -1.0}, 'loss_distance_m'),
                     ({'fsm.control_timestep_s': 0.04}, "unknown parameter 'fsm.control")):
    with pytest.raises(ValueError, match=match):
      guidance.resolve('paper', bad)
  with pytest.raises(ValueError, match='guidance'):
    guidance.resolve('best')


def test_robust_is_improved_with_gentler_gains():
  robust, improved = guidance.resolve('robust'), guidance.resolve('improved')
  assert robust.fsm == improved.fsm and robust.capture == improved.capture
  pid, smc = robust.gains_of('pid'), robust.gains_of('smc')
  assert (pid.kp, pid.ki, pid.kd) == (2.5e-3, 0.0, 0.1)
  assert pid.kd == pytest.approx(2.0 * pid.kp ** 0.5)  # Critically damped, as improved's.
  assert smc == dataclasses.replace(improved.gains_of('smc'), boundary=0.6)
  # Within the boundary layer the sliding law is a PD: Kd = lambda + K / sigma, Kp =
  # K lambda / sigma, the PID's own gains.
  assert smc.slope + smc.switching / smc.boundary == pytest.approx(pid.kd)
  assert smc.switching * smc.slope / smc.boundary == pytest.approx(pid.kp)


def test_legacy_is_refused_with_the_presets_named():
  import debris_suite
  with pytest.raises(ValueError, match=r"guidance must be one of 'paper', 'improved', 'robust', got "
                     r"'legacy' \('legacy' is no longer a preset"):
    debris_suite.load('static_capture', guidance='legacy')


def test_distance_to_rotated_boxes():
  rotation = geometry.quaternion_to_matrix(np.array([np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)]))
  points = np.array([[3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 2.5]])
  distance = geometry.distance_to_boxes(points, np.zeros((1, 3)), np.array([[1.0, 1.0, 1.0]]),
                                        rotation[None])
  np.testing.assert_allclose(distance, [3.0 - np.sqrt(2.0), 0.0, 1.5])


def test_the_hold_is_released_when_contact_is_gone_and_the_corners_close_again():
  settings = _machine(envelop_spread_m=7.5, contact_loss_s=2 * DT,
                                      loss_distance_m=1.0)
  target = np.zeros((1, 3))
  closed = _square([0, 0, -1], side=5.0)[None]
  on_target = np.array([False])
  state = _capturing(settings, closed, target, on_target)
  fsm.step(settings, state, closed, target, np.array([True]), SIDE, DT, on_target)
  assert state.enveloped[0]
  for _ in range(2):  # Resting on the target without touching it: no retry, hold released.
    targets = fsm.step(settings, state, closed, target, np.array([False]), SIDE, DT, on_target)
  assert state.phase[0] == fsm.CAPTURING and not state.enveloped[0]
  np.testing.assert_allclose(targets[0], np.zeros((4, 3)))  # Closing on the target again.


def test_pid_anti_windup_stops_integrating_while_the_command_is_saturated():
  corners, targets = np.zeros((1, 4, 3)), np.full((1, 4, 3), 100.0)  # Far: saturated.
  masses, phase = np.full((1, 4), 350.0), np.zeros(1, int)
  plain = tracking.make_tracker('pid', tracking.PidGains(kd=0.0))
  guarded = tracking.make_tracker('pid', tracking.PidGains(kd=0.0, anti_windup=True), 20.0)
  for _ in range(100):
    plain.command(corners, targets, masses, phase, 0.02)
    guarded.command(corners, targets, masses, phase, 0.02)
  assert np.all(plain._integral > 1.9) and np.all(guarded._integral == 0.0)
  near = np.full((1, 4, 3), 0.01)  # Within the limit: both integrate the same error.
  before = guarded._integral.copy()
  guarded.command(corners, near, masses, phase, 0.02)
  np.testing.assert_allclose(guarded._integral - before, 0.01 * 0.02)


def test_a_capture_that_cannot_close_is_abandoned_and_the_net_backs_off():
  settings = _machine(envelop_spread_m=7.5, closing_timeout_s=3 * DT,
                                      anchor_orienting=True, retreat_m=2.0,
                                      loss_distance_m=1.0, contact_loss_s=2 * DT)
  target = np.zeros((1, 3))
  wide = _square([0, 0, 1])[None]  # Spread 17 m: never envelops.
  on_target = np.array([False])
  state = _capturing(settings, wide, target, on_target)
  for _ in range(4):
    fsm.step(settings, state, wide, target, np.array([True]), SIDE, DT, on_target)
  # Abandoned although still touching: orienting about a centre 2 m farther out.
  assert state.retries[0] == 1 and state.phase[0] == fsm.ORIENTING and state.backing_off[0]
  np.testing.assert_allclose(state.anchor_m[0], [0.0, 0.0, 3.0])  # 1 m out, plus 2 m.
  fsm.step(settings, state, wide, target, np.array([True]), SIDE, DT, on_target)
  assert state.phase[0] == fsm.ORIENTING  # Contact does not restart capturing yet ...
  for _ in range(limits.whole_steps(settings.contact_loss_s, DT)):
    fsm.step(settings, state, wide + [0, 0, 3], target, np.array([False]), SIDE, DT, on_target)
  assert not state.backing_off[0]  # ... until the net has been clear of the target.
  fsm.step(settings, state, wide, target, np.array([True]), SIDE, DT, on_target)
  assert state.phase[0] == fsm.CAPTURING
