"""What the thrusters deliver of a command, each control step (before propulsion clips it to
the thrust limit and the propellant left): a command delay, a failed satellite, each
satellite's magnitude error and misalignment, and the minimum on-time of its thrusters
(continuous thrusters drop a firing too short; on-off thrusters fire whole impulse bits, the
rest carried over). See `world.settings.Actuation` and `Fault`.
"""

from __future__ import annotations

import math

import numpy as np

from debris_suite import geometry, portable


class Thrusters:
  """The thrusters of B episodes.

  Args:
    uncertainty: A `world.settings.Uncertainty`.
    batch: B.
    timestep_s: The control step, s.
    thrust_limit_n: Each satellite's thrust limit, N (an on-off thruster's thrust).
  """

  def __init__(self, uncertainty, batch: int, timestep_s: float, thrust_limit_n: float):
    self.settings, self.fault = uncertainty.actuation, uncertainty.fault
    self.dt, self.thrust_limit_n = float(timestep_s), float(thrust_limit_n)
    self._scale = np.ones((batch, 4, 1))
    self._rotation = np.tile(np.eye(3), (batch, 4, 1, 1))
    self._carried = np.zeros((batch, 4, 3))  # On-off: impulse not yet delivered, N s.
    self._queue = [np.zeros((batch, 4, 3))] * self.settings.delay_steps
    self._failed = np.zeros(batch, bool)
    self._latched = np.zeros(batch, bool)  # The failed valve's thrust is set.
    self._stuck = np.zeros((batch, 3))  # Stuck on: the thrust it fires, N.
    bit_s = self.settings.minimum_on_time_s
    self.impulse_bit_n_s = self.thrust_limit_n * bit_s
    # Whole bits one control step holds (a bit is never split across two steps). A bit
    # longer than the step (none fits) holds its valve open over the steps it spans.
    self._bits_per_step = math.floor(self.dt / bit_s + 1e-9) if bit_s > 0 else 0
    self._open_s = np.zeros((batch, 4, 3))  # On-off, long bits: the open bit's time left, s.
    self._direction = np.zeros((batch, 4, 3))  # Its sign per axis.

  def reset(self, rows: np.ndarray, streams) -> None:
    """New episodes in the (B,) mask `rows`: errors drawn, the delay line emptied."""
    index = np.flatnonzero(rows)
    draws = streams.normal('actuation', index, (16,))
    s = self.settings
    self._scale[index] = 1.0 + s.thrust_scale_error * draws[:, :4, None]
    self._rotation[index] = geometry.quaternion_to_matrix(geometry.small_rotation(
        s.misalignment_rad * draws[:, 4:16].reshape(-1, 4, 3)))
    self._carried[index] = 0.0
    self._open_s[index] = 0.0
    self._direction[index] = 0.0
    self._queue = [np.where(rows[:, None, None], 0.0, old) for old in self._queue]
    self._failed[index] = self.fault.satellite is not None and (
        self.fault.from_phase is None and not self.fault.from_s)
    self._stuck[index] = 0.0
    self._latched[index] = False

  def failed_corners(self) -> np.ndarray | None:
    """(B, 4) bool, the satellite that has failed in each episode (it says so: its
    thruster telemetry), or None when no fault is set."""
    if self.fault.satellite is None:
      return None
    failed = np.zeros(self._failed.shape + (4,), bool)
    failed[:, self.fault.satellite] = self._failed
    return failed

  def deliver(self, command_n: np.ndarray, rows: np.ndarray, phase: np.ndarray,
              time_s: np.ndarray) -> np.ndarray:
    """The thrust the satellites deliver for `command_n` (B, 4, 3) N over this control step,
    for the rows in the (B,) mask `rows` (the others' state is kept)."""
    command = np.asarray(command_n, dtype=float)
    mask = rows[:, None, None]
    if self._queue:  # The command given delay_steps control steps ago.
      late, shifted = self._queue[0], [*self._queue[1:], command]
      self._queue = [np.where(mask, new, old) for new, old in zip(shifted, self._queue)]
      command = late
    thrust = portable.matrix_vector(self._rotation, self._scale * command)
    return self._fail(self._pulses(thrust, rows), thrust, rows, phase, time_s)

  def _fail(self, delivered, thrust, rows, phase, time_s):
    """`delivered` with the failed satellite's thrust: none (stuck off), or its limit along
    `thrust`, its command at the failure (stuck on: a valve open, not pulsed)."""
    fault = self.fault
    if fault.satellite is None:
      return delivered
    if fault.from_phase is not None:
      comes = phase >= fault.phase_index
    else:
      comes = time_s >= (fault.from_s or 0.0)
    self._failed |= rows & comes
    failed = self._failed & rows
    new = failed & ~self._latched  # Its first step failed: the valve sticks as commanded.
    if new.any() and fault.mode == 'stuck_on':
      self._stuck = np.where(new[:, None], self.thrust_limit_n * geometry.unit(
          thrust[:, fault.satellite]), self._stuck)
    self._latched |= new
    stuck = self._stuck if fault.mode == 'stuck_on' else 0.0
    out = delivered.copy()
    out[:, fault.satellite] = np.where(failed[:, None], stuck, delivered[:, fault.satellite])
    return out

  def _pulses(self, thrust, rows):
    s = self.settings
    if s.minimum_on_time_s == 0.0:
      return thrust
    if not s.on_off:  # Continuous: a firing shorter than the minimum on-time is dropped.
      on_time_s = np.abs(thrust) / self.thrust_limit_n * self.dt
      return np.where(on_time_s < s.minimum_on_time_s, 0.0, thrust)
    wanted = self._carried + thrust * self.dt  # N s per axis.
    if not self._bits_per_step:
      return self._long_bits(wanted, rows)
    bits = np.clip(np.rint(wanted / self.impulse_bit_n_s), -self._bits_per_step,
                   self._bits_per_step)
    impulse = bits * self.impulse_bit_n_s
    self._carried = np.where(rows[:, None, None], wanted - impulse, self._carried)
    return impulse / self.dt

  def _long_bits(self, wanted, rows):
    """On-off thrusters whose bit outlasts the control step: a closed valve opens for one
    whole bit when the impulse owed (`wanted`, N s per axis) rounds to one, the bit's impulse
    counted at once, and stays open at the thrust limit over the steps the bit spans; what
    is owed meanwhile waits for the valve to close."""
    closed = self._open_s <= _OPEN_TOLERANCE_S
    start = closed & (np.rint(wanted / self.impulse_bit_n_s) != 0.0)
    direction = np.where(start, np.sign(wanted), self._direction)
    open_s = np.where(start, self.settings.minimum_on_time_s, np.where(closed, 0.0,
                                                                       self._open_s))
    full = open_s >= self.dt - _OPEN_TOLERANCE_S  # Open the whole step (residues aside).
    on_s = np.where(full, self.dt, open_s)
    keep = rows[:, None, None]
    self._carried = np.where(keep, wanted - np.where(start, direction * self.impulse_bit_n_s,
                                                     0.0), self._carried)
    self._open_s = np.where(keep, open_s - on_s, self._open_s)
    self._direction = np.where(keep, direction, self._direction)
    return direction * self.thrust_limit_n * np.where(full, 1.0, on_s / self.dt)


# A valve whose bit has this little time left is closed, and one this close to a whole step
# is open all of it (the bit's steps subtract to rounding residues, not to exact values), s.
_OPEN_TOLERANCE_S = 1e-12
