"""What a stiffer `edges` net costs: wall time of the edge settings on the work-precision
front (`studies/net_stretch/front.py` joins it with the strain the records measured), side by
side in one run.

Each setting runs the same episodes (the `edges` net, guidance `paper`, PID and SMC alternating,
static_capture from starts 0, 10, ...) for a fixed simulated time through the composer
environment (one episode at a time, as `debris-suite run`) and through the batch runner (all
in one batch, one thread, as a sweep), settings interleaved round by round so all see the same
machine; the best round of each is kept. The figure is control steps per wall second (a control
step is 20 ms of simulated time at every setting), so a setting's wall time per simulated
second against the reference's (the `edges` net before it had its own defaults) is the ratio
of the rates.

Run: `python benchmarks/edge_front.py [--episodes 4] [--seconds 40] [--rounds 3]`.
Writes `benchmarks/results/edge_front.{md,jsonl}`.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import _output
import throughput

from debris_suite.runners import batch

STIFF = {'net.edge_timeconst_s': 0.001, 'net.edge_impedance_min': 0.999,
         'net.edge_impedance_max': 0.9999}
CONTROL_TIMESTEP_S = 0.02
# The front's settings, by name (studies/net_stretch/front.py reads the same names), each
# spelled out whatever today's defaults: `mujoco_20ms` is the `edges` net before it had its
# own defaults (MuJoCo's constraint defaults at the paper's 20 ms step), the reference of
# every ratio; `stiff_10ms` is its default since (`scene.MATERIAL_DEFAULTS`).
REFERENCE = 'mujoco_20ms'
SETTINGS = {
    REFERENCE: {'physics_timestep_s': 0.02, 'net.edge_timeconst_s': 0.02,
                'net.edge_impedance_min': 0.9, 'net.edge_impedance_max': 0.95},
    'stiff_20ms': {**STIFF, 'physics_timestep_s': 0.02},
    'stiff_10ms': {**STIFF, 'physics_timestep_s': 0.01},
    'stiff_5ms': {**STIFF, 'physics_timestep_s': 0.005},
    'stiff_2p5ms': {**STIFF, 'physics_timestep_s': 0.0025},
}


def _specs(settings, episodes, seconds):
  return [batch.EpisodeSpec.make('static_capture', seed=0, net='edges', guidance='paper',
                                 controller=('pid', 'smc')[k % 2], time_limit_s=seconds,
                                 start=10 * k, **settings) for k in range(episodes)]


def _batch(specs):
  start = time.perf_counter()
  outcomes = list(batch.run(specs, nsim=len(specs), nthread=1))
  physics_steps = sum(o.steps for o in outcomes)  # The batch runner counts physics steps.
  timestep_s = specs[0].settings()[0].physics.timestep_s
  return physics_steps * timestep_s / CONTROL_TIMESTEP_S / (time.perf_counter() - start)


def main():
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('--episodes', type=int, default=4)
  parser.add_argument('--seconds', type=float, default=40.0, help='simulated s per episode')
  parser.add_argument('--rounds', type=int, default=3)
  args = parser.parse_args()
  runners = (('composer', throughput._composer),  # pylint: disable=protected-access
             ('batch, 1 thread', _batch))
  rates = {(name, runner): [] for name in SETTINGS for runner, _ in runners}
  for _ in range(args.rounds):
    for name, settings in SETTINGS.items():
      specs = _specs(settings, args.episodes, args.seconds)
      for runner, run in runners:
        rates[(name, runner)].append(run(specs))
  command = (f'python benchmarks/edge_front.py --episodes {args.episodes} --seconds '
             f'{args.seconds:g} --rounds {args.rounds}')
  rows = []
  for name, settings in SETTINGS.items():
    row = {'setting': name, 'overrides': settings}
    for runner, _ in runners:
      best = max(rates[(name, runner)])
      row[runner] = {'steps_per_s': best,
                     'wall_ratio': max(rates[(REFERENCE, runner)]) / best}
    rows.append(row)
  lines = ['# What a stiffer `edges` net costs', '',
           f'Made by `{command}` on {os.cpu_count()} cores: control steps (20 ms) per wall '
           f'second, {args.episodes} episodes of {args.seconds:g} simulated s per setting '
           '(the `edges` net, `paper`, PID and SMC alternating, starts 0, 10, ...), '
           'interleaved round by round, the best round of each; the ratio is the wall time '
           f'per simulated second against `{REFERENCE}`\'s (the `edges` net before it had its '
           'own defaults; `stiff_10ms` is its default since).', '',
           '| setting | overrides | composer, steps/s | ratio | batch (1 thread), steps/s '
           '| ratio |', '|---|---|---|---|---|---|']
  for row in rows:
    composer, batched = row['composer'], row['batch, 1 thread']
    lines.append(f"| {row['setting']} | `{json.dumps(row['overrides'])}` | "
                 f"{composer['steps_per_s']:.0f} | {composer['wall_ratio']:.2f} | "
                 f"{batched['steps_per_s']:.0f} | {batched['wall_ratio']:.2f} |")
  path = _output.default_path('edge_front')
  _output.publish(lines, path)
  with open(os.path.splitext(path)[0] + '.jsonl', 'w', encoding='utf-8') as out:
    for row in rows:
      out.write(json.dumps({**row, 'command': command}) + '\n')


if __name__ == '__main__':
  main()
