"""Where a capture's propellant goes: propellant, time and thrust per phase of the state machine.

Run: `python studies/propellant_phases/propellant_phases.py [--every 20] [--guidance paper]
[--spread adjacent]` -> `studies/propellant_phases/propellant_phases.md`. For every
`--every`-th start of the 200-point lattice, each net and both controllers, one static_capture
episode from 5 m in the composer environment, run to its end. Each control step's propellant
(summed over the four satellites) is put down to the phase the step was taken in (the phase the
agent's corner targets came from): orienting, approaching, capturing while the corners close,
and capturing while the net is held (`fsm.envelop_spread_m`: the corner targets frozen, the
paper's thrust "reaching zero"). Per controller, over the captured episodes: the mean
propellant per capture in each phase, its share, the mean time in each phase, and the mean
thrust per satellite there.

It says why `paper` spends more than the paper's 2 kg target per capture.
"""

from __future__ import annotations

import argparse
import collections
import pathlib

import numpy as np

import debris_suite
from debris_suite.evaluation import report
from debris_suite.agents import fsm
from debris_suite.runners import episode as episode_loop

OUT = pathlib.Path(__file__).resolve().parent / 'propellant_phases.md'
PHASES = ('orienting', 'approaching', 'capturing, closing', 'capturing, held')
NETS = ('edges', 'shell', 'elasticity')


def _phase(task) -> str:
  phase = int(task.logic.machine.phase[0])
  if phase == fsm.CAPTURING:
    return PHASES[3] if bool(task.logic.machine.enveloped[0]) else PHASES[2]
  return PHASES[phase]


class _PhaseLedger(episode_loop.Observer):
  """Puts each step's propellant, steps and thrust down to the phase it was taken in."""

  def __init__(self):
    self.spent, self.steps, self.thrust = (collections.Counter() for _ in range(3))

  def begin(self, env, timestep):
    self._phase, self._left = _phase(env.task), float(env.task.dynamics.propellant_kg.sum())

  def step(self, env, timestep, steps):
    dynamics = env.task.dynamics
    now = float(dynamics.propellant_kg.sum())
    self.spent[self._phase] += self._left - now
    self.steps[self._phase] += 1
    self.thrust[self._phase] += float(np.linalg.norm(dynamics.thrust_n, axis=-1).mean())
    # The phase after this step is the one whose targets the next step's command tracks.
    self._phase, self._left = _phase(env.task), now


def episode(start: int, net: str, controller: str, params: dict) -> dict:
  """Propellant kg, control steps and summed thrust N per phase of one episode."""
  env = debris_suite.load('static_capture', seed=0, start=start, net=net,
                          controller=controller, **params)
  ledger = _PhaseLedger()
  result = episode_loop.run_episode(env, debris_suite.make_agent(env), observers=[ledger])
  return dict(captured=result.metrics['captured'], total=result.metrics['total_propellant_kg'],
              spent=ledger.spent, steps=ledger.steps, thrust=ledger.thrust,
              dt=env.control_timestep())


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('--every', type=int, default=20, help='every N-th start (default 20)')
  parser.add_argument('--guidance', default='paper')
  parser.add_argument('--spread', default='adjacent', choices=['pairwise', 'adjacent'],
                      help="capture.spread (default 'adjacent': the reading that meets the "
                           'rate targets)')
  parser.add_argument('--out', default=str(OUT))
  args = parser.parse_args()
  if not 1 <= args.every <= 200:
    parser.error(f'--every must be in [1, 200], got {args.every}')
  params = {'guidance': args.guidance, 'capture.spread': args.spread}
  starts = range(0, 200, args.every)
  lines = ['# Where a capture\'s propellant goes', '',
           f'`python studies/propellant_phases/propellant_phases.py --every {args.every} '
           f'--guidance {args.guidance} '
           f'--spread {args.spread}`: starts {", ".join(map(str, starts))} of the lattice, '
           f'nets {", ".join(NETS)}, from 5 m; means over the captured episodes; propellant '
           'summed over the four satellites.', '']
  for controller in ('pid', 'smc'):
    runs = [episode(k, net, controller, params) for net in NETS for k in starts]
    won = [r for r in runs if r['captured']]
    if not won:
      lines += [f'## {controller.upper()}: no capture in {len(runs)} episodes', '']
      continue
    total = sum(r['total'] for r in won) / len(won)
    lines += [f'## {controller.upper()}: {len(won)} of {len(runs)} captured, '
              f'{total:.2f} kg per capture', '',
              '| phase | kg per capture | share | s per capture | mean thrust N per satellite |',
              '|---|---|---|---|---|']
    for phase in PHASES:
      kg = sum(r['spent'][phase] for r in won) / len(won)
      steps = sum(r['steps'][phase] for r in won)
      seconds = steps * won[0]['dt'] / len(won)
      thrust = sum(r['thrust'][phase] for r in won) / steps if steps else float('nan')
      lines.append(f'| {phase} | {kg:.3f} | {kg / total:.0%} | {seconds:.1f} | '
                   + (f'{thrust:.1f} |' if steps else '- |'))
    lines.append('')
  text = '\n'.join(lines) + '\n'
  report.publish(text, args.out)


if __name__ == '__main__':
  main()
