"""The parameter table: every parameter a task takes, read from the settings dataclasses.

A parameter is a settings field (`fields.setting` gives its bound, short name and flag; its
type, default and docstring line are the dataclass's own), or one of the few that name a
preset rather than a field (`guidance`, `preset`, `nodes`). `table(tasks)` lists them;
validation (`suite.parameters`), `load`'s keywords and signature (`suite.registry`), the
episode commands' flags and `-h` (`cli`, a flag per short name), protocols and records
(through `suite.parameters`) and `docs/parameters.md` (`markdown`) all read it, so a new
parameter is one field:

    thrust_noise_n: float = fields.setting(0.0, bound=fields.NON_NEGATIVE,
                                           alias='thrust_noise_n')

in a settings class the table walks (`SCENE_GROUPS`' classes, `TaskSettings`, the task's
start class); any scene field is also a dotted parameter (`net.side_length_m`).
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing

from debris_suite import fields
from debris_suite.entities.net import NetSettings
from debris_suite.suite import guidance as guidance_presets
from debris_suite.suite.composer_task import TaskSettings
from debris_suite.suite.scene import SceneSettings
from debris_suite.world import settings as uncertainty_presets


@dataclasses.dataclass(frozen=True)
class Parameter:
  """One parameter, as `load`, protocols, records and the command line name it.

  Attributes:
    name: What `load` takes: the short name ('time_limit_s', 'net') or, for a field with
      none, the dotted one ('net.side_length_m').
    path: Where it lands in a record's settings tree ('scene.net.material',
      'task.time_limit_s', 'task.start.spin_deg_s'); '' for a preset's name.
    dotted: The dotted spelling `load` also takes for a scene field ('net.material'); None.
    types: The types its values may have (`float | None` -> (float, NoneType)).
    default: Its default (the dataclass's); None: absent (drawn from the seed, no preset).
    unit: Its unit ('s', 'm', 'N', ...; '' for none).
    bound: Its `fields.Bound` (words, and the names of a choice), or None.
    doc: Its description, from its class's docstring.
    tasks: The tasks that take it.
    owner: The settings class that holds it, or None (a preset's name).
    field: Its field in `owner`, or None.
    sets: The dotted fields a parameter without a field of its own sets (`nodes`).
  """

  name: str
  path: str
  dotted: str | None
  types: tuple
  default: object
  unit: str
  bound: fields.Bound | None
  doc: str
  tasks: tuple
  owner: type | None = None
  field: str | None = None
  sets: tuple = ()

  @property
  def bound_text(self) -> str:
    """The bound in words ('> 0', "one of 'pid', 'smc'"); '' for any value of its type."""
    return self.bound.words if self.bound else ''

  @property
  def choices(self) -> tuple | None:
    """The values a choice allows (a registry's, read now), or None."""
    return self.bound.names() if self.bound and self.bound.names else None


_SCENE = SceneSettings()
# The scene's settings groups: any of their fields is a dotted parameter.
SCENE_GROUPS = tuple(f.name for f in dataclasses.fields(SceneSettings)
                     if dataclasses.is_dataclass(getattr(_SCENE, f.name)))


@functools.lru_cache(maxsize=None)
def _hints(settings_class) -> dict:
  return typing.get_type_hints(settings_class)


@functools.lru_cache(maxsize=None)
def _docs(settings_class) -> dict:
  return fields.attribute_docs(settings_class)


def field_types(settings_class, field: str) -> tuple:
  """The types a settings field's annotation allows (`float | None` -> (float, NoneType))."""
  return type_args(_hints(settings_class)[field])


def type_args(hint) -> tuple:
  """The types an annotation allows (`float | None` -> (float, NoneType))."""
  return typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)


def _from_field(settings_class, field, name, path, dotted, tasks) -> Parameter:
  meta = fields.info(field)
  return Parameter(
      name=name, path=path, dotted=dotted, types=type_args(_hints(settings_class)[field.name]),
      default=field.default, unit=fields.unit_of(field),
      bound=meta.bound, doc=_docs(settings_class).get(field.name, ''), tasks=tasks,
      owner=settings_class, field=field.name)


def _scene_parameters(tasks: tuple) -> list:
  out = []
  for group in SCENE_GROUPS:
    group_class = type(getattr(_SCENE, group))
    for field in dataclasses.fields(group_class):
      dotted = f'{group}.{field.name}'
      alias = fields.info(field).alias
      out.append(_from_field(group_class, field, alias or dotted, f'scene.{dotted}', dotted,
                             tasks))
  return out


def _aliased(settings_class, path: str, tasks: tuple) -> list:
  """The fields of `settings_class` that have a short name, as parameters."""
  return [_from_field(settings_class, field, fields.info(field).alias,
                      f'{path}.{field.name}', None, tasks)
          for field in dataclasses.fields(settings_class) if fields.info(field).alias]


def _start_parameters(starts: dict) -> list:
  """Each start class's short-named fields, once per name, with the tasks that take it."""
  by_name = {}
  for task, start_class in starts.items():
    for parameter in _aliased(start_class, 'task.start', (task,)):
      seen = by_name.get(parameter.name)
      by_name[parameter.name] = parameter if seen is None else dataclasses.replace(
          seen, tasks=seen.tasks + (task,))
  return list(by_name.values())


def preset_parameter(name, types_, default, bound, doc, tasks=(), sets=()) -> Parameter:
  """A parameter that names a preset or sets several fields (no field of its own)."""
  return Parameter(name=name, path='', dotted=None, types=types_, default=default, unit='',
                   bound=bound, doc=doc, tasks=tasks, sets=sets)


def _preset_parameters(tasks: tuple) -> list:
  net = NetSettings()
  nodes = preset_parameter(
      'nodes', (int,), net.rows, fields.at_least(2),
      'Nodes per side of the net: sets net.rows and net.columns (a square net).', tasks,
      sets=('net.rows', 'net.columns'))
  guidance = preset_parameter(
      'guidance', (str,), guidance_presets.DEFAULT, fields.choice(tuple(guidance_presets.PRESETS)),
      "The reading of the paper's controller (`suite.guidance`): 'paper', our faithful "
      "reading, 'improved', ours, beyond the paper, or 'robust', improved with gentler "
      "gains for the uncertain world; `fsm.`, `capture.` and "
      "`<controller>.` dotted fields override single settings.", tasks)
  uncertainty = preset_parameter(
      'uncertainty', (str,), uncertainty_presets.DEFAULT,
      fields.choice(uncertainty_presets.PRESETS),
      "What is uncertain (`world.settings`): 'none', the perfect world, or 'realistic' "
      "(sensing, estimation, actuation and the target's model at levels from the "
      "literature; docs/uncertainty.md), or one source of it ('realistic_sensing', "
      "'realistic_actuation', 'realistic_target'); `sensing.`, `estimation.`, "
      "`actuation.`, `fault.` and `target_model.` dotted fields override single settings.",
      tasks)
  scale = preset_parameter(
      'uncertainty_scale', (float,), 1.0, fields.NON_NEGATIVE,
      "Multiplies every level of the uncertainty preset (noise, biases, errors, the minimum "
      "on-time; delays rounded to whole control steps), before dotted overrides.", tasks)
  return [nodes, guidance, uncertainty, scale]


def table(starts: dict, presets: tuple = ()) -> tuple:
  """Every parameter of the tasks `starts` names, in the order `load`'s signature has them.

  Args:
    starts: Task name -> its start settings class (`starts.StaticStart`, ...).
    presets: Task-specific parameters that name a preset (`Parameter`s, e.g. tumbling's
      `preset`).

  Returns:
    A tuple of `Parameter`, one per name.
  """
  tasks = tuple(starts)
  rows = [*_scene_parameters(tasks), *_aliased(TaskSettings, 'task', tasks),
          *_start_parameters(starts), *_preset_parameters(tasks), *presets]
  names = [row.name for row in rows]
  doubled = sorted({name for name in names if names.count(name) > 1})
  if doubled:
    raise ValueError(f'parameter name(s) {", ".join(doubled)} given by two settings fields')
  return tuple(rows)


def guidance_parameters(controllers: tuple | None = None) -> tuple:
  """The dotted guidance parameters ('fsm.x', 'capture.x', '<controller>.x'), their defaults
  the dataclasses' own (a preset changes several: `suite.guidance.PRESETS`).

  Args:
    controllers: The controllers whose gains to list; None: every registered one.
  """
  out = []
  groups = guidance_presets.groups() if controllers is None else ('fsm', 'capture',
                                                                   *controllers)
  for group in groups:
    settings = guidance_presets.group_settings(guidance_presets.Guidance(), group)
    for field in dataclasses.fields(settings):
      dotted = f'{group}.{field.name}'
      out.append(_from_field(type(settings), field, dotted, '', dotted, ()))
  return tuple(out)


def uncertainty_parameters() -> tuple:
  """The dotted uncertainty parameters ('sensing.x', 'actuation.x', ...), their defaults
  the perfect world's (a preset changes several: `world.settings.PRESETS`)."""
  out = []
  for group in uncertainty_presets.GROUPS:
    settings = getattr(uncertainty_presets.Uncertainty(), group)
    for field in dataclasses.fields(settings):
      dotted = f'{group}.{field.name}'
      out.append(_from_field(type(settings), field, dotted, f'task.uncertainty.{dotted}',
                             dotted, ()))
  return tuple(out)


def _cell(text) -> str:
  return str(text).replace('|', '\\|').replace('\n', ' ')


def _default_text(parameter: Parameter) -> str:
  if parameter.default is None:
    return 'none'
  return repr(parameter.default) if isinstance(parameter.default, str) else str(
      parameter.default)


def markdown(rows: tuple, guidance_rows: tuple = (), flag_of=None) -> str:
  """The table as the Markdown of `docs/parameters.md` (one row per parameter).

  Args:
    rows: The parameters (`table`).
    guidance_rows: The dotted guidance fields (`guidance_parameters`), listed after.
    flag_of: `flag_of(row)` -> the command line's flag for a row, or None (no flag column).
  """
  flags = flag_of is not None
  lines = ['| parameter |' + (' flag |' if flags else '') + ' unit | default | bound | tasks | '
           'what it is |', '|---|' + ('---|' if flags else '') + '---|---|---|---|---|']
  for row in rows:
    name = row.name if row.dotted in (None, row.name) else f'{row.name} ({row.dotted})'
    tasks = 'all' if row.tasks == rows[0].tasks else ', '.join(row.tasks)
    flag = f' {flag_of(row) or ""} |' if flags else ''
    lines.append(f'| `{_cell(name)}` |{flag} {row.unit} | '
                 f'{_cell(_default_text(row))} | {_cell(row.bound_text)} | {tasks} | '
                 f'{_cell(row.doc)} |')
  for row in guidance_rows:
    lines.append(f'| `{row.name}` |' + ('  |' if flags else '') +
                 f' {row.unit} | {_cell(_default_text(row))} | '
                 f'{_cell(row.bound_text)} | all | {_cell(row.doc)} |')
  return '\n'.join(lines)
