"""The six material x controller captures from the canonical start, and closed-loop speed.

Run: `python benchmarks/closed_loop.py`. Writes `benchmarks/results/closed_loop.md`. For each
of the six combinations: one `static_capture` episode from 5 m above Envisat (start direction +z,
seed 0) through the dm_env loop with the paper's controller, reporting capture time,
effective area at first contact and propellant; and, on that same episode, the steps per
second of the whole closed loop (physics + orbit + thrust + state machine + controller +
observations) against its MuJoCo physics steps alone (timed by wrapping `mjcf.Physics.step`).
"""

from __future__ import annotations

import argparse
import platform
import time

import _output
import mujoco
from dm_control import mjcf

import debris_suite
from debris_suite.runners.episode import run_episode


def _timed_episode(net, controller):
  env = debris_suite.load('static_capture', net=net, controller=controller,
                          start_direction=(0.0, 0.0, 1.0), seed=0)
  untimed = mjcf.Physics.step  # Composer recompiles on reset: wrap the class's method.
  spent = [0.0, 0]

  def timed_step(physics, nstep=1):
    tick = time.perf_counter()
    untimed(physics, nstep)
    spent[0] += time.perf_counter() - tick
    spent[1] += nstep

  mjcf.Physics.step = timed_step
  try:
    result = run_episode(env, debris_suite.make_agent(env))
  finally:
    mjcf.Physics.step = untimed
  return result, spent[1] / spent[0], result.steps / result.wall_s


def main():
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('--out', default=_output.default_path('closed_loop'))
  args = parser.parse_args()
  lines = [f'# Closed loop ({platform.machine()}, Python {platform.python_version()}, '
           f'mujoco {mujoco.__version__})', '',
           'static_capture, net 5 m above Envisat (start_direction +z), seed 0, 20 ms.', '',
           '| net | controller | captured | time to capture s | first contact s | '
           'effective area m^2 | propellant total kg | retries | physics steps/s | '
           'closed loop steps/s | loop / physics |', '|---|---|---|---|---|---|---|---|---|---|---|']
  for net in ('edges', 'shell', 'elasticity'):
    for controller in ('pid', 'smc'):
      result, physics_rate, loop_rate = _timed_episode(net, controller)
      m = result.metrics
      capture_time = '-' if m['time_to_capture_s'] is None else f'{m["time_to_capture_s"]:.1f}'
      lines.append(
          f'| {net} | {controller} | {m["captured"]} | {capture_time} | '
          f'{m["first_contact_s"]:.1f} | {m["effective_area_m2"]:.1f} | '
          f'{m["total_propellant_kg"]:.3f} | {m["retries"]} | {physics_rate:.0f} | '
          f'{loop_rate:.0f} | {loop_rate / physics_rate:.2f} |')
  _output.publish(lines, args.out)


if __name__ == '__main__':
  main()
