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

Tumbling: the new default through `protocols/edges_default_tumbling.toml`, paired with the
committed `tumbling_paper` episodes of the net before its own defaults.

Run: `python studies/net_stretch/front.py` -> `results/front.md`.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import statistics

from scipy import stats

from debris_suite.evaluation import results, stats as rates

HERE = pathlib.Path(__file__).parent
RESULTS = HERE / 'results'
BENCH = HERE.parents[1] / 'benchmarks' / 'results' / 'edge_front.jsonl'
BASE = HERE.parents[1] / 'studies' / 'paper_fidelity' / 'results' / 'static_sphere_paper'
TUMBLING_BASE = HERE.parents[1] / 'studies' / 'tumbling' / 'results' / 'tumbling_paper'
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


@dataclasses.dataclass(frozen=True)
class Point:
  """One setting on the front, from its records and the bench."""

  name: str
  read: str  # How often its strain was read.
  strains: dict  # Controller -> peak strains %, one per episode.
  captured: int
  episodes: int
  flips: tuple  # (to capture, to failure, McNemar p) against the base.
  mean_length_s: float
  composer_ratio: float  # Wall per simulated second against mujoco_20ms's.
  batch_ratio: float
  per_episode_ratio: float

  @property
  def pooled_median(self) -> float:
    return statistics.median(s for values in self.strains.values() for s in values)

  @property
  def within_0p1(self) -> int:
    return sum(s <= 0.1 for values in self.strains.values() for s in values)


def front_points() -> list:
  """Every setting's `Point`, in `_sources` order."""
  bench, _ = _bench()
  sources = _sources()
  base = _base_outcomes(BASE)
  reference_length = statistics.mean(
      length for _, _, length in sources['mujoco_20ms'][0].values())
  points = []
  for name, (rows, read) in sources.items():
    length = statistics.mean(length for _, _, length in rows.values())
    composer = bench[name]['composer']['wall_ratio']
    points.append(Point(
        name, read, {controller: [s for (c, _), (s, _, _) in rows.items() if c == controller]
                     for controller in ('pid', 'smc')},
        sum(c for _, c, _ in rows.values()), len(rows),
        paired(base, {k: c for k, (_, c, _) in rows.items()}), length, composer,
        bench[name]['batch, 1 thread']['wall_ratio'], composer * length / reference_length))
  return points


def _spread(values, figure) -> str:
  return f'{figure(statistics.median(values))} / {figure(max(values))}'


def front_lines() -> list:
  """The lines of `results/front.md`, from the committed records and the bench's file."""
  _, command = _bench()
  points = front_points()
  lines = ['# The `edges` work-precision front (generated by front.py)', '',
           'Peak edge strain per episode (median / largest, %) on the unbiased sample (every '
           '10th start x PID and SMC, static capture under `paper`), against wall time per '
           f'episode; wall ratios per simulated second from `{command}` '
           '(`benchmarks/results/edge_front.md`).', '',
           '| setting | physics step ms | strain read | PID | SMC | episodes within 0.1 % '
           '| captured | flips to capture / to failure, McNemar p | mean episode s '
           '| wall / sim s, composer | batch | wall / episode, composer |',
           '|---|---|---|---|---|---|---|---|---|---|---|---|']
  three = '{:.3f}'.format
  for point in points:
    to_capture, to_failure, p = point.flips
    lines.append(
        f'| {point.name} | {PHYSICS_STEP_MS[point.name]:g} | {point.read} | '
        f'{_spread(point.strains["pid"], three)} | {_spread(point.strains["smc"], three)} | '
        f'{point.within_0p1} of {point.episodes} | {point.captured} of {point.episodes}, '
        f'{rates.format_rate(point.captured, point.episodes)} | '
        f'{to_capture} / {to_failure}, {p:.2f} | {point.mean_length_s:.1f} | '
        f'{point.composer_ratio:.2f} | {point.batch_ratio:.2f} | '
        f'{point.per_episode_ratio:.2f} |')
  best = min((point.pooled_median, point.name) for point in points
             if point.per_episode_ratio <= BUDGET)
  replicate = paired(_base_outcomes(BASE), _base_outcomes(BASE.with_name(BASE.name + '_r1')))
  lines += ['', f'The base\'s 1 um replicate on the same 40 episodes: {replicate[0]} flips to '
            f'capture, {replicate[1]} to failure (McNemar p = {replicate[2]:.2f}). The '
            '`mujoco_20ms` row is the base itself.', '',
            f'Within {BUDGET:g}x `mujoco_20ms`\'s wall time per episode, the lowest median '
            f'peak strain (PID and SMC pooled) is `{best[1]}`: {best[0]:.3f} %.']
  return lines


def _tumbling_key(record):
  params = record['params']
  return (params['controller'], params['spin_deg_s'], params['alpha_deg'], params['beta_deg'])


def _tumbling_rows():
  """Per controller: (episodes, peak strains, captured, base captured, paired flips)."""
  new = {_tumbling_key(r): r['metrics'] for r in results.read(RESULTS / 'edges_default_tumbling')}
  base = {_tumbling_key(r): r['metrics']['captured'] for r in results.read(TUMBLING_BASE)
          if r['params']['net'] == 'edges' and _tumbling_key(r) in new}
  for controller in ('pid', 'smc'):
    keys = [k for k in new if k[0] == controller]
    yield (controller, len(keys), [new[k]['peak_edge_strain_pct'] for k in keys],
           sum(new[k]['captured'] for k in keys), sum(base[k] for k in keys),
           paired({k: base[k] for k in keys}, {k: new[k]['captured'] for k in keys}))


def _net_rows():
  """Per (net, controller) at the defaults: (episodes, peak strains %, penetrations mm)."""
  folders = {'edges': ['edges_front_10ms'], 'shell': ['nets_strain_sample'],
             'elasticity': ['nets_strain_sample']}
  for net, names in folders.items():
    records = [r for name in names for r in results.read(RESULTS / name)
               if r['params']['net'] == net]
    for controller in ('pid', 'smc'):
      chosen = [r['metrics'] for r in records if r['params']['controller'] == controller]
      yield (net, controller, len(chosen), [m['peak_edge_strain_pct'] for m in chosen],
             [m['peak_penetration_mm'] for m in chosen])


def nets_block() -> list:
  """Every net at its defaults: the study README's `<!-- nets -->` table and front.md's."""
  lines = ['| net | controller | episodes | peak edge strain median / largest % | within 0.1 % '
           '| deepest penetration median / largest mm |', '|---|---|---|---|---|---|']
  for net, controller, count, strains, depths in _net_rows():
    lines.append(f'| {net} | {controller.upper()} | {count} | {_spread(strains, _figure)} | '
                 f'{sum(s <= 0.1 for s in strains)} | {_spread(depths, "{:.1f}".format)} |')
  return lines


def tumbling_readme_block() -> list:
  """The study README's table between `<!-- tumbling -->` and `<!-- /tumbling -->`."""
  lines = ['| controller | peak strain median / largest % | within 0.1 % | captured, new / '
           'before | flips to capture / to failure, p |', '|---|---|---|---|---|']
  for controller, count, strains, captured, before, (up, down, p) in _tumbling_rows():
    lines.append(f'| {controller.upper()} | {_spread(strains, "{:.3f}".format)} | '
                 f'{sum(s <= 0.1 for s in strains)} of {count} | '
                 f'{rates.format_rate(captured, count)} / {rates.format_rate(before, count)} | '
                 f'{up} / {down}, {p:.2f} |')
  return lines


def tumbling_lines() -> list:
  """The new default through the tumbling sample (`protocols/edges_default_tumbling.toml`),
  paired with the committed `tumbling_paper` run of the net before its own defaults."""
  lines = ['', '## Tumbling: the `edges` default through 48 tumbling captures', '',
           '`protocols/edges_default_tumbling.toml` (spin 1, 2, 3 deg/s x alpha 30, 60 deg x 4 '
           'beta x PID and SMC, `paper`) against the same episodes of the committed '
           '`studies/tumbling/results/tumbling_paper` (the net before its own defaults; its '
           'records predate the strain).', '',
           '| controller | episodes | peak strain median / largest % | within 0.1 % | captured '
           '| base captured | flips to capture / to failure, McNemar p |',
           '|---|---|---|---|---|---|---|']
  for controller, count, strains, captured, before, (up, down, p) in _tumbling_rows():
    lines.append(f'| {controller} | {count} | {_spread(strains, "{:.3f}".format)} | '
                 f'{sum(s <= 0.1 for s in strains)} | {rates.format_rate(captured, count)} | '
                 f'{rates.format_rate(before, count)} | '
                 f'{up} / {down}, {p:.2f} |')
  return lines


LABELS = {'mujoco_20ms': 'before (MuJoCo\'s constraint)', 'stiff_20ms': 'stiff constraint',
          'stiff_10ms': 'stiff constraint, **the default now**', 'stiff_5ms': 'stiff constraint',
          'stiff_2p5ms': 'stiff constraint'}


def _figure(value: float) -> str:
  return f'{value:.3f}' if value < 0.1 else f'{value:.2f}'


def readme_block() -> list:
  """The study README's table between `<!-- front -->` and `<!-- /front -->`."""
  lines = ['| setting | physics step | peak strain PID, median / largest % | SMC | within 0.1 % '
           '| captured | flips to capture / to failure, p | wall / episode |',
           '|---|---|---|---|---|---|---|---|']
  for point in front_points():
    to_capture, to_failure, p = point.flips
    flips = 'base' if point.name == 'mujoco_20ms' else f'{to_capture} / {to_failure}, {p:.2f}'
    lines.append(f'| {LABELS[point.name]} | {PHYSICS_STEP_MS[point.name]:g} ms | '
                 f'{_spread(point.strains["pid"], _figure)} | '
                 f'{_spread(point.strains["smc"], _figure)} | '
                 f'{point.within_0p1} of {point.episodes} | '
                 f'{point.captured} of {point.episodes}, '
                 f'{rates.format_rate(point.captured, point.episodes)} | {flips} | '
                 f'{point.per_episode_ratio:.2f} |')
  return lines


def all_lines() -> list:
  """The whole of `results/front.md`."""
  return (front_lines() + tumbling_lines() +
          ['', '## Every net at its defaults', '',
           'The unbiased sample (every 10th start x PID and SMC, static, `paper`): `edges` from '
           '`edges_front_10ms` (its default), `shell` and `elasticity` from '
           '`nets_strain_sample`.', ''] + nets_block())


def main():
  lines = all_lines()
  (RESULTS / 'front.md').write_text('\n'.join(lines) + '\n', encoding='utf-8')
  print('\n'.join(lines))


if __name__ == '__main__':
  main()
