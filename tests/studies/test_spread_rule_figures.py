"""The spread-rule README's figures: `spread_geometry.md` is what `spread_geometry.py` makes
(geometry only), the README's table rows are its rows, and each figure of the prose is its
12 m row's (issue 36)."""

import pathlib

import scripts

STUDY = pathlib.Path(__file__).parents[2] / 'studies' / 'spread_rule'
SIDES = [12, 12.5, 13, 14, 16, 18]


def _module():
  return scripts.load(STUDY / 'spread_geometry.py', 'spread_rule_geometry')


def _rows(text):
  rows = {}
  for line in text.splitlines():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if len(cells) == 9 and cells[0].replace('.', '').isdigit():
      rows[cells[0]] = line
  return rows


def test_the_committed_table_is_the_script_s():
  table = _module().table(SIDES)
  expected = '\n'.join(['# The 8 m rule against the net\'s side', '', table]) + '\n'
  assert (STUDY / 'spread_geometry.md').read_text() == expected


def test_the_readme_quotes_the_table():
  generated = _rows(_module().table(SIDES))
  text = (STUDY / 'README.md').read_text()
  quoted = _rows(text)
  assert set(quoted) == {'12', '14'} and all(generated[k] == v for k, v in quoted.items())
  cells = [c.strip() for c in generated['12'].strip('|').split('|')]
  best, turned, aligned, passing, off_45, off_aligned, neighbours, neighbours_pass = cells[1:]
  assert best == f'{turned} (45 deg)' and passing == '0%'
  prose = ' '.join(text.split())
  assert (f'the bound is {turned} m turned 45 deg, {float(aligned):g} m aligned, so it must land '
          f'{float(off_45):.1f}-{float(off_aligned):.1f} m off the bus\'s middle' in prose)
  assert (f'meets 8 m at {neighbours_pass.rstrip("%")} % of its turns ({neighbours} m turned '
          '45 deg), over every pair at none' in prose)
