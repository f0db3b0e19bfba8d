"""Cost of one physics step against net resolution N (an N x N net), and its growth exponent.

Run: `python benchmarks/scaling.py [--sizes 10 15 20 30 40]`. Writes
`benchmarks/results/scaling.md`.

For each material and N, the net flies the open-loop 'wrap' pattern (`suite/maneuvers.py`)
for 30 s: it spreads, flies onto Envisat (first contact at about 16 s) and wraps it. Only the
`mujoco.mj_step` calls are timed, averaged over the whole run, so every N is measured over
the same mix of free flight and contact. The exponent is the
least-squares slope of log(step time) against log(N^2), i.e. against the number of nodes:
1 means linear in the node count.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import _output
import mujoco
import numpy as np

from debris_suite.checks import maneuvers
from debris_suite.checks.rig import Rig
from debris_suite.entities.net import MATERIALS, NetSettings
from debris_suite.suite.scene import SceneSettings

WRAP_S = 30.0  # First contact comes at about 16 s.


def _step_cost(material: str, nodes: int) -> tuple[float, int, int]:
  """(mean seconds per mj_step over the run, most contacts, most constraint rows)."""
  settings = SceneSettings(net=dataclasses.replace(NetSettings(), material=material,
                                                   rows=nodes, columns=nodes))
  rig = Rig(settings)
  physics, dynamics = rig.physics, rig.dynamics
  model, data = physics.model.ptr, physics.data.ptr
  steps = int(WRAP_S / settings.physics.timestep_s)
  physics_s, ncon, nefc = 0.0, 0, 0
  for _ in range(steps):
    corners = dynamics.index.positions(data.qpos)[dynamics.corner_rows]
    dynamics.before_step(physics, maneuvers.wrap(corners, data.qpos[:3], 20.0))
    tick = time.perf_counter()
    mujoco.mj_step(model, data)
    physics_s += time.perf_counter() - tick
    dynamics.after_step(physics)
    ncon, nefc = max(ncon, data.ncon), max(nefc, data.nefc)
  return physics_s / steps, ncon, nefc


def main():
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('--sizes', type=int, nargs='+', default=[10, 15, 20, 30, 40])
  parser.add_argument('--out', default=_output.default_path('scaling'))
  args = parser.parse_args()
  lines = [f'# Step cost against net resolution ({platform.processor() or platform.machine()}, '
           f'{os.cpu_count()} CPUs, mujoco {mujoco.__version__})', '',
           f'Mean `mj_step` time over {WRAP_S:.0f} s of the open-loop wrap pattern (spread, '
           'flight, contact from about 16 s, wrapping); most contacts and constraint rows '
           'seen.', '',
           '| material | N | nodes | step ms | contacts | constraint rows |',
           '|---|---|---|---|---|---|']
  fits = []
  for material in MATERIALS:
    costs = []
    for nodes in args.sizes:
      cost, ncon, nefc = _step_cost(material, nodes)
      costs.append(cost)
      lines.append(f'| {material} | {nodes} | {nodes * nodes} | {cost * 1e3:.3f} | {ncon} | '
                   f'{nefc} |')
      print(lines[-1], flush=True)
    slope = np.polyfit(np.log(np.square(args.sizes)), np.log(costs), 1)[0]
    fits.append(f'| {material} | {slope:.2f} | {2 * slope:.2f} |')
  lines += ['', '| material | exponent in node count N^2 | exponent in N |', '|---|---|---|']
  lines += fits
  _output.publish(lines, args.out)


if __name__ == '__main__':
  main()
