"""Records written with older names: the one table that reads them in today's names.

Used wherever a record is read back: a rerun or a settings check (`evaluation.reproduce`) and
an import (`evaluation.transfer.import_jsonl`). Committed records keep what they were written
with; new ones are written with today's names.
"""

from __future__ import annotations

from debris_suite.suite import parameters
from debris_suite.suite.capture_criteria import CaptureCriteria
from debris_suite.suite.scene import SceneSettings

# The one translation of names and values records were written with before they changed,
# applied when a record is read back for a rerun or a settings check (committed records
# keep what they were written with; new ones are written with today's names):
# * Times in control steps became seconds (steps x control_timestep_s; the machine counts
#   round(s / control_timestep_s) steps): `fsm.contact_loss_steps` -> `fsm.contact_loss_s`,
#   `fsm.closing_timeout_steps` -> `fsm.closing_timeout_s`; the capture test's hold in
#   physics steps became seconds (steps x physics_timestep_s; counted round(s / physics
#   step)): `capture.hold_steps` -> `capture.hold_s` (`task.criteria.hold_s`). A record
#   that left it at its old default of 200 steps held 200 physics steps, 4 s only at 20 ms:
#   at another step its params gain the `capture.hold_s` it ran with.
# * `task.state_machine.control_timestep_s`, a copy of `task.control_timestep_s` that the
#   task always overwrote, was removed (the machine is given the task's control step).
# * Strings for on and off became a boolean: `guidance_mode` 'on' / 'off' (a parameter and
#   `task.guidance_mode`) -> `run_state_machine` True / False.
# * The printed SMC law became its own controller: `smc.printed_law = True` with
#   `controller = 'smc'` -> `controller = 'smc_printed'` (the same `SmcGains`, its `smc.`
#   overrides as `smc_printed.`); `smc.printed_law = False` is the 'smc' law itself.
# * Both trackers' gains (`task.pid_gains`, `task.smc_gains`) became the running
#   controller's own (`task.controller_gains`): the other tracker's never ran.
# * A net material gained its own defaults (`suite.scene.MATERIAL_DEFAULTS`: the `edges`
#   net's physics step and edge constraint): a record whose params leave one out ran the
#   settings' value before the table, which its params gain (from its stored settings, or
#   the dataclass default where it stored none).
# * Parameters came after the record (`parameters.ADDED_LATER`: `uncertainty`,
#   `uncertainty_scale`): its params gain the value that is what it ran, the perfect world.
STEPS_TO_SECONDS = {'contact_loss_steps': 'contact_loss_s',
                    'closing_timeout_steps': 'closing_timeout_s'}
PRINTED_LAW = ('smc', 'printed_law', 'smc_printed')  # Old controller, flag, new controller.
OLD_GAINS = {'pid': 'pid_gains', 'smc': 'smc_gains'}  # Controller -> its old field.
PHYSICS_STEPS_TO_SECONDS = {'hold_steps': 'hold_s'}  # Capture criteria, physics steps.
ON_OFF = {'guidance_mode': 'run_state_machine'}  # Old name -> today's boolean.
REMOVED = {'state_machine': ('control_timestep_s',)}  # Task settings group -> its old copies.


def _in_seconds(steps, control_timestep_s):
  return None if steps is None else steps * control_timestep_s


def translated(record: dict) -> dict:
  """`record` with its `params` and `settings` in today's names (the table above); a record
  written with today's names comes back equal."""
  params = dict(record['params'])
  old, flag, new = PRINTED_LAW
  settings = record.get('settings') or {}
  task = settings.get('task')
  dt = params.get('control_timestep_s', task and task['control_timestep_s'])  # Times' step.
  physics_dt = params.get('physics_timestep_s',
                          settings and settings['scene']['physics']['timestep_s'])
  printed = params.pop(f'{old}.{flag}', False)
  if printed and params.get('controller') == old:
    params = {(f'{new}.{key[len(old) + 1:]}' if key.startswith(f'{old}.') else key): value
              for key, value in params.items()}
    params['controller'] = new
  params = _in_seconds_of(params, STEPS_TO_SECONDS, dt, 'fsm.')
  params = _in_seconds_of(params, PHYSICS_STEPS_TO_SECONDS, physics_dt, 'capture.')
  params = _booleans(params)
  params = _material_defaults_named(params, settings)
  params = {**parameters.ADDED_LATER, **params}  # What it ran before they existed.
  held = task and task['criteria'].get('hold_steps')  # Stored in steps: an old record.
  if held is not None and 'capture.hold_s' not in params and (
      held * physics_dt != CaptureCriteria().hold_s):
    params['capture.hold_s'] = held * physics_dt  # The old default, at another step.
  out = dict(record, params=params)
  if task is not None:
    out['settings'] = dict(settings, task=_translated_task(
        task, settings['scene']['physics']['timestep_s']))
  return out


def _material_defaults_named(params: dict, settings: dict) -> dict:
  """`params` with every field its material defaults otherwise named as the record ran it."""
  scene = settings.get('scene') if settings else None
  params = dict(params)
  material = params.get('net', parameters.defaults()['net'])
  for key in parameters.material_defaults(material):
    if key in params:
      continue
    group, _, field = parameters.SCENE_ALIASES.get(key, key).partition('.')
    stored = scene.get(group, {}).get(field) if scene else None
    params[key] = stored if stored is not None else getattr(getattr(SceneSettings(), group),
                                                            field)
  return params


def _in_seconds_of(group: dict, table: dict, timestep_s: float, prefix: str = '') -> dict:
  """`group` with each `prefix` + field of `table` (a time in steps of `timestep_s`)
  renamed to its field in seconds."""
  group = dict(group)
  for steps, seconds in table.items():
    if prefix + steps in group:
      group[prefix + seconds] = _in_seconds(group.pop(prefix + steps), timestep_s)
  return group


def _booleans(group: dict) -> dict:
  """`group` with each field of `ON_OFF` ('on' / 'off') renamed to its boolean."""
  return {ON_OFF.get(key, key): (value == 'on' if key in ON_OFF else value)
          for key, value in group.items()}


def _translated_task(task: dict, physics_timestep_s: float) -> dict:
  task = _booleans(task)
  task['state_machine'] = _in_seconds_of(task['state_machine'], STEPS_TO_SECONDS,
                                         task['control_timestep_s'])
  task['criteria'] = _in_seconds_of(task['criteria'], PHYSICS_STEPS_TO_SECONDS,
                                    physics_timestep_s)
  for group, fields in REMOVED.items():
    task[group] = {key: value for key, value in task[group].items() if key not in fields}
  if 'controller_gains' in task:
    return task  # Written after the gains were the running controller's.
  old, flag, new = PRINTED_LAW
  gains = {name: dict(task.pop(key)) for name, key in OLD_GAINS.items() if key in task}
  if gains.get(old, {}).pop(flag, False) and task['controller'] == old:
    task['controller'] = new
  if old in gains:
    gains[new] = gains[old]
  task['controller_gains'] = gains.get(task['controller'])
  return task
