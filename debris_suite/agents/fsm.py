"""The paper's high-level control: a finite-state machine that sets the corner targets.

Phases (paper, "Control Strategy", Fig. "finite-state machine"):

* ORIENTING: the plane of the corners is found by PCA; theta is the angle between its normal
  and the net-centre -> target vector. Targets are the corners rotated about their centroid
  by the rotation that brings the normal onto that vector (theta -> 0), pushed out to the
  fully stretched radius in the plane, so the net opens while it turns.
* APPROACHING, once theta < 36 deg and the projected corner area >= 80 % of the fully
  stretched one: the orienting targets plus the net-centre -> target vector.
* CAPTURING, on contact between net and target: every corner's target is the corners'
  centroid, so the net closes around the target.
* Back to ORIENTING when contact is lost (a retry).

Everything is vectorised over a leading batch axis B, so one code path serves the composer
task (B = 1) and a batch runner (B = hundreds).

The readings the settings choose by name are small named strategies, one registry per
decision, as controllers are (`tracking.register_controller`): where the corners close while
capturing (`register_closing_point`, `StateMachineSettings.capture_target`) and the frame the
envelop hold keeps its targets in (`register_hold_frame`, `StateMachineSettings.hold_frame`).
A new rule is one function and one registration; the defaults are the built-in ones.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import numpy as np

from debris_suite import batch_state, geometry, limits, portable, validation

ORIENTING, APPROACHING, CAPTURING = 0, 1, 2
PHASE_NAMES = ('orienting', 'approaching', 'capturing')


@dataclasses.dataclass(frozen=True)
class StateMachineSettings:
  """Thresholds and readings of the state machine.

  Attributes:
    max_alignment_deg: theta below which approaching may start, deg (paper: 36).
    min_area_fraction: Projected area, as a fraction of the fully stretched one, needed to
      approach (paper: 0.8).
    contact_loss_s: Time without contact before a capture attempt can count as lost, s
      (counted in whole control steps of the step `step` is given, `limits.whole_steps`).
      The paper reacts to "the absence of external contact"; contacts flicker from step to step while the net slides and
      closes, so we wait 2 s (100 steps at 20 ms).
    capture_target: Where the corners go while capturing, a name in `CLOSING_POINTS`
      (`register_closing_point` adds one): 'centroid' (the corners' mean
      position, recomputed every step), 'contact_centroid' (their mean position when contact
      began, held: the paper's "upon contact, the satellites' centroid is determined by
      their mean position, and they are propelled toward such a centroid"), 'debris' (the
      target's centre of mass) or 'beyond' (a point `closing_depth_m` past the target's
      centre of mass along the approach direction at contact, so the corners close behind
      it, drawing the net round it like a bag) or 'failed_corner' (the target's centre of
      mass, or with a satellite failed halfway from it to that satellite's corner:
      `toward_failed_corner`).
    closing_depth_m: How far past the target's centre the 'beyond' point lies, m.
    envelop_spread_m: Once capturing, in contact and with the satellites within this spread
      (m, measured as the capture test measures it: `step`'s `spread_measure`), the net
      counts as enveloping the target: each corner's target freezes where the
      corner is, relative to the target, so the closing thrust falls to zero (the paper:
      capture is confirmed "by the applied thrust reaching zero"). After `contact_loss_s`
      without contact the hold is released and the corners close again.
      None: never (the corners keep pressing towards `capture_target`).
    envelop_squeeze_m: The frozen corner targets lie this far (m) inside where the corners
      were, towards the closing point, so the net keeps a light hold on the target: with no
      force at all a resting net's contacts flicker and the capture test's 200 consecutive
      steps in contact are never met. 0: frozen exactly where they were.
    envelop_speed_m_s: ... and with every corner slower than this relative to the target
      (m/s), so the corners are frozen where they come to rest (at a turning point of their
      motion) and not where they fly through. None: no speed condition.
    loss_distance_m: A capture attempt is lost only when, besides `contact_loss_s`
      without contact, no net node is within this distance (m) of the target's surface (a
      real loss, the net off the target, not contact flicker). None: contact alone decides.
    anchor_orienting: Orienting turns the net about a centre held fixed relative to the
      target, latched when orienting begins (at the start, and at each retry), instead of
      about the corners' current centroid, so that a retry stops the net's drift.
    closing_timeout_s: A capture attempt that has not enveloped the target after this long
      capturing (s, counted in whole control steps) is abandoned (a retry): the net is
      pressed on the target in a pose it cannot close from. None: never (the paper).
    retreat_m: At a retry, the orienting centre is latched this much farther from the target
      than the net is (m), so the net backs off before it turns and approaches again.
    hold_frame: Where the envelop hold keeps its frozen corner targets, a name in
      `HOLD_FRAMES` (`register_hold_frame` adds one): 'hill' (offsets from
      the target's centre of mass that keep their direction in the Hill frame: the default)
      or 'target' (offsets fixed in the target's body frame, so the held corners turn with a
      spinning target; `studies/tumbling/READINGS.md`, R1). Alike for a target at rest.
  """

  max_alignment_deg: float = 36.0
  min_area_fraction: float = 0.8
  contact_loss_s: float = 2.0
  capture_target: str = 'debris'
  closing_depth_m: float = 3.0
  envelop_spread_m: float | None = None
  envelop_speed_m_s: float | None = None
  envelop_squeeze_m: float = 0.0
  loss_distance_m: float | None = None
  anchor_orienting: bool = False
  closing_timeout_s: float | None = None
  retreat_m: float = 0.0
  hold_frame: str = 'hill'

  def __post_init__(self):
    validation.require_choice('fsm.capture_target', self.capture_target,
                              tuple(CLOSING_POINTS))
    validation.require_open_interval('fsm.max_alignment_deg', self.max_alignment_deg, 0, 90)
    validation.require_open_interval('fsm.min_area_fraction', self.min_area_fraction, 0, 1)
    validation.require_positive('fsm.contact_loss_s', self.contact_loss_s)
    validation.require_positive('fsm.closing_depth_m', self.closing_depth_m)
    validation.require_positive_or_none('fsm.envelop_spread_m', self.envelop_spread_m)
    validation.require_positive_or_none('fsm.envelop_speed_m_s', self.envelop_speed_m_s)
    validation.require_non_negative('fsm.envelop_squeeze_m', self.envelop_squeeze_m)
    validation.require_positive_or_none('fsm.loss_distance_m', self.loss_distance_m)
    validation.require_bool('fsm.anchor_orienting', self.anchor_orienting)
    validation.require_positive_or_none('fsm.closing_timeout_s', self.closing_timeout_s)
    validation.require_non_negative('fsm.retreat_m', self.retreat_m)
    validation.require_choice('fsm.hold_frame', self.hold_frame, tuple(HOLD_FRAMES))


@dataclasses.dataclass
class MachineState(batch_state.BatchState):
  """Per-episode state; every field is an array with the batch axis B first.

  Attributes:
    phase: (B,) ORIENTING, APPROACHING or CAPTURING.
    steps_without_contact: (B,) consecutive control steps without net-target contact.
    retries: (B,) capture attempts lost so far.
    anchor_m: (B, 3) m, the orienting centre relative to the target (NaN: not latched).
    closing_point_m: (B, 3) m, the closing point latched at contact, relative to the target
      ('contact_centroid', 'beyond').
    enveloped: (B,) the net envelops the target (corner targets frozen).
    hold_offsets_m: (B, 4, 3) m, the frozen corner targets relative to the target (in the
      target's body frame when `hold_frame` is 'target').
    capturing_steps: (B,) control steps since the current capture attempt began.
    backing_off: (B,) an abandoned attempt: contact does not start capturing, nor does
      orienting turn into approaching, until the net has been out of contact for
      `contact_loss_s`.
    failed_corner_m: (B, 3) m, the position of a corner whose satellite has failed (NaN:
      none has), as the machine read it this step (`step`'s `failed_corners`).
  """

  phase: np.ndarray = batch_state.field(ORIENTING)
  steps_without_contact: np.ndarray = batch_state.field(0)
  retries: np.ndarray = batch_state.field(0)
  anchor_m: np.ndarray = batch_state.field(np.nan, (3,))
  closing_point_m: np.ndarray = batch_state.field(np.nan, (3,))
  enveloped: np.ndarray = batch_state.field(False)
  hold_offsets_m: np.ndarray = batch_state.field(0.0, (4, 3))
  capturing_steps: np.ndarray = batch_state.field(0)
  backing_off: np.ndarray = batch_state.field(False)
  failed_corner_m: np.ndarray = batch_state.field(np.nan, (3,))


_EYE = np.eye(3)
_SKEW_UPPER = np.array([1, 2, 5])  # (0, 1), (0, 2), (1, 2) of a flattened 3 x 3 matrix ...
_SKEW_OF_AXIS = np.array([2, 1, 0])  # ... hold -k_z, k_y, -k_x.
_SKEW_SIGNS = np.array([-1.0, 1.0, -1.0])


def _mean_of_corners(corners_m: np.ndarray, keepdims: bool = False) -> np.ndarray:
  """`corners_m.mean(axis=-2)`: the same sum and division, without `mean`'s wrapper."""
  return np.add.reduce(corners_m, axis=-2, keepdims=keepdims) / corners_m.shape[-2]


def plane_normal(corners_m: np.ndarray, centroid_m: np.ndarray | None = None) -> np.ndarray:
  """Normal of the corners' best-fit plane (smallest principal component), (B, 3).

  Args:
    corners_m: (B, K, 3) m.
    centroid_m: Their mean, (B, 3) m, if already known.
  """
  if centroid_m is None:
    centroid_m = _mean_of_corners(corners_m)
  centred = corners_m - centroid_m[:, None]
  # Broadcast products summed over the corners, not einsum: einsum's summation order (and so
  # the last bit) depends on the batch size, and both runners must agree to the bit.
  covariance = np.add.reduce(centred[:, :, :, None] * centred[:, :, None, :], axis=1)
  # Jacobi in exactly rounded operations, not LAPACK's `eigh`: its kernel (and last bit) is
  # the CPU's choice, and a last bit grows into another episode.
  return portable.smallest_eigenvector(covariance)


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
  """Rotation matrices taking unit vectors a to b, (B, 3, 3) (Rodrigues)."""
  axis = geometry.cross(a, b)
  sine = geometry.norm(axis)
  cosine = np.add.reduce(a * b, axis=-1)
  k = axis / np.maximum(sine, 1e-12)[:, None]
  skew = np.zeros(a.shape[:-1] + (9,))
  skew[:, _SKEW_UPPER] = k.take(_SKEW_OF_AXIS, axis=-1) * _SKEW_SIGNS
  skew = skew.reshape(a.shape[:-1] + (3, 3))
  skew = skew - np.swapaxes(skew, -1, -2)
  angle = portable.arctan2(sine, cosine)[:, None, None]
  skew2 = np.add.reduce(skew[:, :, :, None] * skew[:, None, :, :], axis=2)  # skew @ skew.
  sine_angle, cosine_angle = portable.sin_cos(angle)
  return _EYE + sine_angle * skew + (1 - cosine_angle) * skew2


def _facing(corners_m: np.ndarray, target_m: np.ndarray, centroid_m: np.ndarray):
  """(the corners' plane normal facing the target (B, 3), unit net -> target vector (B, 3)):
  theta, the angle orienting turns to zero, is the angle between them (`_angle`)."""
  towards = geometry.unit(target_m - centroid_m)
  normal = plane_normal(corners_m, centroid_m)
  normal = np.where(np.add.reduce(normal * towards, axis=-1, keepdims=True) < 0, -normal,
                    normal)
  return normal, towards


def _angle(normal: np.ndarray, towards: np.ndarray) -> np.ndarray:
  """theta, rad (B,), between unit vectors (B, 3)."""
  cosine = np.add.reduce(normal * towards, axis=-1)
  return portable.arccos(np.minimum(np.maximum(cosine, -1.0), 1.0))  # np.clip's arithmetic.


class ClosingPoint(NamedTuple):
  """A rule for where the corners close while capturing (`capture_target`).

  Attributes:
    point: `point(settings, state, centroid_m, target_m)` -> (B, 3) m, each control step:
      the `StateMachineSettings`, the `MachineState`, the corners' centroid (B, 3) m and the
      target's centre of mass (B, 3) m.
    latch: None, or `latch(settings, centroid_m, target_m)` -> (B, 3) m, called when a
      capture attempt begins: an offset from the target kept in
      `MachineState.closing_point_m` (`latched_point` reads it back).
  """

  point: Callable
  latch: Callable | None = None


class HoldFrame(NamedTuple):
  """A frame the envelop hold keeps its frozen corner targets in (`hold_frame`).

  Attributes:
    into: `into(offsets_m, rotation)` -> the offsets in this frame: corner targets relative
      to the target's centre of mass in the Hill frame (B, 4, 3) m, and the target's
      orientation, body to world (B, 3, 3) (None unless `reads_rotation`).
    out_of: `out_of(offsets_m, rotation)` -> the Hill frame's offsets, the inverse.
    reads_rotation: Whether the two read the target's orientation.
  """

  into: Callable
  out_of: Callable
  reads_rotation: bool = False


# The state machine's named rules, by the name the settings select them with.
CLOSING_POINTS: dict = {}  # `StateMachineSettings.capture_target` -> ClosingPoint.
HOLD_FRAMES: dict = {}  # `StateMachineSettings.hold_frame` -> HoldFrame.


def _register(table: dict, kind: str, name: str, rule) -> None:
  if not isinstance(name, str) or not name:
    raise ValueError(f'a {kind} name must be a non-empty string, got {name!r}')
  if name in table:
    raise ValueError(f'{kind} {name!r} is already registered')
  table[name] = rule


def register_closing_point(name: str, point: Callable, latch: Callable | None = None) -> None:
  """Adds a closing point to `CLOSING_POINTS`, selected by `fsm.capture_target = name`.

  Args:
    name: The rule's name.
    point: As `ClosingPoint.point`.
    latch: As `ClosingPoint.latch` (None: nothing latched).

  Raises:
    ValueError: For a name already registered.
  """
  if not callable(point) or (latch is not None and not callable(latch)):
    raise ValueError(f'closing point {name!r}: point and latch must be functions')
  _register(CLOSING_POINTS, 'closing point', name, ClosingPoint(point, latch))


def register_hold_frame(name: str, into: Callable, out_of: Callable,
                        reads_rotation: bool = False) -> None:
  """Adds a hold frame to `HOLD_FRAMES`, selected by `fsm.hold_frame = name`.

  Args:
    name: The frame's name.
    into: As `HoldFrame.into`.
    out_of: As `HoldFrame.out_of`.
    reads_rotation: As `HoldFrame.reads_rotation`.

  Raises:
    ValueError: For a name already registered.
  """
  if not callable(into) or not callable(out_of):
    raise ValueError(f'hold frame {name!r}: into and out_of must be functions')
  validation.require_bool(f'hold frame {name!r}: reads_rotation', reads_rotation)
  _register(HOLD_FRAMES, 'hold frame', name, HoldFrame(into, out_of, reads_rotation))


def latched_point(settings, state, centroid_m, target_m):
  """The point latched when the attempt began (`MachineState.closing_point_m`), moving
  with the target, (B, 3) m: the `point` of every latching `ClosingPoint` here."""
  del settings, centroid_m
  return target_m + state.closing_point_m


def _in_body_frame(offsets_m, rotation):
  """R^T offsets, (B, 4, 3): Hill-frame offsets in the target's body frame."""
  return (offsets_m[..., :, None] * rotation[:, None]).sum(axis=-2)


def _out_of_body_frame(offsets_m, rotation):
  """R offsets, (B, 4, 3): body-frame offsets back in the Hill frame."""
  return (rotation[:, None] * offsets_m[..., None, :]).sum(axis=-1)


def _unchanged(offsets_m, rotation):
  del rotation
  return offsets_m


register_closing_point('centroid', lambda settings, state, centroid_m, target_m: centroid_m)
register_closing_point('contact_centroid', latched_point,
                       latch=lambda settings, centroid_m, target_m: centroid_m - target_m)
register_closing_point('debris', lambda settings, state, centroid_m, target_m: target_m)
register_closing_point('beyond', latched_point, latch=lambda settings, centroid_m, target_m: (
    settings.closing_depth_m * geometry.unit(target_m - centroid_m)))


def toward_failed_corner(settings, state, centroid_m, target_m):
  """'failed_corner': with a satellite failed, halfway from the target's centre of mass to
  its corner, so the three that work close the net on the side the dead one holds and drag
  it in; with none failed, the target's centre of mass ('debris')."""
  del settings, centroid_m
  failed = state.failed_corner_m
  return np.where(np.isnan(failed), target_m, 0.5 * (target_m + failed))


register_closing_point('failed_corner', toward_failed_corner)
register_hold_frame('hill', _unchanged, _unchanged)
register_hold_frame('target', _in_body_frame, _out_of_body_frame, reads_rotation=True)


def _closing_point(settings, state, centroid, target_m):
  """Where the corners close while capturing, (B, 3) m."""
  return CLOSING_POINTS[settings.capture_target].point(settings, state, centroid, target_m)


def _require_inputs(settings, off_target, corner_velocities_m_s, target_rotation) -> None:
  """Raises ValueError when a rule that is on lacks the input it reads."""
  if settings.loss_distance_m is not None and off_target is None:
    raise ValueError('off_target is needed when fsm.loss_distance_m is set')
  if settings.envelop_speed_m_s is not None and corner_velocities_m_s is None:
    raise ValueError('corner_velocities_m_s is needed when fsm.envelop_speed_m_s is set')
  if HOLD_FRAMES[settings.hold_frame].reads_rotation and target_rotation is None:
    raise ValueError(f'target_rotation is needed when fsm.hold_frame is '
                     f'{settings.hold_frame!r}')


class _Steps(NamedTuple):
  """The machine's times in whole control steps (`limits.whole_steps`)."""

  contact_loss: int  # `contact_loss_s`.
  closing_timeout: int | None  # `closing_timeout_s` (None: never).

  @classmethod
  def of(cls, settings: StateMachineSettings, control_timestep_s: float) -> '_Steps':
    timeout = settings.closing_timeout_s
    return cls(limits.whole_steps(settings.contact_loss_s, control_timestep_s),
               None if timeout is None else limits.whole_steps(timeout, control_timestep_s))


def _lost_attempts(settings, state, off_target, steps: _Steps) -> np.ndarray:
  """(B,) capture attempts lost this step: contact gone for `contact_loss_s` (and the net
  off the target with `loss_distance_m`), or not closed after `closing_timeout_s` (which
  starts backing off)."""
  loss_steps = steps.contact_loss
  lost = (state.phase == CAPTURING) & (state.steps_without_contact >= loss_steps)
  if off_target is not None and settings.loss_distance_m is not None:
    if callable(off_target):  # Computed only for the rows it can decide.
      lost &= off_target(lost) if lost.any() else False
    else:
      lost &= np.asarray(off_target, dtype=bool)
  if steps.closing_timeout is not None:
    stalled = (state.phase == CAPTURING) & ~state.enveloped & (
        state.capturing_steps >= steps.closing_timeout)
    lost |= stalled
    state.backing_off = (state.backing_off | stalled) & (
        state.steps_without_contact < loss_steps)
  return lost


def _latch_anchor(settings, state, phase, lost, centroid, target_m) -> None:
  """`anchor_orienting`: latches the orienting centre when orienting begins (backed off by
  `retreat_m` at a retry)."""
  latch = (phase == ORIENTING) & (lost | np.isnan(state.anchor_m).any(axis=-1))
  anchor = centroid - target_m
  if settings.retreat_m:
    anchor = np.where(lost[:, None], anchor + settings.retreat_m * geometry.unit(anchor),
                      anchor)
  state.anchor_m = np.where(latch[:, None], anchor, state.anchor_m)


def _free_targets(settings, state, phase, corners_m, target_m, centroid, stretched_side_m):
  """(phase (B,), corner targets (B, 4, 3) m) of the rows not capturing: orienting turns the
  net onto theta = 0 stretched to the full radius, approaching moves it on to the target;
  orienting ends once aligned and open enough."""
  normal, towards = _facing(corners_m, target_m, centroid)
  rotation = _rotation_between(normal, towards)
  offsets = (rotation[:, None, :, :] * (corners_m - centroid[:, None])[:, :, None, :]).sum(-1)
  offsets -= np.add.reduce(offsets * towards[:, None], axis=-1,
                           keepdims=True) * towards[:, None]
  radius = stretched_side_m / np.sqrt(2.0)
  spokes = radius * geometry.unit(offsets)
  centre = target_m + state.anchor_m if settings.anchor_orienting else centroid
  oriented = centre[:, None] + spokes
  orienting = (phase == ORIENTING) & ~state.backing_off
  if orienting.any():
    area_ok = geometry.projected_area(corners_m, towards) >= settings.min_area_fraction * \
        stretched_side_m**2
    aligned = _angle(normal, towards) < np.deg2rad(settings.max_alignment_deg)
    phase = np.where(orienting & aligned & area_ok, APPROACHING, phase)
  approach = centroid[:, None] + spokes + (target_m - centroid)[:, None]
  return phase, np.where((phase == APPROACHING)[:, None, None], approach, oriented)


def _update_hold(settings, state, capturing, in_contact, corners_m, target_m, centroid,
                 spread_measure, corner_velocities_m_s, target_rotation, steps) -> None:
  """`envelop_spread_m`: freezes the corner targets (relative to the target) where the net
  envelops it, and releases them after `contact_loss_s` without contact."""
  now = capturing & ~state.enveloped & in_contact & (
      geometry.spread(corners_m, spread_measure) <= settings.envelop_spread_m)
  if settings.envelop_speed_m_s is not None:
    now &= geometry.norm(corner_velocities_m_s).max(axis=-1) <= settings.envelop_speed_m_s
  held = corners_m - target_m[:, None]
  if settings.envelop_squeeze_m:
    inward = geometry.unit(_closing_point(settings, state, centroid, target_m)[:, None] -
                           corners_m)
    held = held + settings.envelop_squeeze_m * inward
  held = HOLD_FRAMES[settings.hold_frame].into(held, target_rotation)
  state.hold_offsets_m = np.where(now[:, None, None], held, state.hold_offsets_m)
  # Contact gone for `contact_loss_s` while the net still lies on the target: the hold is
  # released and the corners close again, until contact comes back.
  released = state.steps_without_contact >= steps.contact_loss
  state.enveloped = (state.enveloped | now) & capturing & ~released


def _closing_targets(settings, state, centroid, target_m, target_rotation) -> np.ndarray:
  """The capturing rows' corner targets, (B, 4, 3) m (broadcast over the corners): the
  closing point, or the held targets where the net envelops the target."""
  closing = _closing_point(settings, state, centroid, target_m)[:, None]
  if settings.envelop_spread_m is None:  # Nothing is ever enveloped.
    return closing
  offsets = HOLD_FRAMES[settings.hold_frame].out_of(state.hold_offsets_m, target_rotation)
  return np.where(state.enveloped[:, None, None], target_m[:, None] + offsets, closing)


def step(settings: StateMachineSettings, state: MachineState, corners_m: np.ndarray,
         target_m: np.ndarray, in_contact: np.ndarray, stretched_side_m: float,
         control_timestep_s: float, off_target: np.ndarray | None = None,
         corner_velocities_m_s: np.ndarray | None = None, spread_measure: str = 'pairwise',
         target_rotation: np.ndarray | None = None, failed_corners: np.ndarray | None = None):
  """Advances the machine one control step and returns the corner targets.

  Args:
    settings: Thresholds and readings.
    state: Per-episode state, updated in place.
    corners_m: Corner (satellite) positions, (B, 4, 3) m, in order around the net.
    target_m: Target (debris) centre of mass, (B, 3) m.
    in_contact: Net touching the target this step, (B,) bool.
    stretched_side_m: Side of the fully stretched net, m (the corner square's side).
    control_timestep_s: The step the machine runs at, s (the task's control step): its
      times (`contact_loss_s`, `closing_timeout_s`) are counted in whole steps of it.
    off_target: No net node within `settings.loss_distance_m` of the target, (B,) bool, or
      a function of a (B,) mask giving it for the rows of the mask (called only when some
      attempt may be lost, with those rows); needed when that setting is on.
    corner_velocities_m_s: Corner velocities relative to the target, (B, 4, 3) m/s; needed
      when `settings.envelop_speed_m_s` is set.
    spread_measure: How `settings.envelop_spread_m` is measured, as the capture test
      measures the satellites' spread (`geometry.SPREAD_MEASURES`, `capture.spread`).
    target_rotation: The target's orientation, body to world, (B, 3, 3); needed when
      `settings.hold_frame` names a frame that reads it (`HoldFrame.reads_rotation`).
    failed_corners: (B, 4) bool, the corners whose satellite has failed and says so (its
      thruster telemetry), or None (none fails); the first one's position is kept in
      `state.failed_corner_m` for the closing points that read it.

  Returns:
    Corner targets, (B, 4, 3) m.
  """
  in_contact = np.asarray(in_contact, dtype=bool)
  _require_inputs(settings, off_target, corner_velocities_m_s, target_rotation)
  centroid = _mean_of_corners(corners_m)
  if failed_corners is not None:
    failed = np.asarray(failed_corners, dtype=bool)
    first = corners_m[np.arange(len(failed)), failed.argmax(axis=-1)]
    state.failed_corner_m = np.where(failed.any(axis=-1)[:, None], first, np.nan)
  previous_phase = state.phase
  state.steps_without_contact = np.where(in_contact, 0, state.steps_without_contact + 1)
  steps = _Steps.of(settings, control_timestep_s)
  lost = _lost_attempts(settings, state, off_target, steps)
  state.retries = state.retries + lost
  phase = np.where(lost, ORIENTING, state.phase)
  phase = np.where(in_contact & ~state.backing_off, CAPTURING, phase)
  if settings.anchor_orienting:
    _latch_anchor(settings, state, phase, lost, centroid, target_m)
  # The orienting and approaching targets, and the test that ends orienting, are computed
  # only when some row needs them (rows capturing use neither; it changes no value).
  free_targets = corners_m  # Never chosen below when every row is capturing.
  if (phase != CAPTURING).any():
    phase, free_targets = _free_targets(settings, state, phase, corners_m, target_m, centroid,
                                        stretched_side_m)
  state.phase = phase
  capturing = phase == CAPTURING
  began = capturing & (previous_phase != CAPTURING)
  state.capturing_steps = np.where(capturing & ~began, state.capturing_steps + 1, 0)
  latched = CLOSING_POINTS[settings.capture_target].latch
  if latched is not None:
    state.closing_point_m = np.where(began[:, None], latched(settings, centroid, target_m),
                                     state.closing_point_m)
  if settings.envelop_spread_m is not None:
    _update_hold(settings, state, capturing, in_contact, corners_m, target_m, centroid,
                 spread_measure, corner_velocities_m_s, target_rotation, steps)
  closing = _closing_targets(settings, state, centroid, target_m, target_rotation)
  return np.where(capturing[:, None, None], closing, free_targets)
