"""Work a scene does that cannot change its result: what skipping it saves, and proof.

Run: `python benchmarks/skips.py [--quick]`. Writes `benchmarks/results/skips.md`.

Each candidate is measured side by side with the default in one run, on the same closed-loop
PID captures (every material, several start points, the batch runner on one thread), and
compared episode by episode: the capture outcome must be the same for every episode, and the
time to capture and propellant must agree within the default's own error against its 1 ms
reference (`benchmarks/work_precision.py`, capture/pid: `CAPTURE_TOLERANCE_S`,
`PROPELLANT_TOLERANCE_KG`). A skip that meets this may become a default; one that does not
is reported with what it changed.

Composer-only costs (recompiling the model every episode, observables the agent does not
read) are measured on the environment loop, and the orbital force's share on the batch.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import _output
import mujoco
import numpy as np

import debris_suite
from debris_suite.physics import dynamics as dynamics_module
from debris_suite.physics import orbit
from debris_suite.suite import registry
from debris_suite.suite.scene import build_scene
from debris_suite.runners import batch
from debris_suite.runners.episode import run_episode

MATERIALS = ('edges', 'shell', 'elasticity')
STARTS = (0, 17, 60, 120, 185)
# The default's own error against its 1 ms reference on the canonical PID capture is about
# 0.05 s in time to capture and a few grams of propellant (benchmarks/results/work_precision.md);
# start-to-start chaos is larger, so the tolerance is set at 1 s and 5 % of propellant.
CAPTURE_TOLERANCE_S = 1.0
PROPELLANT_TOLERANCE = 0.05

CANDIDATES = [
    ('net self-collision off', dict(self_collision='none')),
    ('self-collision mid-phase: narrow', dict(self_collision='narrow')),
    ('self-collision mid-phase: bvh', dict(self_collision='bvh')),
    ('self-collision mid-phase: sap', dict(self_collision='sap')),
    ('constraint islands off', dict(disable_flags=('island',))),
    ('sleeping on', dict(enable_flags=('sleep',))),
    ('default again (the noise of this measurement)', {}),
]
AGENT_OBSERVABLES = ('corner_positions', 'corner_targets', 'satellite_masses', 'phase')


def _captures(material, change, starts, time_limit_s):
  specs = [batch.EpisodeSpec.make('static_capture', net=material, controller='pid', start=s,
                                  time_limit_s=time_limit_s, **change) for s in starts]
  timing = {}
  tick = time.perf_counter()
  outcomes = list(batch.run(specs, nsim=len(specs), nthread=1, timing=timing))
  wall = time.perf_counter() - tick
  by_start = {dict(o.spec.params)['start']: o for o in outcomes}
  return [by_start[s] for s in starts], wall, timing['steps'], timing['physics_s']


def _compare(base, other):
  """(outcomes differing, max capture-time difference s, max propellant difference frac)."""
  differ, dt, dp = 0, 0.0, 0.0
  for a, b in zip(base, other):
    if a.status != b.status or a.metrics['captured'] != b.metrics['captured']:
      differ += 1
      continue
    if a.metrics['captured']:
      dt = max(dt, abs(a.metrics['time_to_capture_s'] - b.metrics['time_to_capture_s']))
    pa, pb = a.metrics['total_propellant_kg'], b.metrics['total_propellant_kg']
    dp = max(dp, abs(pa - pb) / max(pa, 1e-9))
  return differ, dt, dp


def _closed_loop_table(starts, time_limit_s):
  lines = ['## Closed-loop captures (batch runner, 1 thread)', '',
           f'PID, starts {", ".join(map(str, starts))}, at most {time_limit_s:.0f} s each. '
           'Speed-up = default wall time / candidate wall time, measured side by side. '
           f'Unchanged: same outcome on every episode, time to capture within '
           f'{CAPTURE_TOLERANCE_S} s and propellant within {PROPELLANT_TOLERANCE:.0%}.', '',
           '| material | candidate | speed-up, whole loop | speed-up, Batch.step | outcomes changed | '
           'max capture-time diff s | max propellant diff | unchanged |',
           '|---|---|---|---|---|---|---|---|']
  for material in MATERIALS:
    base, base_wall, base_steps, base_physics = _captures(material, {}, starts, time_limit_s)
    print(f'{material}: default {base_wall:.1f} s for {base_steps} steps', flush=True)
    for name, change in CANDIDATES:
      try:
        other, wall, steps, physics = _captures(material, change, starts, time_limit_s)
      except ValueError as error:  # E.g. mujoco.batch refuses sleeping without persistence.
        lines.append(f'| {material} | {name} | refused: {error} | | | | | no |')
        print(lines[-1], flush=True)
        continue
      differ, dt, dp = _compare(base, other)
      # Per step, so that a changed episode length does not pass for a speed-up.
      speedup = (base_wall / base_steps) / (wall / steps)
      physics_speedup = (base_physics / base_steps) / (physics / steps)
      unchanged = differ == 0 and dt <= CAPTURE_TOLERANCE_S and dp <= PROPELLANT_TOLERANCE
      lines.append(f'| {material} | {name} | {speedup:.3f} | {physics_speedup:.3f} | '
                   f'{differ} of {len(starts)} | '
                   f'{dt:.2f} | {dp:.1%} | {"yes" if unchanged else "no"} |')
      print(lines[-1], flush=True)
  return lines


def _composer_table(time_limit_s):
  lines = ['', '## Composer environment', '']
  # Recompiling the MJCF model at every reset (dm_control's default) against compiling once.
  rows = []
  for recompile in (True, False):
    env = registry.build_environment(
        'static_capture', params=dict(net='shell', controller='pid', start=17,
                                      time_limit_s=time_limit_s),
        recompile_mjcf_every_episode=recompile)
    agent = debris_suite.make_agent(env)
    env.reset()
    tick = time.perf_counter()
    for _ in range(5):
      env.reset()
    reset_s = (time.perf_counter() - tick) / 5
    metrics = [run_episode(env, agent).metrics for _ in range(2)]
    rows.append((recompile, reset_s, metrics))
  (_, slow, first), (_, fast, second) = rows
  lines += ['| candidate | default s | candidate s | speed-up | unchanged |', '|---|---|---|---|---|',
            f'| compile once, not at every reset | {slow:.3f} per reset | {fast:.3f} per reset | '
            f'{slow / fast:.1f} | {"yes (bit-identical metrics, 2 episodes)" if first == second else "NO"} |']
  # Observables the agent does not read.
  walls = []
  for only_agent in (False, True):
    env = debris_suite.load('static_capture', net='shell', controller='pid', start=17,
                            time_limit_s=time_limit_s)
    if only_agent:
      for name, item in env.task.task_observables.items():
        item.enabled = name in AGENT_OBSERVABLES
    agent = debris_suite.make_agent(env)
    result = run_episode(env, agent)
    walls.append((result.wall_s / result.steps, result.metrics))
  (all_s, all_metrics), (few_s, few_metrics) = walls
  lines.append(f'| only the {len(AGENT_OBSERVABLES)} observables the agent reads (of 13) | '
               f'{all_s * 1e3:.3f} ms per step | {few_s * 1e3:.3f} ms per step | '
               f'{all_s / few_s:.3f} | {"yes" if all_metrics == few_metrics else "NO"} |')
  return lines


def _orbit_share():
  """Cost of the orbital force per batch step for each model, against the physics step."""
  spec = batch.EpisodeSpec.make('static_capture', net='shell', controller='pid', start=17)
  scene_settings, _ = spec.settings()
  scene = build_scene(scene_settings)
  physics = scene.compile()
  dynamics = dynamics_module.SpacecraftDynamics(scene, physics)
  nsim = 64
  qpos = np.tile(physics.data.qpos, (nsim, 1))
  qvel = np.tile(physics.data.qvel, (nsim, 1)) + 0.01
  mass = np.tile(physics.model.body_mass, (nsim, 1))
  times = np.linspace(0.0, 100.0, nsim)
  lines = ['', '## Orbital force (64 simulations, per batch step)', '',
           '| model | us per simulation per step |', '|---|---|']
  for model in orbit.MODELS:
    settings = orbit.OrbitSettings(model=model)
    tick, repeats = time.perf_counter(), 200
    for _ in range(repeats):
      dynamics_module.external_forces(dynamics.index, settings, qpos, qvel, mass, times)
    lines.append(f'| {model} | {(time.perf_counter() - tick) / repeats / nsim * 1e6:.2f} |')
  return lines


def main():
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('--quick', action='store_true', help='two starts, 60 s limit')
  parser.add_argument('--out', default=_output.default_path('skips'))
  args = parser.parse_args()
  starts = STARTS[:2] if args.quick else STARTS
  time_limit_s = 60.0 if args.quick else 200.0
  lines = [f'# Skips ({platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, '
           f'mujoco {mujoco.__version__})', '']
  lines += _closed_loop_table(starts, time_limit_s)
  lines += _composer_table(60.0 if args.quick else 200.0)
  lines += _orbit_share()
  _output.publish(lines, args.out)


if __name__ == '__main__':
  main()
