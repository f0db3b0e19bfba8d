"""Every material survives 600 s at 20 ms at full thrust, pulled apart and wrapped on Envisat.

`open_loop.run` checks the state after every step and raises on any MuJoCo instability
warning or non-finite value, so finishing is the main assertion; the strain bounds catch a
net that tears apart without going to NaN.

The second part tests the stress-test classifier `debris_suite.checks.stability` (the
`benchmarks/stability.py` sweep): defaults stable, each failure detected with its reason, bad
input refused (`-k classif` runs only these, in seconds).
"""

import dataclasses
import json
import math

import mujoco
import numpy as np
import pytest

from debris_suite.checks import open_loop, stability
from debris_suite.entities.net import MATERIALS, NetSettings
from debris_suite.suite.scene import PhysicsSettings, SceneSettings, material_scene

# Largest edge stretch allowed: inextensible edges hold to a few percent even next to the
# 350 kg corners; the 11 kPa membrane stretches by design.
STRAIN_BOUND = {'edges': 0.1, 'shell': 0.1, 'elasticity': 0.6}


@pytest.mark.slow
@pytest.mark.parametrize('pattern', ['spread', 'wrap'])
@pytest.mark.parametrize('material', MATERIALS)
def test_600_seconds_at_full_thrust(material, pattern):
  summary = open_loop.run(SceneSettings(net=NetSettings(material=material)), duration_s=600.0,
                          pattern=pattern)
  assert summary.steps == 30000
  assert summary.simulated_s == pytest.approx(600.0)
  assert summary.max_edge_strain < STRAIN_BOUND[material]
  assert np.all(summary.propellant_used_kg == pytest.approx(600 * 20 / (250 * 9.80665)))
  if pattern == 'wrap':
    assert summary.first_contact_s is not None  # It really was pressed onto Envisat.
    assert np.linalg.norm(summary.envisat_displacement_m) > 1.0  # And pushed it along.
  else:
    assert summary.first_contact_s is None


# The stress-test classifier. Small nets and short phases keep each test to about a second.
SMALL = SceneSettings(net=NetSettings(rows=5, columns=5))
SHORT = stability.Phases(wrap_s=4.0, coast_s=3.0)
QUICK_SETTLE = stability.StabilityLimits(settle_s=1.0)


def _small_cell(material, parameters=None, base=SMALL, **kwargs):
  return stability.run_cell(material, parameters, base=base, phases=SHORT, limits=QUICK_SETTLE,
                            **kwargs)


def _node_ids(physics):
  model = physics.model.ptr
  return [i for i in range(model.nbody) if model.body(i).name.startswith('net/node_')]


def _envisat_id(physics):
  model = physics.model.ptr
  assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE  # Envisat's joint comes first.
  return int(model.jnt_bodyid[0])


@pytest.mark.slow
@pytest.mark.parametrize('material', MATERIALS)
def test_classifies_the_default_cell_stable(material):
  result = stability.run_cell(material)  # 10 x 10 net, 20 s wrap + 10 s coast.
  assert result.status == stability.STABLE, result.detail
  assert result.reason is None and result.trouble_s is None and result.detail == ''
  step_s = material_scene(material).physics.timestep_s  # The material's own (edges: 10 ms).
  assert result.steps == round(30.0 / step_s) and result.simulated_s == pytest.approx(30.0)
  assert result.first_contact_s is not None  # It did hit Envisat.
  assert 0 < result.max_penetration_m < 0.1
  assert result.max_strain < 0.5
  assert result.coast_energy_ratio < 1.0  # Coasting only loses energy.
  assert result.node_to_satellite_mass_ratio == pytest.approx(0.1 / 350.0)


@pytest.mark.parametrize('material', MATERIALS)
def test_classifies_a_small_impact_stable(material):
  result = _small_cell(material, {'impact_speed_m_s': 2.0})
  assert result.stable, result.detail
  assert result.first_contact_s == pytest.approx(1.85, abs=0.1)
  assert result.steps == 350


def test_classifies_a_stiff_membrane_under_explicit_euler_diverged():
  euler = dataclasses.replace(SMALL, physics=PhysicsSettings(integrator='Euler'))
  result = _small_cell('elasticity', {'young_pa': 1e7}, base=euler)
  assert result.status == stability.UNSTABLE
  assert result.reason == stability.DIVERGED
  assert 'mjWARN' in result.detail
  assert result.trouble_s < 1.0


def test_classifies_an_injected_nan_diverged_at_its_step():
  def poison(physics, phase):
    if phase == 'coast':
      physics.data.qvel[-1] = np.nan

  result = _small_cell('shell', disturbance=poison)
  assert result.reason == stability.DIVERGED
  assert result.trouble_s == pytest.approx(SHORT.wrap_s + 0.02)
  assert result.coast_energy_ratio is None  # Stopped before the coast was measured.


def test_classifies_a_huge_pull_excessive_stretch():
  def pull(physics, phase):
    del phase
    physics.data.xfrc_applied[_node_ids(physics)[0], :3] += (-1e4, -1e4, 0.0)

  result = _small_cell('elasticity', disturbance=pull)
  assert result.reason == stability.EXCESSIVE_STRETCH
  assert result.max_strain > 1.0
  assert result.trouble_s < 1.0


def test_classifies_a_fast_impact_at_a_large_step_penetration():
  result = _small_cell('elasticity', {'impact_speed_m_s': 20.0, 'timestep_s': 0.08})
  assert result.reason == stability.PENETRATION
  assert result.max_penetration_m > 2 * SMALL.net.node_radius_m
  assert 'penetration' in result.detail


def test_classifies_energy_growth_without_thrust():
  def push(physics, phase):
    if phase == 'coast':  # Unseen by the check: energy appears from nowhere.
      physics.data.xfrc_applied[_envisat_id(physics), 0] += 1000.0

  coast_only = stability.Phases(wrap_s=0.0, coast_s=3.0)
  pushed = stability.run_cell('edges', {'thrust_n': 0.0}, base=SMALL, phases=coast_only,
                              limits=QUICK_SETTLE, disturbance=push)
  assert pushed.reason == stability.ENERGY_GROWTH, pushed.detail
  # Energy grows as t^2 under a constant push: 1.5 x its 1 s value at about 1.22 s.
  assert 1.2 < pushed.trouble_s < 1.4
  assert pushed.max_coast_energy_j > 1.5 * pushed.coast_reference_energy_j
  left_alone = stability.run_cell('edges', {'thrust_n': 0.0}, base=SMALL, phases=coast_only,
                                  limits=QUICK_SETTLE)
  assert left_alone.stable, left_alone.detail
  assert left_alone.max_coast_energy_j < 1e-3


def test_classifier_kinetic_energy_is_barycentric(make_rig):
  rig = make_rig(dataclasses.replace(SMALL, net_velocity_m_s=(0.0, 0.0, -1.0)))
  masses = rig.masses()
  net_kg, envisat_kg = masses[1:].sum(), masses[0]
  expected = 0.5 * net_kg * envisat_kg / (net_kg + envisat_kg)  # Reduced mass, 1 m/s.
  inertia = SMALL.envisat.principal_inertia_kg_m2
  assert stability.kinetic_energy_j(rig.dynamics, rig.physics, inertia) == \
      pytest.approx(expected, rel=1e-12)
  rig.physics.data.qvel[3:6] = (0.01, 0.0, 0.0)  # Envisat's spin about its x axis.
  assert stability.kinetic_energy_j(rig.dynamics, rig.physics, inertia) == \
      pytest.approx(expected + 0.5 * inertia[0] * 1e-4, rel=1e-12)


def test_classifier_cell_settings_move_only_the_named_setting():
  base = SceneSettings()
  assert stability.cell_settings('shell') == base
  assert stability.cell_settings('elasticity', {'young_pa': 1e5}).net.young_pa == 1e5
  assert stability.cell_settings('shell', {'damping': 0.0}).net.damping == 0.0
  assert stability.cell_settings('edges', {'timestep_s': 0.005}).physics.timestep_s == 0.005
  assert stability.cell_settings('edges', {'net_mass_kg': 100.0}).net.mass_kg == 100.0
  assert stability.cell_settings('edges', {'thrust_n': 80.0}).satellite.thrust_limit_n == 80.0
  assert stability.cell_settings('edges', {'impact_speed_m_s': 0.5}).net_velocity_m_s == \
      (0.0, 0.0, -0.5)
  net = stability.cell_settings('edges', {'nodes_per_side': 20}).net
  assert (net.rows, net.columns, net.material) == (20, 20, 'edges')


def test_classifier_rows_are_json():
  row = _small_cell('edges', {'impact_speed_m_s': 2.0}).to_dict()
  assert json.loads(json.dumps(row))['material'] == 'edges'
  assert row['parameters'] == {'impact_speed_m_s': 2.0}
  inf_row = dataclasses.replace(_small_cell('edges', {'thrust_n': 0.0}),
                                coast_energy_ratio=math.inf).to_dict()
  assert inf_row['coast_energy_ratio'] is None


@pytest.mark.parametrize('name, value', [
    ('young_pa', -1.0), ('damping', -1e-3), ('timestep_s', -0.02), ('timestep_s', 0.0),
    ('net_mass_kg', -10.0), ('thrust_n', -5.0), ('impact_speed_m_s', -1.0),
    ('nodes_per_side', 1), ('nodes_per_side', 10.5), ('young_pa', math.nan)])
def test_classifier_refuses_a_bad_value_naming_the_parameter(name, value):
  with pytest.raises(ValueError, match=name):
    stability.cell_settings('shell', {name: value})
  with pytest.raises(ValueError, match=name):
    stability.run_cell('shell', {name: value})


def test_classifier_refuses_unknown_or_meaningless_parameters():
  with pytest.raises(ValueError, match="'stiffness'"):
    stability.run_cell('shell', {'stiffness': 1e4})
  with pytest.raises(ValueError, match="'young_pa'.*'edges'"):
    stability.cell_settings('edges', {'young_pa': 1e5})
  with pytest.raises(ValueError, match='material'):
    stability.cell_settings('rubber')
  with pytest.raises(ValueError, match='coast_s'):
    stability.run_cell('edges', phases=stability.Phases(wrap_s=1.0, coast_s=2.0))
  with pytest.raises(ValueError, match='energy_growth_factor'):
    stability.StabilityLimits(energy_growth_factor=0.5)
