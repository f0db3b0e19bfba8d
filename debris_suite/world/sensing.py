"""What the controller reads: the simulator's state through noisy, biased, late sensors.

`Layout` says where the readings lie in `qpos` and `qvel`; `Sensors.measure` gives each
control step's `estimators.Measurement` of the rows that advanced (white noise drawn anew,
biases held for the episode, `delay_steps` control steps late); `write` puts a measurement
(or an estimate) into copies of `qpos` and `qvel`, which the state machine and the trackers
then read in place of the simulator's.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from debris_suite import geometry, portable
from debris_suite.world.estimators import Measurement

_NOISES = 36  # Normals per row and control step: 12 + 12 corner, 3 + 3 + 3 + 3 target.


class Layout(NamedTuple):
  """Where the controller's readings lie, the target first, then the four corners.

  Attributes:
    position_addresses: qpos indices of each one's x, y, z, (5, 3).
    position_offsets_m: Added to them to give each one's centre, (5, 3) m.
    velocity_addresses: qvel indices of each one's vx, vy, vz, (5, 3).
    quaternion_addresses: qpos indices of the target's quaternion, (4,).
    spin_addresses: qvel indices of the target's angular velocity (body frame), (3,).
  """

  position_addresses: np.ndarray
  position_offsets_m: np.ndarray
  velocity_addresses: np.ndarray
  quaternion_addresses: np.ndarray
  spin_addresses: np.ndarray


def read(layout: Layout, qpos: np.ndarray, qvel: np.ndarray) -> Measurement:
  """The simulator's own values, as a `Measurement` (the perfect sensor)."""
  positions = qpos.take(layout.position_addresses, axis=-1) + layout.position_offsets_m
  velocities = qvel.take(layout.velocity_addresses, axis=-1)
  return Measurement(positions[:, 1:], velocities[:, 1:], positions[:, 0], velocities[:, 0],
                     qpos.take(layout.quaternion_addresses, axis=-1),
                     qvel.take(layout.spin_addresses, axis=-1))


def write(layout: Layout, qpos: np.ndarray, qvel: np.ndarray, measurement: Measurement):
  """Copies of `qpos` and `qvel` that hold `measurement` where the readings lie."""
  qpos, qvel = qpos.copy(), qvel.copy()
  positions = np.concatenate([measurement.target_position[:, None],
                              measurement.corner_positions], axis=1)
  velocities = np.concatenate([measurement.target_velocity[:, None],
                               measurement.corner_velocities], axis=1)
  qpos[:, layout.position_addresses] = positions - layout.position_offsets_m
  qvel[:, layout.velocity_addresses] = velocities
  qpos[:, layout.quaternion_addresses] = measurement.target_quaternion
  qvel[:, layout.spin_addresses] = measurement.target_spin
  return qpos, qvel


class Sensors:
  """The sensors of B episodes (`world.settings.Sensing`, and the target model's biases).

  Args:
    uncertainty: A `world.settings.Uncertainty`.
    layout: The `Layout`.
    batch: B.
  """

  def __init__(self, uncertainty, layout: Layout, batch: int):
    self.settings, self.target_model = uncertainty.sensing, uncertainty.target_model
    self.layout = layout
    self._corner_bias = np.zeros((batch, 4, 3))
    self._centre_offset = np.zeros((batch, 3))  # In the target's body frame.
    self._spin_bias = np.zeros((batch, 3))
    self._history = None  # delay_steps + 1 measurements, the oldest first.

  BIASES = 18  # Standard normals `reset` takes per row: 12 corner, 3 centre, 3 spin.

  def reset(self, rows: np.ndarray, biases: np.ndarray, streams,
            truth: Measurement) -> Measurement:
    """New episodes in the (B,) mask `rows`: biases set from `biases` (standard normals,
    (rows, `BIASES`)), the delay line filled with the first measurement (nothing older
    exists); returns it."""
    index = np.flatnonzero(rows)
    s, t = self.settings, self.target_model
    self._corner_bias[index] = s.corner_position_bias_m * biases[:, :12].reshape(-1, 4, 3)
    self._centre_offset[index] = t.centre_of_mass_offset_m * biases[:, 12:15]
    self._spin_bias[index] = t.spin_bias_rad_s * biases[:, 15:18]
    first = self._noisy(index, rows, streams, truth)
    if self._history is None:
      self._history = [first] * (s.delay_steps + 1)
    else:
      self._history = [first.where(rows, old) for old in self._history]
    return first

  def measure(self, rows: np.ndarray, streams, truth: Measurement) -> Measurement:
    """This control step's measurement of the rows in the (B,) mask `rows` (the others keep
    their last), `delay_steps` control steps late."""
    new = self._noisy(np.flatnonzero(rows), rows, streams, truth)
    history = self._history
    shifted = [later.where(rows, earlier) for earlier, later in zip(history, history[1:])]
    self._history = shifted + [new.where(rows, history[-1])]
    return self._history[0]

  def _noisy(self, index, rows, streams, truth: Measurement) -> Measurement:
    """`truth` with this step's noise and the held biases, in the rows `index`."""
    s = self.settings
    noise = np.zeros((len(rows), _NOISES))
    noise[index] = streams.normal('sensing', index, (_NOISES,))
    rotation = geometry.quaternion_to_matrix(truth.target_quaternion)
    centre = portable.matrix_vector(rotation, self._centre_offset)
    turn = geometry.small_rotation(s.target_attitude_noise_rad * noise[:, 30:33])
    return Measurement(
        truth.corner_positions + self._corner_bias +
        s.corner_position_noise_m * noise[:, :12].reshape(-1, 4, 3),
        truth.corner_velocities + s.corner_velocity_noise_m_s * noise[:, 12:24].reshape(-1, 4, 3),
        truth.target_position + centre + s.target_position_noise_m * noise[:, 24:27],
        truth.target_velocity + s.target_velocity_noise_m_s * noise[:, 27:30],
        geometry.quaternion_multiply(truth.target_quaternion, turn),
        truth.target_spin + self._spin_bias + s.target_spin_noise_rad_s * noise[:, 33:36])
