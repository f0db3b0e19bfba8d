"""Orbital models: closed forms, the exact two-body reference, and free drift in the scene."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from debris_suite.checks import verification
from debris_suite.physics import orbit
from debris_suite.physics.orbit import OrbitSettings


def test_cw_free_drift_follows_closed_form():
  error_m, relative = verification.cw_drift_error(offset_m=50.0, duration_s=600.0)
  assert error_m > 0  # A real comparison, not two copies of one array.
  assert relative < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize('offset_m, bound', [(5.0, 1e-5), (100.0, 1e-4)])
def test_ya_free_drift_matches_nonlinear(offset_m, bound):
  error_m, relative = verification.ya_linearisation_error(offset_m)
  assert 0 < relative < bound


def _two_body(t, state, mu):
  r = state[:3]
  return np.concatenate([state[3:], -mu * r / np.linalg.norm(r)**3])


def test_nonlinear_model_matches_inertial_two_body():
  """Relative motion from two inertial Kepler orbits, expressed in the Hill frame."""
  settings = OrbitSettings(model='nonlinear', eccentricity=0.01, true_anomaly0_rad=0.3)
  mu, e, a, f0 = settings.mu_m3_s2, settings.eccentricity, settings.semi_major_axis_m, 0.3
  p = a * (1 - e * e)
  r0 = p / (1 + e * np.cos(f0))
  radial = np.array([np.cos(f0), np.sin(f0), 0.0])
  along = np.array([-np.sin(f0), np.cos(f0), 0.0])
  v_target = np.sqrt(mu / p) * (e * np.sin(f0) * radial + (1 + e * np.cos(f0)) * along)
  rho0, rhodot0 = np.array([40.0, -30.0, 20.0]), np.array([0.05, 0.02, -0.03])
  ref0 = orbit.reference_state(settings, 0.0)
  w0 = np.array([0, 0, ref0.anomaly_rate_rad_s])
  basis = np.stack([radial, along, [0, 0, 1]], 1)  # Hill -> inertial.
  chaser_r = r0 * radial + basis @ rho0
  chaser_v = v_target + basis @ (rhodot0 + np.cross(w0, rho0))
  span = (0.0, 1200.0)
  times = np.linspace(*span, 7)
  target = solve_ivp(_two_body, span, np.concatenate([r0 * radial, v_target]), args=(mu,),
                     t_eval=times, rtol=1e-12, atol=1e-9, method='DOP853')
  chaser = solve_ivp(_two_body, span, np.concatenate([chaser_r, chaser_v]), args=(mu,),
                     t_eval=times, rtol=1e-12, atol=1e-9, method='DOP853')
  relative = solve_ivp(
      lambda t, s: np.concatenate([s[3:], orbit.acceleration(settings, s[:3], s[3:], t)]),
      span, np.concatenate([rho0, rhodot0]), t_eval=times, rtol=1e-12, atol=1e-12,
      method='DOP853')
  for k in range(len(times)):
    rt = target.y[:3, k]
    vt = target.y[3:, k]
    x_axis = rt / np.linalg.norm(rt)
    z_axis = np.cross(rt, vt) / np.linalg.norm(np.cross(rt, vt))
    hill = np.stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    expected = hill @ (chaser.y[:3, k] - rt)
    assert np.linalg.norm(relative.y[:3, k] - expected) < 1e-4  # 0.1 mm after 20 min.


def test_true_anomaly_propagation_matches_reference_radius():
  settings = OrbitSettings(eccentricity=0.05)
  for t in (0.0, 500.0, 3000.0):
    state = orbit.reference_state(settings, t)
    f = orbit.true_anomaly(settings, t)
    a, e = settings.semi_major_axis_m, settings.eccentricity
    assert state.radius_m == pytest.approx(a * (1 - e * e) / (1 + e * np.cos(f)), rel=1e-14)
  assert orbit.true_anomaly(settings, 0.0) == pytest.approx(0.0, abs=1e-15)
  period = 2 * np.pi / settings.mean_motion_rad_s
  assert np.cos(orbit.true_anomaly(settings, period)) == pytest.approx(1.0, abs=1e-12)


def test_ya_reduces_to_cw_on_a_circular_orbit():
  rng = np.random.default_rng(0)
  position, velocity = rng.normal(size=(5, 3)) * 10, rng.normal(size=(5, 3)) * 0.1
  circular = OrbitSettings(model='ya', eccentricity=0.0)
  cw = OrbitSettings(model='cw')
  np.testing.assert_allclose(orbit.acceleration(circular, position, velocity, 123.0),
                             orbit.acceleration(cw, position, velocity, 123.0), rtol=1e-9)


def test_cw_closed_form_solves_the_cw_equations():
  n = OrbitSettings().mean_motion_rad_s
  x0, v0 = np.array([3.0, -2.0, 1.0]), np.array([0.01, 0.02, -0.01])
  times = np.linspace(0, 3000, 31)
  settings = OrbitSettings(model='cw')
  numeric = solve_ivp(
      lambda t, s: np.concatenate([s[3:], orbit.acceleration(settings, s[:3], s[3:], t)]),
      (0, 3000), np.concatenate([x0, v0]), t_eval=times, rtol=1e-12, atol=1e-12)
  closed, _ = orbit.cw_closed_form(x0, v0, n, times)
  np.testing.assert_allclose(closed, numeric.y[:3].T, atol=1e-7)


def test_none_model_applies_no_force():
  assert not np.any(orbit.acceleration(OrbitSettings(model='none'), np.ones((4, 3)),
                                       np.ones((4, 3)), 0.0))


@pytest.mark.parametrize('eccentricity', [0.0, 0.05])
def test_reference_table_gives_reference_state_bit_for_bit(eccentricity):
  settings = OrbitSettings(eccentricity=eccentricity, true_anomaly0_rad=0.3)
  table = orbit.ReferenceTable(settings, 0.02, block=16, capacity=40)
  clock, times = 0.0, []
  for _ in range(100):  # MuJoCo's clock, then some times off the grid, in batches.
    times.append(clock)
    clock += 0.02
  times += [0.123, 7.0, 1e4]
  for start in range(0, len(times), 3):
    batch = np.array(times[start:start + 3])
    got, want = table.at(batch), orbit.reference_state(settings, batch)
    for field in ('radius_m', 'anomaly_rate_rad_s', 'anomaly_accel_rad_s2'):
      assert getattr(got, field).tobytes() == getattr(want, field).tobytes()
  assert len(table._states) <= 40  # pylint: disable=protected-access
  many = np.array(times)  # More rows than max_rows: computed directly, the same bits.
  assert (orbit.ReferenceTable(settings, 0.02, max_rows=8).at(many).radius_m.tobytes() ==
          orbit.reference_state(settings, many).radius_m.tobytes())
