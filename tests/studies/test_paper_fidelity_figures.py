"""Figures the paper-fidelity README quotes, recomputed from the committed records (issue 36:
each was found to differ from its records and mended)."""

import collections
import pathlib

from debris_suite.evaluation import compare, results

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'paper_fidelity'
README = ' '.join((STUDY / 'README.md').read_text().split())


def test_the_smc_failures_retries():
  failed = [r for r in results.read(STUDY / 'results/static_sphere_paper')
            if r['params']['controller'] == 'smc' and not r['metrics']['captured']]
  retries = collections.Counter(r['metrics']['retries'] for r in failed)
  assert (len(failed), retries[0], retries[1], retries[2]) == (26, 21, 4, 1)
  assert {r['metrics']['phase'] for r in failed} == {'capturing'}
  assert 'All 26 SMC failures end in the capture phase, 21 with no retry, 4 after one and 1 ' \
         'after two (median 0)' in README


def test_the_legacy_retries_are_the_base_s():
  def mean(folder, keep):
    values = [r['metrics']['retries'] for r in results.read(folder) if keep(r['params'])]
    return round(sum(values) / len(values), 1)
  base = mean(ROOT / 'studies/legacy_reading/results/static_sphere',
              lambda p: p['controller'] == 'smc' and p.get('net', 'shell') == 'shell' and
              p['start'] % 5 == 0)
  replicate = mean(STUDY / 'results/paper_screens/legacy_r1', lambda p: p['controller'] == 'smc')
  assert (base, replicate) == (17.9, 20.1)
  assert f'SMC retries per episode {base} (the base; {replicate} in its 1 um replicate' in README


def test_the_neighbours_reading_is_judged_pair_by_pair():
  runs = [compare.load(STUDY / f'results/{name}') for name in (
      'static_sphere_paper', 'static_sphere_paper_spread_adjacent', 'static_sphere_paper_r1')]
  base, other, replicate = runs
  smc = [k for k in base if k[0] == 'smc']
  paired = compare.paired(smc, base, other, replicate)
  assert (paired.flips.gained, paired.flips.lost) == (21, 0) and paired.differ
  assert (paired.replicate.gained, paired.replicate.lost) == (15, 14)
  assert 'pooled (21 / 0, p = 9.5e-07), where the replicate flips 15 / 14' in README
  table = (STUDY / 'results/static_sphere_paper_spread_adjacent/against_paper.md').read_text()
  assert '| 21 / 0, p = 9.5e-07 | 15 / 14, p = 1 |' in table


NETS = ('edges', 'shell', 'elasticity')


def _rows(name: str) -> dict:
  from debris_suite.evaluation import report  # pylint: disable=import-outside-toplevel
  rows = report.summary(results.read(STUDY / 'results' / name))
  return {(r['controller'], r['net']): r for r in rows}


def _rates(rows: dict, controller: str, interval: bool = False, sep: str = ' / ') -> str:
  from debris_suite.evaluation import stats  # pylint: disable=import-outside-toplevel
  cells = [rows[(controller, net)] for net in NETS]
  if interval:
    return sep.join(stats.format_rate(c['captured'], c['episodes']) for c in cells)
  return sep.join(f'{c["capture_percent"]:.1f}' for c in cells)


def _captures(name: str, controller: str | None = None) -> list:
  return [r['metrics'] for r in results.read(STUDY / 'results' / name) if r['metrics']['captured']
          and controller in (None, r['params']['controller'])]


def _mean(values) -> float:
  values = list(values)
  return sum(values) / len(values)


def test_the_full_paper_tables_targets_and_findings():
  rows, replicate = _rows('static_sphere_paper'), _rows('static_sphere_paper_r1')
  gaps = {net: rows[('smc', net)]['capture_percent'] - rows[('smc', net)]['paper_capture_percent']
          for net in NETS}
  assert (f'SMC edges ({gaps["edges"]:.1f}) and elasticity ({gaps["elasticity"]:.1f}) are inside '
          f'the +-4.5-point band; SMC shell ({gaps["shell"]:.1f}) lies just outside it') in README
  low, high = rows[('smc', 'edges')]['capture_interval_percent']
  assert f'(edges [{low:.1f}, {high:.1f}] against 99.5 %)' in README
  assert f'again in the 1 um replicate ({_rates(replicate, "smc", interval=True)}, below)' in README
  kg = [rows[(c, n)]['mean_propellant_kg'] for c in ('pid', 'smc') for n in NETS]
  captured = _captures('static_sphere_paper')
  pid, smc = (_mean(m['total_propellant_kg'] for m in _captures('static_sphere_paper', c))
              for c in ('pid', 'smc'))
  assert (f'It is {min(kg):.1f}-{max(kg):.2f} kg per capture, '
          f'{_mean(m["total_propellant_kg"] for m in captured):.2f} kg over all {len(captured)} '
          f'captures (PID {pid:.2f}, SMC {smc:.2f})') in README
  times = {c: _mean(m['time_to_capture_s'] for m in _captures(name, c))
           for name in ('static_sphere_paper',) for c in ('pid', 'smc')}
  areas = {c: _mean(m['effective_area_m2'] for m in _captures('static_sphere_paper', c))
           for c in ('pid', 'smc')}
  assert (f'SMC is slower ({times["smc"]:.0f} against {times["pid"]:.0f} s) and meets Envisat '
          f'with a larger effective area ({areas["smc"]:.0f} against {areas["pid"]:.0f} m^2)'
          ) in README
  smc = [f'{rows[("smc", n)]["capture_percent"]:.1f}' for n in NETS]
  assert f'under SMC ({smc[0]}, {smc[1]} and {smc[2]} %' in README
  assert (f'(SMC {_rates(replicate, "smc", sep=", ")} %; PID {_rates(replicate, "pid", sep=", ")} '
          '%;') in README
  r_times = {c: _mean(m['time_to_capture_s'] for m in _captures('static_sphere_paper_r1', c))
             for c in ('pid', 'smc')}
  r_areas = {c: _mean(m['effective_area_m2'] for m in _captures('static_sphere_paper_r1', c))
             for c in ('pid', 'smc')}
  assert (f'slower, {r_times["smc"]:.0f} against {r_times["pid"]:.0f} s, with a larger area, '
          f'{r_areas["smc"]:.0f} against {r_areas["pid"]:.0f} m^2)') in README


def test_the_pid_propellant_follows_its_time():
  import numpy as np  # pylint: disable=import-outside-toplevel
  edges = [r['metrics'] for r in results.read(STUDY / 'results/static_sphere_paper')
           if r['metrics']['captured'] and r['params']['controller'] == 'pid'
           and r['params']['net'] == 'edges']
  kg = np.array([m['total_propellant_kg'] for m in edges])
  time_s = np.array([m['time_to_capture_s'] for m in edges])
  assert f'(correlation {np.corrcoef(kg, time_s)[0, 1]:.2f} on edges' in README
  long = time_s > 100
  assert (f'The {100 * long.mean():.0f} % of edges captures that take longer than 100 s spend '
          f'{100 * kg[long].sum() / kg.sum():.0f} % of the propellant') in README


def test_the_neighbours_reading_figures():
  adjacent, again = _rows('static_sphere_paper_spread_adjacent'), _rows(
      'static_sphere_paper_spread_adjacent_r1')
  assert (f'PID {_rates(adjacent, "pid", interval=True)}, SMC '
          f'{_rates(adjacent, "smc", interval=True)}') in README
  both = [sum(rows[('smc', n)]['captured'] for n in NETS) for rows in (adjacent, again)]
  assert both[0] == both[1]
  assert f'gives {_rates(again, "smc")} %, {both[0]} of 600 both times' in README
  runs = {name: compare.load(STUDY / f'results/{name}') for name in (
      'static_sphere_paper', 'static_sphere_paper_r1', 'static_sphere_paper_spread_adjacent',
      'static_sphere_paper_spread_adjacent_r1')}
  def flips(base, other, controller='smc'):
    keys = [k for k in runs[base] if k[0] == controller and k in runs[other]]
    return compare.paired(keys, runs[base], runs[other]).flips
  own = flips('static_sphere_paper_spread_adjacent', 'static_sphere_paper_spread_adjacent_r1')
  paper = flips('static_sphere_paper', 'static_sphere_paper_r1')
  assert (f'flips {own.gained + own.lost} outcomes where `paper`\'s replicate flips '
          f'{paper.gained + paper.lost}') in README
  every = [flips('static_sphere_paper', 'static_sphere_paper_spread_adjacent', c)
           for c in ('pid', 'smc')]
  assert sum(f.lost for f in every) == 0
  assert (f'All {sum(f.gained for f in every)} outcomes that flip against `paper` are failures '
          'turned into captures') in README
  per_net = []
  for net in NETS:
    keys = [k for k in runs['static_sphere_paper'] if k[:2] == ('smc', net)]
    per_net.append(compare.paired(keys, runs['static_sphere_paper'],
                                  runs['static_sphere_paper_spread_adjacent']).flips)
  assert ('differs in every net (' + ', '.join(f'{f.gained} / {f.lost}' for f in per_net) +
          ' flips to capture / to failure; exact McNemar p = ' +
          ', '.join(f'{f.p_value:.2g}' for f in per_net) + ')') in README
  off = {name: _rows(name) for name in ('static_sphere_random_sample',
                                        'static_sphere_random_sample_spread_adjacent')}
  smc = [sum(rows[('smc', n)]['captured'] for n in NETS) for rows in off.values()]
  pid = [sum(rows[('pid', n)]['captured'] for n in NETS) for rows in off.values()]
  assert pid[0] == pid[1]
  from debris_suite.evaluation import stats  # pylint: disable=import-outside-toplevel
  assert (f'SMC captures {smc[1]} of 120, {stats.format_rate(smc[1], 120)}, against {smc[0]} '
          f'under `paper`, PID {pid[1]} of 120 both ways') in README
  kg = _mean(m['total_propellant_kg'] for m in _captures('static_sphere_paper_spread_adjacent'))
  pid_kg, smc_kg = (_mean(m['total_propellant_kg'] for m in _captures(
      'static_sphere_paper_spread_adjacent', c)) for c in ('pid', 'smc'))
  again_kg = _mean(m['total_propellant_kg'] for m in _captures(
      'static_sphere_paper_spread_adjacent_r1'))
  assert (f'Propellant: {kg:.2f} kg per capture (PID {pid_kg:.2f}, SMC {smc_kg:.2f}; SMC\'s '
          f'replicate {again_kg:.2f})') in README


def test_the_replicate_and_random_sample_paragraphs():
  runs = {name: compare.load(STUDY / f'results/{name}') for name in (
      'static_sphere_paper', 'static_sphere_paper_r1')}
  flipped = {}
  for controller in ('pid', 'smc'):
    for net in NETS:
      keys = [k for k in runs['static_sphere_paper'] if k[:2] == (controller, net)]
      f = compare.paired(keys, runs['static_sphere_paper'], runs['static_sphere_paper_r1']).flips
      flipped.setdefault(controller, []).append(f.gained + f.lost)
  assert (f'flipped {min(flipped["pid"])}-{max(flipped["pid"])} of 200 PID outcomes per cell and '
          f'{min(flipped["smc"])}-{max(flipped["smc"])} of 200 SMC ones') in README
  rows, replicate = _rows('static_sphere_paper'), _rows('static_sphere_paper_r1')
  moved = {key: replicate[key]['capture_percent'] - rows[key]['capture_percent'] for key in rows}
  largest = max(moved, key=lambda k: abs(moved[k]))
  before, after = rows[largest]['capture_percent'], replicate[largest]['capture_percent']
  assert (f'moved no cell\'s rate by more than {abs(moved[largest]):.1f} points (PID shell '
          f'{before:.1f} -> {after:.1f} %)') in README and largest == ('pid', 'shell')
  assert f'every cell ({_rates(replicate, "pid", interval=True)})' in README
  assert f'SMC 3-4 points under it ({_rates(replicate, "smc", interval=True)}' in README
  kg = _mean(m['total_propellant_kg'] for m in _captures('static_sphere_paper_r1'))
  assert f'both draws), {kg:.2f} kg per capture' in README
  sample = _rows('static_sphere_random_sample')
  captured = sum(r['captured'] for r in sample.values())
  kg = _mean(m['total_propellant_kg'] for m in _captures('static_sphere_random_sample'))
  assert (f'{captured} were captured: PID {_rates(sample, "pid")} % and SMC '
          f'{_rates(sample, "smc")} % '
          f'(edges / shell / membrane), each interval overlapping the lattice cell\'s, with '
          f'{kg:.2f} kg per capture') in README


SCREENS = STUDY / 'results' / 'paper_screens'


def _screen(name: str, controller: str) -> tuple:
  """(captured, episodes, kg per capture, s per capture, retries per episode) of a screen's
  cell, or of the full run ('paper', 'legacy') on the screening sample: shell, every 5th."""
  from debris_suite.evaluation import compare  # pylint: disable=import-outside-toplevel
  folder = {'paper': STUDY / 'results/static_sphere_paper',
            'legacy': ROOT / 'studies/legacy_reading/results/static_sphere'}.get(
                name, SCREENS / name)
  records = [r for k, r in compare.load(folder).items() if k[0] == controller and
             k[1] == 'shell' and int(r['params']['start']) % 5 == 0]
  won = [r['metrics'] for r in records if r['metrics']['captured']]
  spent = _mean(m['total_propellant_kg'] for m in won) if won else None
  took = _mean(m['time_to_capture_s'] for m in won) if won else None
  return (len(won), len(records), spent, took,
          _mean(r['metrics']['retries'] for r in records))


def _rate(cell, interval=False) -> str:
  from debris_suite.evaluation import stats  # pylint: disable=import-outside-toplevel
  return (stats.format_rate(cell[0], cell[1]) if interval else
          f'{100 * cell[0] / cell[1]:.1f} %')


def test_the_readings_tables_screen_figures_are_the_records():
  legacy = {c: _screen('legacy', c) for c in ('pid', 'smc')}
  assert (f'base `legacy`: PID {_rate(legacy["pid"], True)}, {legacy["pid"][2]:.2f} kg per '
          f'capture; SMC {_rate(legacy["smc"], True)}, {legacy["smc"][2]:.2f} kg)') in README
  v1 = {c: _screen('paper_v1', c) for c in ('pid', 'smc')}
  assert (f'(`paper_v1`): PID {_rate(v1["pid"])}, {v1["pid"][2]:.2f} kg; SMC '
          f'{_rate(v1["smc"], True)}, {v1["smc"][2]:.2f} kg') in README
  assert f'releasing the hold (`paper_release`): SMC {_rate(_screen("paper_release", "smc"))}' \
      in README
  v2 = {c: _screen('paper_v2', c) for c in ('pid', 'smc')}
  assert (f'SMC {100 * v1["smc"][0] / 40:.1f} -> {_rate(v2["smc"], True)}, '
          f'{v2["smc"][2]:.2f} kg, {v2["smc"][3]:.0f} s (PID {_rate(v2["pid"])}, '
          f'{v2["pid"][2]:.2f} kg)') in README
  paper = {c: _screen('paper', c) for c in ('pid', 'smc')}
  assert (f'PID {_rate(paper["pid"])}, {v2["pid"][2]:.2f} -> {paper["pid"][2]:.2f} kg, '
          f'{v2["pid"][3]:.0f} -> {paper["pid"][3]:.0f} s to capture') in README
  assert v2['pid'][0] == paper['pid'][0]
  retries = _screen('legacy', 'smc')[4], _screen('paper_v2', 'smc')[4]
  assert f'-> {retries[1]:.1f} |' in README
  literal = {c: _screen('paper_v2_literal', c) for c in ('pid', 'smc')}
  assert (f'PID {_rate(literal["pid"], True)}, {literal["pid"][2]:.2f} kg, '
          f'{literal["pid"][3]:.0f} s; SMC {literal["smc"][0]} of 40') in README
  centroid = {c: _screen('paper_v2_centroid', c) for c in ('pid', 'smc')}
  assert (f'PID {_rate(centroid["pid"], True)}, {centroid["pid"][2]:.2f} kg, '
          f'{centroid["pid"][3]:.0f} s; SMC {_rate(centroid["smc"], True)}, '
          f'{centroid["smc"][2]:.2f} kg, {centroid["smc"][4]:.1f} retries per episode, against '
          f'{_rate(paper["pid"])} / {paper["pid"][2]:.2f} kg and {_rate(paper["smc"])} / '
          f'{paper["smc"][2]:.2f} kg closing on Envisat\'s centre') in README


def test_the_readings_against_the_full_paper_run_are_the_records():
  paper = {c: _screen('paper', c) for c in ('pid', 'smc')}
  printed = _screen('paper_smc_printed', 'smc_printed')
  assert (f'{printed[0]} of 40 [0.0, 8.8] captured against {paper["smc"][0]}') in README
  contact = {c: _screen('paper_contact_centroid', c) for c in ('pid', 'smc')}
  assert (f'PID {_rate(contact["pid"], True)} against {_rate(paper["pid"])}, '
          f'{contact["pid"][2]:.2f} against {paper["pid"][2]:.2f} kg, {contact["pid"][3]:.0f} '
          f'against {paper["pid"][3]:.0f} s; SMC {_rate(contact["smc"], True)} against '
          f'{_rate(paper["smc"])}, {contact["smc"][2]:.2f} against {paper["smc"][2]:.2f} kg, '
          f'{contact["smc"][3]:.0f} against {paper["smc"][3]:.0f} s') in README
  nodes = {c: _screen('paper_barycentre_net', c) for c in ('pid', 'smc')}
  assert (f'PID {_rate(nodes["pid"], True)} against {_rate(paper["pid"])}') in README
  assert (f'{nodes["pid"][2]:.2f} against {paper["pid"][2]:.2f} kg, {nodes["pid"][3]:.0f} against '
          f'{paper["pid"][3]:.0f} s') in README
  assert nodes['smc'][0] == paper['smc'][0]
  assert (f'SMC {nodes["smc"][0]}/40 both ways, {nodes["smc"][2]:.2f} against '
          f'{paper["smc"][2]:.2f} kg') in README
  side = {c: _screen('paper_side_14', c) for c in ('pid', 'smc')}
  assert (f'PID {_rate(side["pid"], True)} against {_rate(paper["pid"])}, SMC '
          f'{_rate(side["smc"], True)} against {_rate(paper["smc"])}') in README
  assert (f'for {side["pid"][2]:.1f} and {side["smc"][2]:.1f} kg per capture against '
          f'{paper["pid"][2]:.1f}') in README
  adjacent = {c: _screen('paper_spread_adjacent', c) for c in ('pid', 'smc')}
  assert adjacent['pid'][0] == paper['pid'][0]
  assert (f'PID {adjacent["pid"][0]}/40 both ways (no outcome flips), SMC {adjacent["smc"][0]} '
          f'against {paper["smc"][0]}/40, {adjacent["smc"][2]:.2f} against '
          f'{paper["smc"][2]:.2f} kg') in README


def test_the_14_m_nets_full_cell():
  def kg(name):
    return _mean(r['metrics']['total_propellant_kg'] for r in results.read(STUDY / 'results' / name)
                 if r['metrics']['captured'] and r['params']['controller'] == 'smc'
                 and r['params'].get('net', 'shell') == 'shell')
  side, base = kg('static_sphere_paper_side_14'), kg('static_sphere_paper')
  assert f'{side:.2f} against {base:.2f} kg, 230 against 201 s' in README
  folder = (STUDY / 'results/static_sphere_paper_side_14/README.md').read_text()
  assert f'| 14 m | 93.5 % [89.2, 96.2] | {side:.2f} / ' in folder


def test_the_run_times_are_the_records_finish_times():
  def minutes(name):
    times = sorted(r['finished_unix_s'] for r in results.read(STUDY / 'results' / name))
    pause = max(b - a for a, b in zip(times, times[1:]))
    return (times[-1] - times[0]) / 60, (times[-1] - times[-401]) / 60, pause / 60
  span, last_400, pause = minutes('static_sphere_paper')
  assert (f"The records' finish times lie {span:.0f} min apart from first to last, over "
          f'sittings on a shared machine with pauses of up to {pause:.0f} min') in README
  assert f'the records put those 400 at {last_400:.0f} min' in README
  assert (f"9.32 M steps, its records' finish times "
          f"{minutes('static_sphere_paper_spread_adjacent')[0]:.0f} min apart") in README
  assert (f"10.83 M steps, the records' finish times "
          f"{minutes('static_sphere_paper_r1')[0]:.0f} min apart") in README
