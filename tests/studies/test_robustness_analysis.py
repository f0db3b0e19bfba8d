"""studies/robustness/analysis.py: its committed table is what the records give, and its
pairing reads each cell against the perfect world on the same starts."""

import collections
import json
import pathlib

import pytest
from scipy import stats as scipy_stats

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
          'metrics': {'captured': captured, 'total_propellant_kg': kg, 'retries': start // 20,
                      'phase': 'capturing' if captured else 'orienting'}, 'settings': {},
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
  monkeypatch.setattr(analysis, 'PERFECT', {'improved': (tmp_path / 'absent', perfect),
                                            'paper': (tmp_path / 'none',)})
  table = analysis.sources_table()
  assert f'- The perfect world under `improved`: `{perfect}`.' in table  # The first in.
  rows = [line for line in table if line.startswith('| improved')]
  assert len(rows) == 1
  cells = [cell.strip() for cell in rows[0].split('|')[1:-1]]
  assert cells[:4] == ['improved', 'pid', 'realistic', '2']
  assert cells[4].startswith('75.0 %')  # 6 of 8.
  assert cells[5] == '0.70 / 0.85'  # The captured ones' kg.
  assert cells[6] == '8/8, 0.40 kg; 0 / 2, p = 0.5; no difference shown'  # Its 8 starts.


README = ROOT / 'studies' / 'robustness' / 'README.md'


def _kg(cell) -> str:
  spent = [kg for captured, kg in cell.episodes.values() if captured]
  return f'{sum(spent) / len(spent):.2f}'


def test_the_readmes_figures_are_the_records():
  text = ' '.join(README.read_text().split())
  cells = analysis.source_cells()
  x1 = {key[1:3]: cell for key, cell in cells.items() if key[0] == 'improved' and key[3] == 1}
  assert x1, 'its records are committed'
  assert len(x1) == 8 and all(cell.captured == len(cell.episodes) == 40 for cell in x1.values())
  assert 'Every cell of `sources_improved_x1` captured 40 of 40 (100.0 % [91.2, 100.0])' in text
  together = [x1[(c, 'realistic')] for c in ('pid', 'smc')]
  assert (f'All sources together cost PID {_kg(together[0])} kg and SMC {_kg(together[1])} kg '
          'per capture') in text
  worst = [max(kg for got, kg in cell.episodes.values() if got) for cell in together]
  assert f'({worst[0]:.2f} and {worst[1]:.2f} kg)' in text
  perfect = analysis.perfect_world('improved')
  base = [[perfect[k][1] for k in sorted(x1[(c, 'realistic')].episodes)] for c in ('pid', 'smc')]
  assert (f'The perfect world spends {sum(base[0]) / 40:.2f} and {sum(base[1]) / 40:.2f} kg on '
          'these starts') in text
  alone = {source: [_kg(x1[(c, source)]) for c in ('pid', 'smc')] for source in
           ('realistic_actuation', 'realistic_sensing', 'realistic_target')}
  assert (f'the thrusters cost most (PID {alone["realistic_actuation"][0]} kg, SMC '
          f'{alone["realistic_actuation"][1]} kg), then sensing '
          f'({", ".join(alone["realistic_sensing"])} kg), then the target\'s model '
          f'({", ".join(alone["realistic_target"])} kg)') in text
  means = {source: [float(v) for v in values] for source, values in alone.items()}
  assert all(means['realistic_actuation'][i] >= max(means['realistic_sensing'][i],
                                                    means['realistic_target'][i])
             for i in (0, 1))


def test_the_fault_runs_are_compared_pair_by_pair(tmp_path, monkeypatch):
  for name, captured in (('paper', lambda s, k: k != 2), ('improved', lambda s, k: True),
                         ('improved_failed_corner', lambda s, k: s != 0)):
    run = tmp_path / 'results' / f'fault_stuck_off_{name}'
    run.mkdir(parents=True)
    records = [_record(c, s, captured(s, k), 1.0, **{'fault.satellite': k})
               for c in ('pid', 'smc') for s in (0, 20) for k in range(4)]
    (run / 'episodes.jsonl').write_text(''.join(json.dumps(r) + '\n' for r in records))
  monkeypatch.setattr(analysis, 'RESULTS', tmp_path / 'results')
  table = analysis.fault_table()
  assert '| `paper` | pid | 75.0 % [40.9, 92.9] | 1.00 / 1.00 |' in table
  assert ('- `improved` against `paper` on the same 16 episodes: no difference shown: 12/16 '
          'against 16/16; flips 4 to capture / 0 to failure, exact McNemar p = 0.12.') in table
  assert any(line.startswith('- `improved_failed_corner` against `improved` on the same 16')
             and '0 to capture / 8 to failure' in line for line in table)
  # paper fails with satellite 2 (4 episodes, start 0 and 20: retries 0 and 1).
  assert '| `paper` | 4/4 / 4/4 / 0/4 / 4/4 | 4 / 0 / 0 | 0-1 |' in table


def _rate(records, controller) -> str:
  """The rate with its 95 % interval, as the README quotes it."""
  mine = [r for key, r in records.items() if key[0] == controller]
  return analysis.stats.format_rate(sum(r['metrics']['captured'] for r in mine), len(mine))


def _fault_kg(records, controller) -> str:
  spent = [r['metrics']['total_propellant_kg'] for key, r in records.items()
           if key[0] == controller and r['metrics']['captured']]
  return f'{sum(spent) / len(spent):.2f}'


def test_the_readmes_fault_figures_are_the_records():
  text = ' '.join(README.read_text().split())
  runs = analysis.fault_runs()
  assert {'improved', 'improved_failed_corner'} <= set(runs), 'its records are committed'
  base, other = runs['improved'], runs['improved_failed_corner']
  assert f'`improved` captures PID {_rate(base, "pid")}, SMC {_rate(base, "smc")}, ' in text
  assert f'Its {sum(not r["metrics"]["captured"] for r in base.values())} failures' in text
  failed = [r['metrics'] for r in base.values() if not r['metrics']['captured']]
  ends = {phase: sum(m['phase'] == phase for m in failed) for phase in ('orienting',
                                                                         'capturing')}
  retries = sorted(m['retries'] for m in failed)
  assert (f'end orienting ({ends["orienting"]}) or capturing ({ends["capturing"]}) after '
          f'{retries[0]}-{retries[-1]} retries') in text
  assert ends['orienting'] + ends['capturing'] == len(failed)
  three = [r['metrics']['captured'] for key, r in base.items() if key[2] == 3]
  assert all(three) and f'({len(three)} of {len(three)})' in text
  assert (f'captures PID {_rate(other, "pid")}, SMC {_rate(other, "smc")}, on less propellant '
          f'({_fault_kg(other, "pid")} and {_fault_kg(other, "smc")} kg per capture against '
          f'{_fault_kg(base, "pid")} and {_fault_kg(base, "smc")})') in text
  shared = sorted(set(base) & set(other))
  paired = analysis.stats.compare([base[k]['metrics']['captured'] for k in shared],
                                  [other[k]['metrics']['captured'] for k in shared])
  assert (f'it turns {paired.flips.gained} failures into captures and {paired.flips.lost} '
          f'captures into failures: exact McNemar {analysis.stats.format_p(paired.flips.p_value)}'
          f', so no difference is shown on these {len(shared)} episodes') in text
  assert not paired.differ


def test_the_readmes_paper_fault_figures_are_the_records():
  text = ' '.join(README.read_text().split())
  runs = analysis.fault_runs()
  assert {'paper', 'improved'} <= set(runs), 'its records are committed'
  paper, improved = runs['paper'], runs['improved']
  failed = [r['metrics'] for r in paper.values() if not r['metrics']['captured']]
  capturing = sum(m['phase'] == 'capturing' for m in failed)
  assert (f'captures PID {_rate(paper, "pid")}, SMC {_rate(paper, "smc")}; {capturing} of its '
          f'{len(failed)} failures end capturing') in text
  shared = sorted(set(paper) & set(improved))
  paired = analysis.stats.compare([paper[k]['metrics']['captured'] for k in shared],
                                  [improved[k]['metrics']['captured'] for k in shared])
  assert paired.differ
  assert (f'differs from `paper` pair by pair: {paired.flips.gained} failures turned into '
          f'captures against {paired.flips.lost} captures lost, exact McNemar '
          f'{analysis.stats.format_p(paired.flips.p_value)}') in text


def _write(folder, records):
  folder.mkdir(parents=True)
  (folder / 'episodes.jsonl').write_text(''.join(json.dumps(r) + '\n' for r in records))


def test_the_judges_read_each_cell_against_the_rule(tmp_path, monkeypatch):
  monkeypatch.setattr(analysis, 'RESULTS', tmp_path / 'results')
  monkeypatch.setattr(analysis, 'HEADLINE_RESULTS', tmp_path / 'headline')
  judge = [_record('pid', s, True, 0.8, uncertainty='realistic') for s in range(100)]
  judge += [_record('smc', s, s != 7, 1.2 if s < 50 else 0.9, uncertainty='realistic')
            for s in range(100)]
  _write(tmp_path / 'results' / 'static_sphere_realistic_improved', judge)
  _write(tmp_path / 'headline' / 'static_sphere_improved',
         [_record(c, s, s != 3, 0.5) for c in ('pid', 'smc') for s in range(100)])
  rows = {line.split(' | ')[1]: line for line in analysis.judge_table() if line.startswith(
      "| `improved`, the paper's static")}
  assert ' | yes | 99/100; 1 / 0, p = 1; no difference shown |' in rows['pid']
  assert '99.0 % [94.6, 99.8] | 1.05 / 1.20 | no: propellant |' in rows['smc']
  spun = [dict(_record('pid', 0, True, 0.5), task='tumbling_capture', id=f'beta={beta}')
          for beta in (0.0, 45.0, 90.0, 135.0)]
  for record, beta in zip(spun, (0.0, 45.0, 90.0, 135.0)):
    record['params'].update(spin_deg_s=1.0, alpha_deg=0.0, beta_deg=beta)  # One episode.
  _write(tmp_path / 'results' / 'tumbling_grid_realistic_improved', spun)
  tumbling = [line for line in analysis.judge_table()
              if line.startswith('| `improved`, the tum')]
  assert tumbling == ['| `improved`, the tumbling grid up to 3 deg/s, each distinct episode once '
                      '| pid | shell | 1 | 100.0 % [20.7, 100.0] | 0.50 / 0.50 | yes | '
                      'not in yet |']


def test_the_readmes_paper_figures_are_the_records():
  text = ' '.join(README.read_text().split())
  cells = {key[1:3]: cell for key, cell in analysis.source_cells().items()
           if key[0] == 'paper' and key[3] == 1}
  assert len(cells) >= 8, 'its records are committed'
  perfect = analysis.perfect_world('paper')
  assert perfect, 'the paper column is read against the live paper run'

  def paired(controller, source):
    cell = cells[(controller, source)]
    keys = sorted(cell.episodes)
    return analysis.stats.compare([perfect[k][0] for k in keys],
                                  [cell.episodes[k][0] for k in keys]), keys

  pid, keys = paired('pid', 'realistic')
  smc, _ = paired('smc', 'realistic')
  pid_rate = analysis.stats.format_rate(cells[('pid', 'realistic')].captured, 40)
  smc_rate = analysis.stats.format_rate(cells[('smc', 'realistic')].captured, 40)
  assert (f'PID captures {pid_rate} against {pid.captured_a} of 40 in the perfect world, '
          f'{pid.flips.gained} / {pid.flips.lost} flips to capture / to failure (exact McNemar '
          f'p = {str(pid.flips).split("p = ")[1]}): the rate falls.') in text and pid.differ
  assert (f'SMC captures {smc_rate} against {smc.captured_a} of 40 '
          f'({smc.flips})') in text and not smc.differ
  spent = {c: [perfect[k][1] for k in sorted(cells[(c, 'realistic')].episodes) if perfect[k][0]]
           for c in ('pid', 'smc')}
  assert (f'Per capture PID spends {_kg(cells[("pid", "realistic")])} kg '
          f'({sum(spent["pid"]) / len(spent["pid"]):.2f} in the perfect world) and SMC '
          f'{_kg(cells[("smc", "realistic")])} kg ({sum(spent["smc"]) / len(spent["smc"]):.2f})'
          ) in text
  alone = {c: [paired(c, s)[0] for s in ('realistic_sensing', 'realistic_actuation',
                                         'realistic_target')] for c in ('pid', 'smc')}
  counts = {c: [f'{x.flips.gained} / {x.flips.lost}' for x in alone[c]] for c in alone}
  assert (f'PID sensing {counts["pid"][0]}, thrusters {counts["pid"][1]}, target '
          f'{counts["pid"][2]} flips; SMC {", ".join(counts["smc"])} (every p >= '
          f'{min(x.flips.p_value for c in alone for x in alone[c]):.2f})') in text
  assert not any(x.differ for c in alone for x in alone[c])


def test_the_tuning_sentences_are_the_screen():
  text = ' '.join(README.read_text().split())
  screen = json.loads(analysis.SCREEN.read_text())['runs']

  def run(controller, task, **overrides):
    found = [r for r in screen if (r['controller'], r['task']) == (controller, task) and
             r['overrides'] == overrides]
    assert len(found) == 1, (controller, task, overrides)
    episodes = found[0]['episodes']
    spent = [e['propellant_kg'] for e in episodes if e['captured']]
    return len(spent), len(episodes), sum(spent) / len(spent)

  low_k = run('smc', 'tumbling_capture', **{'smc.switching': 0.01})
  assert f'({low_k[0]} of {low_k[1]} at K = 0.01)' in text and low_k[0] < low_k[1]
  wide = run('smc', 'static_capture', **{'smc.boundary': 0.6})
  mid = run('smc', 'static_capture', **{'smc.boundary': 0.4})
  assert f'sigma 0.6 lost one static tuning start ({wide[0]} of {wide[1]})' in text
  assert wide[1] - wide[0] == 1 and mid[0] == mid[1]
  mid_tumbling = run('smc', 'tumbling_capture', **{'smc.boundary': 0.4})
  assert f'sigma 0.4 spent {mid_tumbling[2]:.2f} kg per tumbling capture' in text
  from debris_suite.suite import guidance  # pylint: disable=import-outside-toplevel
  robust = guidance.resolve('robust')
  assert (robust.gains_of('smc').boundary, robust.gains_of('pid').kp) == (0.6, 2.5e-3)
  improved = guidance.resolve('improved')
  pid = robust.gains_of('pid')
  assert pid.kp == improved.gains_of('pid').kp / 4 and pid.kd == 0.1
  assert abs(pid.kd - 2 * pid.kp ** 0.5) < 1e-12  # Critically damped: kd^2 = 4 kp.
  assert abs(robust.gains_of('smc').boundary - 3 * improved.gains_of('smc').boundary) < 1e-12
  assert '(Kp 2.5e-3, Kd 0.1) and SMC\'s boundary layer 3x wider (sigma 0.6 m/s)' in text


def _judge(name):
  """(README text, the judge folder's cells), or None while the folder is not in."""
  folder = analysis.RESULTS / name
  if not (folder / 'episodes.jsonl').exists():
    return None
  return ' '.join(README.read_text().split()), analysis.judge_cells(folder)


def _worst_kg(cells) -> dict:
  """Controller -> the costliest capture over its cells, kg."""
  return {c: max(max(kg for ok, kg in cell.episodes.values() if ok)
                 for key, cell in cells.items() if key[0] == c) for c in ('pid', 'smc')}


def test_the_readmes_judge_figures_are_the_records():
  judged = _judge('static_sphere_realistic_improved')
  assert judged is not None, 'its records are committed'
  text, cells = judged
  nets = analysis.MATERIALS
  assert all(cells[(c, n)].captured == len(cells[(c, n)].episodes) == 200
             for c in ('pid', 'smc') for n in nets)
  assert 'Every cell captured 200 of 200 (100.0 % [98.1, 100.0])' in text
  perfect = analysis._perfect_outcomes('static_sphere_improved')  # pylint: disable=protected-access
  assert f'The perfect world captures {sum(perfect.values())} of these 1200 episodes' in text
  kg = {c: [_kg(cells[(c, n)]) for n in nets] for c in ('pid', 'smc')}
  assert (f'Per capture PID spends {" / ".join(kg["pid"])} kg (edges / shell / membrane) and '
          f'SMC {" / ".join(kg["smc"])} kg') in text
  worst = _worst_kg(cells)
  assert f'up to {worst["pid"]:.2f} kg (PID) and {worst["smc"]:.2f} kg (SMC)' in text
  over = [n for n in nets if float(kg['pid'][nets.index(n)]) > analysis.MAX_KG_PER_CAPTURE]
  assert over == ['edges', 'elasticity'] and all(float(v) <= 1.0 for v in kg['smc'])
  assert "PID's edges and membrane cells exceed the rule's 1 kg" in text


def _per_cell(cells, minimum_percent: float) -> tuple:
  """'edges / shell / membrane' rates (%) and kg per capture per controller, and whether
  every cell meets the rule (at least `minimum_percent`, at most 1 kg)."""
  nets = analysis.MATERIALS
  rate = {c: ' / '.join(f'{100 * cells[(c, n)].captured / len(cells[(c, n)].episodes):.1f}'
                        for n in nets) for c in ('pid', 'smc')}
  kg = {c: ' / '.join(_kg(cells[(c, n)]) for n in nets) for c in ('pid', 'smc')}
  met = all(100 * cell.captured / len(cell.episodes) >= minimum_percent and
            float(_kg(cell)) <= analysis.MAX_KG_PER_CAPTURE for cell in cells.values())
  return rate, kg, met


def test_the_readmes_robust_judge_figures_are_the_records():
  judged = _judge('static_sphere_realistic_robust')
  assert judged is not None, 'its records are committed'
  text, cells = judged
  rate, kg, met = _per_cell(cells, 99.0)
  assert (f'`robust` captures PID {rate["pid"]} % and SMC {rate["smc"]} % (edges / shell / '
          f'membrane), at PID {kg["pid"]} kg and SMC {kg["smc"]} kg per capture') in text
  assert ('every cell meets the rule' if met else 'not every cell meets the rule') in text
  paired = {}
  base = analysis.judge_cells(analysis.RESULTS / 'static_sphere_realistic_improved')
  for key, cell in cells.items():
    shared = sorted(set(cell.episodes) & set(base[key].episodes))
    paired[key] = analysis.stats.compare([base[key].episodes[k][0] for k in shared],
                                         [cell.episodes[k][0] for k in shared])
  gained = sum(p.flips.gained for p in paired.values())
  lost = sum(p.flips.lost for p in paired.values())
  assert f'{gained} / {lost} flips to capture / to failure against `improved`' in text
  assert (f'Pair by pair it loses {lost} of `improved`\'s captures and gains '
          f'{"none" if gained == 0 else gained}') in text
  whole = analysis.stats.mcnemar_exact(gained, lost)
  assert f'(exact McNemar p = {whole:.2g} over the 1200)' in text and whole >= 0.05
  edges = cells[('smc', 'edges')]
  assert f"SMC's edges cell sits at the rule's edge ({edges.captured} of 200)" in text
  worst = _worst_kg(cells)
  assert f'{worst["pid"]:.2f} kg (PID) and {worst["smc"]:.2f} kg (SMC)' in text


def test_the_readmes_robust_holdout_figures_are_the_records():
  judged = _judge('static_sphere_realistic_robust_holdout')
  assert judged is not None, 'its records are committed'
  text, cells = judged
  nets = analysis.MATERIALS
  captured = sum(cell.captured for cell in cells.values())
  episodes = sum(len(cell.episodes) for cell in cells.values())
  kg = {c: ' / '.join(_kg(cells[(c, n)]) for n in nets) for c in ('pid', 'smc')}
  assert (f'`robust` captures {captured} of {episodes}, at PID {kg["pid"]} kg and SMC '
          f'{kg["smc"]} kg per capture') in text
  met = all(100 * cell.captured / len(cell.episodes) >= 99.0 and float(_kg(cell)) <= 1.0
            for cell in cells.values())
  assert met == ('every cell meets the rule. A cell of 40' in text)
  full = [cell for cell in cells.values() if cell.captured == len(cell.episodes) == 40]
  if full:
    rate = analysis.stats.format_rate(40, 40).split(' ', 2)[2]  # '[91.2, 100.0]'
    assert f'A cell of 40 captures has the interval {rate}' in text
  starts = {key[2] for cell in cells.values() for key in cell.episodes}
  assert starts == set(range(40, 80)), 'the holdout is random directions 40..79'


def test_the_readmes_improved_holdout_figures_are_the_records():
  judged = _judge('static_sphere_realistic_improved_holdout')
  robust = _judge('static_sphere_realistic_robust_holdout')
  assert judged is not None and robust is not None, 'its records are committed'
  text, cells = judged
  nets = analysis.MATERIALS
  captured = sum(cell.captured for cell in cells.values())
  kg = {c: ' / '.join(_kg(cells[(c, n)]) for n in nets) for c in ('pid', 'smc')}
  assert (f'clean) captures {captured}, at PID {kg["pid"]} kg and SMC {kg["smc"]} kg per '
          'capture') in text
  over = [n for n in nets if float(_kg(cells[('pid', n)])) > analysis.MAX_KG_PER_CAPTURE]
  assert ("PID's cells exceed the rule's 1 kg, here in all three nets" in text) == (
      over == list(nets))
  gained = lost = less = 0
  saved = []
  for key, cell in cells.items():
    for episode, (was, was_kg) in cell.episodes.items():
      now, now_kg = robust[1][key].episodes[episode]
      gained += now and not was
      lost += was and not now
      if was and now:
        less += now_kg < was_kg
        saved.append(was_kg - now_kg)
  p = analysis.stats.mcnemar_exact(gained, lost)
  assert (f'`robust` turns {gained} of its failures into a capture and loses '
          f'{"none" if lost == 0 else lost} (exact McNemar p = {p:.2g})') in text
  assert (f'of the {len(saved)} episodes both capture it spends less in {less}, by '
          f'{sum(saved) / len(saved):.2f} kg on average') in text
  sign = scipy_stats.binomtest(less, len(saved)).pvalue
  assert '(sign test p < 1e-6)' in text and sign < 1e-6


def test_the_readmes_continuous_thruster_figures_are_the_records():
  rows = {}
  for line in analysis.continuous_table():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if line.startswith('| ') and cells[0] in ('pid', 'smc'):
      rows[cells[0]] = cells
  assert rows, 'its records are committed'
  text = ' '.join(README.read_text().split())
  (_, pid_on, pid_cont, pid_flips, pid_less, pid_saved, pid_perfect, pid_removed) = rows['pid']
  (_, smc_on, smc_cont, smc_flips, smc_less, smc_saved, smc_perfect, smc_removed) = rows['smc']
  assert pid_flips == smc_flips == '0 / 0, p = 1' and 'still captured (no flip)' in text
  kg = lambda cell: cell.split(', ')[1]  # noqa: E731
  p_value = lambda saved: saved.split('[')[1].rstrip(']')  # noqa: E731
  assert (f'Per capture PID spends {kg(pid_cont)} kg against {kg(pid_on)} with on-off '
          f'thrusters, less in {pid_less} pairs (sign test p = {p_value(pid_saved)}); SMC '
          f'{kg(smc_cont)} kg against {kg(smc_on)}, less in {smc_less} (p = '
          f'{p_value(smc_saved)})') in text
  share = lambda removed: removed.split(' ')[0]  # noqa: E731
  assert (f'(({pid_perfect} and {smc_perfect} kg on these starts), the on-off bits are '
          f'{share(pid_removed)} % for PID and {share(smc_removed)} % for SMC').replace(
              '((', '(') in text


def _tumbling_rows(guidance) -> dict:
  """controller -> the tumbling table's cells under `guidance` (both controllers in)."""
  rows = {}
  for line in analysis.tumbling_table():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if line.startswith(f'| {guidance} |'):
      rows[cells[1]] = cells
  assert set(rows) == {'pid', 'smc'} and 'not in yet' not in rows['pid'][4]
  return rows


def test_the_readmes_realistic_tumbling_figures_are_the_records():
  rows = _tumbling_rows('improved')
  text = ' '.join(README.read_text().split())
  (_, _, pid_rate, pid_kg, pid_perfect), (_, _, smc_rate, smc_kg, smc_perfect) = (
      rows['pid'], rows['smc'])
  assert pid_rate == smc_rate == '100.0 % [84.5, 100.0]'
  assert 'PID and SMC each capture 21 of 21 (100.0 % [84.5, 100.0])' in text
  captured = lambda perfect: perfect.split('/')[0]  # noqa: E731
  flips = lambda perfect: perfect.split('; ')[1].split(',')[0]  # noqa: E731
  assert (f'the perfect world captures {captured(pid_perfect)} and {captured(smc_perfect)}, '
          f'and the flips, to capture / to failure, are {flips(pid_perfect)} and '
          f'{flips(smc_perfect)}') in text
  kg = lambda cell: cell.split(' / ')[0]  # noqa: E731
  perfect_kg = lambda perfect: perfect.split(', ')[1].split(';')[0]  # noqa: E731
  assert (f'Per capture PID spends {kg(pid_kg)} kg ({perfect_kg(pid_perfect)} in the perfect '
          f'world) and SMC {kg(smc_kg)} kg ({perfect_kg(smc_perfect)}): SMC is over') in text
  assert float(kg(smc_kg)) > analysis.MAX_KG_PER_CAPTURE >= float(kg(pid_kg))


def test_the_readmes_paper_tumbling_figures_are_the_records():
  rows = _tumbling_rows('paper')
  text = ' '.join(README.read_text().split())
  (pid, smc) = (rows['pid'], rows['smc'])
  captured = lambda perfect: perfect.split('/')[0]  # noqa: E731
  flips = lambda perfect: perfect.split('; ')[1].split(',')[0]  # noqa: E731
  assert (f'PID captures 20 of 21 ({pid[2]}) and SMC 21 of 21 ({smc[2]}); the perfect world '
          f'captures {captured(pid[4])} and {captured(smc[4])}, and the flips, to capture / to '
          f'failure, are {flips(pid[4])} and {flips(smc[4])} (no difference shown)') in text
  assert pid[2].startswith('95.2 %') and smc[2].startswith('100.0 %')  # 20 and 21 of 21.
  assert all('p = 1' in row[4] or 'p = 0.5' in row[4] for row in (pid, smc))
  kg = lambda cell: cell.split(' / ')  # noqa: E731
  perfect_kg = lambda perfect: perfect.split(', ')[1].split(';')[0]  # noqa: E731
  assert (f'Per capture PID spends {kg(pid[3])[0]} kg ({perfect_kg(pid[4])} in the perfect '
          f'world) and SMC {kg(smc[3])[0]} kg ({perfect_kg(smc[4])}); the costliest captures '
          f'spend {kg(pid[3])[1]} and {kg(smc[3])[1]} kg') in text


def test_the_readmes_anatomy_figures_are_the_records():
  rows = [line for line in analysis.anatomy_table()
          if line.startswith('| paper | pid | realistic | 1 |')]
  assert rows, 'its records are committed'
  cells = [c.strip() for c in rows[0].strip('|').split('|')]
  failures, ends, retries, touched, kg = cells[4:]
  text = ' '.join(README.read_text().split())
  assert (f'{failures} failures, ending orienting / approaching / capturing {ends}, after '
          f'{retries} retries') in text
  assert f'spending {kg} kg (min / median / max)' in text
  assert ('Every one touched the target' in text) == (touched == f'{failures} of {failures}')
  full_burn_kg = 4 * 20.0 * 600.0 / (250.0 * 9.80665)  # Four satellites at the limit, 600 s.
  assert f'near the {full_burn_kg:.1f} kg' in text and float(kg.split(' / ')[-1]) <= full_burn_kg


def test_the_readmes_robust_tumbling_figures_are_the_records():
  judged = _judge('tumbling_grid_realistic_robust')
  assert judged is not None, 'its records are committed'
  text, cells = judged
  captured = sum(cell.captured for cell in cells.values())
  episodes = sum(len(cell.episodes) for cell in cells.values())
  assert episodes == 1050, 'each distinct episode once'
  assert (f'`robust` captures {captured} of {episodes} distinct episodes '
          f'({analysis.stats.format_rate(captured, episodes)})') in text
  rate, kg, met = _per_cell(cells, 97.0)
  assert (f'PID {rate["pid"]} % and SMC {rate["smc"]} % (edges / shell / membrane), at PID '
          f'{kg["pid"]} kg and SMC {kg["smc"]} kg per capture') in text
  assert ('every tumbling cell meets the rule' if met else
          'not every tumbling cell meets the rule') in text
  lowest = min(analysis.stats.wilson_interval(cell.captured, len(cell.episodes))[0]
               for cell in cells.values())
  assert f"the lowest cells' intervals reach down to {100 * lowest:.1f} %" in text
  worst = _worst_kg(cells)
  assert (f'Its costliest captures spend {worst["pid"]:.2f} kg (PID) and {worst["smc"]:.2f} kg '
          '(SMC)') in text


def test_the_records_before_the_mended_actuation_rerun_bit_for_bit_on_it():
  text = ' '.join(README.read_text().split())
  mended = text.split('Until ')[1].split(' ')[0]
  assert mended == '54b415c' and 'the 2 and 4 times curves run at 54b415c' in text
  for name in ('sources_improved_x1', 'sources_improved_x0p5'):
    lines = (ROOT / 'studies/robustness/reproduce' / f'{name}.txt').read_text().splitlines()
    assert lines[0].startswith(f'studies/robustness/results/{name}: rerunning ')
    assert f'commit {mended}' in lines[0].split('rerun on')[1]
    reran = int(lines[0].split('rerunning ')[1].split(' of ')[0])
    identical = [line for line in lines if line.startswith('  identical ')]
    assert len(identical) == reran > 0
    assert lines[-1] == f'{reran} of {reran} episodes rerun bit for bit'
    assert all('uncertainty=realistic' in line for line in identical)


def test_the_readmes_scale_curve_figures_are_the_records():
  curves = {key[1:]: row for key, row in analysis.curves().items() if key[0] == 'improved'}
  assert len(curves) == 8 and all(set(row) == {0.0, 0.5, 1.0, 2.0, 4.0} for row in curves.values())
  text = ' '.join(README.read_text().split())
  scaled = [row[s] for row in curves.values() for s in (0.5, 1.0, 2.0, 4.0)]
  captured, episodes = sum(c for c, _, _ in scaled), sum(n for _, n, _ in scaled)
  assert f'Of the {episodes} episodes at 0.5, 1, 2 and 4 times, {captured} are captured' in text
  failed = [(key, s) for key, row in curves.items() for s in (0.5, 1.0, 2.0, 4.0)
            if row[s][0] < row[s][1]]
  assert failed == [(('smc', 'realistic_actuation'), 4.0)] and (
      'The one failure (SMC, thrusters alone, 4 times)' in text)
  cells = analysis.source_cells()
  perfect = analysis.perfect_world('improved')
  cell = cells[('improved', 'smc', 'realistic_actuation', 4.0)]
  paired = analysis.stats.compare([perfect[k][0] for k in sorted(cell.episodes)],
                                  [cell.episodes[k][0] for k in sorted(cell.episodes)])
  flips = paired.flips
  assert f'({flips.gained} / {flips.lost} flips, p = {flips.p_value:.2g})' in text
  kg = {c: ' / '.join(f'{curves[(c, "realistic")][s][2]:.2f}' for s in (0, 0.5, 1, 2, 4))
        for c in ('pid', 'smc')}
  assert (f'PID spends {kg["pid"]} kg per capture and SMC {kg["smc"]} kg (0: the perfect '
          'world)') in text
  assert all(curves[(c, 'realistic')][4.0][2] > analysis.MAX_KG_PER_CAPTURE
             for c in ('pid', 'smc'))
  span = {c: sorted(curves[(c, 'realistic_target')][s][2] for s in (0.5, 1.0, 2.0, 4.0))
          for c in ('pid', 'smc')}
  assert (f'(PID {span["pid"][0]:.2f}-{span["pid"][-1]:.2f} kg, SMC {span["smc"][0]:.2f}-'
          f'{span["smc"][-1]:.2f} kg)') in text
  sensing = {c: curves[(c, 'realistic_sensing')][4.0][2] for c in ('pid', 'smc')}
  assert (f'sensing alone rises to {sensing["pid"]:.2f} kg (PID) and {sensing["smc"]:.2f} kg '
          '(SMC) at 4 times') in text


def test_robust_in_the_perfect_world_is_paired_with_improved(tmp_path, monkeypatch):
  monkeypatch.setattr(analysis, 'RESULTS', tmp_path / 'results')
  monkeypatch.setattr(analysis, 'HEADLINE_RESULTS', tmp_path / 'headline')
  assert analysis.robust_perfect_table() == []  # Until both are in.

  def run(captured, kg, seconds):
    records = [_record('pid', s, captured(s), kg(s)) for s in range(10)]
    for record in records:
      record['metrics']['time_to_capture_s'] = seconds(record['params']['start'])
    return records

  _write(tmp_path / 'headline' / 'static_sphere_improved',
         run(lambda s: s != 0, lambda s: 0.8, lambda s: 60.0))
  _write(tmp_path / 'results' / analysis.ROBUST_PERFECT,  # Loses 2 and 3, gains 0.
         run(lambda s: s not in (2, 3), lambda s: 0.6 if s < 9 else 0.9, lambda s: 120.0))
  rows = [line for line in analysis.robust_perfect_table() if line.startswith('| PID')]
  assert rows == ['| PID | shell | 9/10, 0.80 | 8/10, 0.64 | 1 / 2, p = 1; no difference shown '
                  '| 1 / 6 of 7 [p = 0.12] | 60 -> 120 | 7 / 0 of 7 [p = 0.016] |']


@pytest.mark.parametrize('name', ['sources_improved_x2', 'sources_improved_x4'])
def test_every_source_of_a_scale_curve_reran_bit_for_bit(name):
  lines = (ROOT / 'studies/robustness/reproduce' / f'{name}.txt').read_text().splitlines()
  reran = int(lines[0].split('rerunning ')[1].split(' of ')[0])
  identical = [line for line in lines if line.startswith('  identical ')]
  assert len(identical) == reran and lines[-1] == f'{reran} of {reran} episodes rerun bit for bit'
  configurations = {(r['params']['controller'], r['params']['uncertainty'])
                    for r in analysis.results.read(analysis.RESULTS / name)}
  covered = {(controller, source) for controller, source in configurations
             if any(f'uncertainty={source},' in line and
                    ('controller=pid' in line) == (controller == 'pid') for line in identical)}
  assert covered == configurations == {(c, s) for c in ('pid', 'smc') for s in analysis.SOURCES}


def test_the_readmes_paper_scale_curve_figures_are_the_records():
  curves = {key[1:]: row for key, row in analysis.curves().items() if key[0] == 'paper'}
  assert len(curves) == 8 and all(set(row) == {0.0, 0.5, 1.0, 2.0, 4.0} for row in curves.values())
  text = ' '.join(README.read_text().split())
  scales = (0.0, 0.5, 1.0, 2.0, 4.0)
  captured = {c: ' / '.join(str(curves[(c, 'realistic')][s][0]) for s in scales)
              for c in ('pid', 'smc')}
  assert (f'PID captures {captured["pid"]} of 40 and SMC {captured["smc"]} (0: the perfect '
          'world)') in text
  fmt = analysis.stats.format_rate
  assert (f'30 of 40 is {fmt(30, 40)} and 39 of 40 is {fmt(39, 40)}; every cell\'s is in '
          '`results.md`, "Each source"') in text
  assert {30, 39} <= {row[s][0] for row in curves.values() for s in scales}
  cells = analysis.source_cells()
  perfect = analysis.perfect_world('paper')
  differ = {}
  for (guidance, controller, source, scale), cell in cells.items():
    if guidance == 'paper':
      keys = sorted(cell.episodes)
      paired = analysis.stats.compare([perfect[k][0] for k in keys],
                                      [cell.episodes[k][0] for k in keys])
      if paired.differ:
        differ[(controller, source, scale)] = paired.flips
  assert len([key for key in cells if key[0] == 'paper']) == 32
  assert set(differ) == {('pid', 'realistic_actuation', 2.0), ('pid', 'realistic_actuation', 4.0),
                         ('pid', 'realistic', 1.0)}
  assert 'Of the 32 `paper` cells, 3 differ from the perfect world' in text
  two, four = (differ[('pid', 'realistic_actuation', scale)] for scale in (2.0, 4.0))
  assert (f'({two.gained} / {two.lost} and {four.gained} / {four.lost} flips to capture / to '
          f'failure, p = {two.p_value:.2g} and {four.p_value:.2g})') in text
  kg = {c: ' / '.join(f'{curves[(c, "realistic")][s][2]:.2f}' for s in scales)
        for c in ('pid', 'smc')}
  assert f'PID spends {kg["pid"]} kg and SMC {kg["smc"]} kg' in text
  span = {source: sorted(curves[('smc', source)][s][2] for s in scales[1:])
          for source in ('realistic_sensing', 'realistic_target')}
  assert (f'sensing costs it {span["realistic_sensing"][0]:.2f}-'
          f'{span["realistic_sensing"][-1]:.2f} kg and the target\'s model '
          f'{span["realistic_target"][0]:.2f}-{span["realistic_target"][-1]:.2f} kg') in text
  anatomy = [[c.strip() for c in line.strip('|').split('|')] for line in analysis.anatomy_table()
             if line.startswith('| paper | pid |')]
  assert len(anatomy) == 3
  assert all(row[7] == f'{row[4]} of {row[4]}' for row in anatomy)  # Every failure touched.
  low = min(float(row[8].split(' / ')[0]) for row in anatomy)
  high = max(float(row[8].split(' / ')[-1]) for row in anatomy)
  assert f'each spent {low:.1f}-{high:.1f} kg' in text


def test_the_verdict_is_the_target_table():
  text = ' '.join(README.read_text().split())
  verdicts = collections.defaultdict(list)
  for line in analysis.judge_table():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if line.startswith('| `'):
      verdicts[cells[0]].append((cells[1], cells[2], cells[6]))
  robust = [v for judge, rows in verdicts.items() if judge.startswith('`robust`') for v in rows]
  assert len(robust) == 18 and all(verdict == 'yes' for _, _, verdict in robust)
  assert '**`robust` meets the target on every judge**' in text
  static, holdout = (verdicts[judge] for judge in (
      "`improved`, the paper's static experiment, 200 starts",
      '`improved`, unseen random start directions 40..79'))
  assert all(v == 'yes' or 'propellant' in v for _, _, v in static + holdout)
  assert not any('rate' in v for _, _, v in static)
  over = [[net for controller, net, v in rows if controller == 'pid' and 'propellant' in v]
          for rows in (static, holdout)]
  assert len(over[0]) == 2 and len(over[1]) == 3
  assert ('PID spends more than 1 kg per capture in 2 of its 3 cells, and in all 3 on the '
          'holdout') in text


def test_the_readmes_robust_perfect_world_figures_are_the_records():
  """The README's paragraph on `robust` in the perfect world, from `robust_perfect_table`
  on the committed records (1200 at c86ca32, clean, paired with the headline's live
  `improved` run)."""
  records = analysis.results.read(analysis.RESULTS / analysis.ROBUST_PERFECT)
  assert len(records) == 1200 and {(r['versions']['commit'][:7], r['versions']['dirty'])
                                   for r in records} == {('c86ca32', False)}
  rows = [line.split(' | ') for line in analysis.robust_perfect_table()
          if line.startswith(('| PID', '| SMC'))]
  assert len(rows) == 6
  text = ' '.join(README.read_text().split())
  captured = sum(int(row[3].split('/')[0]) for row in rows)
  assert f'`robust` captures {captured} of 1200, and no cell differs from `improved`' in text
  assert all(row[4].endswith('p = 1; no difference shown') for row in rows)
  moved = [row[4].split(',')[0] for row in rows if not row[4].startswith('0 / 0')]
  assert moved == ['0 / 1', '1 / 1'] and [row[1] for row in rows if not row[4].startswith(
      '0 / 0')] == ['shell', 'elasticity']
  kg = {side: {c: ' / '.join(row[side].split(', ')[1] for row in rows if row[0] == f'| {c}')
               for c in ('PID', 'SMC')} for side in (2, 3)}
  assert (f'{kg[3]["PID"]} kg per capture for PID against {kg[2]["PID"]}, and '
          f'{kg[3]["SMC"]} for SMC against {kg[2]["SMC"]} (edges / shell / membrane)') in text
  less = [(int(row[5].split(' / ')[1].split(' of ')[0]), int(row[5].split(' of ')[1].split()[0]),
           float(row[5].split('p = ')[1].rstrip(']'))) for row in rows]
  assert (f'spends less in at least {min(v[0] for v in less)} of each cell\'s '
          f'{min(v[1] for v in less)}-{max(v[1] for v in less)} episodes both capture (sign '
          f'test p <= {max(v[2] for v in less):.2g})') in text
  times = [[float(t) for t in row[6].split(' -> ')] for row in rows]
  longer = [(int(row[7].split(' / ')[0]), float(row[7].split('p = ')[1].rstrip('] |')))
            for row in rows]
  assert (f'{min(t[1] for t in times):.0f}-{max(t[1] for t in times):.0f} s mean time to '
          f'capture against {min(t[0] for t in times):.0f}-{max(t[0] for t in times):.0f} s, '
          f'longer in at least {min(v[0] for v in longer)} of each cell\'s pairs '
          f'(p <= {max(v[1] for v in longer):.2g})') in text
