"""The learning study's committed figures: the README's Gymnasium block is generated from
`studies/learning/results/evaluation.json` (never typed), and the table tells the policies
apart."""

import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
STUDY = ROOT / 'studies' / 'learning'
sys.path.insert(0, str(STUDY))
import report  # noqa: E402  (the study's, no training libraries)


def _result():
  return json.loads((STUDY / 'results' / 'evaluation.json').read_text())


def test_the_readme_block_is_the_committed_evaluation():
  readme = (ROOT / 'README.md').read_text()
  assert report.readme_block(_result()) in readme


def test_the_evaluation_table_is_the_committed_evaluation():
  text = (STUDY / 'results' / 'evaluation.md').read_text()
  assert '\n'.join(report.table(_result())) in text


def test_the_table_tells_the_built_in_controller_from_the_learned_policies():
  """Episodes are long enough for the built-in controller to capture (issue 36): its
  capture rate's interval lies above every other policy's; and the README says how the
  trained network's return stands against the untrained one's, as the records have it."""
  rows = {row['policy']: row for row in _result()['rows']}
  built_in = rows['built-in (state machine + PID, guidance on)']
  others = [row for name, row in rows.items() if not name.startswith('built-in')]
  assert {row['policy'] for row in others} >= {'random (uniform actions)', 'PPO, trained',
                                               'PPO, untrained (initial weights)'}
  assert all(built_in['capture_low'] > row['capture_high'] for row in others)
  trained, untrained = rows['PPO, trained'], rows['PPO, untrained (initial weights)']
  study = ' '.join((STUDY / 'README.md').read_text().split())
  if trained['return_high'] < untrained['return_low']:
    assert 'the trained network returns less than the untrained one' in study
  elif trained['return_low'] > untrained['return_high']:
    assert 'the trained network returns more than the untrained one' in study
  else:
    assert 'no difference in return shown' in study
  assert (f"{built_in['captures']} of {built_in['episodes']} held-out starts (95 % interval "
          f"{100 * built_in['capture_low']:.0f} to {100 * built_in['capture_high']:.0f} %)"
          in study)
  assert (f"{built_in['captures']} of {built_in['episodes']}" in study and
          all(row['captures'] == 0 for row in others) ==
          ('none of the others captures' in study))
