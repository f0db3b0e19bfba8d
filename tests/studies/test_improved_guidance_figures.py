"""The improved-guidance README's figures, recomputed from the committed records (issue 36):
the screens (`studies/paper_fidelity/results/paper_screens/`, against the legacy full run's
same 40 starts), the full table and its pooled figures, and the random start set. Two
"differ" sentences were judged by overlapping intervals and are now the paired test's."""

import pathlib
import statistics

from debris_suite.evaluation import compare, report, results, stats

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'improved_guidance'
SCREENS = ROOT / 'studies' / 'paper_fidelity' / 'results' / 'paper_screens'
LEGACY = ROOT / 'studies' / 'legacy_reading' / 'results' / 'static_sphere'
README = ' '.join((STUDY / 'README.md').read_text().split())


def _sentence(start: str) -> str:
  """The README's text from `start` (unique) to the next full stop and space."""
  assert README.count(start) == 1, start
  tail = README[README.index(start):]
  return tail[:tail.find('. ') + 1 if '. ' in tail else len(tail)]


def _captures(records):
  return [r for r in records if r['metrics']['captured']]


def _mean(values, digits):
  return round(statistics.mean(values), digits)


def _cell(records) -> str:
  """'rate [interval], kg, s' as the screening table gives a screen's controller."""
  captured = _captures(records)
  kg = _mean([r['metrics']['total_propellant_kg'] for r in captured], 2)
  time = _mean([r['metrics']['time_to_capture_s'] for r in captured], 0)
  return f'{stats.format_rate(len(captured), len(records))}, {kg:.2f} kg, {time:.0f} s'


def _screen(name, controller):
  return [r for r in compare.load(SCREENS / name).values()
          if r['params']['controller'] == controller]


def _legacy(controller):
  """The legacy full run's episodes of the screens' starts (every 5th, shell net)."""
  keys = {k for k in compare.load(SCREENS / 'improved')}
  return [r for k, r in compare.load(LEGACY).items() if k in keys and k[0] == controller]


def test_the_screening_table():
  rows = {
      '`legacy` (base)': (_legacy('pid'), _legacy('smc')),
      '`improved` without the abandon rule, sigma 0.01': (_screen('improved', 'pid'),
                                                         _screen('improved', 'smc')),
      '`improved` with sigma 0.01': (_screen('improved_v2', 'pid'),
                                     _screen('improved_v2', 'smc')),
  }
  for label, (pid, smc) in rows.items():
    assert len(pid) == len(smc) == 40
    assert f'| {label} | {_cell(pid)} | {_cell(smc)} |' in README, label
  pid, smc = _screen('improved_v2', 'pid'), _screen('improved_v3_smc', 'smc')
  assert f'its row above stands) | **{_cell(pid)}** | **{_cell(smc)}** |' in README
  both = [r['metrics']['total_propellant_kg'] for r in _captures(pid + smc)]
  assert len(both) == 80
  assert (f"the mean over both controllers' captures is {_mean(both, 2):.2f} kg"
          in README)
  smc_v3 = _captures(smc)
  assert (f'took it to {len(smc_v3)} of {len(smc)} at '
          f'{_mean([r["metrics"]["total_propellant_kg"] for r in smc_v3], 2):.2f} kg' in README)


def test_the_screens_steps():
  def steps(*runs):
    return f'{sum(r["steps"] for run in runs for r in run) / 1e6:.2f} M'
  legacy = steps(_legacy('pid'), _legacy('smc'))
  paper = steps(_screen('paper_v2', 'pid'), _screen('paper_v2', 'smc'))
  improved = steps(_screen('improved_v2', 'pid'), _screen('improved_v3_smc', 'smc'))
  assert (legacy, paper, improved) == ('1.17 M', '0.91 M', '0.30 M')
  assert (f'`legacy` {legacy}, `paper` (v2) {paper}, `improved` {improved}' in README)


def test_the_costliest_smc_episodes_at_sigma_0_01_retry():
  smc = sorted(_screen('improved_v2', 'smc'), key=lambda r: -r['metrics']['total_propellant_kg'])
  costliest = [r for r in smc if r['metrics']['total_propellant_kg'] > 3.0]
  retries = [r['metrics']['retries'] for r in costliest]
  kg = [r['metrics']['total_propellant_kg'] for r in costliest]
  assert len(costliest) == 5 and (min(retries), max(retries)) == (1, 3)
  assert f'retry {min(retries)}-{max(retries)} times, {min(kg):.1f}-{max(kg):.1f} kg' in README


def test_pid_improved_differs_from_legacy_pair_by_pair():
  base, replicate = compare.load(LEGACY), compare.load(SCREENS / 'legacy_r1')
  other = compare.load(SCREENS / 'improved_v2')
  pid = [k for k in other if k[0] == 'pid']
  paired = compare.paired(pid, base, other, replicate)
  assert (paired.captured_a, paired.captured_b, paired.episodes) == (29, 40, 40)
  assert paired.differ
  assert (f'({paired.captured_b}/{paired.episodes} against {paired.captured_a}/'
          f'{paired.episodes}: {paired.flips.gained} / {paired.flips.lost} flips to capture / '
          f'to failure, exact McNemar {stats.format_p(paired.flips.p_value)}, where the 1 um '
          f'replicate flips {paired.replicate}' in README)
  lowered = set()
  for name in ('paper_v1', 'paper_release', 'paper_v2', 'paper_v2_aw', 'paper_v2_literal',
               'paper_v2_centroid'):
    screen = compare.load(SCREENS / name)
    for controller in ('pid', 'smc'):
      keys = [k for k in screen if k[0] == controller]
      if keys:
        result = compare.paired(keys, base, screen)
        if result.differ:
          assert result.flips.lost > result.flips.gained, (name, controller)
          lowered.add((name, controller))
  assert lowered == {('paper_v1', 'smc'), ('paper_v2_literal', 'pid'),
                     ('paper_v2_literal', 'smc')}
  assert "and `paper_v1`'s SMC and `paper_v2_literal` lowered one" in README


def test_the_smc_gains_table():
  rows = {'K 0.03 m/s^2, sigma 0.05 m/s (the first `improved`)': 'improved_v3_smc',
          'K 0.01': 'improved_smc_k01', 'K 0.01, every start moved by 1 um': 'improved_smc_k01_r1',
          'K 0.015': 'improved_smc_k015', 'K 0.02': 'improved_smc_k02',
          'K 0.02, sigma 0.1': 'improved_smc_k02_b01', '**K 0.03, sigma 0.2**': 'improved_smc_b02'}
  quoted = {}
  for line in (STUDY / 'README.md').read_text().splitlines():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if len(cells) == 4 and cells[0] in rows:
      quoted[cells[0]] = [c.strip('*') for c in cells[1:]]
  assert set(quoted) == set(rows)
  for label, name in rows.items():
    records = _screen(name, 'smc')
    captured = _captures(records)
    kg = [r['metrics']['total_propellant_kg'] for r in captured]
    captured_cell, kg_cell, time_cell = quoted[label]
    assert captured_cell == f'{len(captured)}/{len(records)}', label
    assert kg_cell.split(' / ')[0].split()[0] == f'{statistics.mean(kg):.2f}', label
    if ' / ' in kg_cell:
      worst = kg_cell.split(' / ')[1].split()[0]
      if '(the failure)' in kg_cell:  # The one failure's propellant, above every capture's.
        failed = [r for r in records if not r['metrics']['captured']]
        assert len(failed) == 1 and worst == f'{failed[0]["metrics"]["total_propellant_kg"]:.2f}'
      else:
        assert worst == f'{max(kg):.2f}', label
    time = statistics.mean(r['metrics']['time_to_capture_s'] for r in captured)
    assert time_cell == f'{time:.0f}', label


def test_the_first_full_table_smc():
  rows = [row for row in report.summary(results.read(STUDY / 'results/static_sphere_improved_v1'))
          if row['controller'] == 'smc']
  assert {row['capture_percent'] for row in rows} == {99.5}
  kg = sorted(row['mean_propellant_kg'] for row in rows)
  assert f'captured 99.5 % with SMC in every material but spent {kg[0]:.2f}-{kg[-1]:.2f} kg' \
      in README


def test_the_first_full_tables_smc_retries_cost():
  captured = _captures([r for r in results.read(STUDY / 'results/static_sphere_improved_v1')
                        if r['params']['controller'] == 'smc'])
  retries = [r['metrics']['retries'] for r in captured]
  kg = [r['metrics']['total_propellant_kg'] for r in captured]
  by = {n: statistics.mean(k for r, k in zip(retries, kg) if r == n) for n in (0, 1)}
  slope = statistics.linear_regression(retries, kg).slope
  assert (f'a capture after one retry spends {by[1]:.2f} kg on average against {by[0]:.2f} kg '
          f'with none, and a straight line through all {len(captured)} SMC captures gives '
          f'{slope:.2f} kg per retry') in README


def test_the_full_table_is_the_records():
  records = results.read(STUDY / 'results/static_sphere_improved')
  text = (STUDY / 'README.md').read_text()
  for row in report.summary(records):
    low, high = row['capture_interval_percent']
    line = (f'| {row["controller"].upper()} | {row["net"]} | {row["capture_percent"]:.1f} '
            f'[{low:.1f}, {high:.1f}] | {row["paper_capture_percent"]:.1f} | '
            f'{row["mean_time_to_capture_s"]:.1f} | {row["mean_propellant_kg"]:.2f} / '
            f'{row["max_propellant_kg"]:.2f} | {row["mean_effective_area_m2"]:.1f} |')
    assert line in text, line
  captured = _captures(records)
  cells = report.summary(records)
  assert min(row['capture_percent'] for row in cells) >= 99.0
  worst = max(row['mean_propellant_kg'] for row in cells)
  kg = _mean([r['metrics']['total_propellant_kg'] for r in captured], 2)
  legacy = _mean([r['metrics']['total_propellant_kg'] for r in _captures(results.read(LEGACY))], 2)
  assert (f'({len(records) - len(captured)} failures in {len(records)}) with at most '
          f'{worst:.2f} kg per capture ({kg:.2f} kg over all {len(captured)} captures, against '
          f'{legacy:.2f} kg under `legacy`)' in README)
  steps = sum(r['steps'] for r in records) / 1e6
  legacy_steps = sum(r['steps'] for r in results.read(LEGACY)) / 1e6
  first = sum(r['steps'] for r in results.read(STUDY / 'results/static_sphere_improved_v1')) / 1e6
  assert (f'Run time: {steps:.2f} M control steps, against {legacy_steps:.1f} M for the legacy '
          f'table; the first `improved` table (same PID, {first:.2f} M steps)' in README)
  def by(controller, metric, digits=0):
    return _mean([r['metrics'][metric] for r in captured
                  if r['params']['controller'] == controller], digits)
  assert (f'SMC takes longer than PID ({by("smc", "time_to_capture_s"):.0f} against '
          f'{by("pid", "time_to_capture_s"):.0f} s)' in README)
  assert (f'its effective area is not larger ({by("smc", "effective_area_m2"):.0f} against '
          f'{by("pid", "effective_area_m2"):.0f} m^2)' in README)


def test_another_start_set():
  legacy = {c: _screen('random_legacy', c) for c in ('pid', 'smc')}
  improved = {c: _screen('random_improved', c) for c in ('pid', 'smc')}
  wide = _screen('random_improved_smc_b02', 'smc')
  def kg(records):
    return f'{_mean([r["metrics"]["total_propellant_kg"] for r in _captures(records)], 2):.2f}'
  retries = _mean([r['metrics']['retries'] for r in legacy['smc']], 1)
  assert (f'`legacy` PID {_cell(legacy["pid"]).rsplit(",", 1)[0]}; SMC '
          f'{_cell(legacy["smc"]).rsplit(",", 1)[0]}, {retries} retries per episode. '
          f'`improved` PID {_cell(improved["pid"])}; SMC (sigma 0.05) {_cell(improved["smc"])}; '
          f'SMC (sigma 0.2, `random_improved_smc_b02`) {_cell(wide)}.' in README)
  assert kg(legacy['pid']) == '2.67'
  flips = {}
  for name, runs in (('sigma 0.05', improved), ('sigma 0.2', {'smc': wide})):
    for controller, records in runs.items():
      base = compare.load(SCREENS / 'random_legacy')
      other = compare.load(SCREENS / ('random_improved' if name == 'sigma 0.05' else
                                      'random_improved_smc_b02'))
      keys = [k for k in other if k[0] == controller]
      result = compare.paired(keys, base, other)
      assert result.differ
      flips[controller, name] = str(result.flips)
  assert flips == {('pid', 'sigma 0.05'): '10 / 0, p = 0.002',
                   ('smc', 'sigma 0.05'): '8 / 0, p = 0.0078',
                   ('smc', 'sigma 0.2'): '8 / 0, p = 0.0078'}
  assert ('Both differ pair by pair here too (PID 10 / 0 flips to capture / to failure, exact '
          'McNemar p = 0.002; SMC 8 / 0, p = 0.0078, with sigma 0.05 and with sigma 0.2 alike)'
          in README)


def test_the_random_sample_on_three_materials():
  records = results.read(STUDY / 'results/static_sphere_improved_random_sample')
  captured = _captures(records)
  cells = report.summary(records)
  assert {stats.format_rate(row['captured'], row['episodes']) for row in cells} == {
      '100.0 % [91.2, 100.0]'}
  kg = [r['metrics']['total_propellant_kg'] for r in captured]
  per_cell = sorted(row['mean_propellant_kg'] for row in cells)
  assert (f'`improved` captured {len(captured)} of {len(records)} (each cell 100.0 % [91.2, '
          f'100.0]' in README)
  assert (f'with {statistics.mean(kg):.2f} kg per capture ({per_cell[0]:.2f}-{per_cell[-1]:.2f} '
          f'per cell, at most {max(kg):.2f})' in README)
  paper = results.read(ROOT / 'studies/paper_fidelity/results/static_sphere_random_sample')
  lattice = {(row['controller'], row['net']): row['capture_interval_percent'] for row in
             report.summary(results.read(ROOT / 'studies/paper_fidelity/results/static_sphere_paper'))}
  rows = {(row['controller'], row['net']): row for row in report.summary(paper)}
  def rates(controller):
    return ' / '.join(f'{rows[controller, net]["capture_percent"]:.1f}'
                      for net in ('edges', 'shell', 'elasticity'))
  paper_kg = statistics.mean(r['metrics']['total_propellant_kg'] for r in _captures(paper))
  sentence = _sentence('Under `paper` on the same 240')
  assert (f'{len(_captures(paper))} were captured: PID {rates("pid")} % and SMC '
          f'{rates("smc")} % (edges / shell / membrane)' in sentence)
  assert f'with {paper_kg:.2f} kg per capture' in sentence
  for key, row in rows.items():  # "each interval overlapping the lattice cell's"
    low, high = row['capture_interval_percent']
    assert low <= lattice[key][1] and lattice[key][0] <= high, key


def _folder_readme(name: str) -> str:
  return ' '.join((STUDY / 'results' / name / 'README.md').read_text().split())


def test_the_results_folders_readmes():
  def steps(records, keep=lambda r: True):
    return f'{sum(r["steps"] for r in records if keep(r)) / 1e6:.2f} M'
  current = results.read(STUDY / 'results/static_sphere_improved')
  text = _folder_readme('static_sphere_improved')
  assert (f'the store ran the 600 SMC episodes: '
          f'{steps(current, lambda r: r["params"]["controller"] == "smc")} control steps' in text)
  assert f'The whole table is {steps(current)} steps' in text
  first = results.read(STUDY / 'results/static_sphere_improved_v1')
  failed = [r for r in first if not r['metrics']['captured']]
  text = _folder_readme('static_sphere_improved_v1')
  assert (f'{steps(first)} control steps ({sum(r["steps"] for r in failed):,} of them in the '
          f'{len(failed)} failures'.replace(',', ' ') in text)
  kg = sorted(row['mean_propellant_kg'] for row in report.summary(first)
              if row['controller'] == 'smc')
  assert f'spent {kg[0]:.2f}-{kg[-1]:.2f} kg per capture' in text
  sample = results.read(STUDY / 'results/static_sphere_improved_random_sample')
  cells = sorted(row['mean_propellant_kg'] for row in report.summary(sample))
  kg = [r['metrics']['total_propellant_kg'] for r in _captures(sample)]
  text = _folder_readme('static_sphere_improved_random_sample')
  assert f'{steps(sample)} control steps' in text
  assert (f'All {len(_captures(sample))} captured (every cell 100.0 % [91.2, 100.0]) with '
          f'{statistics.mean(kg):.2f} kg per capture ({cells[0]:.2f}-{cells[-1]:.2f} kg per cell, '
          f'at most {max(kg):.2f} kg)' in text)
