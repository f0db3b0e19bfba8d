"""Physics-core figures: speed of the default scene per material, and accuracy checks.

Run: `python benchmarks/physics_core.py [--seconds 60]`. Prints a table and writes it to
`benchmarks/results/physics_core.md`. Speed is measured side by side in one run:

* idle: `mujoco.mj_step` on the compiled default scene with no forces (a net at rest);
* spread: corners pulled apart at 20 N through `SpacecraftDynamics` (YA orbital force on every
  body, thrust clipping, propellant, masses, health check), timing the whole loop and, on the
  same trajectory, its `mj_step` calls alone: their ratio is the cost of our Python step;
* wrap: the whole loop with the net driven onto Envisat (contacts).
"""

from __future__ import annotations

import argparse
import platform
import time

import _output
import mujoco
import numpy as np

from debris_suite import constants
from debris_suite.checks import maneuvers, open_loop, verification
from debris_suite.checks.rig import Rig
from debris_suite.entities.net import MATERIALS, NetSettings
from debris_suite.physics.orbit import OrbitSettings
from debris_suite.suite.scene import SceneSettings, build_scene


def _bare_steps_per_second(settings, steps):
  physics = build_scene(settings).compile()
  model, data = physics.model.ptr, physics.data.ptr
  start = time.perf_counter()
  for _ in range(steps):
    mujoco.mj_step(model, data)
  return steps / (time.perf_counter() - start)


def _dynamics_steps_per_second(settings, steps):
  """(closed loop steps/s, steps/s of its mj_step calls alone) on one trajectory."""
  rig = Rig(settings)
  physics, dynamics = rig.physics, rig.dynamics
  model, data = physics.model.ptr, physics.data.ptr
  physics_s = 0.0
  start = time.perf_counter()
  for _ in range(steps):
    corners = dynamics.index.positions(physics.data.qpos)[dynamics.corner_rows]
    dynamics.before_step(physics, maneuvers.spread(corners, 20.0))
    tick = time.perf_counter()
    mujoco.mj_step(model, data)
    physics_s += time.perf_counter() - tick
    dynamics.after_step(physics)
  return steps / (time.perf_counter() - start), steps / physics_s


def _rocket_equation_error():
  rig = Rig(SceneSettings(net=NetSettings(rows=3, columns=3),
                          orbit=OrbitSettings(model='none')))
  scene, physics, dynamics = rig.scene, rig.physics, rig.dynamics
  command = np.zeros((4, 3))
  command[0, 2] = 20.0
  for _ in range(5000):
    dynamics.step(physics, command)
  expected = 20.0 * 100.0 / (250.0 * constants.STANDARD_GRAVITY_M_S2)
  used = 350.0 - float(physics.bind(scene.satellites[0].body).mass)
  return used, expected, abs(used - expected) / expected


def main():
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('--seconds', type=float, default=60.0, help='simulated s per speed run')
  parser.add_argument('--out', default=_output.default_path('physics_core'))
  args = parser.parse_args()
  steps = int(args.seconds / constants.TIMESTEP_S)
  lines = [f'# Physics core ({platform.processor() or platform.machine()}, '
           f'{platform.python_version()}, mujoco {mujoco.__version__})', '',
           f'Default scene (10 x 10 net, self-contact on, 20 ms, discrete), {steps} steps each.',
           '', '| material | idle net, mj_step steps/s | spread: its mj_step alone steps/s | '
           'spread: closed loop steps/s | loop / mj_step | wrap on Envisat, closed loop '
           'steps/s |', '|---|---|---|---|---|---|']
  for material in MATERIALS:
    settings = SceneSettings(net=NetSettings(material=material))
    idle = _bare_steps_per_second(settings, steps)
    loop, physics_only = _dynamics_steps_per_second(settings, steps)
    wrap = open_loop.run(settings, duration_s=args.seconds, pattern='wrap').steps_per_second
    lines.append(f'| {material} | {idle:.0f} | {physics_only:.0f} | {loop:.0f} | '
                 f'{loop / physics_only:.2f} | {wrap:.0f} |')
  cw_error, cw_relative = verification.cw_drift_error()
  lines += ['', '| accuracy check | figure |', '|---|---|',
            f'| CW drift vs closed form, 600 s at 20 ms, 50 m start | {cw_error:.2e} m, '
            f'{cw_relative:.2e} of distance travelled |']
  for offset in (5.0, 100.0):
    error, relative = verification.ya_linearisation_error(offset)
    lines.append(f'| YA vs nonlinear, 600 s, {offset:g} m start | {error:.2e} m, '
                 f'{relative:.2e} of distance travelled |')
  used, expected, rocket_relative = _rocket_equation_error()
  lines.append(f'| mass lost firing 20 N for 100 s | {used:.12f} kg vs {expected:.12f} kg, '
               f'relative error {rocket_relative:.1e} |')
  for material in MATERIALS:
    lines.append(f'| momentum drift, net thrown at Envisat, {material} | '
                 f'{verification.thrown_net(material)[0]:.1e} relative |')
  _output.publish(lines, args.out)


if __name__ == '__main__':
  main()
