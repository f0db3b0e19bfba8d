"""The tumbling study's PID-against-SMC table is what the committed records give, paired on
the same episodes, and the figures its README and READINGS.md quote are in it."""

import pathlib
import re

import scripts

STUDY = pathlib.Path(__file__).parents[2] / 'studies' / 'tumbling'


def test_controllers_md_is_generated_from_the_committed_records():
  module = scripts.load(STUDY / 'controllers.py', 'tumbling_controllers')
  text = module.text()
  assert (STUDY / 'controllers.md').read_text() == text + '\n'
  rows = module.by_rate(module._outcomes(STUDY / 'results/tumbling_paper'))  # pylint: disable=protected-access
  assert [n for _, n, _, _, _ in rows] == [75] * 7  # 3 nets x 25 distinct episodes a rate.
  assert rows[0][2:4] == (75, 69)  # 0 deg/s: PID 75, SMC 69 of 75.


def test_the_readme_s_paired_figures_are_in_the_table():
  table = (STUDY / 'controllers.md').read_text()
  readme = ' '.join((STUDY / 'README.md').read_text().split())
  quoted = readme.split('against PID it depends on the rate')[1].split('- **The hard alpha')[0]
  flips = re.findall(r'`(\d+ / \d+, p = [0-9.e-]+)`', quoted)
  assert len(flips) == 3
  for cell in flips:
    assert f'| {cell} |' in table, cell
  assert '| 0 | 75 | 100.0 % [95.1, 100.0] | 92.0 % [83.6, 96.3] | 0 / 6, p = 0.031 |' in table
  readings = ' '.join((STUDY / 'READINGS.md').read_text().split())
  assert 'PID captures every episode in 32 (65 %), SMC in 37 (76 %), both in 24 (49 %)' in (
      readings)
  assert 'PID 32 (65 %), SMC 37 (76 %), both 24 (49 %)' in table


def _module():
  return scripts.load(STUDY / 'controllers.py', 'tumbling_controllers')


def test_the_findings_are_judged_from_the_records_by_their_rules():
  module = _module()
  outcomes = module._outcomes(STUDY / 'results/tumbling_paper')  # pylint: disable=protected-access
  rows = {finding.split(':')[0]: (measured, held)
          for finding, _, measured, held in module.findings(outcomes)}
  paired = module.by_rate(outcomes)
  pid_above = sum(p > s and c.differ for _, _, p, s, c in paired)
  smc_above = sum(s > p and c.differ for _, _, p, s, c in paired)
  assert (pid_above, smc_above) == (1, 2)  # 0 deg/s for PID; 1.5 and 2.5 deg/s for SMC.
  assert rows['F1'] == ('PID above at 1, SMC above at 2 of 7 rates', False)
  spinning_ninety = [ok for key, ok in outcomes['smc'].items() if key[2] == 90.0 and key[1]]
  assert len(spinning_ninety) == 3 * 6 * 4  # nets x spinning rates x betas.
  assert f'SMC {module.stats.format_rate(sum(spinning_ninety), 72)}' in rows['F4'][0]
  assert [held for _, held in rows.values()] == [False] * 4
  readings = ' '.join((STUDY / 'READINGS.md').read_text().split())
  assert ('On the committed baseline (`results/tumbling_paper`, an earlier commit) no '
          'finding is held') in readings


def test_a_reading_is_paired_with_paper_on_the_episodes_both_ran():
  """On R3's first screen (21 shell episodes per controller) the pairing gives the flips
  READINGS.md quotes from `screens.py`, a different path through the library."""
  module = _module()
  lines = module.paired_section('r3', STUDY / 'results/tumbling_paper',
                                STUDY / 'results/tumbling_screen_r3')
  text = '\n'.join(lines)
  assert '| pid | shell | 21 |' in text and '| 1 / 0, p = 1 |' in text
  assert '| smc | shell | 21 |' in text and '| 0 / 2, p = 0.5 |' in text
  per_rate = [line for line in lines if line.startswith(('| PID |', '| SMC |'))]
  assert sum(int(line.split(' | ')[2]) for line in per_rate) == 42
  readings = ' '.join((STUDY / 'READINGS.md').read_text().split())
  assert 'PID 20/21 to 21/21 (`1 / 0, p = 1`), SMC 20/21 to 18/21 (`0 / 2, p = 0.5`)' in readings


def test_the_full_grid_pair_waits_for_both_runs():
  module = _module()
  base, other = module.PAIRED['tumbling_paper_r3']
  text = (STUDY / 'controllers.md').read_text()
  landed = all((folder / 'episodes.jsonl').exists() for folder in (base, other))
  assert ('Not in yet' in text) != landed


def test_the_readings_67_percent_counts_are_the_screens_records():
  """READINGS.md's per-reading "67 %" counts are `perfect_cells` on each screen's own
  (spin, alpha) cells, and the base's on the same episodes."""
  module = _module()
  read = module._outcomes  # pylint: disable=protected-access
  base, both = read(STUDY / 'results/tumbling_paper'), {}
  for names in module.SCREENS.values():
    for name in names:
      screen = read(STUDY / f'results/tumbling_screen_{name}')
      same = {c: {k: base[c][k] for k in screen[c]} for c in screen}
      both[name] = (module.perfect_cells(screen), module.perfect_cells(same)['both'])
  assert {counts['cells'] for name, (counts, _) in both.items() if '_b' not in name} == {12}
  assert both['r3_b'][0]['cells'] == 9
  first = {name: both[name][0]['both'] for name in module.SCREENS['first sample']}
  readings = ' '.join((STUDY / 'READINGS.md').read_text().split())
  assert (f'Both controllers perfect, first sample: base {both["r1"][1]} of 12 '
          f'({100 * both["r1"][1] / 12:.0f} %), the 1 um replicate {first["replicate"]}, R1 '
          f'{first["r1"]}, R2 {first["r2"]}, R3 {first["r3"]}, R7 {first["r7"]}; second '
          f'sample: base {both["r3_b"][1]} of 9, replicate {both["replicate_b"][0]["both"]}, '
          f'R3 {both["r3_b"][0]["both"]}') in readings
  moved = {name for name, value in first.items() if value != both['r1'][1]}
  assert moved == {'r2', 'r3'} and 'Only R2 (10) and R3 (9 of 12, 75 %) move' in readings
  assert both['r3_b'][0]['both'] == both['r3_b'][1]


def test_r3_s_full_grid_outcome_is_its_records_and_its_rule():
  """READINGS.md's outcome of R3 on the full grid: the findings under both readings, the
  flips pair by pair, and the verdict the rule fixed before the run gives."""
  module = _module()
  base, other = module.PAIRED['tumbling_paper_r3']
  read = module._outcomes  # pylint: disable=protected-access
  was, now = module.findings(read(base)), module.findings(read(other))
  assert [row[3] for row in was] == [row[3] for row in now] == [False] * 4
  adopted = any(n[3] and not w[3] for w, n in zip(was, now)) and not any(
      w[3] and not n[3] for w, n in zip(was, now))
  assert not adopted
  assert was[0][2] == now[0][2] == 'PID above at 2, SMC above at 0 of 7 rates'
  text = ' '.join((STUDY / 'READINGS.md').read_text().split('## R3 on the full grid: outcome')[1]
                  .split())
  # The paired table (`compare.table`; controllers.md is checked against the records above).
  table = (STUDY / 'controllers.md').read_text().split('`tumbling_paper_r3` against `paper`')[1]
  cells = {tuple(line.split(' | ')[:2]): line.split(' | ')[5] for line in table.splitlines()
           if line.startswith(('| pid |', '| smc |'))}
  short = {c: ', '.join(cells[(f'| {c}', n)].split(',')[0] for n in ('edges', 'shell',
                                                                     'elasticity'))
           for c in ('pid', 'smc')}
  assert f'PID {short["pid"]} and SMC {short["smc"]} (edges / shell / membrane' in text
  smallest = min(float(v.split('p = ')[1]) for k, v in cells.items() if k[1] != 'all')
  assert f'smallest p {smallest:.2g})' in text
  assert (f'pooled PID {cells[("| pid", "all")].replace(", p", " (p")}), SMC '
          f'{cells[("| smc", "all")].replace(", p", " (p")})') in text
  per_rate = [line for line in table.splitlines() if line.startswith(('| PID |', '| SMC |'))]
  smallest = min(float(line.split('p = ')[1].rstrip(' |')) for line in per_rate)
  assert len(per_rate) == 14 and f'no controller differs (smallest p {smallest:.2g})' in text
  held = module.perfect_cells(read(other))
  assert f'both are perfect in {held["both"]} of the 49 (spin, alpha) cells' in text
  assert 'it is not adopted' in text
  readme = ' '.join((STUDY / 'README.md').read_text().split())
  pooled = {c: cells[(f'| {c}', 'all')] for c in ('pid', 'smc')}
  assert (f'pooled PID {pooled["pid"].replace(", p", " flips, p")}; SMC {pooled["smc"]}'
          in readme)
  paper_both = module.perfect_cells(read(base))['both']
  assert (f'perfect in {held["both"]} of the 49 (spin, alpha) cells under R3 and {paper_both} '
          'under `paper`') in readme and 'R3 is not adopted' in readme
  assert ("the paper's four tumbling findings hold with the net 5 m neither from Envisat's "
          'surface (ours) nor from its centre of mass') in (STUDY.parents[1] / 'README.md').read_text()
