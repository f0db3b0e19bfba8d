"""`bench/compare_runs.py`'s table: paired cells, the verdict, and no 'nan' for no capture."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parents[2] / 'bench'))
import compare_runs  # noqa: E402  (bench script)


def _run(outcomes):
  return {('smc', 'shell', k, None, None, None, None, 5.0): {'metrics': {
      'captured': captured, 'total_propellant_kg': 2.0 if captured else 19.6,
      'time_to_capture_s': 200.0 if captured else None}} for k, captured in enumerate(outcomes)}


def test_a_run_without_captures_shows_dashes_and_differs():
  table = compare_runs.table(_run([True] * 30), _run([False] * 30))
  row = table.splitlines()[-1]
  assert row.startswith('| smc | shell | 30 | 100.0 %')
  assert '| 0 / 30 | 2.00 / - | 200 / - |' in row and 'nan' not in row
  assert 'differ' in row


def test_the_same_outcomes_show_no_difference():
  row = compare_runs.table(_run([True, False] * 10), _run([True, False] * 10)).splitlines()[-1]
  assert 'no difference shown' in row and '(0 outcomes flip' in row


def test_a_controller_with_several_nets_gets_a_pooled_row_and_flips_by_direction():
  def two_nets(first, second):
    runs = _run(first)
    runs.update({('smc', 'edges', *key[2:]): value for key, value in _run(second).items()})
    return runs
  base = two_nets([True, False, False], [True, True, False])
  other = two_nets([True, True, True], [False, True, False])
  rows = compare_runs.table(base, other).splitlines()[2:]
  assert [row.split(' | ')[1] for row in rows] == ['edges', 'shell', 'all']
  assert '| 0 / 1 |' in rows[0] and '| 2 / 0 |' in rows[1]
  assert rows[2].startswith('| smc | all | 6 | 50.0 %') and '| 2 / 1 |' in rows[2]


def test_unchanged_counts_episodes_with_identical_metrics():
  base, other = _run([True, False, True]), _run([True, False, True])
  key = sorted(other)[0]
  other[key] = {'metrics': dict(other[key]['metrics'], time_to_capture_s=200.0 + 1e-12)}
  assert compare_runs.unchanged(base, other) == ('Unchanged: 2 of 3 paired episodes have the '
                                                 'same metrics in both runs, to the bit.')
