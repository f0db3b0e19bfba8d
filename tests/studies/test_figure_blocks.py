"""Every table block in a study README is what `studies/figures.py` makes of its records."""

import pathlib

import pytest

import scripts

ROOT = pathlib.Path(__file__).parents[2]
figures = scripts.load(ROOT / 'studies' / 'figures.py', 'study_figures')


def test_every_table_block_is_its_records():
  blocks = 0
  for path in figures.readmes():
    text = path.read_text()
    blocks += len(figures.BLOCK.findall(text))
    assert figures.rewritten(text) == text, (
        f'{path.relative_to(ROOT)}: a table block differs from its records: run python '
        'studies/figures.py')
  assert blocks >= 3


def test_a_changed_figure_is_caught_and_a_bad_kind_named():
  path = ROOT / 'studies' / 'paper_fidelity' / 'README.md'
  text = path.read_text()
  tampered = text.replace('| PID | edges | 91.5 [86.8, 94.6]', '| PID | edges | 92.5 [86.8, 94.6]')
  assert tampered != text and figures.rewritten(tampered) == text
  with pytest.raises(ValueError, match="table kind 'nope'"):
    figures.rewritten('<!-- table: nope studies/x -->\n<!-- /table -->')
