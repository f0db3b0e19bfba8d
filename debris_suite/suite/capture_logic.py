"""The rules of B capture episodes of one scene, on arrays with a leading batch axis.

Both runners call this one class: the composer task with B = 1, the batch runner
(`debris_suite.runners.batch`) with B = its number of simulations. Per physics step,
`after_physics` reads the state (qpos, qvel, body_mass, sensordata, time) and updates the
contact state, the capture test and the metrics; per control step, `control` runs the
paper's state machine and returns the corner targets.
"""

from __future__ import annotations

import numpy as np

from debris_suite import geometry
from debris_suite.agents import fsm
from debris_suite.suite import capture


class CaptureLogic:
  """Capture state and metrics of B episodes.

  Args:
    spacecraft: The scene's `SpacecraftModel` (point masses, corner rows).
    task_settings: A `capture_task.TaskSettings`.
    side_length_m: Fully stretched side of the net, m.
    contact_addresses: sensordata indices of the scene's contact sensors (Envisat's contacts,
      then Envisat against each satellite), (5,).
    batch: B.
    target_boxes: The target's geoms as boxes in its body frame (`Scene.target_boxes`),
      for the state machine's off-target test (`fsm.StateMachineSettings.loss_distance_m`).
  """

  def __init__(self, spacecraft, task_settings, side_length_m, contact_addresses, batch,
               target_boxes=None):
    self._spacecraft = spacecraft
    self._criteria = task_settings.criteria
    self._machine_settings = task_settings.state_machine
    self._side_length_m = side_length_m
    self._contact_addresses = np.asarray(contact_addresses)
    self._hold_time_s = self._criteria.hold_steps * spacecraft.timestep_s
    self.batch = batch
    self.machine = fsm.MachineState.initial(batch)
    self.in_contact = np.zeros(batch, bool)
    self.hold = np.zeros(batch, int)
    self.captured = np.zeros(batch, bool)
    self.time_to_capture_s = np.full(batch, np.nan)
    self.first_contact_s = np.full(batch, np.nan)
    self.effective_area_m2 = np.full(batch, np.nan)
    self.peak_thrust_n = np.zeros(batch)
    self.targets = np.zeros((batch, 4, 3))
    self._target_boxes = target_boxes
    if target_boxes is None and (self._machine_settings.loss_distance_m is not None or
                                 self._criteria.contact_distance_m is not None):
      raise ValueError('target_boxes are needed when fsm.loss_distance_m or '
                       'capture.contact_distance_m is set')
    self._target_quaternion_addresses = spacecraft.index.qpos_addresses[0, 0] + np.arange(3, 7)

  def reset(self, rows: np.ndarray) -> None:
    """Starts new episodes in `rows` (a boolean mask or indices); call `control` next."""
    self.machine.reset(rows)
    self.in_contact[rows] = False
    self.hold[rows] = 0
    self.captured[rows] = False
    self.time_to_capture_s[rows] = np.nan
    self.first_contact_s[rows] = np.nan
    self.effective_area_m2[rows] = np.nan
    self.peak_thrust_n[rows] = 0.0

  def net_contacts(self, sensordata: np.ndarray) -> np.ndarray:
    """Net-Envisat contacts per episode, (B,): Envisat's contacts minus the satellites'."""
    found = sensordata[:, self._contact_addresses]
    return found[:, 0] - found[:, 1:].sum(axis=1)

  def corners(self, qpos: np.ndarray) -> np.ndarray:
    return self._spacecraft.index.positions(qpos)[:, self._spacecraft.corner_rows]

  _STATE = ('in_contact', 'hold', 'captured', 'time_to_capture_s', 'first_contact_s',
            'effective_area_m2', 'peak_thrust_n', 'targets')

  def _keep_rows(self, rows, before: dict, machine_before) -> None:
    """Restores every row outside `rows` to its state in `before` (the others ran)."""
    if rows is None:
      return
    for name, old in before.items():
      new = getattr(self, name)
      mask = rows.reshape(rows.shape + (1,) * (new.ndim - 1))
      setattr(self, name, np.where(mask, new, old))
    if machine_before is not None:
      self.machine.keep(rows, machine_before)

  def _snapshot(self, rows, machine: bool = True):
    """The state to restore outside `rows`; the machine's too unless `machine` is False."""
    if rows is None:
      return None, None
    return ({name: getattr(self, name).copy() for name in self._STATE},
            self.machine.copy() if machine else None)

  def net_distance(self, qpos: np.ndarray) -> np.ndarray:
    """Distance from the nearest net node's centre to the target's surface, (B,) m."""
    positions = self._spacecraft.index.positions(qpos)
    rotation = geometry.quaternion_to_matrix(qpos[:, self._target_quaternion_addresses])
    relative = positions[:, 1:] - positions[:, :1]
    local = (relative[..., :, None] * rotation[:, None]).sum(axis=-2)  # R^T (p - c).
    return geometry.distance_to_boxes(local, *self._target_boxes).min(axis=-1)

  def off_target(self, qpos: np.ndarray) -> np.ndarray:
    """No net node within `loss_distance_m` of the target's surface, (B,) bool."""
    return self.net_distance(qpos) > self._machine_settings.loss_distance_m

  def after_physics(self, qpos, qvel, body_mass, sensordata, time_s, thrust_n,
                    rows=None) -> None:
    """Contact, the capture test and the metrics after one physics step, all (B, ...).

    Args:
      rows: Boolean mask (B,) of the episodes that stepped; None for all.
    """
    before, machine_before = self._snapshot(rows, machine=False)  # It does not change the machine.
    self._after_physics(qpos, qvel, body_mass, sensordata, time_s, thrust_n)
    self._keep_rows(rows, before, machine_before)

  def _after_physics(self, qpos, qvel, body_mass, sensordata, time_s, thrust_n) -> None:
    index = self._spacecraft.index
    positions = index.positions(qpos)
    velocities = index.velocities(qvel)
    masses = index.masses(body_mass)
    self.in_contact = self.net_contacts(sensordata) > 0
    corners = positions[:, self._spacecraft.corner_rows]
    first = self.in_contact & np.isnan(self.first_contact_s)
    if np.any(first):
      self.first_contact_s = np.where(first, time_s, self.first_contact_s)
      area = capture.effective_area(corners, positions[:, 1:].mean(axis=1), positions[:, 0])
      self.effective_area_m2 = np.where(first, area, self.effective_area_m2)
    if self._criteria.barycentre == 'system':
      net_velocity = (masses[:, 1:, None] * velocities[:, 1:]).sum(axis=1) / \
          masses[:, 1:].sum(axis=1, keepdims=True)
    else:
      net_velocity = velocities[:, 1:].mean(axis=1)
    touching = self.in_contact
    if self._criteria.contact_distance_m is not None:
      touching = touching | (self.net_distance(qpos) <= self._criteria.contact_distance_m)
    met = capture.conditions_met(self._criteria, touching, corners, net_velocity,
                                 velocities[:, 0])
    self.hold = capture.update_hold(self.hold, met)
    self.peak_thrust_n = np.maximum(self.peak_thrust_n,
                                    np.linalg.norm(thrust_n, axis=-1).max(axis=-1))
    done = ~self.captured & (self.hold >= self._criteria.hold_steps)
    self.time_to_capture_s = np.where(done, time_s - self._hold_time_s, self.time_to_capture_s)
    self.captured = self.captured | done

  def control(self, qpos, qvel, rows=None) -> np.ndarray:
    """Advances the state machine one control step; the corner targets, (B, 4, 3) m.

    Args:
      qpos: (B, nq).
      qvel: (B, nv).
      rows: Boolean mask (B,) of the episodes to advance; None for all.
    """
    before, machine_before = self._snapshot(rows)
    positions = self._spacecraft.index.positions(qpos)
    velocities = self._spacecraft.index.velocities(qvel)
    corners = self._spacecraft.corner_rows
    off_target = (None if self._machine_settings.loss_distance_m is None
                  else self.off_target(qpos))
    self.targets = fsm.step(self._machine_settings, self.machine, positions[:, corners],
                            positions[:, 0], self.in_contact, self._side_length_m, off_target,
                            velocities[:, corners] - velocities[:, :1])
    self._keep_rows(rows, before, machine_before)
    return self.targets

  def metrics(self, row: int, propellant_used_kg: np.ndarray) -> dict:
    """The metrics of episode `row` (see the README's "Capture tasks")."""
    def optional(value):
      return None if np.isnan(value) else float(value)
    return dict(captured=bool(self.captured[row]),
                time_to_capture_s=optional(self.time_to_capture_s[row]),
                first_contact_s=optional(self.first_contact_s[row]),
                effective_area_m2=optional(self.effective_area_m2[row]),
                retries=int(self.machine.retries[row]),
                peak_thrust_n=float(self.peak_thrust_n[row]),
                propellant_used_kg=[float(u) for u in propellant_used_kg],
                total_propellant_kg=float(np.sum(propellant_used_kg)),
                phase=fsm.PHASE_NAMES[int(self.machine.phase[row])])
