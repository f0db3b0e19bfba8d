"""Which parts of Envisat the net touches: steps in contact with each part, per episode.

Run: `python studies/solar_array_placement/target_contacts.py [--array-offset 0 1.3]
[--controller pid smc] [--every 10]` -> `studies/solar_array_placement/target_contacts.md`. For
every `--every`-th start of the 200-point lattice, static_capture from 5 m on the edges net
under `paper` guidance with the spread between neighbours (`static_sphere_array_offset`'s
settings), one episode per array offset (`envisat.array_offset_m`) and controller, run to its
end in the composer environment. Per episode: captured or not, the control steps, and in how
many of them the net (any node) touches each of Envisat's parts (MuJoCo's contacts after the
step); then, per offset and controller, the episodes that touched the array or its boom at all,
and the captures in which the net touched neither the bus nor the ASAR antenna (it held the
array). The capture test under `paper` also counts a node within 0.1 m of the target as
touching (`capture.contact_distance_m`), so a capture can show few steps of MuJoCo contact.

It says whether the array's placement can matter to capture: the array spans x = -21 to
-7 m, the bus -5 to 5 m, and a 12 m net is centred on Envisat's centre of mass.
"""

from __future__ import annotations

import argparse
import pathlib

import debris_suite
from debris_suite.evaluation import report
from debris_suite.entities import debris
from debris_suite.runners import episode as episode_loop

OUT = pathlib.Path(__file__).resolve().parent / 'target_contacts.md'
PARTS = ('bus', 'asar_antenna') + debris.ARRAY_PARTS


class _PartContacts(episode_loop.Observer):
  """Counts, after each step, the parts of Envisat the net touches."""

  def __init__(self, part_of: dict):
    self.part_of, self.touched = part_of, dict.fromkeys(PARTS, 0)

  def step(self, env, timestep, steps):
    data = env.physics.data
    # The net is the scene's flex: its contacts name the flex on one side (geom -1 there);
    # a satellite touching Envisat is a geom-geom contact and is not counted.
    parts = {self.part_of.get(int(g)) for c in data.contact[:data.ncon] if max(c.flex) >= 0
             for g in c.geom}
    for part in parts - {None}:
      self.touched[part] += 1


def episode(start: int, controller: str, array_offset_m: float) -> dict:
  """One episode's contact steps per part."""
  env = debris_suite.load('static_capture', seed=0, start=start, net='edges',
                          controller=controller, guidance='paper',
                          **{'capture.spread': 'adjacent',
                             'envisat.array_offset_m': array_offset_m})
  model = env.physics.model
  part_of = {i: model.geom(i).name.split('/')[-1] for i in range(model.ngeom)}
  counter = _PartContacts({i: name for i, name in part_of.items() if name in PARTS})
  result = episode_loop.run_episode(env, debris_suite.make_agent(env), observers=[counter])
  return dict(start=start, captured=result.metrics['captured'], steps=result.steps,
              **counter.touched)


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('--array-offset', type=float, nargs='+', default=[0.0, 1.3],
                      help='envisat.array_offset_m values, m (default: 0 1.3)')
  parser.add_argument('--controller', nargs='+', default=['pid', 'smc'],
                      choices=['pid', 'smc'])
  parser.add_argument('--every', type=int, default=10, help='every N-th start (default 10)')
  parser.add_argument('--out', default=str(OUT))
  args = parser.parse_args()
  if not 1 <= args.every <= 200:
    parser.error(f'--every must be in [1, 200], got {args.every}')
  starts = range(0, 200, args.every)
  header = '| start | captured | control steps | ' + ' | '.join(
      f'steps touching {p}' for p in PARTS) + ' |'
  intro = ['# Which parts of Envisat the net touches', '',
           f'`python studies/solar_array_placement/target_contacts.py --array-offset '
           f'{" ".join(f"{o:g}" for o in args.array_offset)} --controller '
           f'{" ".join(args.controller)} --every {args.every}`: starts {starts.start}, '
           f'{starts.start + args.every}, ... of the lattice, edges net, `paper` guidance, '
           'spread between neighbours; steps in which any net node touches each part.', '']
  lines = []
  summary = ['| array offset m | controller | episodes | touching the array or boom | '
             'captured | captured touching neither the bus nor the antenna |',
             '|---|---|---|---|---|---|']
  for offset in args.array_offset:
    for controller in args.controller:
      rows = [episode(k, controller, offset) for k in starts]
      lines += [f'## array offset {offset:g} m, {controller.upper()}', '', header,
                '|---' * (3 + len(PARTS)) + '|']
      lines += [f'| {r["start"]} | {r["captured"]} | {r["steps"]} | ' +
                ' | '.join(str(r[p]) for p in PARTS) + ' |' for r in rows]
      lines.append('')
      on_array = sum(any(r[p] for p in debris.ARRAY_PARTS) for r in rows)
      array_only = sum(r['captured'] and not r['bus'] and not r['asar_antenna'] for r in rows)
      summary.append(f'| {offset:g} | {controller.upper()} | {len(rows)} | {on_array} | '
                     f'{sum(r["captured"] for r in rows)} | {array_only} |')
  text = '\n'.join(intro + summary + [''] + lines) + '\n'
  report.publish(text, args.out)


if __name__ == '__main__':
  main()
