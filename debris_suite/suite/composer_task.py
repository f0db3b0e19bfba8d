"""The capture task (composer.Task): one class, started static or tumbling.

Per physics step (`before_substep` / `after_substep`): orbital force, thrust, propellant and
health through `SpacecraftDynamics`, then the capture test. Per control step (`after_step`):
the paper's state machine (`debris_suite.agents.fsm`) updates the phase and the corner
targets, which the task exposes as observables for the low-level agent (PID, SMC, or any
learning agent) to track. The action is the four thrust vectors, 12 numbers in newtons.

Reward (`reward`): 'sparse' (the paper's, the default): 1 on the step capture is confirmed,
0 otherwise. 'shaped' (an option for learning agents): 1 on that step, otherwise
`SHAPED_CONTACT_REWARD` while the net touches the target minus `SHAPED_DISTANCE_PER_M` times
the distance, m, from the nearest net node to the target's surface. Either way the episode
then ends with discount 0; the time limit (600 s by default) is the environment's.

The state machine (`run_state_machine`): True (the default) runs it as above. False does not
run it: the phase stays 0 (orienting), `corner_targets` are the corners themselves (updated
each control step), there are no retries, and the agent does the whole job from the
observations; the capture test and the metrics are the same.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from debris_suite import fields, limits
from debris_suite.agents import fsm, tracking
from debris_suite.physics import health
from debris_suite.physics.dynamics import SpacecraftDynamics
from debris_suite.suite import capture_criteria, control_step, starts
from debris_suite.suite.episode_rules import CaptureLogic
from debris_suite.suite.metrics import EpisodeMetrics
from debris_suite.suite.scene import Scene
from debris_suite.world import noise, stages
from debris_suite.world.settings import Uncertainty

REWARDS = ('sparse', 'shaped')
SHAPED_CONTACT_REWARD = 1e-2  # Per control step while the net touches the target.
SHAPED_DISTANCE_PER_M = 1e-3  # Per control step per metre, net to target surface.


@dataclasses.dataclass(frozen=True)
class TaskSettings:
  """Settings of a capture task beyond the scene.

  Attributes:
    start: A `starts.StaticStart` or `starts.TumblingStart`.
    controller: Tracking controller (a name in `agents.tracking.CONTROLLERS`). The task
      does not use it; `debris_suite.agents.make_agent` and the batch runner do.
    control_timestep_s: Agent step, s (paper: 20 ms); a multiple of the physics step.
    time_limit_s: Episode length, s (paper: 600).
    criteria: Capture thresholds.
    state_machine: State machine thresholds; its times count in this task's control step
      (`CaptureLogic` gives the machine `control_timestep_s`).
    controller_gains: The gains of `controller`, an instance of its registered gains class
      (`tracking.CONTROLLERS[controller].gains`); None: that class's defaults. Every
      controller, registered here or by a user, receives its gains this one way.
    run_state_machine: Run the paper's state machine inside the task, publishing corner
      targets (False: the agent does the whole job; see the module docstring).
    reward: The paper's sparse reward or a shaped one (see the module docstring).
    uncertainty: What is uncertain (`world.settings.Uncertainty`: sensing, estimation,
      actuation, a failed satellite, the target's model); the default is the perfect world.
  """

  start: object = starts.StaticStart()
  controller: str = fields.setting('smc', bound=fields.choice(tracking.CONTROLLERS),
                                   alias='controller')
  control_timestep_s: float = fields.setting(0.02, bound=fields.TIMESTEP,
                                             alias='control_timestep_s')
  time_limit_s: float = fields.setting(600.0, bound=fields.TIME_LIMIT, alias='time_limit_s')
  criteria: capture_criteria.CaptureCriteria = capture_criteria.CaptureCriteria()
  state_machine: fsm.StateMachineSettings = fsm.StateMachineSettings()
  controller_gains: object = None
  run_state_machine: bool = fields.setting(True, bound=fields.BOOLEAN,
                                           alias='run_state_machine')
  reward: str = fields.setting('sparse', bound=fields.choice(REWARDS), alias='reward')
  uncertainty: Uncertainty = Uncertainty()

  def __post_init__(self):
    if not isinstance(self.start, (starts.StaticStart, starts.TumblingStart)):
      raise ValueError(f'start must be a StaticStart or TumblingStart, got {self.start!r}')
    if not isinstance(self.uncertainty, Uncertainty):
      raise ValueError(f'uncertainty must be a world.settings.Uncertainty, got '
                       f'{self.uncertainty!r}')
    fields.check_bounds(self)
    gains_class = tracking.CONTROLLERS[self.controller].gains
    if self.controller_gains is None:  # Normalised once, here: the class's defaults.
      object.__setattr__(self, 'controller_gains', gains_class())
    elif not isinstance(self.controller_gains, gains_class):
      raise ValueError(f'controller_gains for {self.controller!r} must be a '
                       f'{gains_class.__name__}, got {self.controller_gains!r}')
    if self.control_timestep_s > self.time_limit_s:
      raise ValueError(f'control_timestep_s ({self.control_timestep_s:g} s) must not exceed '
                       f'time_limit_s ({self.time_limit_s:g} s): an episode is whole control '
                       f'steps, and one would overrun the limit')


def physics_steps_per_control_step(control_timestep_s: float, physics_timestep_s: float) -> int:
  """Physics steps in one control step; both runners use it.

  Raises:
    ValueError: Unless the control step is a whole multiple (>= 1) of the physics step, of
      at most `limits.MAX_PHYSICS_STEPS_PER_CONTROL_STEP` physics steps.
  """
  ratio = control_timestep_s / physics_timestep_s
  if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
    raise ValueError(f'control_timestep_s ({control_timestep_s}) must be a whole multiple of '
                     f'physics_timestep_s ({physics_timestep_s})')
  if round(ratio) > limits.MAX_PHYSICS_STEPS_PER_CONTROL_STEP:
    raise ValueError(f'control_timestep_s ({control_timestep_s:g} s) must be at most '
                     f'{limits.MAX_PHYSICS_STEPS_PER_CONTROL_STEP} physics steps of '
                     f'physics_timestep_s ({physics_timestep_s:g} s), got {round(ratio)}')
  return int(round(ratio))


class CaptureTask(composer.Task):
  """Capture the target (Envisat, or any debris) with the net; see the module docstring."""

  def __init__(self, scene: Scene, settings: TaskSettings = TaskSettings()):
    physics_step = scene.settings.physics.timestep_s
    physics_steps_per_control_step(settings.control_timestep_s, physics_step)
    self._scene = scene
    self._settings = settings
    self.set_timesteps(control_timestep=settings.control_timestep_s,
                       physics_timestep=physics_step)
    self._task_observables = self._build_observables()
    for item in self._task_observables.values():
      item.enabled = True

  @property
  def root_entity(self):
    return self._scene.arena

  @property
  def scene(self) -> Scene:
    return self._scene

  @property
  def dynamics(self) -> SpacecraftDynamics:
    """Forces, thrust and propellant of the compiled scene."""
    return self._dynamics

  @property
  def logic(self) -> CaptureLogic:
    """The capture rules of this episode (a batch of one): the state machine's state
    (`logic.machine`), the capture test's (`logic.state`), `net_distance`; for tools that
    trace an episode. Read it; the task writes it."""
    return self._logic

  @property
  def settings(self) -> TaskSettings:
    return self._settings

  def set_start(self, start) -> None:
    """Starts the episodes after the next reset from `start` (the scene is unchanged).

    Args:
      start: A `starts.StaticStart` or `starts.TumblingStart`.
    """
    self._settings = dataclasses.replace(self._settings, start=start)

  @property
  def task_observables(self):
    return self._task_observables

  def action_spec(self, physics):
    limit = self._scene.settings.satellite.thrust_limit_n
    return specs.BoundedArray((12,), np.float64, -limit, limit,
                              name='thrust_n (4 satellites x, y, z; norm clipped per satellite)')

  # Episode life cycle.

  def after_compile(self, physics, random_state):
    self._scene.settings.physics.apply_flags(physics.model.ptr)
    self._dynamics = SpacecraftDynamics(self._scene, physics)
    self._logic = CaptureLogic(self._dynamics.spacecraft, self._settings,
                               self._scene.settings.net.side_length_m,
                               self._scene.contact_sensor_addresses(physics), batch=1,
                               target_boxes=self._scene.target_boxes(physics),
                               net_edges=self._scene.net_edges(
                                   physics, self._dynamics.spacecraft.index),
                               nearest_contact_address=self._scene.nearest_contact_address(
                                   physics))
    self.start_position_m = np.asarray(self._scene.settings.net_position_m, dtype=float)
    # The target's nominal model (the uncertain world draws each episode's about it).
    self._nominal_mass = physics.model.body_mass.copy()
    self._nominal_inertia = physics.model.body_inertia.copy()
    self._reset_episode_state(physics, seed=0)  # Observables are read once after compiling.

  def initialize_episode(self, physics, random_state):
    self.start_position_m = starts.initialize(physics, self._scene, self._settings.start,
                                              random_state)
    # Drawn after the start, as the batch runners draw it.
    self._reset_episode_state(physics, noise.episode_seed(random_state,
                                                          self._settings.uncertainty))

  def _reset_episode_state(self, physics, seed=None):
    self.healthy_time_s = float(physics.data.time)
    target = stages.target_bodies_of(self._dynamics.spacecraft.index)  # Its nominal model
    physics.model.body_mass[target] = self._nominal_mass[target]  # (the same values in a
    physics.model.body_inertia[target] = self._nominal_inertia[target]  # perfect world).
    self._dynamics.reset(physics)
    # The agent is outside (the action is the thrust): no tracker here.
    self._control = control_step.ControlStep(
        self._dynamics.physics_step, self._logic, None,
        physics_steps_per_control_step(self._settings.control_timestep_s,
                                       self._scene.settings.physics.timestep_s),
        self._settings.control_timestep_s, self._settings.uncertainty, self._nominal_mass,
        self._nominal_inertia)
    self._control.begin(self._dynamics.stepper(physics), np.array([True]),
                        None if seed is None else [seed])
    self._delivered = None

  def before_step(self, physics, action, random_state):
    """The action is thrust: what the thrusters deliver of it this control step
    (`ControlStep.actuate`), applied per physics step in `before_substep`."""
    command = np.asarray(action, dtype=float).reshape(4, 3)
    self._delivered = self._control.actuate(self._dynamics.stepper(physics), command[None])

  def before_substep(self, physics, action, random_state):
    self._control.before_physics(self._dynamics.stepper(physics), self._delivered)

  def after_substep(self, physics, random_state):
    failed, reasons = self._control.after_physics(self._dynamics.stepper(physics), {})
    if failed[0]:
      raise health.SimulationDivergedError(float(physics.data.time), reasons[0][0])
    self.healthy_time_s = float(physics.data.time)  # The last time the state passed the checks.

  def after_step(self, physics, random_state):
    self._control.control(self._dynamics.stepper(physics))

  @property
  def _captured(self) -> bool:
    return bool(self._logic.captured[0])

  def get_reward(self, physics):
    if self._captured:
      return 1.0
    if self._settings.reward == 'sparse':
      return 0.0
    distance_m = float(self._logic.net_distance(physics.data.qpos[None])[0])
    return (SHAPED_CONTACT_REWARD * float(self._logic.in_contact[0])
            - SHAPED_DISTANCE_PER_M * distance_m)

  def should_terminate_episode(self, physics):
    return self._captured

  def get_discount(self, physics):
    return 0.0 if self._captured else 1.0

  # State the observables and metrics read.

  def _observe(self, name, physics) -> np.ndarray:
    """`control_step.OBSERVATIONS[name]` of this episode (the batch of one's row)."""
    view = control_step.ObservationView(self._control, self._dynamics.stepper(physics))
    return control_step.OBSERVATIONS[name].read(view)[0]

  def corner_positions(self, physics) -> np.ndarray:
    return self._observe('corner_positions', physics)

  def target_position(self, physics) -> np.ndarray:
    return self._observe('target_position', physics)

  @property
  def phase(self) -> int:
    return int(self._logic.machine.phase[0])

  def episode_metrics(self) -> EpisodeMetrics:
    """Episode metrics so far, typed; see the README's "Capture tasks" section."""
    used = self._scene.settings.satellite.propellant_kg - self._dynamics.propellant_kg
    return self._logic.metrics(0, used, self.start_position_m)

  def metrics(self) -> dict:
    """Episode metrics so far, as the results store keeps them (`EpisodeMetrics.to_record`)."""
    return self.episode_metrics().to_record()

  def _build_observables(self):
    """Every entry of the one observation table (`control_step.OBSERVATIONS`), B = 1."""
    return {name: observable.Generic(lambda physics, name=name: self._observe(name, physics))
            for name in control_step.OBSERVATIONS}
