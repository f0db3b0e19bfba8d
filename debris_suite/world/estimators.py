"""Estimators between the sensors and the state machine, registered by name.

An estimator takes each control step's measurement (`Measurement`: what the sensors gave,
(B, ...) arrays) of the rows that advanced and gives the state the controller acts on, in the
same form. `none` passes the measurements through; `kalman` filters each corner's and the
target's position and velocity per axis (a constant-velocity model driven by the commanded
acceleration, both position and velocity measured) and the target's attitude and spin (the
same two-state filter per body axis on the attitude error, a multiplicative filter). Its
measurements are `sensing.delay_steps` control steps old: it filters the state of then,
driven by the commands of then, and predicts it forward to now through the commands given
since (the target on its estimated velocity and spin). Every product is written out
elementwise (no BLAS on the episode path).

`register_estimator(name, factory)` adds one: `factory(settings, batch, timestep_s)` -> an
object with `reset(rows, measurement)` and `update(rows, measurement, acceleration_m_s2)`.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from debris_suite import geometry


class Measurement(NamedTuple):
  """What the controller reads, (B, ...) each (Hill frame; spin in the target's body frame).

  Attributes:
    corner_positions: (B, 4, 3) m.
    corner_velocities: (B, 4, 3) m/s.
    target_position: (B, 3) m, the target's centre of mass as the controller believes it.
    target_velocity: (B, 3) m/s.
    target_quaternion: (B, 4) (w, x, y, z).
    target_spin: (B, 3) rad/s.
  """

  corner_positions: np.ndarray
  corner_velocities: np.ndarray
  target_position: np.ndarray
  target_velocity: np.ndarray
  target_quaternion: np.ndarray
  target_spin: np.ndarray

  def where(self, rows: np.ndarray, other: 'Measurement') -> 'Measurement':
    """This measurement in the (B,) mask `rows`, `other` elsewhere."""
    return Measurement(*(np.where(rows.reshape((-1,) + (1,) * (a.ndim - 1)), a, b)
                         for a, b in zip(self, other)))


class PassThrough:
  """`none`: the raw measurements."""

  def __init__(self, settings, batch: int, timestep_s: float):
    del settings, batch, timestep_s

  def reset(self, rows, measurement: Measurement) -> Measurement:
    return measurement

  def update(self, rows, measurement: Measurement, acceleration_m_s2) -> Measurement:
    return measurement


class _TwoState:
  """Per-axis Kalman filters of a value and its rate, both measured: (B, ...) arrays.

  Predict with F = [[1, dt], [0, 1]], input a (x += v dt + a dt^2 / 2, v += a dt) and the
  discrete white-acceleration noise Q = s^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]; update with
  H = I, R = diag(r_x^2, r_v^2). The 2 x 2 inverse and products are written out.
  """

  def __init__(self, shape: tuple, timestep_s: float, process_noise: float):
    self.dt = float(timestep_s)
    q = float(process_noise) ** 2
    dt = self.dt
    self.q11, self.q12, self.q22 = q * dt**4 / 4, q * dt**3 / 2, q * dt**2
    self.x, self.v = np.zeros(shape), np.zeros(shape)
    self.p11, self.p12, self.p22 = np.zeros(shape), np.zeros(shape), np.zeros(shape)

  def reset(self, rows, x, v, r_x, r_v) -> None:
    self.x[rows], self.v[rows] = x[rows], v[rows]
    self.p11[rows] = r_x * r_x + self.q11
    self.p12[rows] = self.q12
    self.p22[rows] = r_v * r_v + self.q22

  def predict(self, rows, acceleration=0.0):
    """(x, v, p11, p12, p22) predicted for the (B,) mask `rows` (others unchanged)."""
    dt, mask = self.dt, rows.reshape((-1,) + (1,) * (self.x.ndim - 1))
    x = self.x + self.v * dt + 0.5 * acceleration * (dt * dt)
    v = self.v + acceleration * dt
    p11 = self.p11 + 2.0 * dt * self.p12 + (dt * dt) * self.p22 + self.q11
    p12 = self.p12 + dt * self.p22 + self.q12
    p22 = self.p22 + self.q22
    keep = lambda new, old: np.where(mask, new, old)
    return (keep(x, self.x), keep(v, self.v), keep(p11, self.p11), keep(p12, self.p12),
            keep(p22, self.p22))

  def correct(self, rows, predicted, dx, dv, r_x, r_v) -> None:
    """The update with the innovations (dx, dv) of the rows in the (B,) mask `rows`."""
    x, v, p11, p12, p22 = predicted
    s11, s12, s22 = p11 + r_x * r_x, p12, p22 + r_v * r_v
    det = s11 * s22 - s12 * s12
    k11 = (p11 * s22 - p12 * s12) / det
    k12 = (p12 * s11 - p11 * s12) / det
    k21 = (p12 * s22 - p22 * s12) / det
    k22 = (p22 * s11 - p12 * s12) / det
    mask = rows.reshape((-1,) + (1,) * (self.x.ndim - 1))
    new = (x + k11 * dx + k12 * dv, v + k21 * dx + k22 * dv,
           (1.0 - k11) * p11 - k12 * p12, (1.0 - k11) * p12 - k12 * p22,
           (1.0 - k22) * p22 - k21 * p12)
    self.x, self.v, self.p11, self.p12, self.p22 = (
        np.where(mask, a, b) for a, b in zip(new, predicted))


class Kalman:
  """`kalman`: see the module docstring.

  Args:
    settings: The episode's `world.settings.Uncertainty` (its sensing levels are the
      filter's measurement noise; its estimation settings the process noise).
    batch: B.
    timestep_s: The control step, s.
  """

  def __init__(self, settings, batch: int, timestep_s: float):
    sensing, estimation = settings.sensing, settings.estimation
    floor = 1e-6  # A measurement noise of zero is still a finite R.
    self._corner_r = (max(sensing.corner_position_noise_m, floor),
                      max(sensing.corner_velocity_noise_m_s, floor))
    target_velocity_noise = max(sensing.target_velocity_noise_m_s, floor)
    self._target_r = (max(sensing.target_position_noise_m, floor), target_velocity_noise)
    self._attitude_r = (max(sensing.target_attitude_noise_rad, floor),
                        max(sensing.target_spin_noise_rad_s, floor))
    self._corners = _TwoState((batch, 4, 3), timestep_s,
                              estimation.corner_acceleration_noise_m_s2)
    self._target = _TwoState((batch, 3), timestep_s, estimation.target_acceleration_noise_m_s2)
    self._attitude = _TwoState((batch, 3), timestep_s,
                               estimation.target_angular_acceleration_noise_rad_s2)
    self._quaternion = np.tile([1.0, 0.0, 0.0, 0.0], (batch, 1))
    self.dt = float(timestep_s)
    self.delay_steps = sensing.delay_steps
    # The commanded accelerations of the last delay_steps + 1 control steps, the oldest
    # first: the oldest drives the filter to the measurement's time, the rest predict on.
    self._accelerations = [np.zeros((batch, 4, 3))] * (self.delay_steps + 1)

  def reset(self, rows, measurement: Measurement) -> Measurement:
    m = measurement
    self._corners.reset(rows, m.corner_positions, m.corner_velocities, *self._corner_r)
    self._target.reset(rows, m.target_position, m.target_velocity, *self._target_r)
    self._attitude.reset(rows, np.zeros_like(m.target_spin), m.target_spin, *self._attitude_r)
    self._quaternion[rows] = m.target_quaternion[rows]
    self._accelerations = [np.where(rows[:, None, None], 0.0, a) for a in self._accelerations]
    return self.estimate()

  def update(self, rows, measurement: Measurement, acceleration_m_s2) -> Measurement:
    m = measurement
    mask = rows[:, None, None]
    history = self._accelerations
    self._accelerations = [np.where(mask, later, earlier) for earlier, later in
                           zip(history, [*history[1:], np.asarray(acceleration_m_s2)])]
    predicted = self._corners.predict(rows, self._accelerations[0])
    self._corners.correct(rows, predicted, m.corner_positions - predicted[0],
                          m.corner_velocities - predicted[1], *self._corner_r)
    predicted = self._target.predict(rows)
    self._target.correct(rows, predicted, m.target_position - predicted[0],
                         m.target_velocity - predicted[1], *self._target_r)
    # The attitude: propagate the quaternion by the estimated spin (body frame), then filter
    # the error between it and the measured one as a small rotation, per body axis.
    spin = self._attitude.v
    turned = geometry.quaternion_multiply(self._quaternion,
                                          geometry.small_rotation(spin * self.dt))
    residual = geometry.rotation_vector_of(geometry.quaternion_multiply(
        geometry.quaternion_conjugate(turned), m.target_quaternion))
    predicted = self._attitude.predict(rows)  # The error state: zero once propagated.
    predicted = (np.zeros_like(predicted[0]),) + predicted[1:]
    self._attitude.correct(rows, predicted, residual, m.target_spin - predicted[1],
                           *self._attitude_r)
    corrected = geometry.quaternion_multiply(turned, geometry.small_rotation(self._attitude.x))
    self._quaternion = np.where(rows[:, None], corrected, self._quaternion)
    return self.estimate()

  def estimate(self) -> Measurement:
    """The state now: the filtered state of the measurements' time, predicted forward
    through the `delay_steps` commands given since."""
    dt = self.dt
    x, v = self._corners.x.copy(), self._corners.v.copy()
    for acceleration in self._accelerations[1:]:
      x = x + v * dt + 0.5 * acceleration * (dt * dt)
      v = v + acceleration * dt
    ahead_s = self.delay_steps * dt
    quaternion = self._quaternion.copy()
    if self.delay_steps:
      quaternion = geometry.quaternion_multiply(
          quaternion, geometry.small_rotation(self._attitude.v * ahead_s))
    return Measurement(x, v, self._target.x + self._target.v * ahead_s, self._target.v.copy(),
                       quaternion, self._attitude.v.copy())


ESTIMATORS: dict = {'none': PassThrough, 'kalman': Kalman}


def register_estimator(name: str, factory: Callable) -> None:
  """Adds an estimator `estimation.estimator` can name (see the module docstring)."""
  if not callable(factory):
    raise ValueError(f'an estimator factory must be callable, got {factory!r}')
  ESTIMATORS[name] = factory
