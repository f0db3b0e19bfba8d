"""Which capture condition a run's failed episodes miss: a trace of their capture phase.

Run: `python studies/failure_anatomy/trace_failures.py FOLDER --controller smc [--count 4]
[--captured] [--where alpha_deg=0 ...] [--out F.md]`. Picks `count` failed episodes of the
controller (with `--captured`: captured ones, for comparison; with `--where`: only those whose
parameters match), evenly in the order of their parameters (the start index, or spin, alpha and
beta for tumbling; not by how they ended), reruns each in the composer environment
(bit-identical to the stored run) and, over the last 300 s of its capture phase, gives the
share of steps each of the paper's capture conditions held (contact, the four satellites within
8 m of each other, barycentre speeds within 0.1 m/s), the satellites' spread, the relative
speed, the longest hold and the mean thrust per satellite. At the episode's last step it also
gives where the net's centre (the nodes' mean) lies in Envisat's body frame: along the bus axis
(x, m from the bus's middle; the bus is 10 m long) and over which faces ('broadside' over a
long face, 'end' beyond an end face), against `studies/spread_rule/spread_geometry.py`'s bound:
a 12 m net centred broadside cannot bring its corners within 8 m.
"""

from __future__ import annotations

import argparse
import pathlib

import mujoco
import numpy as np

import debris_suite
from debris_suite import geometry
from debris_suite.entities import debris
from debris_suite.evaluation import compare, record_names
from debris_suite.evaluation.report import distinct

CAPTURING = 2  # fsm phase index.
WINDOW_S = 300.0


ORDER = ('start', 'spin_deg_s', 'alpha_deg', 'beta_deg')


def label(params) -> str:
  """The start index, or 'spin/alpha/beta' (deg/s, deg, deg) for a tumbling episode."""
  if 'start' in params:
    return str(params['start'])
  return '/'.join(f'{params[key]:g}' for key in ORDER[1:] if key in params)


def order(record) -> tuple:
  return tuple(record['params'].get(key, 0) for key in ORDER)


def matches(params, where: dict) -> bool:
  """Whether every KEY=VALUE of `where` holds (numbers compared as numbers)."""
  for key, value in where.items():
    if key not in params:
      return False
    have = params[key]
    try:
      if float(have) != float(value):
        return False
    except (TypeError, ValueError):
      if str(have) != value:
        return False
  return True


def parse_where(items, parser) -> dict:
  where = {}
  for item in items:
    key, sep, value = item.partition('=')
    if not sep or not key or not value:
      parser.error(f'--where takes KEY=VALUE, got {item!r}')
    where[key] = value
  return where


def _net_centre_on_bus(observation) -> tuple[float, str]:
  """The net centre's body-frame x (m) and whether it lies over a long face or an end."""
  rotation = np.zeros(9)
  mujoco.mju_quat2Mat(rotation, observation['target_orientation'])
  centre = observation['node_positions'].mean(axis=0) - observation['target_position']
  body = rotation.reshape(3, 3).T @ centre
  length, _, height = debris.envisat_geometry()['parts']['bus']['size_m']  # Square section.
  half_length, half_width = length / 2, height / 2
  end = abs(body[0]) / half_length > max(abs(body[1]), abs(body[2])) / half_width
  return float(body[0]), 'end' if end else 'broadside'


def trace(record) -> dict:
  """The capture-phase summary of one stored episode, rerun."""
  params = record_names.translated(record)['params']  # Stored with older names.
  env = debris_suite.load(record['task'], seed=record['seed'], **params)
  agent = debris_suite.make_agent(env)
  task, timestep = env.task, env.reset()
  samples = []
  while not timestep.last():
    timestep = env.step(agent(timestep))
    physics, logic = env.physics, task.logic
    qpos = physics.data.qpos[None]
    met = logic.conditions(qpos, physics.data.qvel[None], physics.model.body_mass[None])
    corners = task.dynamics.spacecraft.index.positions(qpos)[:, task.dynamics.corner_rows]
    samples.append((physics.data.time, task.phase, bool(met.touching[0]),
                    float(met.spread_m[0]), float(met.relative_speed_m_s[0]),
                    int(logic.state.hold[0]),
                    float(np.linalg.norm(task.dynamics.thrust_n, axis=-1).mean()),
                    float(geometry.spread(corners, 'pairwise')[0]),
                    bool(met.close[0]), bool(met.slow[0])))
  along_m, over = _net_centre_on_bus(timestep.observation)
  a = np.array(samples, dtype=float)
  phase = a[a[:, 1] == CAPTURING]
  last = phase[phase[:, 0] > phase[-1, 0] - WINDOW_S] if len(phase) else a[-1:]
  return dict(start=label(record['params']), net=record['params']['net'],
              band=compare.band(record['metrics']['start_position_m']),
              capturing_s=len(phase) * task.control_timestep,
              contact=last[:, 2].mean(),
              close=last[:, 8].mean(), slow=last[:, 9].mean(),
              spread=(last[:, 3].min(), last[:, 3].mean()), speed=last[:, 4].mean(),
              hold=int(a[:, 5].max()), thrust=last[:, 6].mean(), along=along_m, over=over,
              pairwise_end=a[-1, 7],
              retries=record['metrics']['retries'], phase=record['metrics']['phase'],
              captured=bool(task.logic.captured[0]))


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('folder')
  parser.add_argument('--controller', default='smc', choices=('pid', 'smc'))
  parser.add_argument('--count', type=int, default=4)
  parser.add_argument('--captured', action='store_true',
                      help='trace captured episodes instead of failed ones')
  parser.add_argument('--where', nargs='+', default=[], metavar='KEY=VALUE',
                      help='only episodes with these parameters, e.g. alpha_deg=0 net=shell')
  parser.add_argument('--out', help='markdown file (default: print only)')
  args = parser.parse_args()
  if args.count < 1:
    parser.error(f'--count must be at least 1, got {args.count}')
  if not pathlib.Path(args.folder).exists():
    parser.error(f'folder: no results folder or episodes.jsonl at {args.folder}')
  where = parse_where(args.where, parser)
  kind = 'captured' if args.captured else 'failed'
  records = compare.load(args.folder)
  known = set().union(*(r['params'] for r in records.values()))
  for key in where:
    if key not in known:
      parser.error(f'--where: no parameter {key!r} in {args.folder} '
                   f'(it has {", ".join(sorted(known))})')
  # Copies (every beta at alpha 0 is one episode) are traced once.
  failed = sorted(distinct([
      r for r in records.values() if r['params']['controller'] == args.controller
      and r['metrics']['captured'] == args.captured and matches(r['params'], where)]),
      key=order)
  if not failed:
    raise SystemExit(f'no {kind} {args.controller} episodes in {args.folder}'
                     + (f' with {" ".join(args.where)}' if where else ''))
  picked = failed[::max(1, len(failed) // args.count)][:args.count]
  lines = [f'# {kind.capitalize()} {args.controller.upper()} episodes of '
           f'{pathlib.Path(args.folder).name}, traced ({len(picked)} of {len(failed)})', '',
           f'`python studies/failure_anatomy/trace_failures.py {args.folder} '
           f'--controller {args.controller} '
           f'--count {args.count}{" --captured" if args.captured else ""}'
           f'{" --where " + " ".join(args.where) if where else ""}`. Shares of steps '
           f'over the last {WINDOW_S:g} s of the capture phase; the spread as the run\'s '
           'capture test measures it (`capture.spread`); the net centre at the last step, in '
           'Envisat\'s body frame.', '',
           f'| {"start" if "start" in picked[0]["params"] else "spin / alpha / beta"} | net | '
           'from | retries | phase at the end | s capturing | contact | satellites within 8 m | '
           'speeds within 0.1 m/s | spread m min / mean | relative speed m/s | longest hold '
           '(steps) | thrust N per satellite | net centre along the bus m | over | '
           'captured on rerun | spread over every pair at the end m |',
           '|---' * 17 + '|']
  for record in picked:
    t = trace(record)
    lines.append(f'| {t["start"]} | {t["net"]} | {t["band"]} | {t["retries"]} | '
                 f'{t["phase"]} | {t["capturing_s"]:.0f} | '
                 f'{t["contact"]:.2f} | {t["close"]:.2f} | {t["slow"]:.2f} | '
                 f'{t["spread"][0]:.2f} / {t["spread"][1]:.2f} | {t["speed"]:.3f} | '
                 f'{t["hold"]} | {t["thrust"]:.1f} | {t["along"]:+.2f} | {t["over"]} | '
                 f'{t["captured"]} | {t["pairwise_end"]:.2f} |')
    print(lines[-1], flush=True)
  if args.out:
    pathlib.Path(args.out).write_text('\n'.join(lines) + '\n')


if __name__ == '__main__':
  main()
