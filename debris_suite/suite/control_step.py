"""One control step (20 ms by default) of B capture episodes, written once for every runner.

A control step, over a `physics.dynamics.Stepper` (B simulations' arrays and a step):
  1. `command`: the low-level controller (PID, SMC or any registered tracker) or a batched
     policy turns the state machine's corner targets into thrust commands, (B, 4, 3) N.
  2. `physics_step`, `physics_steps` times: thrust clipping, orbital force and propellant
     (`physics.dynamics.PhysicsStep`), the simulator's step, the health rules, then the
     capture test and metrics (`CaptureLogic.after_physics`) of the rows still healthy.
  3. `control`: the state machine's next targets (`CaptureLogic.control`).
The composer task is a batch of one whose substeps dm_control runs: its hooks call
`before_physics` (`before_substep`), `after_physics` (`after_substep`) and `control`
(`after_step`); the `mujoco.batch` and MuJoCo Warp runners call `step`, which runs the same
three over their steppers.

`OBSERVATIONS` is the one table of what an agent observes: the composer task's observables
read it with B = 1 and a batched policy gets it with the runner's B.

The uncertain world (`world`): under an `Uncertainty` other than the perfect world's, a
`world.stages.World` stands between the simulator and the controller. The state machine, the
tracker and the observations of the corners and the target read what it senses (`belief`,
updated once per control step in `control`), and the thrusters deliver what it makes of the
command (`actuate`, once per control step, before propulsion clips it). The capture test and
the metrics read the simulator. Under `none` there is no `World`: the same arrays as before.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from debris_suite.physics.dynamics import PhysicsStep
from debris_suite.suite.episode_rules import CaptureLogic
from debris_suite.world import stages


class ObservationView(NamedTuple):
  """What an observation reads: a control step and the stepper whose state it steps."""

  control: 'ControlStep'
  stepper: object


def _corners(view):
  return view.control.spacecraft.index.positions(view.control.belief(view.stepper)[0])[
      :, view.control.spacecraft.corner_rows]


def _target_qpos(view, start, stop):
  address = view.control.spacecraft.index.qpos_addresses[0, 0]
  return view.control.belief(view.stepper)[0][:, address + start:address + stop].copy()


def _target_qvel(view, start, stop):
  address = view.control.spacecraft.index.qvel_addresses[0, 0]
  return view.control.belief(view.stepper)[1][:, address + start:address + stop].copy()


class Observation(NamedTuple):
  """One entry of `OBSERVATIONS`: its units and shape (for B episodes), and its reader."""

  description: str
  read: Callable[[ObservationView], np.ndarray]


OBSERVATIONS = {
    'corner_positions': Observation('(B, 4, 3) m, Hill frame', _corners),
    'corner_velocities': Observation(
        '(B, 4, 3) m/s', lambda view: view.control.spacecraft.index.velocities(
            view.control.belief(view.stepper)[1])[:, view.control.spacecraft.corner_rows]),
    'corner_targets': Observation(
        "(B, 4, 3) m, the state machine's targets (the corners themselves with "
        "run_state_machine=False)", lambda view: view.control.logic.targets.copy()),
    'node_positions': Observation(
        '(B, P - 1, 3) m, every net node', lambda view: view.control.spacecraft.index.positions(
            view.stepper.qpos)[:, 1:]),
    'target_position': Observation(
        "(B, 3) m, the target's centre of mass",
        lambda view: view.control.spacecraft.index.positions(
            view.control.belief(view.stepper)[0])[:, 0]),
    'target_orientation': Observation(
        "(B, 4) the target's quaternion (w, x, y, z)", lambda view: _target_qpos(view, 3, 7)),
    'target_angular_velocity': Observation(
        "(B, 3) rad/s, the target's spin in its body frame",
        lambda view: _target_qvel(view, 3, 6)),
    'orbital_force': Observation(
        '(B, 4, 3) N on the satellites in the last physics step',
        lambda view: view.control.physics.orbital[:, view.control.spacecraft.corner_rows]),
    'thrust': Observation('(B, 4, 3) N delivered in the last physics step',
                          lambda view: view.control.physics.thrust.copy()),
    'satellite_masses': Observation('(B, 4) kg',
                                    lambda view: view.control.physics.satellite_masses()),
    'propellant': Observation('(B, 4) kg left', lambda view: view.control.physics.propellant.copy()),
    'net_in_contact': Observation(
        '(B, 1) 1.0 while the net touches the target',
        lambda view: view.control.logic.in_contact.astype(float)[:, None]),
    'phase': Observation(
        '(B, 1) int, 0 orienting, 1 approaching, 2 capturing',
        lambda view: view.control.logic.machine.phase.astype(np.int64)[:, None]),
}


class ControlStep:
  """The control step of B episodes; see the module docstring.

  Attributes:
    physics: The `PhysicsStep` (propellant, thrust, forces; `physics.propellant` (B, 4) kg).
    logic: The `CaptureLogic` (state machine, capture test, metrics).
    tracker: The low-level controller (`agents.tracking`), or None where the agent is
      outside (the composer task: the action is the thrust).
    steps: Physics steps each row's episode has taken, (B,).
    spacecraft: The scene's `SpacecraftModel`.
    world: The `world.stages.World`, or None (the perfect world).

  Args:
    physics: A `PhysicsStep`.
    logic: A `CaptureLogic` of the same B.
    tracker: A tracker or None.
    physics_steps: Physics steps per control step.
    control_timestep_s: s.
    uncertainty: The episodes' `world.settings.Uncertainty` (None or the perfect world's:
      no `World`).
    nominal_mass: The model's body masses, (nbody,) kg, the target's nominal model (needed
      where the uncertainty draws the target).
    nominal_inertia: The model's body inertias, (nbody, 3) kg m^2.
  """

  def __init__(self, physics: PhysicsStep, logic: CaptureLogic, tracker, physics_steps: int,
               control_timestep_s: float, uncertainty=None, nominal_mass=None,
               nominal_inertia=None):
    self.physics, self.logic, self.tracker = physics, logic, tracker
    self.spacecraft = physics.spacecraft
    self.physics_steps = int(physics_steps)
    self.control_timestep_s = float(control_timestep_s)
    self.steps = np.zeros(logic.batch, int)
    self.world = None
    if uncertainty is not None and not uncertainty.perfect:
      index = self.spacecraft.index
      self.world = stages.World(
          uncertainty, stages.layout_of(index, self.spacecraft.corner_rows), logic.batch,
          self.control_timestep_s, self.spacecraft.satellite.thrust_limit_n,
          stages.target_bodies_of(index), nominal_mass, nominal_inertia)

  def belief(self, stepper):
    """(qpos, qvel) as the controller read them at the last control step: the
    simulator's own arrays in the perfect world."""
    if self.world is None or self.world.belief is None:
      return stepper.qpos, stepper.qvel
    return self.world.belief

  def begin(self, stepper, rows: np.ndarray, seeds=None) -> None:
    """New episodes in `rows` (B,) mask, their state already in `stepper`: tanks, capture
    logic, tracker and the state machine's first targets; `seeds`, one integer per row in
    `rows` (`world.noise.episode_seed`), seed the uncertain world's streams."""
    self.physics.reset(rows)
    self.steps[rows] = 0
    self.logic.reset(rows)
    if self.tracker is not None:
      self.tracker.reset_rows(rows)
    if self.world is not None:
      if seeds is None or len(seeds) != int(np.count_nonzero(rows)):
        raise ValueError('an uncertain world needs one seed per started row')
      self.world.reset(stepper, rows, seeds)
    self.logic.control(*self.belief(stepper), rows=rows)

  def observations(self, stepper) -> dict:
    """Every entry of `OBSERVATIONS` for the B episodes, (B, ...) each."""
    view = ObservationView(self, stepper)
    return {name: entry.read(view) for name, entry in OBSERVATIONS.items()}

  def command(self, stepper, policy=None) -> np.ndarray:
    """This control step's thrust commands, (B, 4, 3) N: the tracker's, or `policy`'s (a
    batched policy: observations -> (B, 12) or (B, 4, 3) N)."""
    if policy is None:
      logic = self.logic
      return self.tracker.command(logic.corners(self.belief(stepper)[0]), logic.targets,
                                  self.physics.satellite_masses(), logic.machine.phase,
                                  self.control_timestep_s)
    batch = self.logic.batch
    command = np.asarray(policy(self.observations(stepper)), dtype=float)
    if command.shape not in ((batch, 12), (batch, 4, 3)):
      raise ValueError(f'a batched policy must return thrust of shape ({batch}, 12) or '
                       f'({batch}, 4, 3) N, got {command.shape}')
    return command.reshape(batch, 4, 3)

  def actuate(self, stepper, command_n: np.ndarray, rows=None) -> np.ndarray:
    """What the thrusters deliver over this control step for the command (B, 4, 3) N (the
    command itself in the perfect world); call once per control step, before its physics
    steps. `rows`: (B,) mask of the episodes stepping (None: all)."""
    if self.world is None:
      return command_n
    rows = np.ones(self.logic.batch, bool) if rows is None else rows
    return self.world.actuate(command_n, rows, self.logic.machine.phase, stepper.time,
                              self.physics.satellite_masses())

  def before_physics(self, stepper, command_n: np.ndarray, rows=None) -> None:
    """Before the simulator's step: thrust and orbital force into `stepper.xfrc`."""
    self.physics.before(stepper, command_n, rows)

  def after_physics(self, stepper, errors: dict, rows=None):
    """After the simulator's step (its own failures `errors`, {row: reason}): propellant,
    masses, health, and the capture test of the rows that stepped and stayed healthy.

    Returns:
      (failed (B,) bool, {row: (reason, time at the failing step's start, s)}).
    """
    failed, reasons = self.physics.after(stepper, errors, rows)
    stepped = ~failed if rows is None else rows & ~failed
    stepper.settle(stepped)
    self.steps += stepped
    self.logic.after_physics(stepper.qpos, stepper.qvel, stepper.body_mass,
                             stepper.sensordata, stepper.time, self.physics.thrust,
                             rows=None if rows is None else stepped)
    return failed, reasons

  def control(self, stepper, rows=None) -> np.ndarray:
    """The state machine's next corner targets, (B, 4, 3) m, from what the controller
    senses this control step."""
    if self.world is None:
      return self.logic.control(stepper.qpos, stepper.qvel, rows=rows)
    self.world.sense(stepper, np.ones(self.logic.batch, bool) if rows is None else rows)
    return self.logic.control(*self.belief(stepper), rows=rows,
                              failed_corners=self.world.failed_corners())

  def step(self, stepper, command_n: np.ndarray, active: np.ndarray):
    """One control step of the episodes in `active` (B,) under `command_n` (B, 4, 3) N.

    Returns:
      (diverged (B,) bool, {row: (reason, time at the failing step's start, s)}).
    """
    diverged = np.zeros(len(active), bool)
    reasons = {}
    command_n = self.actuate(stepper, command_n, active)
    for _ in range(self.physics_steps):
      stepping = active & ~diverged
      self.before_physics(stepper, command_n, stepping)
      failed, new = self.after_physics(stepper, stepper.step(stepping), stepping)
      reasons.update(new)
      diverged |= failed
    self.control(stepper, rows=active & ~diverged)
    return diverged, reasons
