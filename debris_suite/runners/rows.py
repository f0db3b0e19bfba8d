"""Episodes in the rows of a batched runner: how a row starts, and the one episode loop.

Both batched runners (`runners.batch` on `mujoco.batch`, `runners.warp` on MuJoCo Warp)
subclass `EpisodeRows` with their simulator (a `physics.dynamics.Stepper`) and run their
episodes through `run_episodes`: a control step of every active row
(`suite.control_step.ControlStep`), then the rows whose episodes ended (captured, diverged
or out of time) yield their outcomes and take the next episodes.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Iterator

import numpy as np
from dm_control.rl import control as rl_control

from debris_suite.agents import tracking
from debris_suite.physics.dynamics import PhysicsStep
from debris_suite.runners.spec import EpisodeSpec
from debris_suite.suite import composer_task, parameters, starts
from debris_suite.suite.episode_rules import CaptureLogic
from debris_suite.suite.control_step import ControlStep
from debris_suite.world import noise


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

  A subclass is the `Stepper` (its arrays `qpos`, `qvel`, `time`, `sensordata`,
  `body_mass`, `body_inertia`, `xfrc` and `step`, `warnings`, `settle`) and sets `scene`,
  `physics` (the scratch physics episode starts are built in), `spacecraft`, `m0_mass` and
  `m0_inertia` (the model's) before it calls `init_rows`; it writes a started row's state in
  `load_row` and may send started rows to its device in `upload`.
  """

  def init_rows(self, scene_settings, task_settings, n: int, propulsion=None) -> None:
    """The control step (capture logic, tracker, propellant, thrust) of `n` rows."""
    logic = CaptureLogic(self.spacecraft, task_settings, scene_settings.net.side_length_m,
                         self.scene.contact_sensor_addresses(self.physics), n,
                         target_boxes=self.scene.target_boxes(self.physics),
                         net_edges=self.scene.net_edges(self.physics, self.spacecraft.index),
                         nearest_contact_address=self.scene.nearest_contact_address(
                             self.physics))
    tracker = tracking.make_tracker(task_settings.controller, task_settings.controller_gains,
                                    scene_settings.satellite.thrust_limit_n)
    self.control = ControlStep(
        PhysicsStep(self.spacecraft, n, propulsion), logic, tracker,
        composer_task.physics_steps_per_control_step(task_settings.control_timestep_s,
                                                     scene_settings.physics.timestep_s),
        task_settings.control_timestep_s, task_settings.uncertainty, self.m0_mass,
        self.m0_inertia)
    self.world_seeds = np.zeros(n, np.int64)  # Each row's `world.noise.episode_seed`.
    self.specs = [None] * n
    self.limits = np.zeros(n)
    self.starts = np.zeros((n, 3))

  # The control step's state, by the names the benches and tests read.

  @property
  def logic(self) -> CaptureLogic:
    return self.control.logic

  @property
  def tracker(self):
    return self.control.tracker

  @property
  def propellant(self) -> np.ndarray:
    """(B, 4) kg left."""
    return self.control.physics.propellant

  @propellant.setter
  def propellant(self, value) -> None:
    self.control.physics.propellant = value

  @property
  def thrust(self) -> np.ndarray:
    """(B, 4, 3) N delivered in the last physics step."""
    return self.control.physics.thrust

  @thrust.setter
  def thrust(self, value) -> None:
    self.control.physics.thrust = value

  @property
  def steps(self) -> np.ndarray:
    return self.control.steps

  def outcome(self, row: int, reason: str | None = None,
              failed_at_s: float | None = None) -> EpisodeOutcome:
    """Row `row`'s finished episode: 'done', or 'diverged' with `reason` at `failed_at_s` s."""
    used = self.spacecraft.satellite.propellant_kg - self.propellant[row]
    metrics = self.logic.metrics(row, used, self.starts[row]).to_record()
    if reason is None:
      return EpisodeOutcome(self.specs[row], 'done', metrics, int(self.steps[row]))
    return EpisodeOutcome(self.specs[row], 'diverged', metrics, int(self.steps[row]),
                          f'{reason} at t = {failed_at_s:.3f} s')

  def start(self, row: int, spec: EpisodeSpec, task_settings) -> None:
    """Builds `spec`'s start in the scratch physics and writes it into row `row`
    (`load_row`); `begin` then starts the row's control step."""
    physics = self.physics
    physics.reset()
    random_state = np.random.RandomState(spec.seed)
    self.starts[row] = starts.initialize(physics, self.scene, task_settings.start,
                                         random_state)
    seed = noise.episode_seed(random_state, task_settings.uncertainty)  # As the composer
    if seed is not None:  # task draws it.
      self.world_seeds[row] = seed
    self.body_mass[row] = self.m0_mass
    self.body_inertia[row] = self.m0_inertia
    self.specs[row] = spec
    self.limits[row] = parameters.episode_time_limit(task_settings)
    self.load_row(row)

  def failed_start(self, row: int, spec: EpisodeSpec, error: Exception) -> EpisodeOutcome:
    """`spec`'s outcome when its start could not be built in row `row` (MuJoCo warned while
    `start` placed it: dm_control's `PhysicsError`): 'diverged' after 0 steps, with the
    metrics of an episode that never began (full tanks, the scene's net position), as the
    composer environment stores it (`suite.environment.CaptureEnvironment.reset`)."""
    mask = np.zeros(len(self.specs), bool)
    mask[row] = True
    self.control.physics.reset(mask)
    self.control.steps[row] = 0
    self.logic.reset(mask)
    self.specs[row] = spec
    self.starts[row] = self.scene.settings.net_position_m
    outcome = self.outcome(row, f'{error} (while its start was built)', 0.0)
    self.park(row)
    return outcome

  def load_row(self, row: int) -> None:
    """Writes the scratch physics' state into row `row`."""
    raise NotImplementedError

  def park(self, row: int) -> None:
    """Row `row` holds no episode any more."""
    self.specs[row] = None

  def upload(self, rows: np.ndarray) -> None:
    """Sends the rows just started or parked, (B,) mask, to the simulator (if it is not the
    host's memory)."""

  def begin(self, started: np.ndarray, restarted: np.ndarray, reset_policy=None) -> None:
    """After rows started (`started`) or parked (`restarted` includes both), (B,) masks."""
    if started.any():
      self.control.begin(self, started, self.world_seeds[started])
      if reset_policy is not None:
        reset_policy(started.copy())
    self.upload(restarted)


def run_episodes(group: EpisodeRows, take: Callable, policy_factory=None,
                 stop=None) -> Iterator[EpisodeOutcome]:
  """Runs `group`'s rows until `take()` (the next (spec, task_settings), or None) is empty
  and every row's episode has ended; yields each outcome as it ends.

  Args:
    group: An `EpisodeRows`; rows whose `specs` entry is set were started by the caller
      (their control step begun), the others take episodes from `take`.
    take: Gives the next episode, or None.
    policy_factory: A batched policy's factory (`runners.user_agent`), called once: its
      policy commands the thrust instead of the tracker. None: the tracker.
    stop: A `threading.Event`; when set, the loop ends after the control step.
  """
  policy = policy_factory() if policy_factory is not None else None
  reset = getattr(policy, 'reset', None)
  rows = len(group.specs)
  active = np.array([spec is not None for spec in group.specs])  # Rows a caller started.
  started = np.zeros(rows, bool)
  for row in np.flatnonzero(~active):
    if not (yield from _start_next(group, row, take)):
      break
    started[row] = True
  active |= started
  group.begin(started, started.copy(), reset)
  control = group.control
  while np.any(active):
    command = control.command(group, policy)
    diverged, reasons = control.step(group, command, active)
    finished = active & (diverged | control.logic.captured | (group.time >= group.limits))
    started, restarted = np.zeros(rows, bool), np.zeros(rows, bool)
    for row in np.flatnonzero(finished):
      yield group.outcome(row, *reasons.get(row, ()))
      restarted[row] = True
      if (yield from _start_next(group, row, take)):
        started[row] = True
      else:
        active[row] = False
        group.park(row)
    if restarted.any():
      group.begin(started, restarted, reset)
    if stop is not None and stop.is_set():
      return


def _start_next(group: EpisodeRows, row: int, take: Callable):
  """Starts the next episode `take` gives in `row`; one whose start fails (MuJoCo warned
  while it was built) yields its 'diverged' outcome and the next is taken. Returns whether
  an episode started (False: `take` is empty)."""
  while True:
    member = take()
    if member is None:
      return False
    try:
      group.start(row, *member)
      return True
    except rl_control.PhysicsError as error:
      yield group.failed_start(row, member[0], error)
