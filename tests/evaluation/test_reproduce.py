"""Rerunning records: the unbiased sample, the settings check, and a rerun that differs."""

import copy
import pathlib

from debris_suite.suite import parameters
from debris_suite.evaluation import reproduce, results

ROOT = pathlib.Path(__file__).parents[2]
SCREEN = ROOT / 'studies/paper_fidelity/results/paper_screens/paper_v2_aw'


def test_the_sample_takes_the_first_captures_and_failures_in_file_order():
  records = results.read(SCREEN)
  chosen = reproduce.sample(records, captures=2, failures=1)
  captured = [r for r in records if r['metrics']['captured']]
  failed = [r for r in records if not r['metrics']['captured']]
  assert chosen == sorted(captured[:2] + failed[:1], key=records.index)
  agent = dict(records[0], params=dict(records[0]['params'], agent='m:f'))
  assert reproduce.sample([agent]) == []


def test_a_rerun_that_differs_says_how():
  record = results.read(SCREEN)[0]
  changed = copy.deepcopy(record)
  changed['metrics']['total_propellant_kg'] += 1e-12
  same = reproduce.Rerun(record, record['status'], record['steps'], record['metrics'])
  other = reproduce.Rerun(changed, record['status'], record['steps'] + 1, record['metrics'])
  assert same.identical and same.difference() == ''
  assert not other.identical
  assert other.difference().startswith(f'steps {record["steps"]} -> {record["steps"] + 1}')
  assert 'total_propellant_kg' in other.difference()


def test_the_spec_of_a_record_has_its_id():
  record = results.read(SCREEN)[0]
  assert reproduce.spec_of(record).id == record['id']


def test_an_edges_record_from_before_its_material_defaults_reruns_what_it_ran():
  """The `edges` net gained its own defaults (a 10 ms step, a stiff edge constraint); a
  record made before names none of them and reads back as the 20 ms, MuJoCo-default net it
  ran, while a record made since is read as it is."""
  old = next(r for r in results.read(ROOT / 'studies/paper_fidelity/results/static_sphere_paper')
             if r['params']['net'] == 'edges')
  assert 'net.edge_timeconst_s' not in old['params']
  params = reproduce.translated(old)['params']
  assert (params['physics_timestep_s'], params['net.edge_timeconst_s'],
          params['net.edge_impedance_min'], params['net.edge_impedance_max']) == (
              0.02, 0.02, 0.9, 0.95)
  assert reproduce.check_settings(old) == []
  assert reproduce.spec_of(old).settings()[0].physics.timestep_s == 0.02
  bare = dict(old, params={k: v for k, v in old['params'].items()
                           if k != 'physics_timestep_s'})
  assert reproduce.translated(bare)['params']['physics_timestep_s'] == 0.02  # Stored settings.
  new = results.read(ROOT / 'studies/net_stretch/results/edges_front_10ms')[0]
  # Made since the material defaults, before the uncertain world: it gains only that.
  assert reproduce.translated(new)['params'] == {**parameters.ADDED_LATER, **new['params']}
  today = dict(new, params=reproduce.translated(new)['params'])
  assert reproduce.translated(today)['params'] == today['params']


def test_the_sample_covers_each_uncertainty_source_run_beside_the_others():
  records = []
  for source in ('realistic', 'realistic_sensing'):
    for start in range(3):
      record = copy.deepcopy(results.read(SCREEN)[0])
      record['params'].update(uncertainty=source, start=start)
      records.append(record)
  chosen = reproduce.sample(records, captures=1, failures=1)
  assert [r['params']['uncertainty'] for r in chosen] == ['realistic', 'realistic_sensing']
