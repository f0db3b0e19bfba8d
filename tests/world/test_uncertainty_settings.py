"""world.settings: presets, scales and dotted overrides through `load`'s parameters, each bad
value refused naming its parameter, and every field in a record's settings."""

import dataclasses

import pytest

from debris_suite.suite import parameters
from debris_suite.world import settings as ws


def test_the_perfect_world_is_the_default_and_leaves_ids_alone():
  built = parameters.build('static_capture', {'uncertainty': 'none'})
  assert built.task.uncertainty.perfect and built.canonical == {}
  assert parameters.canonical_params('static_capture', {}) == {}


def test_realistic_is_imperfect_in_every_source_but_the_fault():
  realistic = ws.PRESETS['realistic']
  assert realistic.measures and realistic.actuates and realistic.perturbs_target
  assert realistic.fault.satellite is None
  for name, group in (('realistic_sensing', 'sensing'), ('realistic_actuation', 'actuation'),
                      ('realistic_target', 'target_model')):
    preset = ws.PRESETS[name]
    assert getattr(preset, group) == getattr(realistic, group)
    others = [g for g in ws.GROUPS if g not in (group, 'estimation')]
    assert all(getattr(preset, g) == getattr(ws.Uncertainty(), g) for g in others), name


def test_a_scale_multiplies_every_level_and_rounds_the_delays():
  doubled = ws.scaled(ws.REALISTIC, 2.0)
  assert doubled.sensing.corner_position_noise_m == 2 * ws.REALISTIC.sensing.corner_position_noise_m
  assert doubled.sensing.delay_steps == 2 * ws.REALISTIC.sensing.delay_steps
  assert doubled.actuation.minimum_on_time_s == 2 * ws.REALISTIC.actuation.minimum_on_time_s
  assert doubled.target_model.mass_error == 2 * ws.REALISTIC.target_model.mass_error
  assert doubled.estimation == ws.REALISTIC.estimation  # Not a level.
  half = ws.scaled(ws.REALISTIC, 0.5)
  assert half.sensing.delay_steps == 3  # 2.5 rounds half up.
  assert half.actuation.delay_steps == 1  # 0.5 rounds half up.
  zero = ws.scaled(ws.REALISTIC, 0.0)
  assert not zero.actuation.on_off and zero.actuation.minimum_on_time_s == 0.0
  assert zero.sensing == ws.Sensing() and zero.target_model == ws.TargetModel()


def test_load_parameters_resolve_preset_scale_then_dotted_overrides():
  task = parameters.build('tumbling_capture', {
      'uncertainty': 'realistic', 'uncertainty_scale': 2, 'sensing.delay_steps': 1,
      'fault.satellite': 2, 'fault.from_phase': 'capturing', 'estimation.estimator': 'none'}).task
  assert task.uncertainty.sensing.delay_steps == 1
  assert task.uncertainty.sensing.corner_position_noise_m == pytest.approx(0.04)
  assert task.uncertainty.fault == ws.Fault(satellite=2, from_phase='capturing')
  assert task.uncertainty.estimation.estimator == 'none'


@pytest.mark.parametrize('params, named', [
    ({'uncertainty': 'worst'}, 'uncertainty must be one of'),
    ({'uncertainty_scale': -1.0}, 'uncertainty_scale'),
    ({'sensing.delay_steps': -1}, 'sensing.delay_steps'),
    ({'sensing.corner_position_noise_m': -0.1}, 'sensing.corner_position_noise_m'),
    ({'sensing.loudness': 1.0}, "unknown parameter 'sensing.loudness'"),
    ({'estimation.estimator': 'oracle'}, 'estimation.estimator'),
    ({'actuation.on_off': True}, 'actuation.on_off needs actuation.minimum_on_time_s'),
    ({'fault.satellite': 4}, 'fault.satellite'),
    ({'fault.satellite': 1, 'fault.from_phase': 'closing'}, 'fault.from_phase'),
    ({'fault.satellite': 1, 'fault.mode': 'wobbly'}, 'fault.mode'),
    ({'fault.satellite': 1, 'fault.from_phase': 'capturing', 'fault.from_s': 3.0},
     'give one of them'),
    ({'target_model.mass_error': 1.0}, 'target_model.mass_error'),
])
def test_a_bad_value_is_refused_naming_its_parameter(params, named):
  with pytest.raises(ValueError, match=named.replace('(', r'\(').replace('.', r'\.')):
    parameters.build('static_capture', params)


def test_a_record_carries_every_uncertainty_field():
  settings = parameters.resolved_settings('static_capture', {'uncertainty': 'realistic'})
  stored = settings['task']['uncertainty']
  for group in ws.GROUPS:
    names = {f.name for f in dataclasses.fields(getattr(ws.Uncertainty, group))}
    assert set(stored[group]) == names
  assert stored['sensing']['corner_position_noise_m'] == 0.02
  assert stored['estimation']['estimator'] == 'kalman'


def test_a_registered_preset_is_a_choice_of_load():
  ws.register_preset('only_delay', ws.Uncertainty(sensing=ws.Sensing(delay_steps=2)))
  try:
    task = parameters.build('static_capture', {'uncertainty': 'only_delay'}).task
    assert task.uncertainty.sensing.delay_steps == 2
  finally:
    del ws.PRESETS['only_delay']
  with pytest.raises(ValueError, match='a preset must be an Uncertainty'):
    ws.register_preset('bad', {'sensing': 1})


def test_a_protocol_evaluates_an_uncertain_world_into_records_that_carry_it(tmp_path):
  from debris_suite.evaluation import protocol, results, sweep
  path = tmp_path / 'noisy.toml'
  path.write_text('name = "noisy"\ntask = "static_capture"\nseed = 0\n[fixed]\n'
                  'time_limit_s = 1.0\nnet = "shell"\nuncertainty = "realistic"\n'
                  '"fault.satellite" = 1\n[grid]\nstart = [17]\nuncertainty_scale = [0.5, 2.0]\n')
  sweep.evaluate(protocol.load(path), tmp_path / 'out', progress=False)
  records = results.read(tmp_path / 'out')
  assert len(records) == 2
  for record in records:
    stored = record['settings']['task']['uncertainty']
    assert stored['fault']['satellite'] == 1
    assert stored['sensing']['corner_position_noise_m'] == pytest.approx(
        0.02 * record['params']['uncertainty_scale'])
    assert record['params']['uncertainty'] == 'realistic'


def test_gymnasium_ids_take_the_uncertainty():
  import gymnasium
  import debris_suite  # noqa: F401  (registers the ids)
  env = gymnasium.make('debris_suite/StaticCapture-v0', uncertainty='realistic',
                       time_limit_s=1.0)
  assert env.unwrapped.dm_env.task.settings.uncertainty == ws.PRESETS['realistic']


def test_the_run_command_writes_a_record_that_carries_every_uncertainty_field(tmp_path, capsys):
  import json
  from debris_suite import cli
  from debris_suite.evaluation import reproduce
  from debris_suite.jsondata import jsonable
  path = tmp_path / 'episode.json'
  assert cli.main(['run', 'static_capture', '--uncertainty', 'realistic', '--guidance',
                   'improved', '--start', '17', '--time-limit', '0.5', '--record',
                   str(path)]) == 0
  record = json.loads(path.read_text())
  stored = record['settings']['task']['uncertainty']
  assert stored == jsonable(dataclasses.asdict(ws.PRESETS['realistic']))
  for group in ws.GROUPS:
    assert set(stored[group]) == {f.name for f in dataclasses.fields(getattr(ws.Uncertainty,
                                                                             group))}
  physics_step_s = record['settings']['scene']['physics']['timestep_s']
  assert record['params']['uncertainty'] == 'realistic'
  assert record['steps'] == round(0.5 / physics_step_s)  # Physics steps, as the store counts.
  assert reproduce.check_settings(record) == []  # It reruns from itself,
  assert reproduce.spec_of(record).id == record['id']
  again, = reproduce.rerun([record], nsim=1, nthread=1)  # on the batch runner, bit for bit.
  assert again.identical, again.difference()
  with pytest.raises(SystemExit) as refused:  # Never over an existing file without --force.
    cli.main(['run', 'static_capture', '--time-limit', '0.1', '--record', str(path)])
  assert refused.value.code == 2
  assert '--force' in capsys.readouterr().err
