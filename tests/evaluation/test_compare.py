"""`debris_suite.evaluation.compare` and `debris-suite compare`: paired cells, the verdict, no
'nan' for no capture, and the CLI on committed screening runs."""

import pathlib
import subprocess
import sys

import pytest

from debris_suite import cli
from debris_suite.evaluation import compare

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCREENS = ROOT / 'studies' / 'paper_fidelity' / 'results' / 'paper_screens'
LEGACY = ROOT / 'studies' / 'legacy_reading' / 'results' / 'static_sphere'


def _run(outcomes):
  return {('smc', 'shell', k, None, None, None, None, 5.0): {'metrics': {
      'captured': captured, 'total_propellant_kg': 2.0 if captured else 19.6,
      'time_to_capture_s': 200.0 if captured else None}} for k, captured in enumerate(outcomes)}


def test_a_run_without_captures_shows_dashes_and_differs():
  table = compare.table(_run([True] * 30), _run([False] * 30))
  row = table.splitlines()[-1]
  assert row.startswith('| smc | shell | 30 | 100.0 %')
  assert '| 0 / 30 | 2.00 / - | 200 / - |' in row and 'nan' not in row
  assert 'differ' in row


def test_the_same_outcomes_show_no_difference():
  row = compare.table(_run([True, False] * 10), _run([True, False] * 10)).splitlines()[-1]
  assert 'no difference shown' in row and '(0 outcomes flip' in row


def test_a_controller_with_several_nets_gets_a_pooled_row_and_flips_by_direction():
  def two_nets(first, second):
    runs = _run(first)
    runs.update({('smc', 'edges', *key[2:]): value for key, value in _run(second).items()})
    return runs
  base = two_nets([True, False, False], [True, True, False])
  other = two_nets([True, True, True], [False, True, False])
  rows = compare.table(base, other).splitlines()[2:]
  assert [row.split(' | ')[1] for row in rows] == ['edges', 'shell', 'all']
  assert '| 0 / 1 |' in rows[0] and '| 2 / 0 |' in rows[1]
  assert rows[2].startswith('| smc | all | 6 | 50.0 %') and '| 2 / 1 |' in rows[2]


def test_unchanged_counts_episodes_with_identical_metrics():
  base, other = _run([True, False, True]), _run([True, False, True])
  key = sorted(other)[0]
  other[key] = {'metrics': dict(other[key]['metrics'], time_to_capture_s=200.0 + 1e-12)}
  assert compare.unchanged(base, other) == ('Unchanged: 2 of 3 paired episodes have the '
                                            'same metrics in both runs, to the bit.')


def test_start_bands_split_at_30_degrees_from_the_horizontal():
  assert compare.band([0.0, 0.0, 7.6]) == 'above'
  assert compare.band([0.0, -5.0, -5.0]) == 'below'  # 45 deg under the horizontal.
  assert compare.band([6.0, 0.0, 2.0]) == 'sides'
  assert compare.BANDS == ('above', 'sides', 'below')


def test_cli_compares_a_screen_with_its_replicate():
  """`debris-suite compare` on two committed 40-episode screens: SMC with K 0.01 and its
  1 um replicate each capture 39 of 40 (README's SMC gains table: 0.67 and 0.78 kg, 130 and
  140 s), one outcome flipping each way."""
  done = subprocess.run(
      [sys.executable, '-m', 'debris_suite', 'compare', str(SCREENS / 'improved_smc_k01_r1'),
       '--base', str(SCREENS / 'improved_smc_k01'), '--unchanged'],
      capture_output=True, text=True, timeout=120, check=False)
  assert done.returncode == 0, done.stderr
  lines = done.stdout.splitlines()
  assert lines[0].startswith('| controller | net | episodes | base captured |')
  assert lines[2] == ('| smc | shell | 40 | 97.5 % [87.1, 99.6] | 97.5 % [87.1, 99.6] | 1 / 1 | '
                      '0.67 / 0.78 | 130 / 140 | no difference shown: 39/40 against 39/40 (2 '
                      'outcomes flip; intervals overlap) |')
  assert ('Unchanged: 0 of 40 paired episodes have the same metrics in both runs, to the bit.'
          in lines)


def test_cli_reproduces_a_committed_screen_row_with_the_replicate_band(tmp_path, capsys):
  out = tmp_path / 'table.md'
  assert cli.main(['compare', str(SCREENS / 'improved_smc_k01'), '--base', str(LEGACY),
                   '--replicate', str(SCREENS / 'legacy_r1'), '--out', str(out)]) == 0
  printed = capsys.readouterr().out
  assert out.read_text() == printed
  row = printed.splitlines()[2]
  assert 'replicate band 4 flips' in row
  assert row in (SCREENS / 'screens.md').read_text().splitlines()  # paper_screens.py's table.


def test_cli_names_a_missing_run_on_one_line(capsys):
  with pytest.raises(SystemExit) as exit:
    cli.main(['compare', 'no/such/run', '--base', str(SCREENS / 'improved_smc_k01')])
  assert exit.value.code == 2
  err = capsys.readouterr().err
  assert err.count('\n') == 1 and 'no/such/run' in err
