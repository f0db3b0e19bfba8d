"""Compares two runs of the same episodes, configuration by configuration, against the chaos band.

Run: `python bench/compare_runs.py OTHER --base BASE [--replicate BASE_REPLICATE] [--out F.md]`,
each a results folder or an `episodes.jsonl`. Episodes are paired by what makes them the same
episode (controller, net, start, start set, spin, alpha, beta, distance); what differs (the
guidance, its overrides, a replicate shift, solver settings, the spin axis: `tumbling_paper`
against `tumbling_paper_long_axis` pairs their cells) is the treatment. Per
configuration it prints each run's capture rate with its 95 % Wilson interval, how many
outcomes flip, and the verdict of `debris_suite.evaluation.stats.compare`: the runs differ
only if the intervals do not overlap and, when a replicate of the base is given (the same
starts moved by 1 um), the change in captures exceeds the replicate's own flips.
"""

from __future__ import annotations

import argparse
import collections
import pathlib

from debris_suite.evaluation import results, stats
from debris_suite.suite import registry

IDENTITY = ('controller', 'net', 'start', 'start_set', 'spin_deg_s', 'alpha_deg', 'beta_deg',
            'start_distance_m')


def _identity(value):
  return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


def load(path) -> dict:
  """Episode identity -> record, from a results folder (SQLite or JSONL) or a JSONL file."""
  path = pathlib.Path(path)
  records = results.read(path) if path.is_dir() else results.read_jsonl(path)
  keyed = {}
  for record in records:
    params = registry.full_params(record['task'], record['params'])  # Defaults filled in.
    keyed[tuple(_identity(params.get(k)) for k in IDENTITY)] = record
  return keyed


def _mean(values, spec) -> str:
  """The mean formatted with `spec`, or '-' when there is nothing to average (no capture)."""
  return format(sum(values) / len(values), spec) if values else '-'


def _row(controller: str, net: str, keys, base: dict, other: dict, replicate) -> str:
  """One table row over the episodes `keys` (one configuration, or a controller's nets)."""
  a = [bool(base[k]['metrics']['captured']) for k in keys]
  b = [bool(other[k]['metrics']['captured']) for k in keys]
  band = (sum(bool(replicate[k]['metrics']['captured']) != x for k, x in zip(keys, a))
          if replicate else None)
  result = stats.compare(a, b, band)
  gained = sum(y and not x for x, y in zip(a, b))
  fuel = [_mean([run[k]['metrics']['total_propellant_kg'] for k in keys
                 if run[k]['metrics']['captured']], '.2f') for run in (base, other)]
  time = [_mean([run[k]['metrics']['time_to_capture_s'] for k in keys
                 if run[k]['metrics']['captured']], '.0f') for run in (base, other)]
  return (f'| {controller} | {net} | {len(keys)} | '
          f'{stats.format_rate(result.captured_a, len(keys))} | '
          f'{stats.format_rate(result.captured_b, len(keys))} | '
          f'{gained} / {result.flips - gained} | '
          f'{fuel[0]} / {fuel[1]} | {time[0]} / {time[1]} | {result.verdict} |')


def table(base: dict, other: dict, replicate: dict | None = None) -> str:
  """The comparison as a markdown table, one row per (controller, net), and per controller
  over all its nets when it has several."""
  shared = sorted(set(base) & set(other) & (set(replicate) if replicate else set(base)),
                  key=repr)
  groups = collections.defaultdict(list)
  for key in shared:
    groups[key[:2]].append(key)
  lines = ['| controller | net | episodes | base captured | other captured | '
           'flips: captured only in other / only in base | '
           'mean propellant kg base / other | mean time s base / other | verdict |',
           '|---|---|---|---|---|---|---|---|---|']
  for controller in sorted({c for c, _ in groups}):
    nets = sorted(n for c, n in groups if c == controller)
    for net in nets:
      lines.append(_row(controller, net, groups[controller, net], base, other, replicate))
    if len(nets) > 1:
      pooled = [k for net in nets for k in groups[controller, net]]
      lines.append(_row(controller, 'all', pooled, base, other, replicate))
  return '\n'.join(lines)


def unchanged(base: dict, other: dict) -> str:
  """A line: how many paired episodes have exactly the same metrics in both runs.

  Where a change touches only some episodes (moving a part of Envisat the net never meets,
  say), those it does not touch rerun bit-identically; this counts them.
  """
  shared = set(base) & set(other)
  same = sum(base[k]['metrics'] == other[k]['metrics'] for k in shared)
  return (f'Unchanged: {same} of {len(shared)} paired episodes have the same metrics in both '
          'runs, to the bit.')


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('other')
  parser.add_argument('--base', default='bench/results/static_sphere/episodes.jsonl')
  parser.add_argument('--replicate', help='the base run moved by a replicate shift')
  parser.add_argument('--out', help='also write the table to this file')
  parser.add_argument('--unchanged', action='store_true',
                      help='add how many paired episodes have identical metrics')
  args = parser.parse_args()
  base, other = load(args.base), load(args.other)
  text = table(base, other, load(args.replicate) if args.replicate else None)
  if args.unchanged:
    text += '\n\n' + unchanged(base, other)
  print(text)
  if args.out:
    pathlib.Path(args.out).write_text(text + '\n')


if __name__ == '__main__':
  main()
