"""Named readings of the paper's controller: state machine settings and tracker gains.

The paper leaves several choices open or contradicts itself (README, "Paper fidelity"); each
reading is a parameter, and a guidance preset fixes them all at once:

* `paper` (the default): our faithful reading: closing thrust that falls to zero once the
  net envelops the target, a retry only when the net is off the target, orienting about a
  held centre, a net resting on the target counted as touching it, and a PID integral that
  does not wind up while the thrust is saturated; the paper's gains, per unit mass; the
  paper's 8 m rule over every pair of satellites (`capture.spread = 'adjacent'`, between
  neighbours only, is a sensitivity reading adopted after the SMC shortfall was seen:
  `studies/paper_fidelity/`).
* `improved`: ours, beyond the paper (documented as such): the `paper` state machine that
  also abandons a capture attempt that has not closed after 60 s (`fsm.closing_timeout_s`)
  and backs off 3 m before it tries again, a critically damped PID (Kd = 2 sqrt(Kp), no integral) and a sliding surface
  5x steeper (lambda 0.05 1/s) with a 20x wider boundary layer (sigma 0.2 m/s: within it the
  switching term is a smooth, proportional push, so the corners do not chatter; screened
  against sigma 0.05 and smaller K in `studies/paper_fidelity/`).
* `robust`: `improved` for the uncertain world (`world`), whose realistic thrusters fire
  whole impulse bits per axis: the same state machine and sliding surface with gentler
  gains, so the corners move more slowly and the bits cost less. A critically damped PID at
  a quarter of `improved`'s Kp (Kp 2.5e-3 1/s^2, Kd 0.1 1/s) and a boundary layer 3x wider
  (sigma 0.6 m/s: within it the sliding law is a PD of the same gains as this PID, and it
  keeps `improved`'s K, 3e-2 m/s^2, far from the target). Tuned at `uncertainty='realistic'` on the robustness study's tuning
  starts only (every 5th of the paper's 200, the shell net; its 21-episode tumbling sample),
  before its protocols were fixed (`studies/robustness/`).

The project's first reading, `legacy` (corners driven at the target's centre of mass while
capturing, never easing off; retry on 2 s without contact), is no longer a preset: its
committed results keep the settings they ran with (`studies/legacy_reading/`).

`load(..., guidance='paper', **{'fsm.envelop_spread_m': 7.0, 'pid.kd': 0.2})` starts from a
preset and overrides single fields (dotted names: `fsm.`, `capture.`, or a registered
controller's name (`pid.`, `smc.`, `smc_printed.`, or one a user registered) + the field).
"""

from __future__ import annotations

import dataclasses

from debris_suite.agents import tracking
from debris_suite.agents.fsm import StateMachineSettings
from debris_suite.agents.tracking import PidGains, SmcGains
from debris_suite.suite.capture_criteria import CaptureCriteria


@dataclasses.dataclass(frozen=True)
class Guidance:
  """A complete reading: the state machine, the controllers' gains and the capture test.

  Attributes:
    fsm: The state machine's settings.
    gains: Controller name -> its gains (an instance of its registered gains class), for the
      controllers this reading tunes; every other registered controller runs with its
      gains class's defaults (`gains_of`).
    capture: The capture test's criteria.
  """

  fsm: StateMachineSettings = StateMachineSettings()
  gains: dict = dataclasses.field(default_factory=dict)
  capture: CaptureCriteria = CaptureCriteria()

  def gains_of(self, controller: str):
    """The gains of a registered controller under this reading."""
    given = self.gains.get(controller)
    return tracking.CONTROLLERS[controller].gains() if given is None else given


_PAPER_FSM = StateMachineSettings(envelop_spread_m=7.5, envelop_speed_m_s=0.1,
                                  loss_distance_m=1.0, anchor_orienting=True)

# A net lying on the target counts as touching it for the capture test (node centres within
# 10 cm of the surface: the 5 cm node radius and 5 cm of bounce); see CaptureCriteria.
_PAPER_CAPTURE = CaptureCriteria(contact_distance_m=0.1)

PRESETS = {
    'paper': Guidance(fsm=_PAPER_FSM, gains={'pid': PidGains(anti_windup=True)},
                      capture=_PAPER_CAPTURE),
    'improved': Guidance(
        fsm=dataclasses.replace(_PAPER_FSM, closing_timeout_s=60.0, retreat_m=3.0),
        gains={'pid': PidGains(kp=1e-2, ki=0.0, kd=0.2),
               'smc': SmcGains(slope=5e-2, boundary=0.2)},
        capture=_PAPER_CAPTURE),
}
PRESETS['robust'] = dataclasses.replace(
    PRESETS['improved'], gains={'pid': PidGains(kp=2.5e-3, ki=0.0, kd=0.1),
                                'smc': SmcGains(slope=5e-2, boundary=0.6)})
DEFAULT = 'paper'


def groups() -> tuple:
  """The dotted groups: 'fsm', 'capture' and every registered controller's name."""
  return ('fsm', 'capture', *tracking.CONTROLLERS)


def group_settings(guidance: Guidance, group: str):
  """The settings a dotted group names under `guidance` (a dataclass instance)."""
  return getattr(guidance, group) if group in ('fsm', 'capture') else guidance.gains_of(group)


def resolve(name: str = DEFAULT, overrides: dict | None = None) -> Guidance:
  """A preset with dotted overrides ('fsm.loss_distance_m', 'pid.kd', ...) applied.

  Raises:
    ValueError: For an unknown preset, group or field, or an invalid value (named).
  """
  if name not in PRESETS:
    retired = (" ('legacy' is no longer a preset: its results keep the settings they ran "
               "with, in studies/legacy_reading/)" if name == 'legacy' else '')
    raise ValueError(f'guidance must be one of {", ".join(map(repr, PRESETS))}, got '
                     f'{name!r}{retired}')
  guidance = PRESETS[name]
  by_group = {}
  for key, value in (overrides or {}).items():
    group, _, field = key.partition('.')
    dotted_field(key)  # Names an unknown group or field.
    by_group.setdefault(group, {})[field] = value
  gains = dict(guidance.gains)
  for group, fields in by_group.items():
    try:
      updated = dataclasses.replace(group_settings(guidance, group), **fields)
    except TypeError as error:
      raise ValueError(f'{group}: {error}') from None
    if group in ('fsm', 'capture'):
      guidance = dataclasses.replace(guidance, **{group: updated})
    else:
      gains[group] = updated
  return dataclasses.replace(guidance, gains=gains)


def dotted_field(key: str) -> dataclasses.Field:
  """The dataclass field a dotted guidance parameter names ('pid.kd' -> PidGains.kd).

  Raises:
    ValueError: For an unknown group or field (the message lists the allowed ones).
  """
  group, _, name = key.partition('.')
  if group not in groups() or not name:
    raise ValueError(f'unknown parameter {key!r}: dotted guidance parameters start with '
                     f'{", ".join(g + "." for g in groups())}')
  fields = {f.name: f for f in dataclasses.fields(group_settings(Guidance(), group))}
  if name not in fields:
    raise ValueError(f'unknown parameter {key!r}; {group}. fields: {", ".join(sorted(fields))}')
  return fields[name]
