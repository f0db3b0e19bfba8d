"""The batch runner: many capture episodes of one compiled scene on `mujoco.batch`.

`mujoco.batch.Batch` steps `nsim` simulations of one model on a thread pool, bit-identical
to a loop of `mj_step`. Between steps everything else runs on numpy arrays over the batch
axis, through the control step the composer task runs with a batch of one
(`suite.control_step.ControlStep`: trackers, thrust, orbital force, propellant, health,
capture logic, state machine), in the batched runners' one episode loop
(`runners.rows.run_episodes`). Every episode starts through
`starts.initialize` on a scratch copy of the physics, exactly as the composer task does, and
its integration state is copied into a free batch row. Episodes that end are replaced by the
next ones, so the batch stays full.

On more than 2 cores the episodes are split over streams: batches stepped by their own Python
threads (`Batch.step` releases the GIL), so that the numpy of one overlaps the physics of
another instead of leaving every core idle while it runs; on 2 cores one batch with both
threads is faster (benchmarks/throughput.py).

A simulation that diverges (MuJoCo raises, or `health.step_causes`, the composer task's rule
set, finds the step untrustworthy: a fatal MuJoCo warning, a non-finite state or force, or
MuJoCo's silent reset after a bad acceleration setting its clock back) ends as `diverged`
with the reason and the time of the failing step's start, and does not stop the others; so
does one whose start fails (`rows.EpisodeRows.failed_start`).
"""

from __future__ import annotations

import collections
import os
import queue
import threading
import time
from typing import Iterable, Iterator

import mujoco
import mujoco.batch
import numpy as np

from debris_suite import validation
from debris_suite.physics.dynamics import SpacecraftDynamics
from debris_suite.runners.rows import EpisodeOutcome, EpisodeRows, run_episodes
from debris_suite.runners.spec import EpisodeSpec
from debris_suite.suite.scene import build_scene

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def settings_group_key(scene_settings, task_settings):
  """Episodes that can share one compiled model and one tracker law."""
  return (scene_settings, task_settings.controller, task_settings.controller_gains,
          task_settings.control_timestep_s, task_settings.criteria, task_settings.state_machine,
          task_settings.run_state_machine, task_settings.uncertainty)


def grouped(specs: Iterable[EpisodeSpec]) -> list:
  """The specs in groups that share one model and tracker law (`settings_group_key`), in
  the order each group first appears: [(scene settings, task settings of its first
  episode, [(spec, its task settings), ...])]. Both batched runners (this one, MuJoCo Warp)
  group by it."""
  groups = collections.OrderedDict()
  for spec in specs:
    scene_settings, task_settings = spec.settings()
    groups.setdefault(settings_group_key(scene_settings, task_settings), []).append(
        (spec, task_settings))
  return [(key[0], members[0][1], members) for key, members in groups.items()]


def group_key(spec: EpisodeSpec):
  """The key under which `run` batches a spec with others."""
  return settings_group_key(*spec.settings())


class _Group(EpisodeRows):
  """One `mujoco.batch.Batch` as a `Stepper`, its scene and the per-row episode state for
  one group of compatible episodes."""

  def __init__(self, scene_settings, task_settings, nsim, nthread, timing):
    self.scene = build_scene(scene_settings)
    self.physics = self.scene.compile()  # Scratch: episode starts are built here.
    self.mj_model = self.physics.model.ptr
    self.spacecraft = SpacecraftDynamics(self.scene, self.physics).spacecraft
    self.task_settings = task_settings
    self.batch = mujoco.batch.Batch(self.mj_model, nsim, nthread)
    if self.batch.nstate != mujoco.mj_stateSize(self.mj_model, _STATE):
      raise RuntimeError('mujoco.batch rows are not mjSTATE_INTEGRATION vectors')
    self.qpos, self.qvel = self.batch.bind('qpos'), self.batch.bind('qvel')
    self.time, self.xfrc = self.batch.bind('time'), self.batch.bind('xfrc_applied')
    self.sensordata = self.batch.bind('sensordata')
    self.body_mass = self.batch.expand('body_mass')
    self.body_inertia = self.batch.expand('body_inertia')
    self.m0_mass = self.mj_model.body_mass.copy()
    self.m0_inertia = self.mj_model.body_inertia.copy()
    self.init_rows(scene_settings, task_settings, nsim)
    self.timing = timing

  def load_row(self, row: int) -> None:
    mujoco.mj_getState(self.mj_model, self.physics.data.ptr, self.batch.state[row], _STATE)

  # The `Stepper`.

  def warnings(self) -> np.ndarray:
    return self.batch.warning.copy()

  def step(self, rows) -> dict:
    """`Batch.step` of the rows in `rows`; {row: MuJoCo's error} for those that raised."""
    ids = np.flatnonzero(rows)
    tick = time.perf_counter()
    errors = {}
    try:
      self.batch.step(ids=ids)
    except mujoco.batch.SimulationError as error:
      errors = {int(sim): f'MuJoCo error: {self.batch.error(int(sim))}' for sim in error.ids}
    if self.timing is not None:
      self.timing['physics_s'] = self.timing.get('physics_s', 0.0) + time.perf_counter() - tick
      self.timing['steps'] = self.timing.get('steps', 0) + len(ids)
    return errors

  def settle(self, rows) -> None:
    """Nothing to restore: `Batch.step` steps only the rows asked."""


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


def default_streams(nthread: int) -> int:
  """`run`'s streams when none are given: one batch with every thread on up to 2 cores
  (benchmarks/throughput.py on 2 cores: 0.86 of bare stepping against 0.76 for 2 streams,
  the logic between steps being small next to the physics), else `min(nthread, 4)`."""
  return 1 if nthread <= 2 else min(nthread, 4)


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
    streams: Batches stepped concurrently (default: `default_streams(nthread)`: one batch
      on up to 2 cores, else `min(nthread, 4)`); each gets `nthread // streams` threads of
      mujoco.batch's pool.
    policy: A batched policy's factory (`runners.user_agent`): each batch calls it once and
      commands its thrust with the result instead of the task's PID/SMC tracker. None: the
      tracker (the default; then nothing here changes).
  """
  nthread = nthread or os.cpu_count() or 1
  streams = streams or default_streams(nthread)
  validation.require_int_at_least('nsim', nsim, 1)
  validation.require_int_at_least('streams', streams, 1)
  work = [(scene_settings, task_settings, _SharedQueue(members))
          for scene_settings, task_settings, members in grouped(specs)]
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


def _run_group(scene_settings, task_settings, shared, nsim, nthread, timing, stop,
               policy_factory=None):
  first = shared.pop()
  if first is None:
    return
  group = _Group(scene_settings, task_settings, min(nsim, len(shared) + 1), nthread, timing)
  pending = [first]
  yield from run_episodes(group, lambda: pending.pop() if pending else shared.pop(),
                          policy_factory, stop)
