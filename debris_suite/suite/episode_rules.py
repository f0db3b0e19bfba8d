"""The rules of B capture episodes of one scene, on arrays with a leading batch axis.

Both runners call this one class: the composer task with B = 1, the batch runner
(`debris_suite.runners.batch`) with B = its number of simulations. Per physics step,
`after_physics` reads the state (qpos, qvel, body_mass, sensordata, time) and updates the
contact state, the capture test and the metrics; per control step, `control` runs the
paper's state machine and returns the corner targets.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from debris_suite import batch_state, geometry, limits, portable
from debris_suite.agents import fsm
from debris_suite.suite import capture_criteria
from debris_suite.suite.metrics import EpisodeMetrics


def _rotate_transposed(vectors: np.ndarray, rotation: np.ndarray) -> np.ndarray:
  """R^T v for vectors (B, ..., 3) and rotations (B, 3, 3): the sum over the rotation's rows
  that `(v[..., :, None] * R[:, None]).sum(axis=-2)` computes, in its order (the same bits),
  without its (B, ..., 3, 3) products."""
  shape = (rotation.shape[0],) + (1,) * (vectors.ndim - 2) + (3,)
  rows = [rotation[:, j].reshape(shape) for j in range(3)]
  return vectors[..., 0:1] * rows[0] + vectors[..., 1:2] * rows[1] + vectors[..., 2:3] * rows[2]


@dataclasses.dataclass
class CaptureState(batch_state.BatchState):
  """Per-episode capture state; every field is an array with the batch axis B first.

  Attributes:
    in_contact: (B,) the net touched the target in the last physics step.
    hold: (B,) consecutive physics steps the capture conditions have held.
    captured: (B,) capture confirmed.
    time_to_capture_s: (B,) s, start of the confirming hold (NaN: not yet).
    first_contact_s: (B,) s (NaN: no contact yet).
    effective_area_m2: (B,) m^2 at first contact (NaN: no contact yet).
    peak_thrust_n: (B,) N, largest thrust of any satellite so far.
    peak_edge_strain: (B,) largest relative stretch of any net edge so far (-inf: no step).
    peak_edge_strain_s: (B,) s, when it was reached (NaN: no step).
    peak_penetration_m: (B,) m, deepest interpenetration of a contact with the target so far.
    targets: (B, 4, 3) m, the corner targets the state machine last published.
  """

  in_contact: np.ndarray = batch_state.field(False)
  hold: np.ndarray = batch_state.field(0)
  captured: np.ndarray = batch_state.field(False)
  time_to_capture_s: np.ndarray = batch_state.field(np.nan)
  first_contact_s: np.ndarray = batch_state.field(np.nan)
  effective_area_m2: np.ndarray = batch_state.field(np.nan)
  peak_thrust_n: np.ndarray = batch_state.field(0.0)
  peak_edge_strain: np.ndarray = batch_state.field(-np.inf)
  peak_edge_strain_s: np.ndarray = batch_state.field(np.nan)
  peak_penetration_m: np.ndarray = batch_state.field(0.0)
  targets: np.ndarray = batch_state.field(0.0, (4, 3))


class CaptureLogic:
  """Capture state and metrics of B episodes.

  Attributes:
    state: The `CaptureState` (`captured`, `in_contact` and `targets` also read here).
    machine: The state machine's `fsm.MachineState`.
    spacecraft, criteria, machine_settings, control_timestep_s, run_state_machine,
    side_length_m, target_boxes: The arguments' and task settings' values (read, not
      changed: the Warp backend's `DeviceCaptureLogic` builds its kernels' settings from
      them).
    hold_steps: The capture hold, physics steps; hold_time_s: the time it spans, s.
    target_quaternion_addresses: qpos indices of the target's quaternion, (4,).

  Args:
    spacecraft: The scene's `SpacecraftModel` (point masses, corner rows).
    task_settings: A `composer_task.TaskSettings`.
    side_length_m: Fully stretched side of the net, m.
    contact_addresses: sensordata indices of the scene's contact sensors (Envisat's contacts,
      then Envisat against each satellite), (5,).
    batch: B.
    target_boxes: The target's geoms as boxes in its body frame (`Scene.target_boxes`),
      for the state machine's off-target test (`fsm.StateMachineSettings.loss_distance_m`).
    net_edges: The net's edges as rows of `spacecraft.index` (E, 2) and their rest lengths
      (E,) m (`Scene.net_edges`), for the peak edge strain; None: not measured.
    nearest_contact_address: sensordata index of the target's deepest contact's distance
      (`Scene.nearest_contact_address`), for the peak penetration; None: not measured.
  """

  def __init__(self, spacecraft, task_settings, side_length_m, contact_addresses, batch,
               target_boxes=None, net_edges=None, nearest_contact_address=None):
    self.spacecraft = spacecraft
    self.criteria = task_settings.criteria
    self.machine_settings = task_settings.state_machine
    self.control_timestep_s = task_settings.control_timestep_s  # The machine's step.
    self.run_state_machine = task_settings.run_state_machine
    self.side_length_m = side_length_m
    self._contact_addresses = np.asarray(contact_addresses)
    # The hold, counted in physics steps, and the time it spans (the start of the hold is
    # the capture time).
    self.hold_steps = limits.whole_steps(self.criteria.hold_s, spacecraft.timestep_s)
    self.hold_time_s = self.hold_steps * spacecraft.timestep_s
    self.batch = batch
    self.net_edges = net_edges
    self.nearest_contact_address = nearest_contact_address
    self.machine = fsm.MachineState.initial(batch)
    self.state = CaptureState.initial(batch)
    self.target_boxes = target_boxes
    if target_boxes is not None:  # The boxes' bounding box in the target's frame: (centre,
      centres, half_sizes, axes = (np.asarray(part, dtype=float) for part in target_boxes)
      extent = (np.abs(axes) * half_sizes[:, None, :]).sum(axis=-1)  # half size), (3,) m each.
      low, high = (centres - extent).min(axis=0), (centres + extent).max(axis=0)
      self._target_bounds = ((low + high) / 2, (high - low) / 2)
    if target_boxes is None and (self.machine_settings.loss_distance_m is not None or
                                 self.criteria.contact_distance_m is not None):
      raise ValueError('target_boxes are needed when fsm.loss_distance_m or '
                       'capture.contact_distance_m is set')
    self.target_quaternion_addresses = spacecraft.index.qpos_addresses[0, 0] + np.arange(3, 7)
    # The free joint's angular velocity, in the target's body frame (MuJoCo's convention).
    self._target_spin_addresses = spacecraft.index.qvel_addresses[0, 0] + np.arange(3, 6)
    few = np.concatenate([[0], spacecraft.corner_rows])  # The target, then the corners.
    self._few_addresses = spacecraft.index.qpos_addresses[few]
    self._few_offsets = spacecraft.index.position_offsets_m[few]
    self._few_velocity_addresses = spacecraft.index.qvel_addresses[few]

  @property
  def captured(self) -> np.ndarray:
    """(B,) capture confirmed."""
    return self.state.captured

  @property
  def in_contact(self) -> np.ndarray:
    """(B,) the net touched the target in the last physics step."""
    return self.state.in_contact

  @property
  def targets(self) -> np.ndarray:
    """(B, 4, 3) m, the corner targets of the last control step."""
    return self.state.targets

  def reset(self, rows: np.ndarray) -> None:
    """Starts new episodes in `rows` (a boolean mask or indices); call `control` next."""
    self.machine.reset(rows)
    self.state.reset(rows)

  def net_contacts(self, sensordata: np.ndarray) -> np.ndarray:
    """Net-Envisat contacts per episode, (B,): Envisat's contacts minus the satellites'."""
    found = sensordata.take(self._contact_addresses, axis=1)
    return found[:, 0] - found[:, 1:].sum(axis=1)

  def corners(self, qpos: np.ndarray) -> np.ndarray:
    """The four corners' positions, (B, 4, 3) m."""
    return self._target_and_corners(qpos)[:, 1:]

  def _target_and_corners(self, qpos: np.ndarray) -> np.ndarray:
    """The target's and the four corners' positions, (B, 5, 3) m: those rows of
    `index.positions(qpos)`, the same bits, without reading every node."""
    return qpos.take(self._few_addresses, axis=-1) + self._few_offsets

  def _local_nodes(self, qpos: np.ndarray, positions=None) -> np.ndarray:
    """The net nodes' centres in the target's body frame, R^T (p - c), (B, P - 1, 3) m
    (`positions`: `index.positions(qpos)` if already known)."""
    if positions is None:
      positions = self.spacecraft.index.positions(qpos)
    rotation = geometry.quaternion_to_matrix(qpos[:, self.target_quaternion_addresses])
    relative = positions[:, 1:] - positions[:, :1]
    return _rotate_transposed(relative, rotation)

  def net_distance(self, qpos: np.ndarray) -> np.ndarray:
    """Distance from the nearest net node's centre to the target's surface, (B,) m."""
    return geometry.distance_to_boxes(self._local_nodes(qpos), *self.target_boxes).min(axis=-1)

  def net_within(self, qpos: np.ndarray, distance_m: float, rows=None,
                 positions=None) -> np.ndarray:
    """`net_distance(qpos) <= distance_m`, (B,) bool, for the rows of the (B,) mask `rows`
    (None: all; False elsewhere); `positions`: `index.positions(qpos)` if already known.

    The same distances, to the bit, for the nodes that can decide it: a node farther than
    `distance_m` (along some world axis) from the world-aligned box around the target's
    boxes is farther from every box, so only the others are turned into the target's frame
    and measured.
    """
    within = np.zeros(len(qpos), bool)
    rows = np.ones(len(qpos), bool) if rows is None else rows
    if not rows.any():
      return within
    ids = None
    if rows.sum() * 4 < len(rows):  # Few rows: gathered; else every row, cheaper than a gather.
      ids = np.flatnonzero(rows)
      qpos, rows = qpos[ids], rows[ids]
      positions = None if positions is None else positions[ids]
    if positions is None:
      positions = self.spacecraft.index.positions(qpos)
    relative = positions[:, 1:] - positions[:, :1]
    rotation = geometry.quaternion_to_matrix(qpos[:, self.target_quaternion_addresses])
    centre, half = self._target_bounds
    # Products summed in index order, not by BLAS (whose order is the CPU's choice).
    reach = portable.matrix_vector(np.abs(rotation), half) + (distance_m + 1e-6)  # 1 um: never
    offset = portable.matrix_vector(rotation, centre)  # too tight for round-off.
    near = np.repeat(rows[:, None], relative.shape[1], axis=1)
    for axis in range(3):  # |relative - R centre| <= reach along each world axis.
      near &= np.abs(relative[..., axis] - offset[:, None, axis]) <= reach[:, None, axis]
    row, node = np.nonzero(near)
    if len(row):
      local = _rotate_transposed(relative[row, node], rotation[row])
      close = geometry.distance_to_boxes(local, *self.target_boxes) <= distance_m
      within[row[close] if ids is None else ids[row[close]]] = True
    return within

  def off_target(self, qpos: np.ndarray, rows=None) -> np.ndarray:
    """No net node within `loss_distance_m` of the target's surface, (B,) bool (for the rows
    of the mask `rows`, None: all; True elsewhere)."""
    return ~self.net_within(qpos, self.machine_settings.loss_distance_m, rows)

  def conditions(self, qpos, qvel, body_mass) -> capture_criteria.Conditions:
    """The capture test's three conditions as the last physics step met them, (B,) each.

    For tools that trace an episode (`studies/failure_anatomy/trace_failures.py`): call it
    after a step with that step's state; the test itself (`after_physics`) computes the same.
    """
    index = self.spacecraft.index
    corners = index.positions(qpos).take(self.spacecraft.corner_rows, axis=1)
    return self._conditions(self.state.in_contact, qpos, qvel, corners,
                            index.velocities(qvel), index.masses(body_mass))

  def _conditions(self, in_contact, qpos, qvel, corners, velocities, masses,
                  positions=None) -> capture_criteria.Conditions:
    net_velocity = capture_criteria.barycentre_velocity(self.criteria.barycentre, velocities,
                                                        masses)
    touching = in_contact
    if self.criteria.contact_distance_m is not None:
      touching = touching | self.net_within(qpos, self.criteria.contact_distance_m,
                                            rows=~touching, positions=positions)
    return capture_criteria.conditions(self.criteria, touching, corners, net_velocity,
                                       self._reference_velocity(qpos, qvel, velocities, masses))

  def _met(self, in_contact, qpos, qvel, body_mass, corners) -> np.ndarray:
    """`_conditions(...).met`, (B,) bool, each condition measured only in the rows where the
    ones before it hold (close, then touching, then slow): the same values, to the bit."""
    criteria = self.criteria
    met = geometry.spread(corners, criteria.spread) <= criteria.max_satellite_spread_m
    touching = np.asarray(in_contact, dtype=bool)
    if criteria.contact_distance_m is not None:
      touching = touching | self.net_within(qpos, criteria.contact_distance_m,
                                            rows=met & ~touching)
    met &= touching
    ids = np.flatnonzero(met)
    if len(ids):
      index = self.spacecraft.index
      qpos, qvel = qpos[ids], qvel[ids]
      velocities, masses = index.velocities(qvel), index.masses(body_mass[ids])
      net_velocity = capture_criteria.barycentre_velocity(criteria.barycentre, velocities, masses)
      speed = geometry.norm(net_velocity - self._reference_velocity(qpos, qvel, velocities,
                                                                      masses))
      met[ids] = speed <= criteria.max_relative_speed_m_s
    return met

  def _reference_velocity(self, qpos, qvel, velocities, masses) -> np.ndarray:
    """The target velocity the net's is compared with (`CaptureCriteria.reference`), (B, 3)."""
    if self.criteria.reference == 'centre_of_mass':
      return velocities[:, 0]
    positions = self.spacecraft.index.positions(qpos)
    rotation = geometry.quaternion_to_matrix(qpos[:, self.target_quaternion_addresses])
    local = qvel[:, self._target_spin_addresses]
    spin = (rotation * local[:, None, :]).sum(axis=-1)  # R omega_body: the world frame.
    point = capture_criteria.barycentre_of(self.criteria.barycentre, positions, masses)
    return capture_criteria.material_point_velocity(velocities[:, 0], spin, positions[:, 0], point)

  def after_physics(self, qpos, qvel, body_mass, sensordata, time_s, thrust_n,
                    rows=None) -> None:
    """Contact, the capture test and the metrics after one physics step, all (B, ...).

    Args:
      rows: Boolean mask (B,) of the episodes that stepped; None for all.
    """
    rows = None if rows is None or rows.all() else rows  # Every row: nothing to keep.
    before = None if rows is None else self.state.copy()  # The machine does not change here.
    self._after_physics(self.state, qpos, qvel, body_mass, sensordata, time_s, thrust_n)
    if rows is not None:
      self.state.keep(rows, before)

  def _after_physics(self, state, qpos, qvel, body_mass, sensordata, time_s,
                     thrust_n) -> None:
    state.in_contact = self.net_contacts(sensordata) > 0
    corners = self.corners(qpos)
    first = np.flatnonzero(state.in_contact & np.isnan(state.first_contact_s))
    if len(first):  # Only the rows touching for the first time (each row's own arithmetic).
      positions = self.spacecraft.index.positions(qpos[first])
      state.first_contact_s[first] = np.asarray(time_s)[first]
      state.effective_area_m2[first] = capture_criteria.effective_area(
          corners[first], positions[:, 1:].mean(axis=1), positions[:, 0])
    met = self._met(state.in_contact, qpos, qvel, body_mass, corners)
    state.hold = capture_criteria.update_hold(state.hold, met)
    state.peak_thrust_n = np.maximum(state.peak_thrust_n, geometry.norm(thrust_n).max(axis=-1))
    self._measure_net(state, qpos, sensordata, time_s)
    done = ~state.captured & (state.hold >= self.hold_steps)
    state.time_to_capture_s = np.where(done, time_s - self.hold_time_s, state.time_to_capture_s)
    state.captured = state.captured | done

  def _measure_net(self, state, qpos, sensordata, time_s) -> None:
    """The peak edge strain and penetration, updated after a physics step (never read by
    the episode: measured, not acted on)."""
    if self.net_edges is not None:
      rows, rest_m = self.net_edges
      positions = self.spacecraft.index.positions(qpos)
      edge = positions[:, rows[:, 0]] - positions[:, rows[:, 1]]
      # Summed in index order (elementwise, the same bits on every CPU); sqrt is exact.
      length = np.sqrt(edge[..., 0] * edge[..., 0] + edge[..., 1] * edge[..., 1]
                       + edge[..., 2] * edge[..., 2])
      strain = (length / rest_m - 1.0).max(axis=-1)
      higher = strain > state.peak_edge_strain
      state.peak_edge_strain = np.where(higher, strain, state.peak_edge_strain)
      state.peak_edge_strain_s = np.where(higher, time_s, state.peak_edge_strain_s)
    if self.nearest_contact_address is not None:
      depth = -sensordata[:, self.nearest_contact_address]
      state.peak_penetration_m = np.maximum(state.peak_penetration_m, depth)

  def control(self, qpos, qvel, rows=None, failed_corners=None) -> np.ndarray:
    """Advances the state machine one control step; the corner targets, (B, 4, 3) m.

    Args:
      qpos: (B, nq).
      qvel: (B, nv).
      rows: Boolean mask (B,) of the episodes to advance; None for all.
      failed_corners: (B, 4) bool, the satellites that have failed and say so (the
        uncertain world's `Fault`), or None.
    """
    rows = None if rows is None or rows.all() else rows  # Every row: nothing to keep.
    if rows is not None:
      before, machine_before = self.state.copy(), self.machine.copy()
    few = self._target_and_corners(qpos)  # The machine reads no other node.
    if not self.run_state_machine:  # The agent does the whole job.
      self.state.targets = few[:, 1:].copy()
      if rows is not None:
        self.state.keep(rows, before)
      return self.state.targets
    off_target = (None if self.machine_settings.loss_distance_m is None
                  else lambda rows: self.off_target(qpos, rows))  # Only where it decides.
    relative_velocities = None  # The machine reads them only for `envelop_speed_m_s`.
    if self.machine_settings.envelop_speed_m_s is not None:
      velocities = qvel.take(self._few_velocity_addresses, axis=-1)
      relative_velocities = velocities[:, 1:] - velocities[:, :1]
    rotation = (geometry.quaternion_to_matrix(qpos[:, self.target_quaternion_addresses])
                if fsm.HOLD_FRAMES[self.machine_settings.hold_frame].reads_rotation
                else None)
    self.state.targets = fsm.step(self.machine_settings, self.machine,
                                  few[:, 1:], few[:, 0], self.state.in_contact,
                                  self.side_length_m, self.control_timestep_s,
                                  off_target, relative_velocities,
                                  spread_measure=self.criteria.spread,
                                  target_rotation=rotation, failed_corners=failed_corners)
    if rows is not None:
      self.state.keep(rows, before)
      self.machine.keep(rows, machine_before)
    return self.state.targets

  def metrics(self, row: int, propellant_used_kg: np.ndarray,
              start_position_m: np.ndarray) -> EpisodeMetrics:
    """The metrics of episode `row`.

    Args:
      row: The episode's row.
      propellant_used_kg: Propellant each satellite spent, (4,) kg.
      start_position_m: The net centre at the start, (3,) m.
    """
    state = self.state
    def optional(value, scale=1.0):
      return None if not np.isfinite(value) else float(value) * scale
    return EpisodeMetrics(
        captured=bool(state.captured[row]),
        time_to_capture_s=optional(state.time_to_capture_s[row]),
        first_contact_s=optional(state.first_contact_s[row]),
        effective_area_m2=optional(state.effective_area_m2[row]),
        retries=int(self.machine.retries[row]),
        peak_thrust_n=float(state.peak_thrust_n[row]),
        propellant_used_kg=tuple(float(u) for u in propellant_used_kg),
        total_propellant_kg=float(np.sum(propellant_used_kg)),
        phase=fsm.PHASE_NAMES[int(self.machine.phase[row])],
        start_position_m=tuple(float(x) for x in start_position_m),
        peak_edge_strain_pct=optional(state.peak_edge_strain[row], 100.0),
        peak_edge_strain_s=optional(state.peak_edge_strain_s[row]),
        peak_penetration_mm=(None if self.nearest_contact_address is None
                             else float(state.peak_penetration_m[row]) * 1000.0))
