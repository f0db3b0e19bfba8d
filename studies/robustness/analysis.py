"""The robustness study's tables and figure, from its committed records.

Run: `python studies/robustness/analysis.py` -> `studies/robustness/results.md` and
`studies/robustness/rate_against_scale.png` (`tests/studies/test_robustness_analysis.py`
checks the table against the records). Every rate has its 95 % Wilson interval. A cell
(guidance, controller, source, scale) is compared with the perfect world on the same starts
pair by pair, by the exact McNemar test of the outcomes that flip (`stats.compare`). The
perfect world is the headline's live static run under the same guidance, read on the same
starts, when it is in. Propellant is per captured episode (mean / max, kg).
"""

from __future__ import annotations

import collections
import json
import pathlib
import re

from debris_suite.evaluation import results, stats

ROOT = pathlib.Path(__file__).parent
RESULTS = ROOT / 'results'
OUT = ROOT / 'results.md'
FIGURE = ROOT / 'rate_against_scale.png'
# The perfect world under each guidance: the headline's live static run, else (until it is
# in) the run the guidance's own study committed, made on the earlier arithmetic (its bits
# differ, its outcomes are a replicate's: `studies/one_result/`).
PERFECT = {'paper': (ROOT.parent / 'headline/results/static_sphere_paper',),
           'improved': (ROOT.parent / 'headline/results/static_sphere_improved',
                        ROOT.parent / 'improved_guidance/results/static_sphere_improved')}
MATERIALS = ('edges', 'shell', 'elasticity')
SOURCES = ('realistic', 'realistic_sensing', 'realistic_actuation', 'realistic_target')
_SOURCES_RUN = re.compile(r'sources_(paper|improved)_x([0-9p]+)$')


def _folders(pattern: str) -> list:
  return sorted(folder for folder in RESULTS.glob(pattern)
                if (folder / results.FILE_NAME).exists())


def _static_key(record) -> tuple:
  p = record['params']
  return p['controller'], p['net'], int(p['start'])


def perfect_folder(guidance: str):
  """The first of `PERFECT[guidance]` that is in, or None."""
  return next((folder for folder in PERFECT[guidance]
               if (folder / results.FILE_NAME).exists()), None)


def perfect_world(guidance: str) -> dict:
  """(controller, net, start) -> (captured, propellant kg) in the perfect world under
  `guidance` ({} when no run of it is in)."""
  folder = perfect_folder(guidance)
  if folder is None:
    return {}
  return {_static_key(r): (bool(r['metrics']['captured']), r['metrics']['total_propellant_kg'])
          for r in results.read(folder)}


def _shown(folder) -> str:
  try:
    return f'`{folder.relative_to(ROOT.parent)}`'
  except ValueError:
    return f'`{folder}`'


class Cell:
  """One cell's episodes: start -> (captured, propellant kg)."""

  def __init__(self):
    self.episodes = {}

  def add(self, key, record) -> None:
    self.episodes[key] = (bool(record['metrics']['captured']),
                          record['metrics']['total_propellant_kg'])

  @property
  def captured(self) -> int:
    return sum(captured for captured, _ in self.episodes.values())

  def rate_and_propellant(self) -> str:
    """The two table cells: the capture rate with its interval, and the propellant."""
    return (f'{stats.format_rate(self.captured, len(self.episodes))} | '
            f'{self.propellant_text()}')

  def propellant_text(self) -> str:
    spent = [kg for captured, kg in self.episodes.values() if captured]
    return f'{sum(spent) / len(spent):.2f} / {max(spent):.2f}' if spent else 'none captured'


def source_cells() -> dict:
  """(guidance, controller, source, scale) -> `Cell`, from the `sources_*` runs."""
  cells = collections.defaultdict(Cell)
  for folder in _folders('sources_*'):
    guidance, scale = _SOURCES_RUN.match(folder.name).groups()
    scale = float(scale.replace('p', '.'))
    for record in results.read(folder):
      p = record['params']
      cells[(guidance, p['controller'], p['uncertainty'], scale)].add(_static_key(record),
                                                                    record)
  return cells


def _against_perfect(cell: Cell, perfect: dict) -> str:
  keys = sorted(key for key in cell.episodes if key in perfect)
  if not keys:
    return 'not yet run'
  base = [perfect[k][0] for k in keys]
  paired = stats.compare(base, [cell.episodes[k][0] for k in keys])
  spent = [perfect[k][1] for k in keys if perfect[k][0]]
  kg = f', {sum(spent) / len(spent):.2f} kg' if spent else ''
  return (f'{sum(base)}/{len(keys)}{kg}; {paired.flips}; '
          f'{"differs" if paired.differ else "no difference shown"}')


def sources_table() -> list:
  cells = source_cells()
  if not cells:
    return []
  notes = []
  for guidance in sorted({key[0] for key in cells}):
    folder = perfect_folder(guidance)
    notes.append(f'- The perfect world under `{guidance}`: '
                 f'{"none in yet" if folder is None else _shown(folder)}.')
  lines = ['## Each source alone and all together, static 5 m, shell net, 40 starts', '',
           *notes, '',
           '| guidance | controller | uncertainty | scale | captured % [95 % interval] | '
           'propellant per capture, mean / max kg | the perfect world on the same starts '
           '(captured, kg per capture); flips to capture / to failure, exact McNemar |',
           '|---|---|---|---|---|---|---|']
  perfect = {guidance: perfect_world(guidance) for guidance in PERFECT}
  order = {source: i for i, source in enumerate(SOURCES)}
  for key in sorted(cells, key=lambda k: (k[0], k[1], order.get(k[2], 9), k[3])):
    guidance, controller, source, scale = key
    cell = cells[key]
    lines.append(f'| {guidance} | {controller} | {source} | {scale:g} | '
                 f'{cell.rate_and_propellant()} | '
                 f'{_against_perfect(cell, perfect[guidance])} |')
  return lines


_FAULT_PREFIX = 'fault_stuck_off_'
# The fault runs compared pair by pair on the same episodes: (base, other).
FAULT_PAIRS = (('paper', 'improved'), ('improved', 'improved_failed_corner'))


def curves() -> dict:
  """(guidance, controller, source) -> {scale: (captured, episodes, mean kg per capture)}, the
  0 point the perfect world on the same starts (when it is in)."""
  cells = source_cells()
  out = {}
  for (guidance, controller, source, scale), cell in cells.items():
    row = out.setdefault((guidance, controller, source), {})
    row[scale] = (cell.captured, len(cell.episodes), _mean_kg(cell.episodes.values()))
    perfect = perfect_world(guidance)
    keys = [k for k in cell.episodes if k in perfect]
    if keys and 0.0 not in row:
      base = [perfect[k] for k in keys]
      row[0.0] = (sum(c for c, _ in base), len(base), _mean_kg(base))
  return out


def curves_table() -> list:
  """The scale curves at a glance: per (guidance, controller, source) and scale, captured of
  the starts and kg per capture."""
  rows = curves()
  if not rows:
    return []
  scales = sorted({scale for row in rows.values() for scale in row})
  lines = ['## The scale curves: captured of 40, kg per capture (0: the perfect world on the '
           'same starts)', '',
           '| guidance | controller | uncertainty | ' +
           ' | '.join(f'x{scale:g}' for scale in scales) + ' |', '|---' * (3 + len(scales)) + '|']
  for (guidance, controller, source), row in sorted(rows.items()):
    cells = [f'{row[s][0]}/{row[s][1]}, {row[s][2]:.2f}' if s in row else '-' for s in scales]
    lines.append(f'| {guidance} | {controller} | {source} | ' + ' | '.join(cells) + ' |')
  return lines


def fault_runs() -> dict:
  """Run ('paper', 'improved', 'improved_failed_corner') -> {(controller, start, failed
  satellite): record}."""
  return {folder.name[len(_FAULT_PREFIX):]: {
      (r['params']['controller'], int(r['params']['start']),
       int(r['params']['fault.satellite'])): r for r in results.read(folder)}
      for folder in _folders(_FAULT_PREFIX + '*')}


def _fault_anatomy(name: str, records: dict) -> str:
  """One row: captures per failed satellite (both controllers), and where the failures end."""
  per_satellite = []
  for satellite in range(4):
    mine = [r for key, r in records.items() if key[2] == satellite]
    per_satellite.append(f'{sum(r["metrics"]["captured"] for r in mine)}/{len(mine)}')
  ends, retries = _where_failures_end(
      [r['metrics'] for r in records.values() if not r['metrics']['captured']])
  return f'| `{name}` | {" / ".join(per_satellite)} | {ends} | {retries} |'


def _where_failures_end(failed: list) -> tuple:
  """(failures ending orienting / approaching / capturing, their retries' range) of failed
  episodes' metrics."""
  ends = [sum(m['phase'] == phase for m in failed) for phase in
          ('orienting', 'approaching', 'capturing')]
  retries = sorted(m['retries'] for m in failed)
  return ' / '.join(map(str, ends)), f'{retries[0]}-{retries[-1]}' if retries else 'none'


def fault_table() -> list:
  runs = fault_runs()
  if not runs:
    return []
  lines = ['## One satellite stuck off from the capture phase, static 5 m, shell net', '',
           '| run | controller | captured % [95 % interval] | propellant per capture, '
           'mean / max kg |', '|---|---|---|---|']
  for name, records in sorted(runs.items()):
    for controller in ('pid', 'smc'):
      cell = Cell()
      for key, record in records.items():
        if key[0] == controller:
          cell.add(key, record)
      lines.append(f'| `{name}` | {controller} | '
                   f'{cell.rate_and_propellant()} |')
  lines += ['', '| run | captured, failed satellite 0 / 1 / 2 / 3 | failures ending orienting / '
            'approaching / capturing | their retries |', '|---|---|---|---|']
  for name, records in sorted(runs.items()):
    lines.append(_fault_anatomy(name, records))
  lines.append('')
  for base, other in FAULT_PAIRS:
    if {base, other} <= set(runs):
      shared = sorted(set(runs[base]) & set(runs[other]))
      paired = stats.compare([runs[base][k]['metrics']['captured'] for k in shared],
                             [runs[other][k]['metrics']['captured'] for k in shared])
      lines.append(f'- `{other}` against `{base}` on the same {len(shared)} episodes: '
                   f'{paired.verdict}.')
  return lines


def anatomy_table() -> list:
  """The failures' anatomy in every source cell whose rate the paired test says falls
  against the perfect world on the same starts (issue 37, item 2)."""
  perfect = {guidance: perfect_world(guidance) for guidance in PERFECT}
  lines = []
  for folder in _folders('sources_*'):
    guidance, _ = _SOURCES_RUN.match(folder.name).groups()
    records = collections.defaultdict(list)
    for record in results.read(folder):
      p = record['params']
      records[(p['controller'], p['uncertainty'], float(p['uncertainty_scale']))].append(record)
    for (controller, source, scale), cell_records in sorted(records.items()):
      keys = [_static_key(r) for r in cell_records]
      if not all(k in perfect[guidance] for k in keys):
        continue
      paired = stats.compare([perfect[guidance][k][0] for k in keys],
                             [bool(r['metrics']['captured']) for r in cell_records])
      if not paired.differ or paired.flips.lost <= paired.flips.gained:
        continue
      failed = [r['metrics'] for r in cell_records if not r['metrics']['captured']]
      ends, retries = _where_failures_end(failed)
      touched = sum(m['first_contact_s'] is not None for m in failed)
      kg = sorted(m['total_propellant_kg'] for m in failed)
      if not lines:
        lines = ["## The failures' anatomy where a rate falls (exact McNemar p < 0.05 against "
                 'the perfect world on the same starts)', '',
                 '| guidance | controller | uncertainty | scale | failures | ending orienting / '
                 'approaching / capturing | their retries | touched the target | propellant '
                 'spent by a failure, min / median / max kg |', '|---' * 9 + '|']
      lines.append(f'| {guidance} | {controller} | {source} | {scale:g} | {len(failed)} | '
                   f'{ends} | {retries} | {touched} of {len(failed)} | {kg[0]:.1f} / '
                   f'{kg[len(kg) // 2]:.1f} / {kg[-1]:.1f} |')
  return lines


CONTINUOUS = 'anatomy_continuous_thrusters_improved'


def _captured_and_kg(cell: Cell, keys: list) -> str:
  """'captured/episodes, mean kg per capture' of `cell` on `keys`."""
  spent = [cell.episodes[k][1] for k in keys if cell.episodes[k][0]]
  return f'{len(spent)}/{len(keys)}, ' + (f'{sum(spent) / len(spent):.2f}' if spent else '-')


def continuous_table() -> list:
  """What the on-off thrusters cost: `CONTINUOUS` (the realistic world with continuous
  thrusters) against `sources_improved_x1`'s `realistic` cells on the same starts, pair by
  pair, with the perfect world's propellant on them."""
  folder = RESULTS / CONTINUOUS
  if not (folder / results.FILE_NAME).exists():
    return []
  cells = source_cells()
  perfect = perfect_world('improved')
  continuous = collections.defaultdict(Cell)
  for record in results.read(folder):
    continuous[record['params']['controller']].add(_static_key(record), record)
  lines = [f'## What the on-off thrusters cost (`{CONTINUOUS}` against `sources_improved_x1`, '
           'uncertainty `realistic`, on the same starts)', '',
           '| controller | on-off: captured, kg per capture | continuous: captured, kg per '
           'capture | flips to capture / to failure | pairs both capture: continuous spends '
           'less | mean saving kg [sign test p] | perfect world kg | extra over the perfect '
           'world removed |', '|---' * 8 + '|']
  for controller, cell in sorted(continuous.items()):
    on_off = cells.get(('improved', controller, 'realistic', 1.0))
    if on_off is None:
      continue
    keys = sorted(set(cell.episodes) & set(on_off.episodes))
    paired = stats.compare([on_off.episodes[k][0] for k in keys],
                           [cell.episodes[k][0] for k in keys])
    both = [k for k in keys if on_off.episodes[k][0] and cell.episodes[k][0]]
    saved = [on_off.episodes[k][1] - cell.episodes[k][1] for k in both]
    less = sum(s > 0 for s in saved)
    sign = stats.mcnemar_exact(less, sum(s < 0 for s in saved))  # The sign test.
    all_three = [k for k in both if perfect.get(k, (False,))[0]]
    means = [sum(source[k][1] for k in all_three) / len(all_three)
             for source in (on_off.episodes, cell.episodes, perfect)] if all_three else None
    removed = (f'{100 * (means[0] - means[1]) / (means[0] - means[2]):.0f} % '
               f'({len(all_three)} episodes: {means[0]:.2f} -> {means[1]:.2f} kg)'
               if means and means[0] > means[2] else '-')
    lines.append(f'| {controller} | {_captured_and_kg(on_off, keys)} | '
                 f'{_captured_and_kg(cell, keys)} | {paired.flips} | '
                 f'{less} of {len(saved)} | {sum(saved) / len(saved):.2f} [{sign:.2g}] | '
                 f'{f"{means[2]:.2f}" if means else "-"} | {removed} |')
  return lines


def _tumbling_cells(folder) -> dict:
  """controller -> `Cell` of a tumbling folder's shell episodes, each distinct one once."""
  cells = collections.defaultdict(Cell)
  for record in results.read(folder):
    key = _episode_key(record)
    if key[1] == 'shell':
      cells[key[0]].add(key, record)
  return cells


def tumbling_table() -> list:
  """The shell net tumbling up to 3 deg/s at `realistic`, against the perfect world (the
  headline's live tumbling run under the same guidance) on the same episodes, pair by pair."""
  lines = []
  for folder in _folders('tumbling_realistic_*'):
    if not lines:
      lines = ['## Tumbling up to 3 deg/s at the realistic preset, shell net', '',
               '| guidance | controller | captured % [95 % interval] | propellant per '
               'capture, mean / max kg | the perfect world on the same episodes: captured, '
               'kg per capture; flips to capture / to failure |', '|---|---|---|---|---|']
    guidance = folder.name.rsplit('_', 1)[1]
    perfect_run = HEADLINE_RESULTS / f'tumbling_{guidance}'
    perfect = (_tumbling_cells(perfect_run) if (perfect_run / results.FILE_NAME).exists()
               else {})
    for controller, cell in sorted(_tumbling_cells(folder).items()):
      against = 'not in yet'
      if controller in perfect:
        keys = sorted(cell.episodes)
        base = perfect[controller]
        paired = stats.compare([base.episodes[k][0] for k in keys],
                               [cell.episodes[k][0] for k in keys])
        against = f'{_captured_and_kg(base, keys)}; {paired.flips}'
      lines.append(f'| {guidance} | {controller} | {cell.rate_and_propellant()} | '
                   f'{against} |')
  return lines


# The target's judges (issue 37, item 3), fixed before they ran: folder -> (what it is, the
# perfect world's folder on the same episodes or None, the rule's rate per cell, %).
JUDGES = {
    'static_sphere_realistic_improved': (
        "`improved`, the paper's static experiment, 200 starts", 'static_sphere_improved', 99.0),
    'static_sphere_realistic_improved_holdout': (
        '`improved`, unseen random start directions 40..79', None, 99.0),
    'tumbling_grid_realistic_improved': (
        '`improved`, the tumbling grid up to 3 deg/s, each distinct episode once',
        'tumbling_improved', 97.0),
    'static_sphere_realistic_robust': (
        "`robust`, the paper's static experiment, 200 starts", 'static_sphere_robust', 99.0),
    'static_sphere_realistic_robust_holdout': (
        '`robust`, unseen random start directions 40..79', None, 99.0),
    'tumbling_grid_realistic_robust': (
        '`robust`, the tumbling grid up to 3 deg/s, each distinct episode once', None, 97.0),
}
MAX_KG_PER_CAPTURE = 1.0  # The rule's mean propellant per capture in a cell, kg.
HEADLINE_RESULTS = ROOT.parent / 'headline' / 'results'  # The perfect world's live runs.


def _episode_key(record) -> tuple:
  """(controller, net, start or (spin, alpha, beta)): alpha 0 is one episode at any beta."""
  p = record['params']
  if 'spin_deg_s' in p:
    alpha = float(p['alpha_deg'])
    where = (float(p['spin_deg_s']), alpha, None if alpha in (0.0, 180.0) else
             float(p['beta_deg']))
  else:
    where = int(p['start'])
  return p['controller'], p['net'], where


def judge_cells(folder) -> dict:
  """(controller, net) -> `Cell` of a judge's folder, each distinct episode once."""
  cells = collections.defaultdict(Cell)
  for record in results.read(folder):
    key = _episode_key(record)
    cells[key[:2]].add(key, record)
  return cells


def _perfect_outcomes(name) -> dict:
  folders = [where / name for where in (HEADLINE_RESULTS, RESULTS)] if name else []
  folder = next((f for f in folders if (f / results.FILE_NAME).exists()), None)
  if folder is None:
    return {}
  return {_episode_key(r): bool(r['metrics']['captured']) for r in results.read(folder)}


def judge_table() -> list:
  """Each judge's cells against the rule: rate >= its target and mean kg per capture <= 1."""
  lines = []
  for name, (what, perfect_name, target) in JUDGES.items():
    folder = RESULTS / name
    if not (folder / results.FILE_NAME).exists():
      continue
    if not lines:
      lines = ['## The target at the realistic preset: at least 99 % per static cell, 97 % per '
               'tumbling cell, at most 1 kg per capture', '',
               '| judge | controller | net | episodes | captured % [95 % interval] | '
               'propellant per capture, mean / max kg | meets the rule | the perfect world on '
               'the same episodes; flips to capture / to failure, exact McNemar |',
               '|---|---|---|---|---|---|---|---|']
    perfect = _perfect_outcomes(perfect_name)
    for (controller, net), cell in sorted(judge_cells(folder).items(), key=lambda kv: (
        kv[0][0], MATERIALS.index(kv[0][1]))):
      spent = [kg for captured, kg in cell.episodes.values() if captured]
      rate_ok = 100.0 * cell.captured / len(cell.episodes) >= target
      kg_ok = bool(spent) and sum(spent) / len(spent) <= MAX_KG_PER_CAPTURE
      verdict = 'yes' if rate_ok and kg_ok else 'no: ' + ', '.join(
          part for part, ok in (('rate', rate_ok), ('propellant', kg_ok)) if not ok)
      keys = sorted((k for k in cell.episodes if k in perfect), key=str)
      against = 'not in yet' if perfect_name else 'none run'
      if keys:
        paired = stats.compare([perfect[k] for k in keys], [cell.episodes[k][0] for k in keys])
        against = (f'{sum(perfect[k] for k in keys)}/{len(keys)}; {paired.flips}; '
                   f'{"differs" if paired.differ else "no difference shown"}')
      lines.append(f'| {what} | {controller} | {net} | {len(cell.episodes)} | '
                   f'{cell.rate_and_propellant()} | {verdict} | {against} |')
  return lines


ROBUST_PERFECT = 'static_sphere_robust'  # `robust` in the perfect world, 1200 episodes.


def _sign_test(differences) -> str:
  """'more in a / less in b of n [p]' of paired differences, by the exact sign test."""
  more, less = sum(d > 0 for d in differences), sum(d < 0 for d in differences)
  p_value = stats.mcnemar_exact(more, less)
  return f'{more} / {less} of {len(differences)} [{stats.format_p(p_value)}]'


def robust_perfect_table() -> list:
  """What `robust`'s gentler gains cost where nothing is uncertain: `ROBUST_PERFECT` against
  the headline's live `improved` static run on the same 1200 episodes, pair by pair: the
  outcomes' flips, and among the episodes both capture, propellant and time to capture."""
  folder, base_folder = RESULTS / ROBUST_PERFECT, HEADLINE_RESULTS / 'static_sphere_improved'
  if not all((f / results.FILE_NAME).exists() for f in (folder, base_folder)):
    return []
  read = [{_static_key(r): r['metrics'] for r in results.read(f)}
          for f in (base_folder, folder)]
  improved, robust = read
  lines = [f'## `robust` in the perfect world (`{ROBUST_PERFECT}` against the headline\'s '
           '`static_sphere_improved`, the same episodes)', '',
           '| controller | net | `improved` captured, kg per capture | `robust` captured, kg per '
           'capture | flips to capture / to failure, exact McNemar | both capture: `robust` '
           'spends more / less [sign test p] | time to capture, mean s: `improved` -> '
           '`robust` | `robust` takes longer / shorter [sign test p] |', '|---' * 8 + '|']
  for controller in ('pid', 'smc'):
    for net in MATERIALS:
      keys = sorted(k for k in robust if k[:2] == (controller, net) and k in improved)
      if not keys:
        continue
      cells = []
      for run in read:
        cell = Cell()
        for k in keys:
          cell.episodes[k] = (bool(run[k]['captured']), run[k]['total_propellant_kg'])
        cells.append(cell)
      paired = stats.compare([improved[k]['captured'] for k in keys],
                             [robust[k]['captured'] for k in keys])
      both = [k for k in keys if improved[k]['captured'] and robust[k]['captured']]
      kg = [robust[k]['total_propellant_kg'] - improved[k]['total_propellant_kg'] for k in both]
      times = [[run[k]['time_to_capture_s'] for k in both] for run in read]
      longer = [b - a for a, b in zip(*times)]
      mean_s = ' -> '.join(f'{sum(t) / len(t):.0f}' for t in times) if both else '-'
      lines.append(f'| {controller.upper()} | {net} | {_captured_and_kg(cells[0], keys)} | '
                   f'{_captured_and_kg(cells[1], keys)} | {paired.flips}; '
                   f'{"differs" if paired.differ else "no difference shown"} | '
                   f'{_sign_test(kg)} | {mean_s} | {_sign_test(longer)} |')
  return lines


SCREEN = ROOT / 'tuning' / 'screen.json'  # The tuning screen behind `robust`.


def tuning_table() -> list:
  """The tuning screen: each override's captures and kg per capture on the tuning starts,
  `improved` itself first (its static row from `sources_improved_x1`'s realistic cells)."""
  if not SCREEN.exists():
    return []
  screen = json.loads(SCREEN.read_text())
  runs = list(screen['runs'])
  cells = source_cells()
  for controller in ('pid', 'smc'):
    cell = cells.get(('improved', controller, 'realistic', 1.0))
    if cell is not None:
      runs.append({'controller': controller, 'task': 'static_capture', 'overrides': {},
                   'episodes': [{'captured': c, 'propellant_kg': kg}
                                for c, kg in cell.episodes.values()]})
  lines = ['## Tuning `robust` (the tuning starts only: `tuning/screen.json`)', '',
           f'{screen["what"]}.', '',
           '| controller | overrides of `improved` | static: captured, kg per capture (mean / max) '
           '| tumbling: captured, kg per capture (mean / max) |', '|---|---|---|---|']
  rows = collections.defaultdict(dict)
  for run in runs:
    overrides = ', '.join(f'`{k} = {v}`' for k, v in run['overrides'].items()) or 'none'
    spent = [e['propellant_kg'] for e in run['episodes'] if e['captured']]
    rows[(run['controller'], overrides)][run['task']] = (
        f'{len(spent)}/{len(run["episodes"])}, {sum(spent) / len(spent):.2f} / {max(spent):.2f}')
  for (controller, overrides), tasks in sorted(rows.items(),
                                                key=lambda kv: (kv[0][0], kv[0][1] != 'none')):
    lines.append(f'| {controller} | {overrides} | {tasks.get("static_capture", "-")} | '
                 f'{tasks.get("tumbling_capture", "-")} |')
  return lines


def text() -> str:
  lines = ['# Robustness results', '',
           'Generated by `python studies/robustness/analysis.py` from the committed records '
           '(`results/`).', '']
  for table in (judge_table(), curves_table(), sources_table(), anatomy_table(),
                continuous_table(),
                fault_table(), tumbling_table(), robust_perfect_table(),
                tuning_table()):
    lines += table + ([''] if table else [])
  if len(lines) == 4:
    lines.append('No run is in yet.')
  return '\n'.join(lines).rstrip('\n')


def _mean_kg(pairs) -> float:
  spent = [kg for captured, kg in pairs if captured]
  return sum(spent) / len(spent) if spent else float('nan')


def figure() -> bool:
  """Rate (top) and propellant per capture (bottom) against scale, one column per guidance,
  a line per controller and source, the 0 point the perfect world on the same starts; False
  when no source run is in."""
  cells = source_cells()
  if not cells:
    return False
  import matplotlib
  matplotlib.use('Agg')
  from matplotlib import pyplot
  guidances = sorted({key[0] for key in cells})
  figure_, axes = pyplot.subplots(2, len(guidances), figsize=(6 * len(guidances), 7.5),
                                  squeeze=False, sharex=True)  # Each panel its own kg axis.
  for column, guidance in enumerate(guidances):
    perfect = perfect_world(guidance)
    for controller, style in (('pid', '-'), ('smc', '--')):
      for source, colour in zip(SOURCES, ('black', 'tab:blue', 'tab:red', 'tab:green')):
        points = sorted((key[3], cells[key]) for key in cells
                        if key[:3] == (guidance, controller, source))
        if not points:
          continue
        keys = sorted(points[0][1].episodes)
        base = [perfect[k] for k in keys if k in perfect] if perfect else []
        scales = ([0.0] if base else []) + [scale for scale, _ in points]
        rates = ([100.0 * sum(c for c, _ in base) / len(base)] if base else []) + [
            100.0 * cell.captured / len(cell.episodes) for _, cell in points]
        kgs = ([_mean_kg(base)] if base else []) + [
            _mean_kg(cell.episodes.values()) for _, cell in points]
        label = f'{controller}, {source}'
        for row, values in ((0, rates), (1, kgs)):
          axes[row][column].plot(scales, values, style, color=colour, marker='o', label=label)
    axes[0][column].set_title(f'{guidance}')
    axes[1][column].set_xlabel('times the realistic level (0: the perfect world)')
    for row in axes[:, column]:
      row.grid(alpha=0.3)
  low = min(axis.get_ylim()[0] for axis in axes[0])
  for axis in axes[0]:
    axis.set_ylim(low, 101.0)  # The rates on one scale.
  axes[0][0].set_ylabel('captured %')
  axes[1][0].set_ylabel('propellant per capture, kg')
  axes[0][-1].legend(fontsize=7)
  figure_.tight_layout()
  figure_.savefig(FIGURE, dpi=110)
  pyplot.close(figure_)
  return True


def main() -> None:
  OUT.write_text(text() + '\n')
  print(text())
  if figure():
    print(f'wrote {FIGURE}')


if __name__ == '__main__':
  main()
