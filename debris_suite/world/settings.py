"""What is uncertain in an episode, and the registered presets.

Every level is one standard deviation per axis unless its docstring says otherwise, drawn
from the episode's own random streams (`world.noise`). `Uncertainty()` is the perfect world
(`none`): every level zero, no estimator, no fault. `PRESETS['realistic']` takes each level
from the literature (`studies/robustness/sources.md`; `docs/uncertainty.md` gives each
figure's source and our reading); `realistic_sensing`, `realistic_actuation` and
`realistic_target` keep one source of it each, for the robustness study's one-source-at-a-
time curves. `resolve(name, scale, overrides)` scales a preset's levels and applies dotted
overrides (`sensing.corner_position_noise_m`, `fault.satellite`, ...).
"""

from __future__ import annotations

import dataclasses
import math

from debris_suite import fields, validation
from debris_suite.world import estimators

PHASES = ('orienting', 'approaching', 'capturing')  # The state machine's, in its order.
FAULT_MODES = ('stuck_off', 'stuck_on')
SATELLITES = 4


@dataclasses.dataclass(frozen=True)
class Sensing:
  """What the controller reads of the corners and the target, each control step.

  Noise is white (a new draw each control step); a bias is drawn once per episode and held.
  Positions are the corners' and the target's centres in the Hill frame, the target's
  attitude a small rotation of its quaternion, its spin in its body frame.

  Attributes:
    corner_position_noise_m: Noise on each corner's position, m (1 sigma per axis).
    corner_velocity_noise_m_s: Noise on each corner's velocity, m/s.
    corner_position_bias_m: A bias on each corner's position, m, held for the episode.
    target_position_noise_m: Noise on the target's position, m.
    target_velocity_noise_m_s: Noise on the target's velocity, m/s.
    target_attitude_noise_rad: Noise on the target's attitude: a rotation of this 1 sigma
      per body axis, rad.
    target_spin_noise_rad_s: Noise on the target's angular velocity, rad/s.
    delay_steps: Every measurement is this many whole control steps old.
  """

  corner_position_noise_m: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  corner_velocity_noise_m_s: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  corner_position_bias_m: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  target_position_noise_m: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  target_velocity_noise_m_s: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  target_attitude_noise_rad: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  target_spin_noise_rad_s: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  delay_steps: int = fields.setting(0, bound=fields.at_least(0), unit='control steps')

  def __post_init__(self):
    fields.check_bounds(self, 'sensing.')


@dataclasses.dataclass(frozen=True)
class Estimation:
  """The estimator between the sensors and the state machine (`world.estimators`).

  Attributes:
    estimator: 'none' (the raw measurements) or 'kalman' (a constant-velocity Kalman filter
      per corner and axis, driven by the commanded thrust, and one for the target's position,
      attitude and spin), or a registered one.
    corner_acceleration_noise_m_s2: The filter's process noise on a corner's acceleration
      beyond the commanded thrust (net tension, thrust errors), m/s^2.
    target_acceleration_noise_m_s2: Its process noise on the target's acceleration, m/s^2.
    target_angular_acceleration_noise_rad_s2: Its process noise on the target's angular
      acceleration, rad/s^2.
  """

  estimator: str = fields.setting('none', bound=fields.choice(estimators.ESTIMATORS))
  corner_acceleration_noise_m_s2: float = fields.setting(0.02, bound=fields.POSITIVE,
                                                         unit='m/s^2')
  target_acceleration_noise_m_s2: float = fields.setting(1e-3, bound=fields.POSITIVE,
                                                         unit='m/s^2')
  target_angular_acceleration_noise_rad_s2: float = fields.setting(
      1e-3, bound=fields.POSITIVE, unit='rad/s^2')

  def __post_init__(self):
    fields.check_bounds(self, 'estimation.')


@dataclasses.dataclass(frozen=True)
class Actuation:
  """What the thrusters deliver of a command.

  Attributes:
    thrust_scale_error: Each satellite's thrust is its command times (1 + e), e drawn once
      per episode with this 1 sigma (a fraction).
    misalignment_rad: Each satellite's thrust is its command turned by a fixed rotation,
      drawn once per episode with this 1 sigma per axis, rad.
    minimum_on_time_s: The thrusters' shortest firing, s (0: any). Continuous thrusters
      (`on_off` false) drop a command whose firing on one axis would be shorter: its on-time
      at the full thrust limit, |F| / thrust_limit_n times the control step.
    on_off: On-off thrusters: each axis fires at the full thrust limit for whole minimum
      on-times (impulse bits), as many as the command's impulse rounds to, the rest carried
      to the next control step (a pulse-width modulator); needs `minimum_on_time_s` > 0. A
      bit longer than the control step holds its valve open over the steps it spans.
    delay_steps: Each command reaches the thrusters this many whole control steps late.
  """

  thrust_scale_error: float = fields.setting(0.0, bound=fields.NON_NEGATIVE, unit='')
  misalignment_rad: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  minimum_on_time_s: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  on_off: bool = fields.setting(False, bound=fields.BOOLEAN)
  delay_steps: int = fields.setting(0, bound=fields.at_least(0), unit='control steps')

  def __post_init__(self):
    fields.check_bounds(self, 'actuation.')
    if self.on_off and self.minimum_on_time_s == 0.0:
      raise ValueError('actuation.on_off needs actuation.minimum_on_time_s > 0 (the impulse '
                       'bit is the thrust limit times it)')


def _satellite(name, value):
  if value is not None and (not isinstance(value, int) or isinstance(value, bool) or
                            not 0 <= value < SATELLITES):
    raise ValueError(f'{name} must be a satellite, 0 to {SATELLITES - 1}, or none, got '
                     f'{value!r}')


def _phase_or_none(name, value):
  if value is not None:
    validation.require_choice(name, value, PHASES)


def _time_or_none(name, value):
  if value is not None:
    validation.require_non_negative(name, value)


@dataclasses.dataclass(frozen=True)
class Fault:
  """A satellite whose thruster fails: from a time or from the start of a phase, to the end.

  Attributes:
    satellite: The failed satellite (0 to 3, the corners' order), or none (no fault).
    mode: 'stuck_off' (it delivers nothing) or 'stuck_on' (it fires at the thrust limit,
      along its last command before the failure, until its propellant is spent).
    from_phase: The failure comes when the state machine first enters this phase
      ('orienting', 'approaching', 'capturing'); none: at `from_s`.
    from_s: The failure comes at this time, s; none with no `from_phase`: from the start.
  """

  satellite: int | None = fields.setting(None, bound=fields.Bound(
      f'0 to {SATELLITES - 1}, or none', _satellite))
  mode: str = fields.setting('stuck_off', bound=fields.choice(FAULT_MODES))
  from_phase: str | None = fields.setting(None, bound=fields.Bound(
      'one of ' + ', '.join(map(repr, PHASES)) + ', or none', _phase_or_none))
  from_s: float | None = fields.setting(None, bound=fields.Bound('>= 0, or none',
                                                                 _time_or_none))

  def __post_init__(self):
    fields.check_bounds(self, 'fault.')
    if self.from_phase is not None and self.from_s is not None:
      raise ValueError('fault.from_phase and fault.from_s both say when the fault comes; '
                       'give one of them')

  @property
  def phase_index(self) -> int | None:
    return None if self.from_phase is None else PHASES.index(self.from_phase)


@dataclasses.dataclass(frozen=True)
class TargetModel:
  """How far the simulated target differs from what the controller knows of it.

  The controller's model is the nominal target; each episode's simulated body is drawn about
  it (mass, inertia), and what the controller believes of its centre of mass and spin is off
  by a bias drawn once per episode.

  Attributes:
    mass_error: The simulated target's mass is the nominal times exp(e), e of this 1 sigma
      (about a fraction of the nominal; a log-normal factor, never zero).
    inertia_error: Its inertia about each principal axis is the nominal times exp(e), drawn
      per axis, e of this 1 sigma.
    centre_of_mass_offset_m: Where the controller believes the centre of mass lies, off the
      true one by a fixed offset in the target's body frame, m (1 sigma per axis).
    spin_bias_rad_s: A bias on the target's angular velocity as the controller reads it,
      held for the episode, rad/s (1 sigma per body axis).
  """

  mass_error: float = fields.setting(0.0, bound=fields.half_open(0.0, 1.0), unit='')
  inertia_error: float = fields.setting(0.0, bound=fields.half_open(0.0, 1.0), unit='')
  centre_of_mass_offset_m: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)
  spin_bias_rad_s: float = fields.setting(0.0, bound=fields.NON_NEGATIVE)

  def __post_init__(self):
    fields.check_bounds(self, 'target_model.')


@dataclasses.dataclass(frozen=True)
class Uncertainty:
  """Every uncertain part of an episode; `Uncertainty()` is the perfect world.

  Attributes:
    sensing: What the controller reads (`Sensing`).
    estimation: The estimator between sensors and state machine (`Estimation`).
    actuation: What the thrusters deliver (`Actuation`).
    fault: A failed satellite (`Fault`).
    target_model: The target as the controller knows it (`TargetModel`).
  """

  sensing: Sensing = Sensing()
  estimation: Estimation = Estimation()
  actuation: Actuation = Actuation()
  fault: Fault = Fault()
  target_model: TargetModel = TargetModel()

  def __post_init__(self):
    for group in GROUPS:
      expected = type(getattr(Uncertainty, group))
      if not isinstance(getattr(self, group), expected):
        raise ValueError(f'uncertainty.{group} must be a {expected.__name__}, got '
                         f'{getattr(self, group)!r}')

  @property
  def perfect(self) -> bool:
    """No stage changes anything: the episode is the perfect world's, bit for bit."""
    return self == Uncertainty()

  @property
  def measures(self) -> bool:
    """The controller reads something other than the simulator's state."""
    return (self.sensing != Sensing() or self.estimation.estimator != 'none' or
            self.target_model.centre_of_mass_offset_m > 0 or
            self.target_model.spin_bias_rad_s > 0)

  @property
  def actuates(self) -> bool:
    """The thrusters deliver something other than the command."""
    return self.actuation != Actuation() or self.fault.satellite is not None

  @property
  def perturbs_target(self) -> bool:
    return self.target_model.mass_error > 0 or self.target_model.inertia_error > 0


GROUPS = ('sensing', 'estimation', 'actuation', 'fault', 'target_model')

# The levels a scale multiplies (every other field is kept): the noise, bias and error
# levels, the minimum on-time, and the delays (rounded to whole steps).
_SCALED = {
    'sensing': tuple(f.name for f in dataclasses.fields(Sensing)),
    'actuation': ('thrust_scale_error', 'misalignment_rad', 'minimum_on_time_s',
                  'delay_steps'),
    'target_model': tuple(f.name for f in dataclasses.fields(TargetModel)),
}

# The realistic levels: `docs/uncertainty.md` gives each one's source and reading.
REALISTIC = Uncertainty(
    sensing=Sensing(corner_position_noise_m=0.02, corner_velocity_noise_m_s=5e-4,
                    corner_position_bias_m=0.01, target_position_noise_m=0.12,
                    target_velocity_noise_m_s=0.01,
                    target_attitude_noise_rad=0.087, target_spin_noise_rad_s=0.0087,
                    delay_steps=5),
    estimation=Estimation(estimator='kalman'),
    actuation=Actuation(thrust_scale_error=0.03, misalignment_rad=5e-4,
                        minimum_on_time_s=0.02, on_off=True, delay_steps=1),
    target_model=TargetModel(mass_error=0.002, inertia_error=0.05,
                             centre_of_mass_offset_m=0.01, spin_bias_rad_s=0.0023))

PRESETS = {
    'none': Uncertainty(),
    'realistic': REALISTIC,
    # One source each (sensing comes with its estimator).
    'realistic_sensing': Uncertainty(sensing=REALISTIC.sensing, estimation=REALISTIC.estimation),
    'realistic_actuation': Uncertainty(actuation=REALISTIC.actuation),
    'realistic_target': Uncertainty(target_model=REALISTIC.target_model),
}
DEFAULT = 'none'


def register_preset(name: str, uncertainty: Uncertainty) -> None:
  """Adds a preset `load(..., uncertainty=name)` and protocols can name."""
  if not isinstance(uncertainty, Uncertainty):
    raise ValueError(f'a preset must be an Uncertainty, got {uncertainty!r}')
  PRESETS[name] = uncertainty


def scaled(uncertainty: Uncertainty, scale: float) -> Uncertainty:
  """`uncertainty` with every level (`_SCALED`) times `scale` (delays rounded half up)."""
  validation.require_non_negative('uncertainty_scale', scale)
  if scale == 1.0:
    return uncertainty
  groups = {}
  for group, names in _SCALED.items():
    settings = getattr(uncertainty, group)
    values = {}
    for name in names:
      value = getattr(settings, name)
      values[name] = (int(math.floor(value * scale + 0.5)) if isinstance(value, int)
                      else value * scale)
    if group == 'actuation' and values['minimum_on_time_s'] == 0.0:
      values['on_off'] = False  # No impulse bit left: continuous thrusters.
    groups[group] = dataclasses.replace(settings, **values)
  return dataclasses.replace(uncertainty, **groups)


def dotted_field(key: str) -> dataclasses.Field:
  """The field a dotted uncertainty parameter names ('sensing.delay_steps').

  Raises:
    ValueError: For an unknown group or field (listing the allowed ones).
  """
  group, _, name = key.partition('.')
  if group not in GROUPS or not name:
    raise ValueError(f'unknown parameter {key!r}: dotted uncertainty parameters start with '
                     f'{", ".join(g + "." for g in GROUPS)}')
  by_name = {f.name: f for f in dataclasses.fields(getattr(Uncertainty, group))}
  if name not in by_name:
    raise ValueError(f'unknown parameter {key!r}; {group}. fields: {", ".join(sorted(by_name))}')
  return by_name[name]


def resolve(name: str = DEFAULT, scale: float = 1.0, overrides: dict | None = None
            ) -> Uncertainty:
  """Preset `name`, its levels times `scale`, then dotted `overrides` applied.

  Raises:
    ValueError: For an unknown preset, group or field, or an invalid value (named).
  """
  validation.require_choice('uncertainty', name, tuple(PRESETS))
  uncertainty = scaled(PRESETS[name], scale)
  by_group = {}
  for key, value in (overrides or {}).items():
    dotted_field(key)
    group, _, field = key.partition('.')
    by_group.setdefault(group, {})[field] = value
  for group, values in by_group.items():
    try:
      updated = dataclasses.replace(getattr(uncertainty, group), **values)
    except TypeError as error:
      raise ValueError(f'{group}: {error}') from None
    uncertainty = dataclasses.replace(uncertainty, **{group: updated})
  return uncertainty
