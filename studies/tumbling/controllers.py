"""PID against SMC on the tumbling grid, paired on the same episodes, and the paper's
"perfect accuracy" count.

Run: `python studies/tumbling/controllers.py` -> `studies/tumbling/controllers.md`
(`tests/studies/test_tumbling_controllers.py` checks it against the committed records and the
figures README.md and READINGS.md quote from it). Each distinct episode counts once (at
alpha 0 every beta is one episode). Per spin rate, PID and SMC ran the same episodes (net,
spin, alpha, beta), so they are compared pair by pair: the episodes only one of them
captured, by the exact McNemar test (`stats.compare`). The paper's F4 says both controllers
"achieve perfect accuracy for 67 % of tested cases"; a case is read as a (spin rate, alpha)
cell of its figures, perfect when every episode in it (every beta and net) is captured.

Each run's findings F1-F4 (READINGS.md) are judged by the rules `findings` states, fixed
2026-12-24 before the live `paper` grid and R3's full grid had run. R3 is paired with
`paper` on the same episodes once both are in (`PAIRED`), the first committed rule of
READINGS.md having required R3 on the full grid. The screens' samples get the same count
on their own cells (`screens_section`), beside the base's on the same episodes.
"""

from __future__ import annotations

import collections
import pathlib

from scipy import stats as scipy_stats

from debris_suite.evaluation import compare, report, results, stats

ROOT = pathlib.Path(__file__).parent
OUT = ROOT / 'controllers.md'
HEADLINE = ROOT.parent / 'headline/results'
RUNS = {'tumbling_paper': ROOT / 'results/tumbling_paper',
        'tumbling_paper_long_axis': ROOT / 'results/tumbling_paper_long_axis',
        'tumbling_paper (live, the headline\'s commit)': HEADLINE / 'tumbling_paper',
        'tumbling_paper_r3': ROOT / 'results/tumbling_paper_r3'}
# Reading R3 against `paper` on the full grid, both at the headline's commit (9a498a9).
PAIRED = {'tumbling_paper_r3': (HEADLINE / 'tumbling_paper', ROOT / 'results/tumbling_paper_r3')}
# The readings' screens (READINGS.md, `screens.md`): each sample's perfect cells beside the
# base's (`results/tumbling_paper`) on the same episodes. Sample -> its screens.
SCREENS = {'first sample': ('replicate', 'r1', 'r2', 'r3', 'r7'),
           'second sample': ('replicate_b', 'r3_b')}


def _outcomes(folder) -> dict:
  """controller -> {(net, spin, alpha, beta or None): captured}, each distinct episode once."""
  out = collections.defaultdict(dict)
  for record in report.distinct(results.read(folder)):
    p = record['params']
    alpha = float(p.get('alpha_deg', 0.0))
    beta = None if alpha in (0.0, 180.0) else float(p.get('beta_deg', 0.0))
    out[p['controller']][(p.get('net', 'shell'), float(p['spin_deg_s']), alpha, beta)] = bool(
        record['metrics']['captured'])
  return out


def by_rate(outcomes: dict) -> list:
  """Per spin rate: (rate, episodes, PID captured, SMC captured, `stats.Comparison`)."""
  rows = []
  for spin in sorted({key[1] for key in outcomes['pid']}):
    keys = sorted(k for k in outcomes['pid'] if k[1] == spin and k in outcomes['smc'])
    pid = [outcomes['pid'][k] for k in keys]
    smc = [outcomes['smc'][k] for k in keys]
    rows.append((spin, len(keys), sum(pid), sum(smc), stats.compare(pid, smc)))
  return rows


def perfect_cells(outcomes: dict) -> dict:
  """Share of (spin, alpha) cells in which every episode was captured: PID, SMC, both."""
  cells = collections.defaultdict(lambda: collections.defaultdict(list))
  for controller, episodes in outcomes.items():
    for (_, spin, alpha, _), captured in episodes.items():
      cells[(spin, alpha)][controller].append(captured)
  perfect = {c: {cell for cell, got in cells.items() if all(got[c])} for c in ('pid', 'smc')}
  return {'cells': len(cells), 'pid': len(perfect['pid']), 'smc': len(perfect['smc']),
          'both': len(perfect['pid'] & perfect['smc'])}


def _captured(outcomes: dict, controller: str, keep) -> tuple:
  """(captured, episodes) of one controller over the episodes whose key `keep` accepts."""
  got = [ok for key, ok in outcomes[controller].items() if keep(key)]
  return sum(got), len(got)


def _lower(high: tuple, low: tuple) -> tuple:
  """(whether `low`'s rate is below `high`'s by Fisher's exact test at p < 0.05, the p);
  (None, None) where either has no episodes."""
  (a, n), (b, m) = high, low
  if not n or not m:
    return None, None
  p_value = float(scipy_stats.fisher_exact([[a, n - a], [b, m - b]]).pvalue)
  return b / m < a / n and p_value < stats.ALPHA, p_value


def _shown(captured: tuple) -> str:
  return stats.format_rate(*captured) if captured[1] else 'no episodes'


def _p(p_value) -> str:
  return '-' if p_value is None else stats.format_p(p_value)


def _both(*held):
  """All held (None where any cannot be judged)."""
  return None if None in held else all(held)


_HELD = {True: 'held', False: 'not held', None: 'cannot be judged here'}


def findings(outcomes: dict) -> list:
  """The paper's four tumbling findings (READINGS.md) judged on one run: rows of (finding,
  the rule it is held by, what the run measured, held or not). Rates pool every net."""
  rows = []
  paired = by_rate(outcomes)
  pid_above = sum(pid > smc and c.differ for _, _, pid, smc, c in paired)
  smc_above = sum(smc > pid and c.differ for _, _, pid, smc, c in paired)
  rows.append(('F1: PID well above SMC in all scenarios',
               'PID above SMC at every spin rate by the paired test',
               f'PID above at {pid_above}, SMC above at {smc_above} of {len(paired)} rates',
               pid_above == len(paired)))
  slow = _captured(outcomes, 'pid', lambda k: k[1] <= 1.0)
  middle = _captured(outcomes, 'pid', lambda k: 1.0 < k[1] <= 2.0)
  fast = _captured(outcomes, 'pid', lambda k: k[1] > 2.0)
  up_to_two = _captured(outcomes, 'pid', lambda k: k[1] <= 2.0)
  drops_above, p_above = _lower(up_to_two, fast)
  drops_early, p_early = _lower(slow, middle)
  rows.append(('F2: PID drops only above 2 deg/s',
               'PID at 2.5-3 deg/s below PID at 0-2 (Fisher p < 0.05), and PID at 1.5-2 not '
               'below PID at 0-1',
               f'PID 0-1 deg/s {_shown(slow)}, 1.5-2 {_shown(middle)} (against 0-1: Fisher '
               f'{_p(p_early)}), 2.5-3 {_shown(fast)} (against 0-2: Fisher '
               f'{_p(p_above)})',
               _both(drops_above, None if drops_early is None else not drops_early)))
  before = _captured(outcomes, 'smc', lambda k: k[1] < 1.0)
  after = _captured(outcomes, 'smc', lambda k: k[1] >= 1.0)
  drops, p_value = _lower(before, after)
  rows.append(('F3: SMC drops from 1 deg/s', 'SMC at 1-3 deg/s below SMC at 0-0.5 (Fisher '
               'p < 0.05)', f'SMC 0-0.5 deg/s {_shown(before)}, 1-3 {_shown(after)} (Fisher '
               f'{_p(p_value)})', drops))
  at_ninety = lambda k: k[2] == 90.0 and k[1] > 0.0  # pylint: disable=unnecessary-lambda-assignment
  smc, pid = _captured(outcomes, 'smc', at_ninety), _captured(outcomes, 'pid', at_ninety)
  counts = perfect_cells(outcomes)
  rows.append(('F4: at alpha 90 deg SMC fails, PID captures about 25 % of betas',
               'at alpha 90 deg (spinning) SMC under 50 % and PID at most 50 %',
               f'alpha 90 deg: SMC {_shown(smc)}, PID {_shown(pid)}; both perfect in '
               f'{counts["both"]} of {counts["cells"]} (spin, alpha) cells (the paper: 67 %)',
               None if not smc[1] or not pid[1] else
               smc[0] < 0.5 * smc[1] and pid[0] <= 0.5 * pid[1]))
  return rows


def findings_table(outcomes: dict) -> list:
  lines = ['| finding | held if | measured | held |', '|---|---|---|---|']
  lines += [f'| {finding} | {rule} | {measured} | {_HELD[held]} |'
            for finding, rule, measured, held in findings(outcomes)]
  return lines


def paired_section(name: str, base, other) -> list:
  """One reading against the base run on the same episodes: the findings side by side and
  the flips per controller and spin rate."""
  lines = [f'## `{name}` against `paper`, the same episodes', '']
  if not all((folder / results.FILE_NAME).exists() for folder in (base, other)):
    return lines + ['Not in yet: both full grids run at the headline\'s commit.', '']
  base_out, other_out = _outcomes(base), _outcomes(other)
  for controller in ('pid', 'smc'):  # Only the episodes both ran, in both.
    shared = base_out[controller].keys() & other_out[controller].keys()
    for out in (base_out, other_out):
      out[controller] = {key: out[controller][key] for key in shared}
  lines += ['| finding | `paper` | `' + name + '` |', '|---|---|---|']
  for was, now in zip(findings(base_out), findings(other_out)):
    lines.append(f'| {was[0]} | {_HELD[was[3]]}: {was[2]} | {_HELD[now[3]]}: {now[2]} |')
  lines += ['', compare.table(compare.load(base), compare.load(other)), '',
            '| controller | spin deg/s | episodes | `paper` | `' + name + '` | flips to capture '
            '/ to failure, exact McNemar |', '|---|---|---|---|---|---|']
  for controller in ('pid', 'smc'):
    for spin in sorted({key[1] for key in base_out[controller]}):
      keys = sorted(k for k in base_out[controller] if k[1] == spin)
      was = [base_out[controller][k] for k in keys]
      now = [other_out[controller][k] for k in keys]
      lines.append(f'| {controller.upper()} | {spin:g} | {len(keys)} | '
                   f'{stats.format_rate(sum(was), len(keys))} | '
                   f'{stats.format_rate(sum(now), len(keys))} | {stats.Flips.of(was, now)} |')
  return lines + ['']


def section(name: str, folder) -> list:
  outcomes = _outcomes(folder)
  lines = [f'## `{name}`', '',
           '| spin deg/s | episodes | PID | SMC | only SMC / only PID captured, exact McNemar '
           '| verdict |', '|---|---|---|---|---|---|']
  for spin, n, pid, smc, paired in by_rate(outcomes):
    higher = '' if not paired.differ else (' (SMC higher)' if smc > pid else ' (PID higher)')
    lines.append(f'| {spin:g} | {n} | {stats.format_rate(pid, n)} | '
                 f'{stats.format_rate(smc, n)} | {paired.flips} | '
                 f'{"differ" if paired.differ else "no difference shown"}{higher} |')
  counts = perfect_cells(outcomes)
  share = {k: 100.0 * counts[k] / counts['cells'] for k in ('pid', 'smc', 'both')}
  lines += ['', f'Perfect (spin, alpha) cells, every episode captured, of {counts["cells"]}: '
            f'PID {counts["pid"]} ({share["pid"]:.0f} %), SMC {counts["smc"]} '
            f'({share["smc"]:.0f} %), both {counts["both"]} ({share["both"]:.0f} %); the '
            'paper: both, 67 %.', '', *findings_table(outcomes), '']
  return lines


def _share(counts: dict, who: str) -> str:
  return f'{counts[who]} ({100.0 * counts[who] / counts["cells"]:.0f} %)'


def screens_section() -> list:
  """The paper's "perfect accuracy for 67 %" count under each screened reading, on its
  sample's (spin, alpha) cells, beside the base's count on the same episodes."""
  lines = ['## The "67 %" count under each screened reading', '',
           'Each screen ran a sample of the grid (shell net; READINGS.md), so its cells are the '
           'sample\'s (spin, alpha) cells, not the grid\'s 49, and the base is counted on the '
           'same episodes.', '',
           '| sample | reading | cells | PID perfect | SMC perfect | both perfect | both '
           'perfect, base on the same episodes |', '|---|---|---|---|---|---|---|']
  base = _outcomes(ROOT / 'results/tumbling_paper')
  for sample, names in SCREENS.items():
    for name in names:
      screen = _outcomes(ROOT / f'results/tumbling_screen_{name}')
      same = {c: {k: base[c][k] for k in screen[c]} for c in screen}
      counts, was = perfect_cells(screen), perfect_cells(same)
      reading = 'the 1 um replicate' if name.startswith('replicate') else name[:2].upper()
      lines.append(f'| {sample} | {reading} | {counts["cells"]} | '
                   f'{_share(counts, "pid")} | {_share(counts, "smc")} | '
                   f'{_share(counts, "both")} | {_share(was, "both")} |')
  return lines + ['']


def text() -> str:
  lines = ['# PID against SMC on the tumbling grid, paired', '',
           'Generated by `python studies/tumbling/controllers.py` from the committed records; '
           'each distinct episode once.', '']
  for name, folder in RUNS.items():
    if (folder / results.FILE_NAME).exists():
      lines += section(name, folder)
  for name, (base, other) in PAIRED.items():
    lines += paired_section(name, base, other)
  lines += screens_section()
  return '\n'.join(lines).rstrip('\n')


def main() -> None:
  OUT.write_text(text() + '\n')
  print(text())


if __name__ == '__main__':
  main()
