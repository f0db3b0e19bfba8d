"""The net-stretch README's strain table quotes `results/capture_strain.md`: the shares of
control steps over a strain are the cells' pooled steps (issue 36: they were first a mean of
per-episode shares), and `capture_strain.py report` makes them from the committed JSONL."""

import pathlib

import scripts

STUDY = pathlib.Path(__file__).parents[2] / 'studies' / 'net_stretch'
LABELS = {'default': 'default', 'stiff, 5 ms': 'stiff_5ms', 'stiff, 2.5 ms': 'stiff_2p5ms',
          'default, 5 ms': 'default_5ms'}


def _percent(text: str) -> float:
  return float(text.strip().rstrip('%').strip() or 0)


def _generated() -> dict:
  rows = {}
  text = (STUDY / 'results/capture_strain.md').read_text()
  per_cell = text.split('## Per cell')[1].split('## Per episode')[0]
  for line in per_cell.splitlines():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if len(cells) == 10 and cells[0] in LABELS.values() and cells[1] in ('pid', 'smc'):
      rows[cells[0], cells[1]] = (_percent(cells[7]), _percent(cells[8]))
  return rows


def test_the_shares_are_of_the_pooled_steps():
  module = scripts.load(STUDY / 'capture_strain.py', 'net_capture_strain')
  cell = [dict(steps=9, share_above_0_001=0.0), dict(steps=89, share_above_0_001=0.5)]
  cell = [{'steps': row['steps'], 'share_above_0.001': row['share_above_0_001']}
          for row in cell]
  assert module.step_share(cell, 0.001) == 0.45  # 45 of 100 readings, not (0 + 0.5) / 2.


def test_the_readme_table_quotes_the_generated_shares():
  generated = _generated()
  readme = (STUDY / 'README.md').read_text().split('## 2. Strain through captures')[1]
  quoted = {}
  for line in readme.splitlines():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if len(cells) == 9 and cells[0] in LABELS:
      quoted[LABELS[cells[0]], cells[1].lower()] = (_percent(cells[7]), _percent(cells[8]))
  assert len(quoted) == 8 and quoted == {key: generated[key] for key in quoted}


def _flips(setting: str) -> dict:
  """Controller -> (starts gained, starts lost) of `setting` against `default`."""
  module = scripts.load(STUDY / 'capture_strain.py', 'net_capture_strain')
  read = module._read  # pylint: disable=protected-access
  base = {(r['controller'], r['start']): r['captured'] for r in read('default')}
  flips = {}
  for controller in ('pid', 'smc'):
    rows = [r for r in read(setting) if r['controller'] == controller]
    flips[controller] = (
        [r['start'] for r in rows if r['captured'] and not base[controller, r['start']]],
        [r['start'] for r in rows if base[controller, r['start']] and not r['captured']])
  return flips


def test_the_readme_flips_of_the_step_alone_are_the_records():
  text = ' '.join((STUDY / 'README.md').read_text().split())
  five = _flips('default_5ms')
  gained, lost = five['pid']
  assert (f'starts {gained[0]} and {gained[1]} gained, {lost[0]} and {lost[1]} lost against the '
          'default') in text
  pid, smc = (len(five[c][0]) + len(five[c][1]) for c in ('pid', 'smc'))
  assert (f'moves {pid} PID outcomes ({len(gained)} / {len(lost)}) and {smc} SMC '
          f'({len(five["smc"][0])} / {len(five["smc"][1])}) on the same 20 starts') in text
  assert (f'`default_5ms` PID {len(gained)} / {len(lost)}, p = 1, SMC {len(five["smc"][0])} / '
          f'{len(five["smc"][1])}, p = 1') in text


def _strain(setting: str) -> dict:
  """Controller (and 'all') -> the episodes' largest edge strains through capture, %."""
  import numpy as np  # pylint: disable=import-outside-toplevel
  module = scripts.load(STUDY / 'capture_strain.py', 'net_capture_strain')
  rows = module._read(setting)  # pylint: disable=protected-access
  out = {c: 100 * np.array([r['strain_overall'] for r in rows if r['controller'] == c])
         for c in ('pid', 'smc')}
  out['all'] = 100 * np.array([r['strain_overall'] for r in rows])
  out['before'] = 100 * np.array([r['strain_before_contact'] for r in rows
                                  if r['strain_before_contact'] is not None])
  return out


def test_the_answer_paragraphs_strains_are_the_records():
  import numpy as np  # pylint: disable=import-outside-toplevel
  text = ' '.join((STUDY / 'README.md').read_text().split('A trap found')[0].split())
  default, stiff, stiff_half = (_strain(s) for s in ('default', 'stiff_5ms', 'stiff_2p5ms'))
  five = _strain('default_5ms')
  median = {name: {c: np.median(run[c]) for c in ('pid', 'smc', 'before')}
            for name, run in (('default', default), ('stiff', stiff), ('half', stiff_half),
                              ('five', five))}
  assert (f'stretches by {median["default"]["pid"]:.1f} % (median over 20 PID episodes) and '
          f'{median["default"]["smc"]:.1f} % (SMC), up to {default["all"].max():.1f} %, in '
          f'{(default["all"] > 1).sum()} of 40 episodes beyond 1 %') in text
  assert f'(median {median["default"]["before"]:.1f} %, while the satellites spread' in text
  cut = sorted(median['default'][c] / median['stiff'][c] for c in ('pid', 'smc'))
  assert round(cut[0]) == 14 and round(cut[1]) == 20, cut
  assert 'cuts the strain fourteen- to twentyfold but not to 0.1 %' in text
  assert (f'the worst edge per capture {median["stiff"]["pid"]:.2f} % (PID) and '
          f'{median["stiff"]["smc"]:.2f} % (SMC) median, up to {stiff["all"].max():.2f} %, '
          f'{(stiff["all"] <= 0.1).sum()} of 40 episodes within 0.1 % and '
          f'{(stiff["all"] <= 0.5).sum()} within 0.5 %') in text
  assert (f'the default constraint at 5 ms stretches as much as at 20 ms '
          f'({median["five"]["pid"]:.2f} % / {median["five"]["smc"]:.2f} % median)') in text
  assert (f'2.5 ms: {stiff_half["all"].max():.2f} % largest, {median["half"]["pid"]:.3f} % / '
          f'{median["half"]["smc"]:.3f} % median, {(stiff_half["all"] <= 0.1).sum()} of 40 '
          'within 0.1 %') in text
  assert f'5 ms: {stiff["all"].max():.2f} % largest' in text


def _row(name: str, controller: str) -> str:
  """Section 3's table row of a stiff run against the committed base and its replicate."""
  from debris_suite.evaluation import compare, stats  # pylint: disable=import-outside-toplevel
  fidelity = STUDY.parent / 'paper_fidelity' / 'results'
  base, replicate = (compare.load(fidelity / n) for n in ('static_sphere_paper',
                                                          'static_sphere_paper_r1'))
  other = compare.load(STUDY / 'results' / name)
  keys = sorted(k for k in other if k[0] == controller)
  def rate(run):
    won = sum(bool(run[k]['metrics']['captured']) for k in keys)
    return f'{won}/{len(keys)}, {stats.format_rate(won, len(keys))}'
  def mean(run, metric):
    values = [run[k]['metrics'][metric] for k in keys if run[k]['metrics']['captured']]
    return sum(values) / len(values)
  paired = compare.paired(keys, base, other, replicate)
  gained = [int(k[2]) for k in keys if other[k]['metrics']['captured'] and
            not base[k]['metrics']['captured']]
  lost = [int(k[2]) for k in keys if base[k]['metrics']['captured'] and
          not other[k]['metrics']['captured']]
  starts = ', '.join(map(str, sorted(gained + lost)))
  band = paired.replicate.gained + paired.replicate.lost
  return (f'| {controller.upper()} | {rate(base)} | {rate(replicate)} | {rate(other)} | '
          f'{len(gained)} / {len(lost)} (starts {starts}) | {band} | '
          f'{mean(base, "total_propellant_kg"):.2f} / {mean(other, "total_propellant_kg"):.2f} | '
          f'{mean(base, "time_to_capture_s"):.0f} / {mean(other, "time_to_capture_s"):.0f} |')


def test_section_3s_tables_are_the_records():
  text = (STUDY / 'README.md').read_text()
  for name in ('edges_stiff_5ms_hold4s', 'edges_stiff_5ms'):
    for controller in ('pid', 'smc'):
      assert _row(name, controller) in text, (name, controller, _row(name, controller))


def test_section_3s_scale_is_the_replicate():
  from debris_suite.evaluation import compare  # pylint: disable=import-outside-toplevel
  fidelity = STUDY.parent / 'paper_fidelity' / 'results'
  base, replicate = (compare.load(fidelity / n) for n in ('static_sphere_paper',
                                                          'static_sphere_paper_r1'))
  flips = {}
  for controller in ('pid', 'smc'):
    keys = [k for k in base if k[:2] == (controller, 'edges') and k in replicate]
    f = compare.paired(keys, base, replicate).flips
    flips[controller] = f.gained + f.lost
  text = ' '.join((STUDY / 'README.md').read_text().split())
  assert (f'the replicate flips {flips["pid"]} PID and {flips["smc"]} SMC `edges` outcomes '
          f'({flips["pid"] / 2:.0f} % and {flips["smc"] / 2:.1f} %), so about '
          f'{flips["pid"] / 10:.1f} and {flips["smc"] / 10:.1f} flips are expected on 20 starts'
          ) in text
  hold = {n: compare.load(STUDY / 'results' / n) for n in ('edges_stiff_5ms_hold4s',
                                                           'edges_stiff_5ms')}
  assert all(hold['edges_stiff_5ms'][k]['metrics']['captured'] ==
             hold['edges_stiff_5ms_hold4s'][k]['metrics']['captured']
             for k in hold['edges_stiff_5ms'])
  sooner = []
  for controller in ('pid', 'smc'):
    means = [sum(r['metrics']['time_to_capture_s'] for k, r in run.items() if k[0] == controller
                 and r['metrics']['captured']) /
             sum(1 for k, r in run.items() if k[0] == controller and r['metrics']['captured'])
             for run in hold.values()]
    sooner.append(means[0] - means[1])
  assert f'the captures {min(sooner):.0f}-{max(sooner):.0f} s sooner on average' in text


def test_section_2s_prose_is_the_records():
  import numpy as np  # pylint: disable=import-outside-toplevel
  module = scripts.load(STUDY / 'capture_strain.py', 'net_capture_strain')
  read = module._read  # pylint: disable=protected-access
  text = ' '.join((STUDY / 'README.md').read_text().split('## 2. Strain through captures')[1]
                  .split('## 3.')[0].split())
  default, stiff = _strain('default'), _strain('stiff_5ms')
  assert (f'At the default {(default["all"] <= 0.1).sum()} of 40 episodes stays within 0.1 % and '
          f'{(default["all"] > 1).sum()} exceed 1 %') in text
  before = sorted(np.median([100 * r['strain_before_contact'] for r in read('default')
                             if r['controller'] == c]) for c in ('pid', 'smc'))
  assert f'(median {before[0]:.1f}-{before[1]:.1f} %)' in text
  assert (f'Under the stiff 5 ms setting {(stiff["all"] <= 0.1).sum()} of 40 stay within 0.1 %, '
          f'{(stiff["all"] <= 0.5).sum()} within 0.5 %, all 40 within 1 %') in text
  assert stiff['all'].max() < 1
  worst = sorted(read('stiff_5ms'), key=lambda r: -r['strain_overall'])[:3]
  assert all(r['controller'] == 'pid' and r['captured'] for r in worst)
  times = [r['time_to_capture_s'] for r in worst]
  worst = sorted(worst, key=lambda r: r['start'])
  starts = ', '.join(str(r['start']) for r in worst)
  strains = ', '.join(f'{100 * r["strain_overall"]:.2f}' for r in worst)
  assert (f'the worst three are PID captures of {min(times):.0f}-{max(times):.0f} s (starts '
          f'{starts}: {strains} %)') in text
  areas = [r['effective_area_m2'] for r in read('default') if r['effective_area_m2']]
  assert all(r['effective_area_m2'] is None or r['effective_area_m2'] <= 144
             for r in read('stiff_5ms'))
  over = [a for a in areas if a > 144]
  assert f'({len(over)} of 40 default episodes do, up to {max(over):.1f} m^2)' in text
  five = _strain('default_5ms')
  assert (f'at 5 ms its worst edge stretches {np.median(five["pid"]):.2f} % (PID) and '
          f'{np.median(five["smc"]):.2f} % (SMC) median, against {np.median(default["pid"]):.2f} '
          f'% and {np.median(default["smc"]):.2f} % at 20 ms, and {(five["all"] > 1).sum()} of '
          '40 episodes still exceed 1 %') in text


def test_the_halving_folds_are_the_records():
  import numpy as np  # pylint: disable=import-outside-toplevel
  five, half = _strain('stiff_5ms'), _strain('stiff_2p5ms')
  largest = [five[c].max() / half[c].max() for c in ('pid', 'smc')]
  medians = [np.median(five[c]) / np.median(half[c]) for c in ('pid', 'smc')]
  text = ' '.join((STUDY / 'README.md').read_text().split())
  assert (f'the largest falls {largest[0]:.1f}-fold (PID) and {largest[1]:.1f}-fold (SMC), the '
          f'medians {medians[0]:.1f}- and {medians[1]:.1f}-fold') in text
  folds = largest + medians
  assert f'{min(folds):.1f}- to {max(folds):.1f}-fold per halving' in text
  assert (f'the largest per cell {five["pid"].max():.2f} / {five["smc"].max():.2f} % at 5 ms and '
          f'{half["pid"].max():.2f} / {half["smc"].max():.2f} % at 2.5 ms') in text
