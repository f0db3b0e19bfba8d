"""The batch runner: many capture episodes of one compiled scene on `mujoco.batch`.

`mujoco.batch.Batch` steps `nsim` simulations of one model on a thread pool, bit-identical
to a loop of `mj_step`. Between steps everything else runs on numpy arrays over the batch
axis, through the same code the composer task calls with a batch of one:
`SpacecraftModel` (thrust, orbital force, propellant), `CaptureLogic` (contact, capture,
metrics, state machine) and the PID/SMC trackers. Every episode starts through
`starts.initialize` on a scratch copy of the physics, exactly as the composer task does, and
its integration state is copied into a free batch row. Episodes that end are replaced by the
next ones, so the batch stays full.

On several cores the episodes are split over streams: batches stepped by their own Python
threads (`Batch.step` releases the GIL), so that the numpy of one overlaps the physics of
another instead of leaving every core idle while it runs (benchmarks/throughput.py).

A simulation that diverges (MuJoCo raises, or `health.step_causes`, the composer task's rule
set, finds the step untrustworthy: a fatal MuJoCo warning, a non-finite state or force, or
MuJoCo's silent reset after a bad acceleration setting its clock back) ends as `diverged`
with the reason and the time of the failing step's start, and does not stop the others.
"""

from __future__ import annotations

import collections
import dataclasses
import os
import queue
import threading
import time
from typing import Iterable, Iterator

import mujoco
import mujoco.batch
import numpy as np

from debris_suite import validation
from debris_suite.agents import tracking
from debris_suite.physics import health
from debris_suite.physics.dynamics import SpacecraftDynamics
from debris_suite.runners.spec import EpisodeSpec
from debris_suite.suite import capture_task, registry, starts
from debris_suite.suite.capture_logic import CaptureLogic
from debris_suite.suite.scene import build_scene

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def settings_group_key(scene_settings, task_settings):
  """Episodes that can share one compiled model and one tracker law."""
  return (scene_settings, task_settings.controller, task_settings.gains,
          task_settings.control_timestep_s, task_settings.criteria, task_settings.state_machine,
          task_settings.guidance_mode)


def group_key(spec: EpisodeSpec):
  """The key under which `run` batches a spec with others."""
  return settings_group_key(*spec.settings())


@dataclasses.dataclass
class EpisodeOutcome:
  """What one episode gave: its spec, status ('done' or 'diverged'), metrics, steps.

  `metrics` is the record the store keeps, `EpisodeMetrics.to_record()`.
  """

  spec: EpisodeSpec
  status: str
  metrics: dict
  steps: int
  reason: str = ''


class EpisodeRows:
  """The host-side state of the episodes in a batched runner's rows, and how a row starts.

  Shared by this runner's groups and the Warp backend's (`runners.warp.WarpGroup`). A
  subclass sets `scene`, `physics` (the scratch physics episode starts are built in),
  `spacecraft`, `body_mass`, `body_inertia` (per-row arrays) and `m0_mass`, `m0_inertia`
  (the model's) before it calls `init_rows`.
  """

  def init_rows(self, scene_settings, task_settings, n: int) -> None:
    """Capture logic, tracker, propellant kg, thrust N and bookkeeping for `n` rows."""
    self.logic = CaptureLogic(self.spacecraft, task_settings, scene_settings.net.side_length_m,
                              self.scene.contact_sensor_addresses(self.physics), n,
                              target_boxes=self.scene.target_boxes(self.physics))
    self.tracker = tracking.make_tracker(task_settings.controller, task_settings.gains,
                                         scene_settings.satellite.thrust_limit_n)
    self.propellant = self.spacecraft.initial_propellant(n)
    self.thrust = np.zeros((n, 4, 3))
    self.specs = [None] * n
    self.limits = np.zeros(n)
    self.steps = np.zeros(n, int)
    self.starts = np.zeros((n, 3))

  def outcome(self, row: int, reason: str | None = None,
              failed_at_s: float | None = None) -> EpisodeOutcome:
    """Row `row`'s finished episode: 'done', or 'diverged' with `reason` at `failed_at_s` s."""
    used = self.spacecraft.satellite.propellant_kg - self.propellant[row]
    metrics = self.logic.metrics(row, used, self.starts[row]).to_record()
    if reason is None:
      return EpisodeOutcome(self.specs[row], 'done', metrics, int(self.steps[row]))
    return EpisodeOutcome(self.specs[row], 'diverged', metrics, int(self.steps[row]),
                          f'{reason} at t = {failed_at_s:.3f} s')

  def start_row(self, row: int, spec: EpisodeSpec, task_settings) -> None:
    """Builds `spec`'s start in the scratch physics and resets row `row`'s host state.

    The caller copies the scratch state into its row and resets the row's logic."""
    physics = self.physics
    physics.reset()
    self.starts[row] = starts.initialize(physics, self.scene, task_settings.start,
                                         np.random.RandomState(spec.seed))
    self.body_mass[row] = self.m0_mass
    self.body_inertia[row] = self.m0_inertia
    self.propellant[row] = self.spacecraft.satellite.propellant_kg
    self.thrust[row] = 0.0
    self.specs[row] = spec
    self.limits[row] = registry.episode_time_limit(task_settings)
    self.steps[row] = 0


class _Group(EpisodeRows):
  """The batch, its scene and the per-row state for one group of compatible episodes."""

  def __init__(self, scene_settings, task_settings, nsim, nthread):
    self.scene = build_scene(scene_settings)
    self.physics = self.scene.compile()  # Scratch: episode starts are built here.
    self.mj_model = self.physics.model.ptr
    self.spacecraft = SpacecraftDynamics(self.scene, self.physics).spacecraft
    self.task_settings = task_settings
    self.n_sub = capture_task.physics_steps_per_control_step(
        task_settings.control_timestep_s, scene_settings.physics.timestep_s)
    self.batch = mujoco.batch.Batch(self.mj_model, nsim, nthread)
    if self.batch.nstate != mujoco.mj_stateSize(self.mj_model, _STATE):
      raise RuntimeError('mujoco.batch rows are not mjSTATE_INTEGRATION vectors')
    self.qpos, self.qvel = self.batch.bind('qpos'), self.batch.bind('qvel')
    self.time, self.xfrc = self.batch.bind('time'), self.batch.bind('xfrc_applied')
    self.sensordata = self.batch.bind('sensordata')
    self.body_mass = self.batch.expand('body_mass')
    self.body_inertia = self.batch.expand('body_inertia')
    self.init_rows(scene_settings, task_settings, nsim)
    self.m0_mass = self.mj_model.body_mass.copy()
    self.m0_inertia = self.mj_model.body_inertia.copy()

  def start(self, row: int, spec: EpisodeSpec, task_settings) -> None:
    self.start_row(row, spec, task_settings)
    mujoco.mj_getState(self.mj_model, self.physics.data.ptr, self.batch.state[row], _STATE)
    rows = np.zeros(len(self.specs), bool)
    rows[row] = True
    self.logic.reset(rows)
    self.tracker.reset_rows(rows)
    self.logic.control(self.qpos, self.qvel, rows=rows)


class _SharedQueue:
  """Episodes of one group, handed out to the streams one at a time."""

  def __init__(self, members):
    self._members = collections.deque(members)
    self._lock = threading.Lock()

  def pop(self):
    """The next (spec, task_settings), or None when none are left."""
    with self._lock:
      return self._members.popleft() if self._members else None

  def __len__(self):
    with self._lock:
      return len(self._members)


_DONE = object()


def run(specs: Iterable[EpisodeSpec], nsim: int = 64, nthread: int = 0,
        timing: dict | None = None, streams: int | None = None,
        policy=None) -> Iterator[EpisodeOutcome]:
  """Runs episodes on batches and yields each outcome as it finishes.

  The episodes are spread over `streams` batches, each stepped by its own Python thread:
  `Batch.step` releases the GIL, so while one stream's simulations step, another's numpy
  (forces, state machine, controller) runs. Streams take the next episode from a shared
  queue as rows free up, and move on to the next group when a group's queue is empty. An
  episode's outcome does not depend on its batch, row or stream (mujoco.batch is
  bit-identical to serial stepping), so the order of the outcomes may vary, their values not.

  Args:
    specs: The episodes. Episodes that share a scene, controller and control step share a
      batch; groups run one after the other.
    nsim: Simulations in flight in all, split evenly over the streams.
    nthread: Threads in all (0: all CPUs).
    timing: If given, `timing['physics_s']` accumulates the wall time of `Batch.step` (summed
      over streams) and `timing['steps']` the simulation steps taken (for benchmarks).
    streams: Batches stepped concurrently (default: `min(nthread, 4)`); each gets
      `nthread // streams` threads of mujoco.batch's pool.
    policy: A batched policy's factory (`runners.user_agent`): each batch calls it once and
      commands its thrust with the result instead of the task's PID/SMC tracker. None: the
      tracker (the default; then nothing here changes).
  """
  nthread = nthread or os.cpu_count() or 1
  streams = streams or min(nthread, 4)
  validation.require_int_at_least('nsim', nsim, 1)
  validation.require_int_at_least('streams', streams, 1)
  groups = collections.OrderedDict()
  for spec in specs:
    scene_settings, task_settings = spec.settings()
    groups.setdefault(settings_group_key(scene_settings, task_settings), []).append(
        (spec, task_settings))
  work = [(key[0], members[0][1], _SharedQueue(members)) for key, members in groups.items()]
  per_stream = max(1, -(-nsim // streams))
  threads_each = max(1, nthread // streams)
  if streams == 1:
    for scene_settings, task_settings, shared in work:
      yield from _run_group(scene_settings, task_settings, shared, per_stream, threads_each,
                            timing, threading.Event(), policy)
    return
  outcomes = queue.Queue()
  stop = threading.Event()
  timings = [dict() for _ in range(streams)]

  def stream(index):
    try:
      for scene_settings, task_settings, shared in work:
        for outcome in _run_group(scene_settings, task_settings, shared, per_stream,
                                  threads_each, timings[index], stop, policy):
          outcomes.put(outcome)
    except BaseException as error:  # pylint: disable=broad-except  (re-raised by the caller)
      outcomes.put(error)
    finally:
      outcomes.put(_DONE)

  workers = [threading.Thread(target=stream, args=(i,), daemon=True) for i in range(streams)]
  for worker in workers:
    worker.start()
  try:
    running = streams
    while running:
      item = outcomes.get()
      if item is _DONE:
        running -= 1
      elif isinstance(item, BaseException):
        raise item
      else:
        yield item
  finally:
    stop.set()  # The consumer stopped early (or failed): the streams end their next step.
    for worker in workers:
      worker.join()
    if timing is not None:
      for part in timings:
        for name, value in part.items():
          timing[name] = timing.get(name, 0) + value


def _observations(group, masses) -> dict:
  """A batched policy's observations (`user_agent.BATCH_OBSERVATIONS`), (B, ...) each."""
  index, logic = group.spacecraft.index, group.logic
  positions, velocities = index.positions(group.qpos), index.velocities(group.qvel)
  corners = group.spacecraft.corner_rows
  return dict(corner_positions=positions[:, corners], corner_velocities=velocities[:, corners],
              corner_targets=logic.targets.copy(), envisat_position=positions[:, 0],
              satellite_masses=masses,
              propellant=group.propellant.copy(),
              net_in_contact=logic.in_contact.astype(float)[:, None],
              phase=logic.machine.phase.astype(np.int64)[:, None])


def _policy_command(policy, observations, batch) -> np.ndarray:
  command = np.asarray(policy(observations), dtype=float)
  if command.shape not in ((batch, 12), (batch, 4, 3)):
    raise ValueError(f'a batched policy must return thrust of shape ({batch}, 12) or '
                     f'({batch}, 4, 3) N, got {command.shape}')
  return command.reshape(batch, 4, 3)


def _run_group(scene_settings, task_settings, shared, nsim, nthread, timing, stop,
               policy_factory=None):
  first = shared.pop()
  if first is None:
    return
  group = _Group(scene_settings, task_settings, min(nsim, len(shared) + 1), nthread)
  policy = policy_factory() if policy_factory is not None else None
  reset = getattr(policy, 'reset', None)
  active = np.zeros(len(group.specs), bool)
  for row in range(len(group.specs)):
    member = first if row == 0 else shared.pop()
    if member is None:
      break
    group.start(row, *member)
    active[row] = True
  if reset is not None:
    reset(active.copy())
  spacecraft, logic = group.spacecraft, group.logic
  dt = scene_settings.physics.timestep_s
  control_dt = group.task_settings.control_timestep_s
  while np.any(active):
    masses = spacecraft.satellite_masses(group.propellant)
    if policy is None:
      command = group.tracker.command(logic.corners(group.qpos), logic.targets, masses,
                                      logic.machine.phase, control_dt)
    else:
      command = _policy_command(policy, _observations(group, masses), len(active))
    diverged = np.zeros(len(active), bool)
    reasons = {}
    failed_at_s = {}  # Row -> start of the failing step (MuJoCo may have reset the clock).
    for _ in range(group.n_sub):
      stepping = active & ~diverged
      before = group.time.copy()
      warnings_before = group.batch.warning.copy()
      group.thrust, _, total = spacecraft.apply_forces(
          command, group.propellant, group.qpos, group.qvel, group.body_mass, group.time,
          group.xfrc, rows=stepping)
      ids = np.flatnonzero(stepping)
      tick = time.perf_counter()
      try:
        group.batch.step(ids=ids)
      except mujoco.batch.SimulationError as error:
        for sim in error.ids:
          diverged[sim] = True
          reasons[sim] = f'MuJoCo error: {group.batch.error(int(sim))}'
          failed_at_s[sim] = float(before[sim])
      if timing is not None:
        timing['physics_s'] = timing.get('physics_s', 0.0) + time.perf_counter() - tick
        timing['steps'] = timing.get('steps', 0) + len(ids)
      group.propellant = spacecraft.spend_propellant(
          group.propellant, group.thrust, group.body_mass, group.body_inertia, rows=stepping)
      causes = health.step_causes(group.qpos, group.qvel, group.time, before, dt, total,
                                  warnings_before, group.batch.warning)
      bad = stepping & ~diverged & (causes != '')
      for sim in np.flatnonzero(bad):
        reasons[sim] = causes[sim]
        failed_at_s[sim] = float(before[sim])
      diverged |= bad
      stepping &= ~diverged
      group.steps += stepping
      logic.after_physics(group.qpos, group.qvel, group.body_mass, group.sensordata,
                          group.time, group.thrust, rows=stepping)
    logic.control(group.qpos, group.qvel, rows=active & ~diverged)
    finished = active & (diverged | logic.captured | (group.time >= group.limits))
    for row in np.flatnonzero(finished):
      yield group.outcome(row, *((reasons[row], failed_at_s[row]) if diverged[row] else ()))
      member = shared.pop()
      if member is not None:
        group.start(row, *member)
        if reset is not None:
          started = np.zeros(len(active), bool)
          started[row] = True
          reset(started)
      else:
        active[row] = False
    if stop.is_set():
      return
