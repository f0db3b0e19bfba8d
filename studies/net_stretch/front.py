"""The `edges` net's work-precision front: peak edge strain through captures against wall time
per episode, and the setting the issue's 1.5x budget picks (issue 35, item 2).

Strain: the worst edge per episode on the unbiased sample (every 10th start of static_sphere
under PID and SMC, the paper's static capture, 600 s limit), in %:

* `mujoco_20ms`, the `edges` net before it had its own defaults (MuJoCo's constraint defaults
  at the paper's 20 ms step), read after every 20 ms step by `capture_strain.py` (`results/
  capture_strain_default.jsonl`; its 40 episodes are the committed base's, bit for bit);
* `stiff_20ms`, `stiff_10ms`: the records of `protocols/edges_front_*.toml`, whose metric
  `peak_edge_strain_pct` is read after every physics step;
* `stiff_5ms`, `stiff_2p5ms`: `capture_strain.py`'s runs, read after every control step only
  (one physics step in 4 and in 8: a lower bound on the peak); stiff_5ms's held the capture
  1 s, so its outcome and length are taken from `edges_stiff_5ms_hold4s` (the paper's 4 s).

Wall time: `benchmarks/results/edge_front.jsonl` gives each setting's wall time per simulated
second against `mujoco_20ms`'s, side by side in one run (composer and batch runners); times
the mean simulated length of the setting's episodes against `mujoco_20ms`'s, it is the wall
time per episode against it.

The rule, written while the 20 and 10 ms runs were under way (their first PID episodes had
been seen, none of the wall times): the issue's budget is 1.5x `mujoco_20ms`'s wall time per
episode (composer runner, as `debris-suite run`); within it, the setting with the lowest
median peak strain (PID and SMC pooled) is the pick. `stiff_10ms` is the `edges` default
since (`suite.scene.MATERIAL_DEFAULTS`).

Outcomes: each setting's captures against the committed base's on the same 40 episodes
(`studies/paper_fidelity/results/static_sphere_paper`, its `edges` cells), the flips each way
and an exact McNemar p (two-sided binomial on the discordant pairs); beside them the base's
own 1 um replicate (`static_sphere_paper_r1`), the chaos band on the same starts.

Run: `python studies/net_stretch/front.py` -> `results/front.md`.
"""

from __future__ import annotations

import json
import pathlib
import statistics

from scipy import stats

from debris_suite.evaluation import results

HERE = pathlib.Path(__file__).parent
RESULTS = HERE / 'results'
BENCH = HERE.parents[1] / 'benchmarks' / 'results' / 'edge_front.jsonl'
BASE = HERE.parents[1] / 'studies' / 'paper_fidelity' / 'results' / 'static_sphere_paper'
BUDGET = 1.5
PHYSICS_STEP_MS = {'mujoco_20ms': 20, 'stiff_20ms': 20, 'stiff_10ms': 10, 'stiff_5ms': 5,
                   'stiff_2p5ms': 2.5}


def _jsonl(name):
  with open(RESULTS / f'capture_strain_{name}.jsonl', encoding='utf-8') as lines:
    return [json.loads(line) for line in lines if line.strip()]


def _from_strain_runs(name, outcome_folder=None):
  """(controller, start) -> (peak strain %, captured, simulated s) from capture_strain.py."""
  rows = {(r['controller'], r['start']): (100 * r['strain_overall'], r['captured'],
                                          r['simulated_s']) for r in _jsonl(name)}
  if outcome_folder:
    for key, (_, captured, simulated_s) in _from_records(outcome_folder, strain=False).items():
      rows[key] = (rows[key][0], captured, simulated_s)
  return rows


def _from_records(folder, strain=True):
  """(controller, start) -> (peak strain %, captured, simulated s) from a results folder."""
  rows = {}  # A record's `steps` counts physics steps.
  for record in results.read(RESULTS / folder):
    params, metrics = record['params'], record['metrics']
    rows[(params.get('controller', 'pid'), params['start'])] = (
        metrics['peak_edge_strain_pct'] if strain else None, metrics['captured'],
        record['steps'] * record['settings']['scene']['physics']['timestep_s'])
  return rows


def _sources():
  return {
      'mujoco_20ms': (_from_strain_runs('default'), 'every physics step'),
      'stiff_20ms': (_from_records('edges_front_20ms'), 'every physics step'),
      'stiff_10ms': (_from_records('edges_front_10ms'), 'every physics step'),
      'stiff_5ms': (_from_strain_runs('stiff_5ms', 'edges_stiff_5ms_hold4s'),
                    'every 4th physics step'),
      'stiff_2p5ms': (_from_strain_runs('stiff_2p5ms'), 'every 8th physics step'),
  }


def _base_outcomes(folder):
  return {(r['params']['controller'], r['params']['start']): r['metrics']['captured']
          for r in results.read(folder)
          if r['params']['net'] == 'edges' and r['params']['start'] % 10 == 0}


def paired(base, other):
  """(flips to capture, flips to failure, exact McNemar p) over the episodes of `base`."""
  to_capture = sum(not base[k] and other[k] for k in base)
  to_failure = sum(base[k] and not other[k] for k in base)
  flips = to_capture + to_failure
  p = stats.binomtest(to_capture, flips, 0.5).pvalue if flips else 1.0
  return to_capture, to_failure, p


def _bench():
  with open(BENCH, encoding='utf-8') as lines:
    rows = [json.loads(line) for line in lines if line.strip()]
  return {row['setting']: row for row in rows}, rows[0]['command']


def front_lines() -> list:
  """The lines of `results/front.md`, from the committed records and the bench's file."""
  bench, command = _bench()
  sources = _sources()
  base = _base_outcomes(BASE)
  default_length = statistics.mean(
      length for _, _, length in sources['mujoco_20ms'][0].values())
  lines = ['# The `edges` work-precision front (generated by front.py)', '',
           'Peak edge strain per episode (median / largest, %) on the unbiased sample (every '
           '10th start x PID and SMC, static capture under `paper`), against wall time per '
           f'episode; wall ratios per simulated second from `{command}` '
           '(`benchmarks/results/edge_front.md`).', '',
           '| setting | physics step ms | strain read | PID | SMC | episodes within 0.1 % '
           '| captured | flips to capture / to failure, McNemar p | mean episode s '
           '| wall / sim s, composer | batch | wall / episode, composer |',
           '|---|---|---|---|---|---|---|---|---|---|---|---|']
  picks = []
  for name, (rows, read) in sources.items():
    cells = []
    for controller in ('pid', 'smc'):
      strains = [s for (c, _), (s, _, _) in rows.items() if c == controller]
      cells.append(f'{statistics.median(strains):.3f} / {max(strains):.3f}')
    strains = [s for s, _, _ in rows.values()]
    length = statistics.mean(length for _, _, length in rows.values())
    to_capture, to_failure, p = paired(base, {k: c for k, (_, c, _) in rows.items()})
    composer = bench[name]['composer']['wall_ratio']
    per_episode = composer * length / default_length
    lines.append(
        f'| {name} | {PHYSICS_STEP_MS[name]:g} | {read} | {cells[0]} | {cells[1]} | '
        f'{sum(s <= 0.1 for s in strains)} of {len(strains)} | '
        f'{sum(c for _, c, _ in rows.values())} of {len(rows)} | '
        f'{to_capture} / {to_failure}, {p:.2f} | {length:.1f} | '
        f'{composer:.2f} | {bench[name]["batch, 1 thread"]["wall_ratio"]:.2f} | '
        f'{per_episode:.2f} |')
    if per_episode <= BUDGET:
      picks.append((statistics.median(strains), name))
  best = min(picks)
  replicate = paired(base, _base_outcomes(BASE.with_name(BASE.name + '_r1')))
  lines += ['', f'The base\'s 1 um replicate on the same 40 episodes: {replicate[0]} flips to '
            f'capture, {replicate[1]} to failure (McNemar p = {replicate[2]:.2f}). The '
            '`mujoco_20ms` row is the base itself.', '',
            f'Within {BUDGET:g}x `mujoco_20ms`\'s wall time per episode, the lowest median '
            f'peak strain (PID and SMC pooled) is `{best[1]}`: {best[0]:.3f} %.']
  return lines


LABELS = {'mujoco_20ms': 'before (MuJoCo\'s constraint)', 'stiff_20ms': 'stiff constraint',
          'stiff_10ms': 'stiff constraint, **the default now**', 'stiff_5ms': 'stiff constraint',
          'stiff_2p5ms': 'stiff constraint'}


def _figure(value: float) -> str:
  return f'{value:.3f}' if value < 0.1 else f'{value:.2f}'


def readme_block() -> list:
  """The study README's table between `<!-- front -->` and `<!-- /front -->`."""
  bench, _ = _bench()
  sources = _sources()
  base = _base_outcomes(BASE)
  default_length = statistics.mean(
      length for _, _, length in sources['mujoco_20ms'][0].values())
  lines = ['| setting | physics step | peak strain PID, median / largest % | SMC | within 0.1 % '
           '| captured | flips to capture / to failure, p | wall / episode |',
           '|---|---|---|---|---|---|---|---|']
  for name, (rows, _) in sources.items():
    cells = []
    for controller in ('pid', 'smc'):
      strains = [s for (c, _), (s, _, _) in rows.items() if c == controller]
      cells.append(f'{_figure(statistics.median(strains))} / {_figure(max(strains))}')
    to_capture, to_failure, p = paired(base, {k: c for k, (_, c, _) in rows.items()})
    length = statistics.mean(length for _, _, length in rows.values())
    per_episode = bench[name]['composer']['wall_ratio'] * length / default_length
    flips = 'base' if name == 'mujoco_20ms' else f'{to_capture} / {to_failure}, {p:.2f}'
    lines.append(f'| {LABELS[name]} | {PHYSICS_STEP_MS[name]:g} ms | {cells[0]} | {cells[1]} | '
                 f'{sum(s <= 0.1 for s, _, _ in rows.values())} of {len(rows)} | '
                 f'{sum(c for _, c, _ in rows.values())} of {len(rows)} | {flips} | '
                 f'{per_episode:.2f} |')
  return lines


def main():
  lines = front_lines()
  (RESULTS / 'front.md').write_text('\n'.join(lines) + '\n', encoding='utf-8')
  print('\n'.join(lines))


if __name__ == '__main__':
  main()
