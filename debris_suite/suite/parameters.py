"""Task parameters: names, defaults, normalisation, canonical ids and the settings they give.

Every parameter, its type, default, unit and bound is a row of the parameter table
(`suite.parameter_table`, read from the settings dataclasses' fields; `docs/parameters.md`
lists them). `build` parses parameters once into a `TaskParameters`; `full_params` (the
defaults filled in), `canonical_params` (left out: episode ids name only what differs) and
`settings_for` ((SceneSettings, TaskSettings)) are its views. A task adds its start
(`StartKind`: its start settings class) when it is registered (`suite.registry.register`).
Beyond the table's rows, dotted names set single fields: `net.`, `satellite.`, `envisat.`,
`debris.`, `orbit.`, `physics.` (`SceneSettings`' groups), and under a guidance preset `fsm.`,
`capture.` and any registered controller's name (`pid.kd`, `smc.boundary`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable

from debris_suite import fields
from debris_suite.jsondata import jsonable
from debris_suite.entities import debris as debris_lib
from debris_suite.entities.net import NetSettings
from debris_suite.suite import composer_task, parameter_table, starts
from debris_suite.suite import scene as scene_lib
from debris_suite.suite import guidance as guidance_presets
from debris_suite.suite.composer_task import TaskSettings
from debris_suite.suite.parameter_table import SCENE_GROUPS
from debris_suite.suite.scene import SceneSettings
from debris_suite.world import settings as uncertainty_presets

_SCENE = SceneSettings()


@dataclasses.dataclass(frozen=True)
class StartKind:
  """How a registered task starts its episodes.

  Attributes:
    settings: The start settings class (`starts.StaticStart`, ...): its fields with a short
      name (`fields.setting(alias=...)`) are the task's start parameters.
    make: `make(fields, params, given)` -> the start settings: `fields` the start class's
      fields by name (those the parameters set), `params` every parameter with its
      default, `given(key)` whether the caller gave it. None: `settings(**fields)`.
    presets: The task's parameters that name a preset instead of a field
      (`parameter_table.Parameter`s, e.g. tumbling's `preset`).
  """

  settings: type
  make: Callable | None = None
  presets: tuple = ()


START_KINDS = {}  # Task name -> its StartKind (`add_task`).


def add_task(name: str, start_kind: StartKind) -> None:
  """Records a task's start and its parameters; `suite.registry.register` calls it."""
  START_KINDS[name] = start_kind


@functools.lru_cache(maxsize=None)
def _table(kinds: tuple) -> tuple:
  presets = tuple(dataclasses.replace(row, tasks=(name,))
                  for name, kind in kinds for row in kind.presets)
  return parameter_table.table({name: kind.settings for name, kind in kinds}, presets)


def table() -> tuple:
  """The parameter table of the registered tasks (`parameter_table.table`)."""
  return _table(tuple(START_KINDS.items()))


@functools.lru_cache(maxsize=None)
def _rows_by_name(kinds: tuple) -> dict:
  return {row.name: row for row in _table(kinds)}


def rows_by_name() -> dict:
  """Parameter name -> its `parameter_table.Parameter` (the registered tasks')."""
  return _rows_by_name(tuple(START_KINDS.items()))


# The short names of scene fields: one field each (a dotted parameter with one of these
# targets is read as its short name, so both spell one episode with one id). `nodes` alone
# sets two fields, net.rows and net.columns, alike.
SCENE_ALIASES = {row.name: row.dotted for row in parameter_table.table({})
                 if row.dotted and row.name != row.dotted}
_ALIAS_OF = {target: alias for alias, target in SCENE_ALIASES.items()}


def defaults(name: str | None = None) -> dict:
  """The short-named parameters and their defaults: task `name`'s, or (None) those every
  registered task takes. A default of None means absent (drawn from the seed, no preset).

  Raises:
    ValueError: For an unknown task.
  """
  if name is not None and name not in START_KINDS:
    raise ValueError(f'unknown task {name!r}; available: {", ".join(START_KINDS)}')
  every = tuple(START_KINDS)
  return {row.name: row.default for row in table() if '.' not in row.name and (
      name in row.tasks if name is not None else row.tasks == every)}


def _scene_default(dotted: str):
  group, _, field = dotted.partition('.')
  return getattr(getattr(_SCENE, group), field)


def material_defaults(material) -> dict:
  """The parameters net `material` defaults otherwise than the table, by the names `load`
  takes (`scene.MATERIAL_DEFAULTS`, short names for fields that have one; empty for most).
  Records made before a material had its own defaults name none of its dotted fields and
  read back as what they ran (`evaluation.record_names`)."""
  if not isinstance(material, str):
    return {}
  return {_ALIAS_OF.get(dotted, dotted): value
          for dotted, value in scene_lib.MATERIAL_DEFAULTS.get(material, {}).items()}


def _tumbling_start(fields_, params, given):
  preset = params.get('preset')
  if preset not in (None, 'envisat_2013'):
    raise ValueError(f"preset must be 'envisat_2013' or absent, got {preset!r}")
  if preset and given('spin_deg_s'):
    raise ValueError('preset sets spin_deg_s; give one of them')
  if preset:
    fields_ = {**fields_, 'spin_deg_s': starts.ENVISAT_2013_SPIN_DEG_S}
  return starts.TumblingStart(**fields_)


# Parameters added after results were stored, with the value that is the behaviour from
# before them: a protocol's fingerprint leaves them out at that value (stores made before
# them resume), and a record read back without them gains it (`evaluation.record_names`).
ADDED_LATER = {'uncertainty': 'none', 'uncertainty_scale': 1.0}


def without_added_later(params: dict) -> dict:
  """`params` less the `ADDED_LATER` parameters at their former behaviour's value."""
  return {key: value for key, value in params.items()
          if key not in ADDED_LATER or value != ADDED_LATER[key]}


STATIC_START = StartKind(starts.StaticStart)
TUMBLING_START = StartKind(starts.TumblingStart, _tumbling_start, presets=(
    parameter_table.preset_parameter(
        'preset', (str, type(None)), None,
        fields.Bound("'envisat_2013', or none", names=lambda: ('envisat_2013',)),
        "Envisat's 2013 spin: sets spin_deg_s (2.67 deg/s)."),))


def _is_number(value) -> bool:
  return isinstance(value, (int, float)) and not isinstance(value, bool)


def _flag_names(key: str, value):
  if isinstance(value, str) or not isinstance(value, (tuple, list)) or not all(
      isinstance(flag, str) for flag in value):
    raise ValueError(f'{key} must be a list of flag names, got {value!r}')
  return tuple(sorted(set(value)))


def _direction(key: str, value):
  if (isinstance(value, str) or not isinstance(value, (tuple, list)) or
      not all(_is_number(v) and math.isfinite(v) for v in value)):
    raise ValueError(f'{key} must be 3 finite numbers, got {value!r}')
  return tuple(float(v) for v in value)


def _self_collision(key: str, value):
  if isinstance(value, bool):
    return 'auto' if value else 'none'
  if not isinstance(value, str):
    raise ValueError(f'{key} must be a mode name or a boolean, got {value!r}')
  return value


# What a field's annotation does not say: flags are a set of names, a direction 3 numbers,
# and self_collision also takes a boolean.
_SEQUENCE_VALUES = {'disable_flags': _flag_names, 'enable_flags': _flag_names,
                    'start_direction': _direction, 'self_collision': _self_collision}


def _parameter_type(key: str) -> tuple:
  return rows_by_name()[key].types


def _scene_field_type(dotted: str) -> tuple:
  group, _, field = dotted.partition('.')
  return _field_type(type(getattr(_SCENE, group)), field)


_field_type = parameter_table.field_types


def _typed(key: str, value, allowed: tuple):
  """`value` as one of the `allowed` types; raises ValueError naming `key` otherwise."""
  if value is None and type(None) in allowed:
    return None
  if float in allowed:
    if not _is_number(value) or not math.isfinite(value):
      raise ValueError(f'{key} must be a finite number, got {value!r}')
    return float(value)
  if int in allowed:
    if not isinstance(value, int) or isinstance(value, bool):
      raise ValueError(f'{key} must be an integer, got {value!r}')
    return int(value)
  if str in allowed and not isinstance(value, str):
    raise ValueError(f'{key} must be a string, got {value!r}')
  return value


def _normalised(key: str, value):
  """One canonical value of a parameter; raises ValueError naming it for a wrong type."""
  if key in _SEQUENCE_VALUES and value is not None:
    return _SEQUENCE_VALUES[key](key, value)
  return _typed(key, value, _parameter_type(key))


def _allowed(name: str) -> set:
  return set(defaults(name))


def _is_dotted(key, groups) -> bool:
  return isinstance(key, str) and '.' in key and key.partition('.')[0] in groups


def _check_scene_field(key: str) -> None:
  """Raises ValueError for a dotted scene parameter naming no field (listing the group's)."""
  group, _, field = key.partition('.')
  names = {f.name for f in dataclasses.fields(getattr(_SCENE, group))}
  if field not in names:
    raise ValueError(f'unknown parameter {key!r}; {group}. fields: {", ".join(sorted(names))}')


def _short_names(params: dict) -> dict:
  """`params` with each dotted scene parameter that has a short name renamed to it
  ('net.material' -> 'net', 'physics.iterations' -> 'solver_iterations').

  Raises:
    ValueError: When a parameter is given under both names.
  """
  out = {}
  for key, value in params.items():
    alias = _ALIAS_OF.get(key)
    if alias is not None:
      if alias in params:
        raise ValueError(f'{key!r} and {alias!r} are one parameter; give one of them')
      key = alias
    out[key] = value
  return out


def _normalised_scene(key: str, value):
  """A dotted scene override's value: floats for float fields (5 -> 5.0), tuples for lists."""
  allowed = _scene_field_type(key)
  if float in allowed and _is_number(value):
    return float(value)
  if tuple in allowed and isinstance(value, list):
    return tuple(value)
  return value


def _is_uncertainty(key) -> bool:
  return _is_dotted(key, uncertainty_presets.GROUPS)


def _normalised_dotted(key: str, value):
  """A dotted guidance or uncertainty override's value: floats for float fields (5 -> 5.0),
  others as given."""
  group = key.partition('.')[0]
  if _is_uncertainty(key):
    field = uncertainty_presets.dotted_field(key)
    owner = type(getattr(uncertainty_presets.Uncertainty(), group))
  else:
    field = guidance_presets.dotted_field(key)
    owner = type(guidance_presets.group_settings(guidance_presets.Guidance(), group))
  if _is_number(value) and isinstance(value, int) and float in _field_type(owner, field.name):
    return float(value)
  return value


@dataclasses.dataclass(frozen=True)
class TaskParameters:
  """A task's parameters, parsed once, and the settings they give.

  Attributes:
    name: The task.
    params: Every parameter, normalised, with the defaults filled in (`full_params`): a
      preset replaces `spin_deg_s`, which is then absent; dotted overrides as given (floats
      for float fields).
    scene: The `SceneSettings`.
    task: The `TaskSettings`.
  """

  name: str
  params: dict
  scene: SceneSettings
  task: TaskSettings

  @property
  def canonical(self) -> dict:
    """The parameters that differ from their defaults (`canonical_params`), the net
    material's own (`MATERIAL_DEFAULTS`) included."""
    defaults = _normalised_defaults(self.name)
    defaults.update({key: _normalised_scene(key, _scene_default(key))
                     for key in self.params if _is_dotted(key, SCENE_GROUPS)})
    defaults.update(_material_params(self.params['net']))
    return {key: value for key, value in self.params.items()
            if key not in defaults or value != defaults[key]}


def _material_params(material) -> dict:
  """The material's own defaults, normalised as `_parsed` gives them."""
  return {key: _normalised_scene(key, value) if '.' in key else _normalised(key, value)
          for key, value in material_defaults(material).items()}


def _normalised_defaults(name: str) -> dict:
  return {key: None if value is None else _normalised(key, value)
          for key, value in defaults(name).items()}


def _split(name: str, params: dict):
  """(plain, guidance dotted, scene dotted) parameters, short names applied, names checked.

  Raises:
    ValueError: For an unknown task, parameter or dotted scene field.
  """
  allowed = _allowed(name)
  params = _short_names(params)
  scene = {key: value for key, value in params.items() if _is_dotted(key, SCENE_GROUPS)}
  dotted = {key: value for key, value in params.items()
            if isinstance(key, str) and '.' in key and key not in scene}
  for key in scene:
    _check_scene_field(key)
  unknown = sorted(set(params) - allowed - set(dotted) - set(scene))
  if unknown:
    raise ValueError(f'unknown parameter(s) {", ".join(map(repr, unknown))} for {name!r}; '
                     f'allowed: {", ".join(sorted(allowed))}')
  plain = {key: value for key, value in params.items() if key not in dotted and key not in scene}
  return plain, dotted, scene


def _parsed(name: str, params: dict):
  """(every parameter normalised with its default, the plain ones given, the dotted scene
  ones given, the guidance with its dotted overrides): the names and types checked."""
  plain, dotted, scene = _split(name, params)
  given = defaults(name)
  material = {key: value for key, value in material_defaults(plain.get('net', given['net']))
              .items() if key not in plain and key not in scene}
  given.update({key: value for key, value in material.items() if '.' not in key})
  scene = {**{key: value for key, value in material.items() if '.' in key}, **scene}
  full = {key: _normalised(key, plain.get(key, given[key])) for key in sorted(given)}
  if full.get('preset') is not None and 'spin_deg_s' not in plain:
    del full['spin_deg_s']
  guidance = guidance_presets.resolve(full['guidance'], {  # Names each bad field.
      key: value for key, value in dotted.items() if not _is_uncertainty(key)})
  full.update({key: _normalised_dotted(key, value) for key, value in sorted(dotted.items())})
  full.update({key: _normalised_scene(key, value) for key, value in sorted(scene.items())})
  return full, plain, scene, guidance


def normalised_params(name: str, params: dict) -> dict:
  """`full_params` without building the settings: names and types only (a protocol's one
  value, checked before it is combined with the others).

  Raises:
    ValueError: For an unknown name or parameter, or a value of the wrong type (named).
  """
  return _parsed(name, params)[0]


def build(name: str, params: dict) -> TaskParameters:
  """Parses task `name`'s parameters once into its settings (`TaskParameters`).

  Raises:
    ValueError: For an unknown name or parameter, a value of the wrong type, or an invalid
      setting (each naming its parameter).
  """
  full, plain, scene, guidance = _parsed(name, params)
  both = [key for key in ('net.rows', 'net.columns') if key in scene]
  if both and 'nodes' in plain:  # Else one would win silently, and the record say the other.
    raise ValueError(f'nodes and {" and ".join(both)} both set the net\'s size; give nodes '
                     f'(a square net) or net.rows and net.columns')
  scene_settings = _scene_settings(full, scene)
  task_settings = _task_settings(name, full, set(plain), guidance)
  composer_task.physics_steps_per_control_step(task_settings.control_timestep_s,
                                               scene_settings.physics.timestep_s)
  return TaskParameters(name, full, scene_settings, task_settings)


def _scene_settings(full: dict, scene: dict) -> SceneSettings:
  """The scene: `nodes` x `nodes`, the short names' fields, then the dotted overrides."""
  overrides = {target: full[alias] for alias, target in SCENE_ALIASES.items()}
  overrides.update({key: full[key] for key in scene})
  return _with_scene_overrides(
      SceneSettings(net=NetSettings(rows=full['nodes'], columns=full['nodes'])), overrides)


def _task_settings(name: str, full: dict, given: set, guidance) -> TaskSettings:
  """The task: its start from the start class's rows, its own fields from `TaskSettings`'
  rows, the guidance's state machine, capture test and gains."""
  kind = START_KINDS[name]
  start_fields = {field.name: full[alias] for field in dataclasses.fields(kind.settings)
                  if (alias := fields.info(field).alias) in full}
  make = kind.make or (lambda fields_, params, given_: kind.settings(**fields_))
  start = make(start_fields, full, given.__contains__)
  own = {row.field: full[row.name] for row in table() if row.owner is TaskSettings}
  uncertainty = uncertainty_presets.resolve(
      full['uncertainty'], full['uncertainty_scale'],
      {key: value for key, value in full.items() if _is_uncertainty(key)})
  return TaskSettings(start=start, criteria=guidance.capture, state_machine=guidance.fsm,
                      controller_gains=guidance.gains.get(full['controller']),  # None: defaults.
                      uncertainty=uncertainty, **own)


def full_params(name: str, params: dict) -> dict:
  """Every parameter of task `name`, normalised, with the defaults filled in.

  A view of `build(name, params)`: a preset replaces `spin_deg_s`, which is then absent;
  dotted overrides ('fsm.x', 'pid.x', 'smc.x', 'capture.x', 'net.x', ...) are checked and
  kept as given. The result is accepted by `load`.

  Raises:
    ValueError: As `build`.
  """
  return build(name, params).params


def canonical_params(name: str, params: dict) -> dict:
  """The parameters that differ from their defaults, normalised (5 -> 5.0 for floats).

  Two parameter sets describe the same episode exactly when their canonical forms are
  equal: a default given explicitly and one left out give the same result. A view of
  `build(name, params)`; dotted guidance overrides are always kept.
  """
  return build(name, params).canonical


def settings_for(name: str, params: dict):
  """The (SceneSettings, TaskSettings) a task name and parameters describe (`build`).

  Raises:
    ValueError: For an unknown name, or an unknown or invalid parameter (named).
  """
  built = build(name, params)
  return built.scene, built.task


def resolved_settings(name: str, params: dict) -> dict:
  """The complete settings task `name` runs with under `params`, as JSON-ready data.

  `{'scene': SceneSettings as a dict, 'task': TaskSettings as a dict}`: every field of the
  scene, the start, the state machine, both trackers' gains and the capture criteria,
  resolved (a preset's values, not its name). Results records store it, so a record says
  what ran even after a default or a preset changes.

  Raises:
    ValueError: As `settings_for`.
  """
  scene_settings, task_settings = settings_for(name, params)
  scene = jsonable(dataclasses.asdict(scene_settings))
  mesh = scene_settings.debris.mesh_path  # What the file held, not only its name.
  scene['debris']['mesh_sha256'] = None if mesh is None else debris_lib.mesh_digest(mesh)
  return {'scene': scene, 'task': jsonable(dataclasses.asdict(task_settings))}


def neutral_settings(name: str) -> dict:
  """The settings tree of the dataclasses' own defaults for task `name` (its start kind's
  default start; no guidance preset applied), as `resolved_settings` writes it: a field
  added to the settings takes its value here, the behaviour from before it existed, which
  is what a record made before then ran with."""
  start = settings_for(name, {})[1].start
  scene = jsonable(dataclasses.asdict(SceneSettings()))
  scene['debris']['mesh_sha256'] = None
  return {'scene': scene, 'task': jsonable(dataclasses.asdict(TaskSettings(start=start)))}


def _with_scene_overrides(scene_settings: SceneSettings, overrides: dict) -> SceneSettings:
  """`scene_settings` with dotted overrides ('net.material': 'edges', ...) applied.

  Groups are replaced one at a time (so each group's validation names its field), then the
  scene (which checks the groups together).
  """
  by_group = {}
  for key, value in overrides.items():
    group, _, field = key.partition('.')
    by_group.setdefault(group, {})[field] = value
  groups = {}
  for group, values in by_group.items():
    try:
      groups[group] = dataclasses.replace(getattr(scene_settings, group), **values)
    except TypeError as error:
      raise ValueError(f'{group}: {error}') from None
  return dataclasses.replace(scene_settings, **groups)


def episode_time_limit(task_settings) -> float:
  """The time at which an episode ends, s: the limit less half a control step.

  Half a control step of slack: the summed time step falls just short of the limit
  (300 x 0.02 s = 5.99999... s), which would otherwise cost one extra step.
  """
  return task_settings.time_limit_s - 0.5 * task_settings.control_timestep_s




def markdown(controllers: tuple | None = None, flag_of=None) -> str:
  """`docs/parameters.md`'s table: every parameter of the registered tasks, then the dotted
  guidance fields (`parameter_table.markdown`) of `controllers` (None: every registered one;
  `docs/parameters.md` has the package's own, `agents.tracking.BUILT_IN`), with the command
  line's flags when `flag_of(row)` gives them."""
  return parameter_table.markdown(table(), parameter_table.guidance_parameters(controllers) +
                                  parameter_table.uncertainty_parameters(),
                                  flag_of)
