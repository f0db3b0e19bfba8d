"""The ten-metre study's figures, recomputed from its committed records and `distance.md`
(itself checked against `distance.py` by `test_generated_files.py`)."""

import pathlib

from debris_suite.evaluation import report, results, stats

import scripts

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'ten_metres'
README = ' '.join((STUDY / 'README.md').read_text().split())
distance = scripts.load(STUDY / 'distance.py', 'ten_metres_distance')


def _rows(folder) -> dict:
  return {(r['controller'], r['net']): r for r in report.summary(
      report.distinct(results.read(folder)))}


def _span(values, digits=1) -> str:
  return f'{min(values):.{digits}f}-{max(values):.{digits}f}'


def test_the_paper_finding_is_the_records():
  mean = sum(report.PAPER_CAPTURE_PERCENT.values()) / len(report.PAPER_CAPTURE_PERCENT)
  assert (f'its own 5 m mean is {mean:.1f} % and the drop is '
          f'{mean - distance.PAPER_10M_PERCENT:.1f} points') in README
  overall = [line for line in (STUDY / 'distance.md').read_text().split('## `improved`')[0]
             .splitlines() if line.startswith('The 6 cells run at 10 m:')][0]
  near, far = overall.split(': 5 m ')[1].split('. The paper')[0].split(', 10 m ')
  assert f'5 m {near} and 10 m {far} over the six cells' in README
  five, ten = (_rows(folder) for folder in distance.RUNS['paper'])
  cells = distance._by_cell  # pylint: disable=protected-access
  near_cells, far_cells = cells(distance.RUNS['paper'][0]), cells(distance.RUNS['paper'][1])
  p_values = {}
  for key in ten:
    starts = sorted(set(near_cells[key]) & set(far_cells[key]), key=repr)
    p_values[key] = stats.compare(
        [bool(near_cells[key][s]['metrics']['captured']) for s in starts],
        [bool(far_cells[key][s]['metrics']['captured']) for s in starts]).flips.p_value
  others = [p for key, p in p_values.items() if key != ('pid', 'shell')]
  assert p_values[('pid', 'shell')] < 0.05 and min(others) >= 0.05
  assert f'the other five show no difference (p >= {min(others):.2f})' in README
  smc = [key for key in ten if key[0] == 'smc']
  kg = [_span([run[k]['mean_propellant_kg'] for k in smc]) for run in (ten, five)]
  assert f'({kg[0]} against {kg[1]} kg)' in README
  assert f'takes longer ({_span([ten[k]["mean_time_to_capture_s"] for k in smc], 0)} s)' in README


def test_the_improved_figures_are_the_records():
  five, ten = (_rows(folder) for folder in distance.RUNS['improved'])
  short = [key for key, row in ten.items() if row['captured'] < row['episodes']]
  assert short == [('pid', 'elasticity')]
  assert (f'PID on the membrane {ten[short[0]]["captured"]}/200 '
          f'({stats.format_rate(ten[short[0]]["captured"], 200)})') in README
  assert (f'{_span([r["mean_propellant_kg"] for r in ten.values()], 2)} kg per capture') in README
  more = [ten[k]['mean_propellant_kg'] - five[k]['mean_propellant_kg'] for k in ten]
  assert f'spends {_span(more, 2)} kg more per capture than at 5 m' in README
  assert f'takes {_span([r["mean_time_to_capture_s"] for r in ten.values()], 0)} s' in README
  sample = _rows(STUDY / 'results/static_sphere_10m_improved_random_sample')
  assert all(r['captured'] == r['episodes'] == 40 for r in sample.values())
  assert (f'{_span([r["mean_propellant_kg"] for r in sample.values()], 2)} kg per capture '
          '(`summary.md`): the lattice result holds') in README


def test_the_first_ten_metre_cell_is_the_records():
  ten = _rows(STUDY / 'results/static_sphere_10m')[('smc', 'elasticity')]
  five = _rows(distance.RUNS['paper'][0])[('smc', 'elasticity')]
  assert f'Measured: {stats.format_rate(ten["captured"], ten["episodes"])}' in README
  assert f'gave {stats.format_rate(five["captured"], five["episodes"])}' in README
  assert (f'({ten["mean_time_to_capture_s"]:.0f} against {five["mean_time_to_capture_s"]:.0f} s)'
          f' and spend more ({ten["mean_propellant_kg"]:.2f} against '
          f'{five["mean_propellant_kg"]:.2f} kg)') in README
  assert (f'({ten["mean_effective_area_m2"]:.0f} against {five["mean_effective_area_m2"]:.0f} '
          'm^2)') in README
  failed = [r['metrics'] for r in results.read(STUDY / 'results/static_sphere_10m')
            if not r['metrics']['captured']]
  assert {m['phase'] for m in failed} == {'capturing'}
  assert f'All {len(failed)} failures end in the capture phase' in README
  steps = sum(r['steps'] for r in results.read(STUDY / 'results/static_sphere_10m'))
  assert f'Run: {steps / 1e6:.2f} M steps' in README
