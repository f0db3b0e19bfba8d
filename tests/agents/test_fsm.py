"""The state machine and the tracking laws on synthetic inputs (batch axis included)."""

import numpy as np
import pytest

from debris_suite.agents import fsm
from debris_suite.agents.tracking import (PidGains, PidTracker, PrintedSmcTracker, SmcGains,
                                          SmcTracker)
from debris_suite.suite import capture_criteria

SIDE = 12.0
DT = 0.02  # The control step, s, the machine counts its times in.


def _machine(**fields):
  """State machine settings at a 20 ms control step."""
  return fsm.StateMachineSettings(**fields)


def _square(centre, normal_tilt_deg=0.0, side=SIDE):
  """Corners of a square of `side` around `centre`, tilted about x by the given angle."""
  half = side / 2
  corners = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
  t = np.deg2rad(normal_tilt_deg)
  rotation = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
  return corners @ rotation.T + centre


def _theta(corners, target):
  """The angle, rad (B,), between the corners' plane and the net -> target direction's
  normal plane: what orienting turns to zero."""
  towards = target - corners.mean(axis=-2)
  towards /= np.linalg.norm(towards, axis=-1, keepdims=True)
  cosine = np.abs(np.sum(fsm.plane_normal(corners) * towards, axis=-1))
  return np.arccos(np.minimum(cosine, 1.0))


def test_plane_normal_of_a_tilted_net():
  corners = np.stack([_square([0, 0, 10], 0), _square([0, 0, 10], 50)])
  np.testing.assert_allclose(np.rad2deg(_theta(corners, np.zeros((2, 3)))), [0.0, 50.0],
                             atol=1e-9)


def test_orienting_targets_face_the_target_and_stretch():
  corners = _square([0, 0, 10], 60, side=8.0)[None]  # Tilted and half-closed.
  state = fsm.MachineState.initial(1)
  targets = fsm.step(_machine(), state, corners, np.zeros((1, 3)),
                     np.array([False]), SIDE, DT)
  assert state.phase[0] == fsm.ORIENTING
  assert _theta(targets, np.zeros((1, 3)))[0] < 1e-7
  np.testing.assert_allclose(np.linalg.norm(targets[0] - targets[0].mean(0), axis=1),
                             SIDE / np.sqrt(2))


def test_phase_transitions_and_retry():
  settings = _machine(contact_loss_s=3 * DT)
  state = fsm.MachineState.initial(2)
  aligned = np.stack([_square([0, 0, 10]), _square([0, 0, 10], 80)])  # Second: 80 deg off.
  target = np.zeros((2, 3))
  targets = fsm.step(settings, state, aligned, target, np.array([False, False]), SIDE, DT)
  np.testing.assert_array_equal(state.phase, [fsm.APPROACHING, fsm.ORIENTING])
  # Approaching adds the net -> target vector.
  np.testing.assert_allclose(targets[0].mean(0), [0, 0, 0], atol=1e-9)
  targets = fsm.step(settings, state, aligned, target, np.array([True, False]), SIDE, DT)
  np.testing.assert_array_equal(state.phase, [fsm.CAPTURING, fsm.ORIENTING])
  np.testing.assert_allclose(targets[0], np.zeros((4, 3)))  # Close on the debris.
  for _ in range(2):  # Contact flickers off for fewer than 3 steps: still capturing.
    fsm.step(settings, state, aligned, target, np.array([False, False]), SIDE, DT)
  assert state.phase[0] == fsm.CAPTURING and state.retries[0] == 0
  fsm.step(settings, state, _square([0, 0, 10], 80)[None].repeat(2, 0), target,
           np.array([False, False]), SIDE, DT)
  assert state.retries[0] == 1 and state.phase[0] == fsm.ORIENTING


def test_half_closed_net_does_not_approach():
  state = fsm.MachineState.initial(1)
  fsm.step(_machine(), state, _square([0, 0, 10], side=8.0)[None],
           np.zeros((1, 3)), np.array([False]), SIDE, DT)
  assert state.phase[0] == fsm.ORIENTING  # Aligned, but 44 % of the stretched area.


def test_pid_is_mass_scaled_proportional_at_rest():
  tracker = PidTracker(PidGains(kp=0.01, ki=0.0, kd=0.0))
  corners = np.zeros((3, 4, 3))
  targets = np.ones((3, 4, 3)) * 5.0
  command = tracker.command(corners, targets, np.full((3, 4), 350.0), np.zeros(3), 0.02)
  np.testing.assert_allclose(command, 350.0 * 0.01 * 5.0)


def test_pid_derivative_restarts_on_phase_change():
  tracker = PidTracker(PidGains(kp=0.0, ki=0.0, kd=1.0))
  corners = np.zeros((1, 4, 3))
  masses = np.ones((1, 4))
  tracker.command(corners, np.zeros((1, 4, 3)), masses, np.array([0]), 0.02)
  kick = tracker.command(corners, np.ones((1, 4, 3)), masses, np.array([1]), 0.02)
  np.testing.assert_allclose(kick, 0.0)  # Targets jumped with the phase: no kick.
  moving = tracker.command(corners, 2 * np.ones((1, 4, 3)), masses, np.array([1]), 0.02)
  np.testing.assert_allclose(moving, 1.0 / 0.02)


def test_smc_pushes_towards_the_target():
  tracker = SmcTracker(SmcGains())
  command = tracker.command(np.zeros((1, 4, 3)), np.full((1, 4, 3), 5.0), np.full((1, 4), 350.0),
                            np.zeros(1), 0.02)
  # At rest, 5 m away: the switching term saturates at m K tanh(lambda e / sigma) ~ m K.
  np.testing.assert_allclose(command, 350.0 * 3e-2 * np.tanh(0.01 * 5.0 / 0.01))


def test_smc_as_printed_pushes_away_and_feeds_the_acceleration_back():
  masses = np.full((1, 4), 350.0)
  printed = PrintedSmcTracker(SmcGains())
  command = printed.command(np.zeros((1, 4, 3)), np.full((1, 4, 3), 5.0), masses, np.zeros(1),
                            0.02)
  # The paper's e = q_tar - q in its printed law: at rest the switching term points away.
  np.testing.assert_allclose(command, -350.0 * 3e-2 * np.tanh(0.01 * 5.0 / 0.01))
  # Without the slope and switching terms it is m q'': corners at constant acceleration a.
  pure = PrintedSmcTracker(SmcGains(slope=0.0, switching=0.0))
  a, dt, targets = np.array([0.3, -0.1, 0.2]), 0.02, np.full((1, 4, 3), 9.0)
  for k in range(3):
    corners = np.broadcast_to(0.5 * a * (k * dt) ** 2, (1, 4, 3))
    command = pure.command(corners, targets, masses, np.zeros(1), dt)
  np.testing.assert_allclose(command, np.broadcast_to(350.0 * a, (1, 4, 3)), rtol=1e-9)


def test_capture_criteria():
  criteria = capture_criteria.CaptureCriteria()
  corners = np.stack([_square([0, 0, 0], side=5.0), _square([0, 0, 0], side=6.0)])
  found = capture_criteria.conditions(criteria, np.array([True, True]), corners,
                                      np.array([[0.05, 0, 0], [0, 0, 0]]), np.zeros((2, 3)))
  met = found.met
  np.testing.assert_array_equal(met, [True, False])  # 6 m square: 8.49 m diagonal > 8 m.
  np.testing.assert_array_equal(found.close, [True, False])
  np.testing.assert_allclose(found.spread_m, [5 * np.sqrt(2), 6 * np.sqrt(2)])
  np.testing.assert_allclose(found.relative_speed_m_s, [0.05, 0.0])
  hold = capture_criteria.update_hold(np.array([5, 5]), met)
  np.testing.assert_array_equal(hold, [6, 0])
  fast = capture_criteria.conditions(criteria, np.array([True]), corners[:1],
                                     np.array([[0.2, 0, 0]]), np.zeros((1, 3)))
  assert not fast.met[0] and not fast.slow[0] and fast.touching[0] and fast.close[0]


def test_barycentre_velocity_of_the_system_is_mass_weighted_and_of_the_net_a_plain_mean():
  velocities = np.array([[[9.0, 9, 9], [1, 0, 0], [0, 0, 0], [0, 3, 0]]])  # Target, 3 bodies.
  masses = np.array([[7821.0, 350, 1, 1]])
  np.testing.assert_allclose(
      capture_criteria.barycentre_velocity('system', velocities, masses),
      [[350 / 352, 3 / 352, 0]])
  np.testing.assert_allclose(capture_criteria.barycentre_velocity('net', velocities, masses),
                             [[1 / 3, 1, 0]])


def test_capture_spread_between_neighbours_passes_a_square_whose_diagonal_is_too_long():
  corners = np.stack([_square([0, 0, 0], side=6.0), _square([0, 0, 0], side=8.5)])
  adjacent = capture_criteria.CaptureCriteria(spread='adjacent')
  met = capture_criteria.conditions(adjacent, np.array([True, True]), corners, np.zeros((2, 3)),
                                    np.zeros((2, 3))).met
  np.testing.assert_array_equal(met, [True, False])  # Sides 6 m and 8.5 m against 8 m.
  with pytest.raises(ValueError, match='capture.spread'):
    capture_criteria.CaptureCriteria(spread='sides')


def test_effective_area_is_the_projection_on_the_approach_plane():
  corners = _square([0, 0, 5], 0)
  assert capture_criteria.effective_area(corners, np.array([0, 0, 5.0]), np.zeros(3)) == \
      pytest.approx(SIDE**2)
  tilted = _square([0, 0, 5], 60)
  assert capture_criteria.effective_area(tilted, np.array([0, 0, 5.0]), np.zeros(3)) == \
      pytest.approx(SIDE**2 * 0.5)


def test_the_failed_corner_closing_point_closes_towards_a_failed_satellite_only():
  settings = _machine(capture_target='failed_corner')
  corners = np.stack([_square([0, 0, 1])] * 2)
  target = np.zeros((2, 3))
  failed = np.array([[False, False, True, False], [False, False, False, False]])
  state = fsm.MachineState.initial(2)
  targets = fsm.step(settings, state, corners, target, np.array([True, True]), SIDE, DT,
                     failed_corners=failed)
  np.testing.assert_array_equal(state.phase, [fsm.CAPTURING] * 2)
  np.testing.assert_allclose(targets[0], np.tile(0.5 * corners[0, 2], (4, 1)))  # Halfway.
  np.testing.assert_array_equal(targets[1], np.zeros((4, 3)))  # None failed: 'debris'.
  debris = fsm.step(_machine(), fsm.MachineState.initial(2), corners, target,
                    np.array([True, True]), SIDE, DT)
  np.testing.assert_array_equal(targets[1], debris[1])  # The same bits.
