"""Which capture condition a run's failed episodes miss: a trace of their capture phase.

Run: `python bench/trace_failures.py FOLDER --controller smc [--count 4] [--out F.md]`.
Picks `count` failed episodes of the controller, evenly by start index (not by how they
failed), reruns each in the composer environment (bit-identical to the stored run) and,
over the last 300 s of its capture phase, gives the share of steps each of the paper's
capture conditions held (contact, the four satellites within 8 m of each other, barycentre
speeds within 0.1 m/s), the satellites' spread, the relative speed, the longest hold and the
mean thrust per satellite.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import compare_runs  # noqa: E402  (bench helper)
import paper_findings  # noqa: E402  (bench helper)

import debris_suite  # noqa: E402
from debris_suite.suite import capture  # noqa: E402

CAPTURING = 2  # fsm phase index.
WINDOW_S = 300.0


def trace(record) -> dict:
  """The capture-phase summary of one stored episode, rerun."""
  env = debris_suite.load(record['task'], seed=record['seed'], **record['params'])
  agent = debris_suite.make_agent(env)
  task, timestep = env.task, env.reset()
  criteria, samples = task.settings.criteria, []
  while not timestep.last():
    timestep = env.step(agent(timestep))
    physics, logic = env.physics, task._logic  # pylint: disable=protected-access
    index = task.dynamics.spacecraft.index
    qpos, qvel = physics.data.qpos[None], physics.data.qvel[None]
    positions, velocities = index.positions(qpos), index.velocities(qvel)
    masses = index.masses(physics.model.body_mass[None])
    corners = positions[:, task.dynamics.spacecraft.corner_rows]
    net_velocity = (masses[:, 1:, None] * velocities[:, 1:]).sum(1) / masses[:, 1:].sum(1)
    relative = float(np.linalg.norm(net_velocity - velocities[:, 0], axis=-1)[0])
    touching = bool(logic.in_contact[0]) or (
        criteria.contact_distance_m is not None
        and float(logic.net_distance(qpos)[0]) <= criteria.contact_distance_m)
    samples.append((physics.data.time, task.phase, touching,
                    float(capture.satellite_spread(corners)[0]), relative,
                    int(logic.state.hold[0]),
                    float(np.linalg.norm(task.dynamics.thrust_n, axis=-1).mean())))
  a = np.array(samples, dtype=float)
  phase = a[a[:, 1] == CAPTURING]
  last = phase[phase[:, 0] > phase[-1, 0] - WINDOW_S] if len(phase) else a[-1:]
  return dict(start=record['params']['start'], net=record['params']['net'],
              band=paper_findings.band(record['metrics']['start_position_m']),
              capturing_s=len(phase) * task.control_timestep,
              contact=last[:, 2].mean(),
              close=(last[:, 3] <= criteria.max_satellite_spread_m).mean(),
              slow=(last[:, 4] <= criteria.max_relative_speed_m_s).mean(),
              spread=(last[:, 3].min(), last[:, 3].mean()), speed=last[:, 4].mean(),
              hold=int(a[:, 5].max()), thrust=last[:, 6].mean(),
              captured=bool(task._logic.captured[0]))  # pylint: disable=protected-access


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('folder')
  parser.add_argument('--controller', default='smc', choices=('pid', 'smc'))
  parser.add_argument('--count', type=int, default=4)
  parser.add_argument('--out', help='markdown file (default: print only)')
  args = parser.parse_args()
  if args.count < 1:
    parser.error(f'--count must be at least 1, got {args.count}')
  if not pathlib.Path(args.folder).exists():
    parser.error(f'folder: no results folder or episodes.jsonl at {args.folder}')
  failed = sorted((r for r in compare_runs.load(args.folder).values()
                   if r['params']['controller'] == args.controller
                   and not r['metrics']['captured']), key=lambda r: r['params']['start'])
  if not failed:
    raise SystemExit(f'no failed {args.controller} episodes in {args.folder}')
  picked = failed[::max(1, len(failed) // args.count)][:args.count]
  lines = [f'# Failed {args.controller.upper()} episodes of {pathlib.Path(args.folder).name}, '
           f'traced ({len(picked)} of {len(failed)})', '',
           f'`python bench/trace_failures.py {args.folder} --controller {args.controller} '
           f'--count {args.count}`. Shares of steps over the last {WINDOW_S:g} s of the '
           'capture phase.', '',
           '| start | net | from | s capturing | contact | satellites within 8 m | '
           'speeds within 0.1 m/s | spread m min / mean | relative speed m/s | longest hold '
           '(steps) | thrust N per satellite | captured on rerun |',
           '|---' * 12 + '|']
  for record in picked:
    t = trace(record)
    lines.append(f'| {t["start"]} | {t["net"]} | {t["band"]} | {t["capturing_s"]:.0f} | '
                 f'{t["contact"]:.2f} | {t["close"]:.2f} | {t["slow"]:.2f} | '
                 f'{t["spread"][0]:.2f} / {t["spread"][1]:.2f} | {t["speed"]:.3f} | '
                 f'{t["hold"]} | {t["thrust"]:.1f} | {t["captured"]} |')
    print(lines[-1], flush=True)
  if args.out:
    pathlib.Path(args.out).write_text('\n'.join(lines) + '\n')


if __name__ == '__main__':
  main()
