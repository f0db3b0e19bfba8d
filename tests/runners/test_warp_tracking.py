"""The Warp tracking kernel (`runners.warp_tracking.DeviceTracker`) against the host's PID and
sliding-mode trackers, on Warp's CPU device: every gains setting, over replayed batch-runner
states of every phase (the host-floor bench's recording), with the finite differences
restarting at phase changes and at episode starts, fed the same inputs each control step.

Needs `warp-lang` and `mujoco_warp` (the `gpu` extra); skipped without them, as in CI.
"""

import pathlib
import sys

import numpy as np
import pytest

from debris_suite.agents import tracking

ROOT = pathlib.Path(__file__).parents[2]
sys.path.insert(0, str(ROOT / 'benchmarks'))
import host_floor  # noqa: E402  (benchmark script)

# float64 on both sides from the same float32 state: what is left is round-off (tanh, and
# the order the compiler keeps), far below the 20 N thrusters' 2^-23 float32 resolution.
COMMAND_RTOL = 1e-12

LAWS = [
    ('pid', tracking.PidGains()),
    ('pid', tracking.PidGains(kp=0.05, ki=0.01, anti_windup=True)),  # Saturates: held.
    ('pid', tracking.PidGains(per_unit_mass=False, kp=2.0)),
    ('smc', tracking.SmcGains()),
    ('smc', tracking.SmcGains(target_feedforward=True)),
    ('smc', tracking.SmcGains(per_unit_mass=False, switching=5.0)),
]


def _modules():
  pytest.importorskip('mujoco_warp')
  pytest.importorskip('warp')
  from debris_suite.runners import warp, warp_tracking  # pylint: disable=import-outside-toplevel
  warp._modules()  # pylint: disable=protected-access
  return warp_tracking


@pytest.mark.parametrize('controller,gains', LAWS)
def test_the_tracking_kernel_gives_the_host_trackers_commands(recording, controller, gains):
  warp_tracking = _modules()
  worlds = 24
  rows = host_floor.DeviceReplayRows(recording, worlds)
  assert isinstance(rows.control, warp_tracking.DeviceControlStep)
  logic, propulsion = rows.control.logic, rows.control.physics.propulsion
  limit = rows.spacecraft.satellite.thrust_limit_n
  host = tracking.make_tracker(controller, gains, limit)
  device = warp_tracking.DeviceTracker(tracking.make_tracker(controller, gains, limit), rows,
                                       logic, propulsion, rows.control.control_timestep_s)
  restarts = np.zeros(worlds, bool)
  restarts[::5] = True
  phases, saturated = set(), 0
  for step in range(90):
    host_floor.control_steps(rows, 1)  # The replay's next state, targets and phases.
    if step == 40:  # Episodes start again in some rows: their differences restart.
      host.reset_rows(restarts)
      device.reset_rows(restarts)
    masses = rows.spacecraft.satellite_masses(propulsion.propellant_numpy())
    phase = logic.device_phase.numpy().copy()
    qpos = rows.mjw_data.qpos.numpy().astype(np.float64)
    expected = host.command(logic.corners(qpos), logic.targets, masses, phase,
                            rows.control.control_timestep_s)
    device.launch()
    got = propulsion.command.numpy()
    np.testing.assert_allclose(got, expected, rtol=COMMAND_RTOL,
                               atol=COMMAND_RTOL * np.abs(expected).max(), err_msg=str(step))
    phases |= set(phase.tolist())
    saturated += int((np.linalg.norm(expected, axis=-1) > limit).sum())
  assert phases == {0, 1, 2}
  if getattr(gains, 'anti_windup', False):
    assert saturated > 0  # The held integral was exercised.


def test_a_law_without_a_kernel_keeps_the_host_tracker(recording):
  warp_tracking = _modules()
  rows = host_floor.DeviceReplayRows(recording, 2)
  printed = tracking.make_tracker('smc_printed')
  assert not warp_tracking.DeviceTracker.supports(printed)
  rows.control.tracker = printed
  assert warp_tracking.use_device_control(rows, rows.control) is rows.control
  with pytest.raises(NotImplementedError, match='PrintedSmcTracker'):
    warp_tracking.DeviceTracker(printed, rows, rows.control.logic,
                                rows.control.physics.propulsion, 0.02)
