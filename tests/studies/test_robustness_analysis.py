"""studies/robustness/analysis.py: its committed table is what the records give, and its
pairing reads each cell against the perfect world on the same starts."""

import json
import pathlib

import scripts

ROOT = pathlib.Path(__file__).parents[2]
analysis = scripts.load(ROOT / 'studies' / 'robustness' / 'analysis.py', 'robustness_analysis')


def test_the_committed_table_is_the_records():
  assert analysis.OUT.read_text().rstrip('\n') == analysis.text(), (
      'studies/robustness/results.md is stale: run python studies/robustness/analysis.py')


def _record(controller, start, captured, kg, **params):
  return {'id': f'{controller}/{start}/{params}', 'task': 'static_capture', 'seed': 0,
          'status': 'done', 'reason': '', 'protocol': '', 'steps': 1,
          'params': dict(controller=controller, net='shell', start=start, **params),
          'metrics': {'captured': captured, 'total_propellant_kg': kg}, 'settings': {},
          'versions': {}}


def test_a_cell_is_paired_with_the_perfect_world_on_its_own_starts(tmp_path, monkeypatch):
  run = tmp_path / 'results' / 'sources_improved_x2'
  run.mkdir(parents=True)
  noisy = [_record('pid', s, s % 4 != 0, 0.5 + s / 100, uncertainty='realistic',
                   uncertainty_scale=2.0) for s in range(0, 40, 5)]
  (run / 'episodes.jsonl').write_text(''.join(json.dumps(r) + '\n' for r in noisy))
  perfect = tmp_path / 'perfect'
  perfect.mkdir()
  clean = [_record('pid', s, True, 0.4) for s in range(0, 200, 5)]  # More starts than run.
  (perfect / 'episodes.jsonl').write_text(''.join(json.dumps(r) + '\n' for r in clean))
  monkeypatch.setattr(analysis, 'RESULTS', tmp_path / 'results')
  monkeypatch.setattr(analysis, 'PERFECT', {'improved': perfect, 'paper': tmp_path / 'none'})
  rows = [line for line in analysis.sources_table() if line.startswith('| improved')]
  assert len(rows) == 1
  cells = [cell.strip() for cell in rows[0].split('|')[1:-1]]
  assert cells[:4] == ['improved', 'pid', 'realistic', '2']
  assert cells[4].startswith('75.0 %')  # 6 of 8.
  assert cells[5] == '0.70 / 0.85'  # The captured ones' kg.
  assert cells[6] == '8/8; 0 / 2, p = 0.5; no difference shown'  # Its 8 starts only.
