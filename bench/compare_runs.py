"""Compares two static_sphere-like result files episode by episode (same controller, net, start).

Run: `python bench/compare_runs.py OTHER.jsonl [--base bench/results/static_sphere/episodes.jsonl]`.
Prints, per configuration, the capture rate of each run on the episodes they share, mean time
to capture and steps. Used for `bench/results/static_sphere_sample_cg/` (CG against Newton).
"""

from __future__ import annotations

import argparse
import collections
import json


def _load(path):
  rows = {}
  for line in open(path):
    if line.strip():
      row = json.loads(line)
      params = row['params']
      rows[(params['controller'], params['net'], params['start'])] = row
  return rows


def _mean(values):
  return sum(values) / len(values) if values else float('nan')


def main():
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('other')
  parser.add_argument('--base', default='bench/results/static_sphere/episodes.jsonl')
  args = parser.parse_args()
  base, other = _load(args.base), _load(args.other)
  groups = collections.defaultdict(list)
  for key in sorted(set(base) & set(other)):
    groups[key[:2]].append((other[key], base[key]))
  print('| controller | net | episodes | captured % (other) | captured % (base) | '
        'mean time to capture s other / base | steps other / base |')
  print('|---|---|---|---|---|---|---|')
  for (controller, net), pairs in sorted(groups.items()):
    captured = [sum(run['metrics']['captured'] for run in side) for side in zip(*pairs)]
    times = [_mean([run['metrics']['time_to_capture_s'] for run in side
                    if run['metrics']['captured']]) for side in zip(*pairs)]
    steps = [sum(run['steps'] for run in side) for side in zip(*pairs)]
    n = len(pairs)
    print(f'| {controller} | {net} | {n} | {100 * captured[0] / n:.1f} | '
          f'{100 * captured[1] / n:.1f} | {times[0]:.1f} / {times[1]:.1f} | '
          f'{steps[0]} / {steps[1]} |')


if __name__ == '__main__':
  main()
