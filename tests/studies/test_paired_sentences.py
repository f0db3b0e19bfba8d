"""Paired figures the study READMEs quote (flips to capture / to failure and their exact
McNemar p), recomputed from the committed records by `compare`."""

import pathlib

from debris_suite.evaluation import compare

ROOT = pathlib.Path(__file__).parents[2]


def _flips(other, base) -> dict:
  base_run, other_run = compare.load(ROOT / base), compare.load(ROOT / other)
  cells = {}
  for key in set(base_run) & set(other_run):
    cells.setdefault(key[0], []).append(key)
  return {controller: str(compare.paired(keys, base_run, other_run).flips)
          for controller, keys in cells.items()}


def _readme(study: str) -> str:
  return ' '.join((ROOT / 'studies' / study / 'README.md').read_text().split())


def test_the_array_placement_moves_no_rate():
  base = 'studies/paper_fidelity/results/static_sphere_paper_spread_adjacent'
  runs = 'studies/solar_array_placement/results/'
  raised = _flips(runs + 'static_sphere_array_offset', base)
  lowered = _flips(runs + 'static_sphere_array_offset_down', base)
  replicate = _flips(runs + 'static_sphere_array_offset_r1', base)
  assert raised == {'pid': '3 / 6, p = 0.51', 'smc': '0 / 0, p = 1'}
  assert lowered == {'pid': '4 / 4, p = 1', 'smc': '0 / 2, p = 0.5'}
  assert replicate['pid'] == '11 / 11, p = 1'
  text = _readme('solar_array_placement')
  assert ('PID raised 3 / 6 flips to capture / to failure (exact McNemar p = 0.51; its '
          'replicate 11 / 11, p = 1), lowered 4 / 4 (p = 1); SMC raised 0 / 0, lowered 0 / 2 '
          '(p = 0.5)') in text


def test_the_stiff_edges_move_no_rate_on_the_sample():
  flips = _flips('studies/net_stretch/results/edges_stiff_5ms_hold4s',
                 'studies/paper_fidelity/results/static_sphere_paper')
  assert flips == {'pid': '3 / 0, p = 0.25', 'smc': '2 / 0, p = 0.5'}
  assert ('PID 3 / 0 flips to capture / to failure, exact McNemar p = 0.25; SMC 2 / 0, '
          'p = 0.5; both 5 / 0, p = 0.062') in _readme('net_stretch')


def test_ten_metres_finds_one_cell_that_differs():
  table = (ROOT / 'studies/ten_metres/distance.md').read_text()
  paper = table.split('## `improved`')[0]
  assert '| PID | shell | 86.0 % [80.5, 90.1] | 94.0 % [89.8, 96.5] | 5 / 21 |' in paper
  assert paper.count('| differ (exact McNemar p = 0.0025) |') == 1
  assert paper.count('no difference shown') == 5
  text = _readme('ten_metres')
  assert ('21 starts captured only at 10 m against 5 only at 5 m (exact McNemar p = 0.0025'
          in text)
  smc_5m_kg = sorted(float(line.split(' | ')[5].split(' / ')[0]) for line in paper.splitlines()
                     if line.startswith('| SMC |'))
  assert (round(smc_5m_kg[0], 1), round(smc_5m_kg[-1], 1)) == (2.2, 2.5)
  assert 'against 2.2-2.5 kg' in text


def test_ten_metres_live_runs_differ_in_no_cell_between_the_distances():
  """The live sections of `distance.md` (both distances at the headline's commit) are what
  the ten-metre README says of them."""
  table = (ROOT / 'studies/ten_metres/distance.md').read_text()
  live = table.split('## `paper, live`')[1].split('## `improved, live`')
  rows = [line for line in live[0].splitlines() if line.startswith(('| PID |', '| SMC |'))]
  assert len(rows) == 6 and all('no difference shown' in row for row in rows)
  assert min(float(row.split('p = ')[1].rstrip(') |')) for row in rows) == 0.13
  assert '| PID | shell | 90.0 % [85.1, 93.4] | 90.5 % [85.6, 93.8] | 12 / 13 |' in live[0]
  assert 'The 6 cells run at 10 m: 5 m 92.5 % [90.9, 93.9], 10 m 93.1 % [91.5, 94.4].' in (
      live[0])
  improved = [line for line in live[1].splitlines() if line.startswith(('| PID |', '| SMC |'))]
  assert len(improved) == 6 and all('(exact McNemar p = 1) |' in row for row in improved)
  smc_kg = [tuple(float(v) for v in row.split(' | ')[5].split(' / ')) for row in rows
            if row.startswith('| SMC |')]
  low, high = min(k[0] for k in smc_kg), max(k[0] for k in smc_kg)
  far_low, far_high = min(k[1] for k in smc_kg), max(k[1] for k in smc_kg)
  text = _readme('ten_metres')
  assert (f'at 10 m ({far_low:.2f}-{far_high:.2f} against {low:.2f}-{high:.2f} kg)' in text and
          'no cell differs between the distances (p >= 0.13)' in text and
          '5 / 21, is not repeated (12 / 13 on the live runs, p = 1)' in text)
