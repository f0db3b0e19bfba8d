"""The MuJoCo Warp backend: world-steps/s against worlds, where the time goes, static_sphere.

Run on a GPU machine (one prepared script, a few minutes; `pip install '.[gpu]'`):

    python benchmarks/gpu.py                     # -> benchmarks/results/gpu.md
    python benchmarks/gpu.py --quick             # a dry run on Warp's CPU device (-> gpu_quick.md)

Sections, each written to the results file as soon as it is measured (a run cut short keeps
what it measured), each skipped with a note once `--budget-s` is spent:

1. **Throughput** per net material and number of worlds (64 .. 8192, or until memory runs
   out): the backend's full closed loop (`runners.warp.episodes`: the host numpy step logic,
   one upload and one download per step, `mujoco_warp.step`) on the static_sphere starts
   (tiled past 200), over `--steps` physics steps; world-steps/s of the loop and of
   `mujoco_warp.step` alone, and the split of the wall time into device physics,
   host-device transfers and host numpy.
2. **static_sphere** (1200 episodes, 17.48 M steps in the committed CPU run): the CPU batch
   runner on this machine's cores and the Warp backend, each measured on the first
   `--protocol-seconds` of episodes of every configuration, and projected to the full
   protocol: CPU = sum over configurations of (its committed steps / its measured rate);
   Warp = sum over configurations of (its longest committed episode, in steps) x (the
   measured step time with the configuration's 200 episodes as worlds), since the backend
   runs the six configurations one after another and a configuration lasts as long as its
   longest episode. `--full` also runs the whole protocol through the backend into a
   scratch results folder and reports its wall time.
3. **The host's floor**: the closed loop with the physics step replaced by nothing, per
   number of worlds: what the numpy between steps and the copies cost whatever the device.
4. **Where the device time goes** (GPU only): MuJoCo Warp's own event trace
   (`warp_util.EventTracer`, as `mjwarp-testspeed --event_trace`) of one step.
5. **One piece of the step logic** (thrust clipping, orbital force, propellant, masses)
   as host numpy with its uploads against Warp kernels on the device
   (`runners.warp.DeviceSpacecraft`), same inputs, outputs checked equal, and the whole
   loop with `step_logic='host'` against `'device'`.
6. `--sample`: the 240-episode `static_sphere_sample` through `--backend warp` into
   `benchmarks/results/static_sphere_sample_warp/` (resumable: a call cut short goes on at the
   next) and its capture rates per configuration against the committed CPU run's
   (`debris-suite compare`), the chaos-band check of issue 14.
7. **The full static table, projected**: the host floor (`benchmarks/host_floor.py`'s Warp
   path, the control logic and the tracker as kernels on this run's device, so on a GPU the
   host's share is the launches and small copies, printed beside it with the numpy host
   path's floor) plus section 1's
   device time per world-step at 200 worlds, over the
   committed table's 200 worlds x longest episode per configuration: whether the 5-minute
   target is met, from this one run.

On one H100/H200: `timeout 570 python benchmarks/gpu.py --budget-s 420` (the kernels compile on
the first run; later runs load them from Warp's cache).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import gc
import json
import os
import pathlib
import platform
import sys
import tempfile
import time

import _output
import host_floor as floor_bench
import numpy as np

from debris_suite.evaluation import protocol as protocols
from debris_suite.runners import batch
from debris_suite.runners import warp

ROOT = pathlib.Path(__file__).resolve().parent.parent
MATERIALS = ('edges', 'shell', 'elasticity')
# The committed CPU run of the static sphere under `paper`, the default guidance that
# `tasks/static_sphere_sample.toml` runs (its every 5th start is the sample's).
COMMITTED = (ROOT / 'studies' / 'paper_fidelity' / 'results' / 'static_sphere_paper' /
             'episodes.jsonl')


class Budget:
  """Wall-clock budget; `keep` is the share a section must leave for the ones after it."""

  def __init__(self, seconds):
    self.start, self.seconds, self.keep = time.perf_counter(), seconds, 0.0

  def left(self) -> float:
    return self.seconds * (1.0 - self.keep) - (time.perf_counter() - self.start)

  def skipped(self, lines, cells, empty) -> bool:
    """Once the budget is spent: appends a table row of `cells`, 'skipped: budget spent' and
    `empty` blank cells, and returns True; otherwise False."""
    if self.left() >= 0:
      return False
    lines.append('| ' + ' | '.join(map(str, cells)) + ' | skipped: budget spent |' + ' |' * empty)
    return True


def _spec(material, start, controller='pid', seconds=600.0, distance_m=5.0):
  return batch.EpisodeSpec.make('static_capture', protocol='static_sphere', net=material,
                                controller=controller, start=start,
                                start_distance_m=distance_m, time_limit_s=seconds)


class _Starts:
  """The static_sphere start states of one material, computed once (CPU, float64)."""

  def __init__(self, material, count, distance_m=5.0):
    spec = _spec(material, 0, distance_m=distance_m)
    scene_settings, task_settings = spec.settings()
    self.scene_settings, self.task_settings = scene_settings, task_settings
    self.specs = [_spec(material, k, distance_m=distance_m) for k in range(count)]
    self.states = []

  def fill(self, group):
    """Starts every world of `group` on the starts, tiled past their number."""
    for row in range(len(self.states), min(len(self.specs), group.nworld)):
      group.start(row, self.specs[row], self.task_settings)
      self.states.append((group.qpos[row].copy(), group.qvel[row].copy(),
                          group.starts[row].copy()))
    n = len(self.states)
    for row in range(group.nworld):
      qpos, qvel, centre = self.states[row % n]
      group.qpos[row], group.qvel[row], group.starts[row] = qpos, qvel, centre
      group.specs[row] = self.specs[row % n]
    group.time[:] = 0.0
    group.body_mass[:] = group.m0_mass
    group.body_inertia[:] = group.m0_inertia
    group.propellant[:] = group.spacecraft.satellite.propellant_kg
    group.steps[:] = 0
    rows = np.ones(group.nworld, bool)
    group.logic.reset(rows)
    group.tracker.reset_rows(rows)
    group.logic.control(group.qpos, group.qvel)
    group.upload(rows)  # The state, and the device's tanks where it keeps them.


def _loop(group, starts, steps, step_logic='host'):
  """Runs every world `steps` physics steps through the backend's loop; the timing."""
  starts.fill(group)
  group.limits[:] = (steps - 0.5) * group.dt
  group.timing.clear()
  timing = {}
  wall = time.perf_counter()
  for _ in warp.episodes(group, collections.deque(), timing, step_logic):
    pass
  timing['wall_s'] = time.perf_counter() - wall
  return timing


def _warm(group, starts):
  """Compiles (or loads) the kernels and captures the CUDA graph; seconds taken."""
  starts.fill(group)
  tick = time.perf_counter()
  group.step()
  group.step()
  return time.perf_counter() - tick


def throughput(args, budget, lines, path):
  lines += ['', '## 1. Throughput: world-steps/s against worlds', '',
            f'{args.steps} physics steps of the closed loop (PID, static_sphere starts, '
            "`step_logic='host'`: all step logic in numpy; sections 3 and 5 compare `'device'`); "
            '"loop" counts everything, "physics" `mujoco_warp.step` alone; the split is of '
            'the loop\'s wall time.', '',
            '| material | worlds | loop world-steps/s | physics world-steps/s | physics % | '
            'transfer % | host numpy % | step ms |', '|---|---|---|---|---|---|---|---|']
  _output.publish(lines, path)
  warm_lines = []
  for material in MATERIALS:
    starts = _Starts(material, 200)
    for nworld in args.worlds:
      if budget.skipped(lines, (material, nworld), 5):
        continue
      try:
        group = warp.WarpGroup(starts.scene_settings, starts.task_settings, nworld,
                               device=args.device)
        if not warm_lines or warm_lines[-1][0] != material:
          warm_lines.append((material, nworld, _warm(group, starts)))
        else:
          _warm(group, starts)
        t = _loop(group, starts, args.steps)
      except Exception as error:  # pylint: disable=broad-except  (out of memory, typically)
        lines.append(f'| {material} | {nworld} | failed: {" ".join(str(error).split())[:120]} '
                     '| | | | | |')
        _output.publish(lines, path)
        break
      loop_s = t['physics_s'] + t['transfer_s'] + t['host_s']
      args.device_us[(material, nworld)] = 1e6 * (t['physics_s'] + t['transfer_s']) / \
          t['world_steps']
      lines.append(
          f"| {material} | {nworld} | {t['world_steps'] / loop_s:,.0f} | "
          f"{t['world_steps'] / t['physics_s']:,.0f} | {100 * t['physics_s'] / loop_s:.0f} | "
          f"{100 * t['transfer_s'] / loop_s:.0f} | {100 * t['host_s'] / loop_s:.0f} | "
          f"{1e3 * loop_s / args.steps:.2f} |")
      _output.publish(lines, path)
      del group
      gc.collect()
  lines += ['', 'First two steps per material (kernel compile or cache load, graph capture): ' +
            ', '.join(f'{m} {s:.1f} s' for m, _, s in warm_lines) + '.']
  _output.publish(lines, path)


def _flatten(trace, depth=0, prefix='', max_depth=3):
  rows = []
  for name, (events, sub) in trace.items():
    rows.append((depth, prefix + name, float(np.sum(events))))
    if depth < max_depth:
      rows += _flatten(sub, depth + 1, prefix + name + ' / ', max_depth)
  return rows


class _HostEvents:
  """On Warp's CPU device (no CUDA events) MuJoCo Warp's event trace gets host timestamps:
  CPU launches run to completion before they return, so these time the work itself."""

  class Event:
    def __init__(self, *args, **kwargs):
      del args, kwargs
      self.t = 0.0

  def __init__(self, wp):
    self.wp, self.saved = wp, None

  class Frame(collections.namedtuple('Frame', 'function')):
    pass

  @staticmethod
  def _stack():
    """What `event_scope` reads of `inspect.stack()` (the function names), without its
    cost: inspect.stack() reads every frame's source and would be most of what is timed."""
    frame, out = sys._getframe(1), []  # pylint: disable=protected-access
    while frame is not None:
      out.append(_HostEvents.Frame(frame.f_code.co_name))
      frame = frame.f_back
    return out

  def __enter__(self):
    from mujoco_warp._src import warp_util  # pylint: disable=import-outside-toplevel
    wp = self.wp
    self.saved = (wp.Event, wp.record_event, wp.get_event_elapsed_time,
                  warp_util.inspect.stack)
    wp.Event = _HostEvents.Event
    wp.record_event = lambda event=None, *a, **k: setattr(event, 't', time.perf_counter())
    wp.get_event_elapsed_time = lambda begin, end, *a, **k: 1e3 * (end.t - begin.t)
    warp_util.inspect.stack = _HostEvents._stack
    return self

  def __exit__(self, *exc):
    from mujoco_warp._src import warp_util  # pylint: disable=import-outside-toplevel
    (self.wp.Event, self.wp.record_event, self.wp.get_event_elapsed_time,
     warp_util.inspect.stack) = self.saved


def _throw_at_envisat(group, speed_m_s=0.5):
  """Every net node and satellite moving towards Envisat (the worlds' own start states)."""
  index = group.spacecraft.index
  towards = -index.positions(group.qpos)[:, 1:].mean(axis=1)
  towards /= np.linalg.norm(towards, axis=-1, keepdims=True)
  for row in range(1, len(index.body_ids)):
    group.qvel[:, index.qvel_addresses[row]] = speed_m_s * towards
  group.upload_state(np.ones(group.nworld, bool))


def where_time_goes(args, budget, lines, path):
  """Section 4: MuJoCo Warp's event trace of one step per material, free and in contact."""
  lines += ['', '## 4. Where the device time goes (one step, MuJoCo Warp event trace)', '']
  cuda = args.device.startswith('cuda')
  nworld = min(args.trace_worlds, max(args.worlds))
  lines += [f'{nworld} worlds, ms per step, from MuJoCo Warp\'s own `event_scope` trace '
            f'({"CUDA events, the step captured as a graph" if cuda else "host timestamps: the CPU device has no CUDA events"}); '
            'two states of the static_sphere starts: "free" after '
            f'{args.steps} closed-loop steps 5 m off, "contact" with the net thrown at '
            f'Envisat from 0.5 m at 0.5 m/s for {args.contact_steps} steps; parts of at least 1 % '
            'of the step, nested as MuJoCo Warp calls them.', '',
            '| material | part | free ms | contact ms |', '|---|---|---|---|']
  for material in MATERIALS:
    if budget.skipped(lines, (material,), 2):
      continue
    try:
      traces = [_trace(args, material, nworld, distance, contact, cuda)
                for distance, contact in ((5.0, False), (0.5, True))]
      _trace_rows(lines, material, traces)
    except Exception as error:  # pylint: disable=broad-except
      lines.append(f'| {material} | failed: {" ".join(str(error).split())[:160]} | | |')
    _output.publish(lines, path)


def _trace(args, material, nworld, distance_m, contact, cuda) -> dict:
  """Part name -> ms of one traced step of `nworld` worlds of a material's starts.

  Args:
    args: The command line (device, steps, contact_steps).
    material: Net material.
    nworld: Worlds.
    distance_m: Start distance from Envisat, m.
    contact: Whether the net is thrown at Envisat for `args.contact_steps` steps first
      (else `args.steps` closed-loop steps); adds '(contacts in world 0)'.
    cuda: Whether the device is a CUDA one (the step captured as a graph).

  Returns:
    The trace's parts, '(step untraced)' (ms, mean of 3) and, in contact, the contacts.
  """
  import warp as wp  # pylint: disable=import-outside-toplevel
  starts = _Starts(material, 200, distance_m)
  group = warp.WarpGroup(starts.scene_settings, starts.task_settings, nworld,
                         device=args.device)
  _warm(group, starts)
  if contact:
    starts.fill(group)
    _throw_at_envisat(group)
    for _ in range(args.contact_steps):
      group.step()
  else:
    _loop(group, starts, args.steps)
  with wp.ScopedDevice(args.device):
    trace = _traced_step(group, cuda)
    tick = time.perf_counter()  # The same step untraced (the tracer's own cost).
    for _ in range(3):
      group.step_physics()
    wp.synchronize()
    trace['(step untraced)'] = 1e3 * (time.perf_counter() - tick) / 3
  if contact:
    trace['(contacts in world 0)'] = float(group.logic.net_contacts(group.sensordata)[0])
  return trace


def _traced_step(group, cuda) -> dict:
  """Part name -> ms of one `mujoco_warp.step` under MuJoCo Warp's `EventTracer` (CUDA
  events of a captured graph, else host timestamps)."""
  from mujoco_warp._src import warp_util  # pylint: disable=import-outside-toplevel
  import mujoco_warp as mjw  # pylint: disable=import-outside-toplevel
  import warp as wp  # pylint: disable=import-outside-toplevel
  with (contextlib.nullcontext() if cuda else _HostEvents(wp)):
    with warp_util.EventTracer(enabled=True) as tracer:
      if cuda:
        with wp.ScopedCapture() as capture:
          mjw.step(group.mjw_model, group.mjw_data)
        wp.capture_launch(capture.graph)
        wp.synchronize()
      else:
        mjw.step(group.mjw_model, group.mjw_data)
      return dict((n, ms) for _, n, ms in _flatten(tracer.trace()))


def _trace_rows(lines, material, traces) -> None:
  """Appends a material's table rows: every part of at least 1 % of the step (and the
  bracketed extras), nested by depth, free and contact side by side."""
  names = list(traces[0]) + [n for n in traces[1] if n not in traces[0]]
  total = max(traces[0].get('step', 0.0), traces[1].get('step', 0.0))
  for name in names:
    if not name.startswith('(') and max(t.get(name, 0.0) for t in traces) < 0.01 * total:
      continue
    depth = name.count(' / ')
    label = '&nbsp;&nbsp;' * depth + name.rsplit(' / ', 1)[-1]
    free, touch = (f'{t[name]:.3f}' if name in t else '' for t in traces)
    lines.append(f'| {material} | {label} | {free} | {touch} |')


def _committed():
  """Per configuration: (total steps, longest episode's steps) of the committed CPU run."""
  steps = collections.defaultdict(list)
  with open(COMMITTED) as f:
    for line in f:
      record = json.loads(line)
      steps[(record['params']['net'], record['params']['controller'])].append(record['steps'])
  return {key: (sum(v), max(v)) for key, v in steps.items()}


def static_sphere(args, budget, lines, path):
  committed = _committed()
  seconds = args.protocol_seconds
  lines += ['', '## 2. static_sphere: the CPU batch runner beside the Warp backend', '',
            f'Each configuration measured on the first {seconds:g} s of its episodes '
            f'(CPU: {args.cpu_starts} starts, every {200 // args.cpu_starts}th, '
            f'{os.cpu_count()} threads; Warp: {args.warp_worlds} starts as worlds), '
            'projected to the full protocol from the committed CPU run '
            f'({sum(v[0] for v in committed.values()) / 1e6:.2f} M steps).', '',
            '| material | controller | CPU steps/s | CPU projected s | Warp step ms '
            f'({args.warp_worlds} worlds) | Warp episode-steps/s | Warp projected s |',
            '|---|---|---|---|---|---|---|']
  _output.publish(lines, path)
  cpu_total = warp_total = 0.0
  complete = True
  for material in MATERIALS:
    for controller in ('pid', 'smc'):
      total_steps, longest = committed[(material, controller)]
      if budget.skipped(lines, (material, controller), 4):
        complete = False
        continue
      every = max(1, 200 // args.cpu_starts)
      specs = [_spec(material, k, controller, seconds) for k in range(0, 200, every)]
      specs = specs[:args.cpu_starts]
      timing, tick = {}, time.perf_counter()
      for _ in batch.run(specs, nsim=len(specs), nthread=os.cpu_count() or 1, timing=timing):
        pass
      cpu_rate = timing['steps'] / (time.perf_counter() - tick)
      cpu_s = total_steps / cpu_rate
      specs = [_spec(material, k, controller, seconds) for k in range(args.warp_worlds)]
      timing, tick = {}, time.perf_counter()
      for _ in warp.run(specs, nworld=len(specs), device=args.device, timing=timing):
        pass
      wall = time.perf_counter() - tick
      loop_s = (timing['physics_s'] + timing['transfer_s'] + timing['host_s'] +
                timing.get('device_logic_s', 0.0))
      step_s = loop_s / (timing['world_steps'] / args.warp_worlds)
      warp_s = longest * step_s
      cpu_total += cpu_s
      warp_total += warp_s
      lines.append(f'| {material} | {controller} | {cpu_rate:,.0f} | {cpu_s:,.0f} | '
                   f'{1e3 * step_s:.2f} | {timing["steps"] / wall:,.0f} | {warp_s:,.0f} |')
      _output.publish(lines, path)
  label = '' if complete else ' (configurations measured so far)'
  lines += ['', f'Projected wall time of the 1200 episodes{label}: CPU batch runner '
            f'{cpu_total / 60:.1f} min on {os.cpu_count()} cores, Warp backend '
            f'{warp_total / 60:.1f} min on {args.device} (target: 5 min). Warp\'s figure '
            'includes the first-step compile only in its own rows\' wall, not in the projection.']
  _output.publish(lines, path)
  if args.full:
    if budget.left() < 0:
      lines.append('The full protocol through `--backend warp`: skipped, budget spent.')
    else:
      loaded = protocols.load(ROOT / 'tasks' / 'static_sphere.toml')
      from debris_suite.evaluation import sweep  # pylint: disable=import-outside-toplevel
      with tempfile.TemporaryDirectory() as folder:
        tick = time.perf_counter()
        records = sweep.evaluate(loaded, pathlib.Path(folder) / 'static_sphere',
                                 backend='warp', nsim=200, progress=False)
        wall = time.perf_counter() - tick
      captured = sum(bool(r['metrics']['captured']) for r in records)
      lines.append(f'The full protocol through `--backend warp`: {len(records)} episodes in '
                   f'{wall / 60:.1f} min, {captured} captured.')
    _output.publish(lines, path)


def _host_piece(group, command, rows):
  """The host path of the piece, as `warp.episodes` runs it: `apply_forces`, upload;
  (step); `spend_propellant` (masses), upload."""
  spacecraft, wp = group.spacecraft, group.wp
  thrust, _, _ = spacecraft.apply_forces(command, group.propellant, group.qpos, group.qvel,
                                         group.body_mass, group.time, group.xfrc, rows=rows)
  group.xfrc[~rows] = 0.0
  with wp.ScopedDevice(group.device):
    group.mjw_data.xfrc_applied.assign(group.xfrc.astype(np.float32))
    wp.synchronize()
  propellant = spacecraft.spend_propellant(group.propellant, thrust, group.body_mass,
                                           group.body_inertia, rows=rows)
  with wp.ScopedDevice(group.device):
    group.upload_masses()
    wp.synchronize()
  return thrust, propellant


def _device_piece(group, device, command, rows):
  """The same on the device; the thrust and propellant come down for the capture logic."""
  device.before_step(command, rows)
  device.after_step()
  with group.wp.ScopedDevice(group.device):
    group.wp.synchronize()
  return device.thrust_numpy(), device.propellant_numpy()


def step_logic_piece(args, budget, lines, path):
  lines += ['', '## 5. One piece of the step logic: host numpy against Warp kernels', '',
            'Thrust clipping, orbital force into `xfrc_applied`, propellant and the '
            "satellites' masses, per physics step (`mujoco_warp.step` not included): on the "
            'host (numpy, then the forces and masses uploaded) or as Warp kernels on the '
            'device (`runners.warp.DeviceSpacecraft`: commands and the orbit\'s reference '
            'state up, thrust and propellant down). Shell net, ya orbit; median of '
            f'{args.piece_reps} repetitions.', '',
            'The last two columns: the whole closed loop (`runners.warp.episodes`, '
            f"`step_logic='host'` or `'device'`), ms per physics step over {args.steps} steps.",
            '', '| worlds | host numpy ms | Warp kernels ms | host / kernels | loop ms, host | '
            'loop ms, device |', '|---|---|---|---|---|---|']
  _output.publish(lines, path)
  starts = _Starts('shell', 200)
  rng = np.random.RandomState(0)
  for nworld in args.piece_worlds:
    if budget.skipped(lines, (nworld,), 4):
      continue
    try:
      group = warp.WarpGroup(starts.scene_settings, starts.task_settings, nworld,
                             device=args.device)
      starts.fill(group)
      device = warp.DeviceSpacecraft(group)
      device.load(group.propellant)
      rows = np.ones(nworld, bool)
      command = rng.uniform(-30.0, 30.0, (nworld, 4, 3))
      host_thrust, host_propellant = _host_piece(group, command, rows)  # Warm-up (compiles).
      dev_thrust, dev_propellant = _device_piece(group, device, command, rows)
      assert np.array_equal(host_thrust, dev_thrust), 'thrust differs'
      np.testing.assert_allclose(dev_propellant, host_propellant, rtol=1e-12)
      times = {'host': [], 'device': []}
      for _ in range(args.piece_reps):
        for name, fn in (('host', lambda: _host_piece(group, command, rows)),
                         ('device', lambda: _device_piece(group, device, command, rows))):
          tick = time.perf_counter()
          fn()
          times[name].append(time.perf_counter() - tick)
      host_ms, dev_ms = (1e3 * float(np.median(times[k])) for k in ('host', 'device'))
      loops = {}
      for logic in ('host', 'device'):
        t = _loop(group, starts, args.steps, logic)
        loops[logic] = 1e3 * t['wall_s'] / args.steps
      lines.append(f'| {nworld} | {host_ms:.3f} | {dev_ms:.3f} | {host_ms / dev_ms:.2f} | '
                   f"{loops['host']:.2f} | {loops['device']:.2f} |")
    except Exception as error:  # pylint: disable=broad-except
      lines.append(f'| {nworld} | failed: {" ".join(str(error).split())[:160]} | | | | |')
    _output.publish(lines, path)


def host_floor(args, budget, lines, path):
  lines += ['', '## 3. The loop without physics: the host\'s floor', '',
            'The closed loop with `mujoco_warp.step` replaced by nothing (shell net, '
            f'{args.floor_steps} steps, host and device alternated, the median of '
            f'{args.floor_reps} runs each): what the host numpy (state machine, trackers, capture '
            'logic, and with `step_logic=\'host\'` the forces) and the copies cost per step, '
            'whatever the device. A protocol step can be no faster than this.', '',
            '| worlds | step logic | host numpy ms | copies ms | device logic ms | all ms | '
            'us per world-step |', '|---|---|---|---|---|---|---|']
  _output.publish(lines, path)
  starts = _Starts('shell', 200)
  keys = ('host_s', 'transfer_s', 'device_logic_s', 'wall_s')
  for nworld in args.floor_worlds:
    if budget.skipped(lines, (nworld,), 5):
      continue
    try:
      group = warp.WarpGroup(starts.scene_settings, starts.task_settings, nworld,
                             device=args.device)
      group.step_physics = lambda: None
      runs = {'host': [], 'device': []}
      for _ in range(args.floor_reps):
        for logic in ('host', 'device'):
          t = _loop(group, starts, args.floor_steps, logic)
          runs[logic].append([1e3 * t.get(k, 0.0) / args.floor_steps for k in keys])
      for logic in ('host', 'device'):
        host_ms, copies_ms, device_ms, wall_ms = np.median(runs[logic], axis=0)
        lines.append(f'| {nworld} | {logic} | {host_ms:.2f} | {copies_ms:.2f} | '
                     f'{device_ms:.2f} | {wall_ms:.2f} | {1e3 * wall_ms / nworld:.1f} |')
    except Exception as error:  # pylint: disable=broad-except
      lines.append(f'| {nworld} | failed: {" ".join(str(error).split())[:160]} | | | | | |')
    _output.publish(lines, path)


def projection(args, budget, lines, path):
  """The full static table's wall time: the host floor (`benchmarks/host_floor.py`, measured
  here on this machine's CPU) plus the device time (physics and transfers) per world-step of
  section 1, at the 200 worlds per configuration the backend runs."""
  table = floor_bench.static_table()
  lines += ['', '## 7. The full static table, projected', '',
            'Per configuration: 200 worlds x its longest committed episode, at the host floor '
            '(`benchmarks/host_floor.py`\'s control step with the physics replaced, the Warp '
            'path: its kernels on this run\'s device) plus section 1\'s device time per world-step (physics '
            'and transfers) at the worlds nearest 200.', '',
            '| material | worlds | host floor us | device us | world-steps (M) | projected s |',
            '|---|---|---|---|---|---|']
  if budget.skipped(lines, ('all',), 4):
    _output.publish(lines, path)
    return
  recording = floor_bench.Recording('shell', 'smc', [0, 17, 80, 86, 103, 121], 1500, 10)
  # The Warp backend's default (step_logic 'auto'): the control logic as kernels on this
  # device, the host's share its launches and copies; the numpy host path for comparison.
  numpy_us = floor_bench.measure(recording, 200, 10, 3)[0]
  measured = floor_bench.measure(recording, 200, 10, 3, device=args.device or 'cpu')
  host_us, share_us = measured[0], measured[4]
  lines.insert(len(lines) - 2, f'Host floor at 200 worlds: {host_us:.2f} us per world-step with '
               f'the kernels on {args.device or "cpu"} (projected below; the host\'s own share '
               f'of it, each launch costed without its kernel\'s work: {share_us:.2f}), '
               f'{numpy_us:.2f} with the numpy host path.\n')
  total, complete = 0.0, True
  for material in MATERIALS:
    measured = [n for m, n in args.device_us if m == material]
    if not measured:
      lines.append(f'| {material} | | {host_us:.2f} | not measured | | |')
      complete = False
      continue
    nworld = min(measured, key=lambda n: abs(n - 200))
    device_us = args.device_us[(material, nworld)]
    steps = sum(200 * table[(material, c)][1] for c in ('pid', 'smc'))
    seconds = floor_bench.projected_s(steps, host_us, device_us)
    total += seconds
    lines.append(f'| {material} | {nworld} | {host_us:.2f} | {device_us:.2f} | '
                 f'{steps / 1e6:.1f} | {seconds:,.0f} |')
  verdict = ('met' if total <= floor_bench.TARGET_S else 'not met') if complete else \
      'not known (a material unmeasured)'
  lines += ['', f'Projected: {total / 60:.1f} min for the {table["world_steps"] / 1e6:.1f} M '
            f'world-steps; the {floor_bench.TARGET_S / 60:.0f}-minute target: {verdict}.']
  _output.publish(lines, path)


def sample_against_cpu(args, lines, path):
  """The 240-episode static_sphere sample through the backend (resumable), against the CPU."""
  from debris_suite.evaluation import compare  # pylint: disable=import-outside-toplevel
  from debris_suite.evaluation import sweep  # pylint: disable=import-outside-toplevel
  out = ROOT / 'benchmarks' / 'results' / 'static_sphere_sample_warp'
  loaded = protocols.load(ROOT / 'tasks' / 'static_sphere_sample.toml')
  tick = time.perf_counter()
  records = sweep.evaluate(loaded, out, backend='warp', nsim=40, progress=False)
  wall = time.perf_counter() - tick
  table = compare.table(compare.load(COMMITTED), compare.load(out))
  (out / 'comparison.md').write_text(table + '\n')
  lines += ['', '## 6. The static_sphere sample (240 episodes) against the CPU runner', '',
            f'`tasks/static_sphere_sample.toml` through `--backend warp` into '
            f'`benchmarks/results/static_sphere_sample_warp/` ({len(records)} episodes, this call '
            f'{wall / 60:.1f} min; resumable), against the committed CPU run of the same '
            'episodes (`debris-suite compare`: rates, intervals, flips):', '', table]
  _output.publish(lines, path)


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
  parser.add_argument('--quick', action='store_true',
                      help="a dry run on Warp's CPU device: tiny sizes, minutes")
  parser.add_argument('--device', help="Warp device (default: the GPU if any, else 'cpu')")
  parser.add_argument('--worlds', type=int, nargs='+')
  parser.add_argument('--steps', type=int, help='physics steps per throughput point')
  parser.add_argument('--trace-worlds', type=int, default=1024)
  parser.add_argument('--contact-steps', type=int, default=60)
  parser.add_argument('--protocol-seconds', type=float, help='episode seconds sampled')
  parser.add_argument('--cpu-starts', type=int)
  parser.add_argument('--warp-worlds', type=int)
  parser.add_argument('--piece-worlds', type=int, nargs='+')
  parser.add_argument('--piece-reps', type=int)
  parser.add_argument('--floor-worlds', type=int, nargs='+')
  parser.add_argument('--floor-steps', type=int)
  parser.add_argument('--floor-reps', type=int)
  parser.add_argument('--budget-s', type=float, default=420.0,
                      help='start no new measurement after this many seconds')
  parser.add_argument('--full', action='store_true',
                      help='also run all 1200 episodes through the backend (long)')
  parser.add_argument('--sample', action='store_true',
                      help='also run the 240-episode static_sphere sample through the '
                      'backend (resumable, benchmarks/results/static_sphere_sample_warp) and '
                      'compare its capture rates with the CPU run')
  parser.add_argument('--out')
  args = parser.parse_args(argv)
  quick = dict(worlds=[2, 4], steps=3, protocol_seconds=0.1, cpu_starts=2, warp_worlds=2,
               piece_worlds=[4, 64, 256], piece_reps=20, floor_worlds=[200, 1024],
               floor_steps=20, floor_reps=3)
  full = dict(worlds=[64, 200, 256, 1024, 4096, 8192], steps=50, protocol_seconds=30.0,
              cpu_starts=32, warp_worlds=200, piece_worlds=[200, 1024, 8192], piece_reps=20,
              floor_worlds=[200, 1024, 8192], floor_steps=20, floor_reps=3)
  for name, value in (quick if args.quick else full).items():
    if getattr(args, name) is None:
      setattr(args, name, value)
  args.device = args.device or ('cpu' if args.quick else warp.default_device())
  path = args.out or _output.default_path('gpu_quick' if args.quick else 'gpu')
  budget = Budget(args.budget_s)
  args.device_us = {}  # (material, worlds): device us per world-step, from section 1.
  import mujoco  # pylint: disable=import-outside-toplevel
  import mujoco_warp  # pylint: disable=import-outside-toplevel
  import warp as wp  # pylint: disable=import-outside-toplevel
  device = wp.get_device(args.device)
  lines = ['# MuJoCo Warp backend benchmark' + (' (--quick: CPU-device dry run)'
                                                if args.quick else ''), '',
           f'`python benchmarks/gpu.py {" ".join(argv if argv is not None else sys.argv[1:])}`'
           f' on {device.name} ({args.device}); host {platform.processor() or platform.machine()}, '
           f'{os.cpu_count()} CPUs; mujoco {mujoco.__version__}, mujoco_warp '
           f'{mujoco_warp.__version__}, warp {wp.__version__}; 10 x 10 net, 20 ms, '
           'float32 on the device.']
  if args.quick:
    lines += ['', 'A dry run proving the script works: Warp\'s CPU device, a few worlds and '
              'steps. These are not GPU figures.']
  _output.publish(lines, path)
  # Throughput may take 55 % of the budget, static_sphere up to 85 %, the rest the others.
  for keep, section in ((0.45, throughput), (0.15, static_sphere), (0.08, host_floor),
                        (0.04, where_time_goes), (0.02, step_logic_piece), (0.0, projection)):
    budget.keep = keep
    section(args, budget, lines, path)
  if args.sample:
    sample_against_cpu(args, lines, path)
  lines += ['', f'Total wall time of this benchmark: {time.perf_counter() - budget.start:.0f} s.']
  _output.publish(lines, path)


if __name__ == '__main__':
  main()
