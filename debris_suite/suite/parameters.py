"""Task parameters: names, defaults, normalisation, canonical ids and the settings they give.

Every default and every type is read from the settings dataclasses (`SceneSettings` and
its groups, `TaskSettings`, the starts, the guidance presets), which hold each one once.
`build` parses parameters once into a `TaskParameters`; `full_params` (the defaults filled
in), `canonical_params` (left out: episode ids name only what differs) and `settings_for`
((SceneSettings, TaskSettings)) are its views. Tasks add their own
parameters with a `StartKind` when they are registered (`suite.registry.register`).

Parameters (all optional):

  net           'edges' | 'shell' | 'elasticity' (net material)
  nodes         nodes per side of the net (>= 2)
  controller    a name in `agents.tracking.CONTROLLERS`: 'pid' | 'smc' | 'smc_printed'
                (the agent `make_agent` builds)
  orbit         'none' | 'cw' | 'ya' | 'nonlinear'
  time_limit_s, control_timestep_s, physics_timestep_s
  integrator, solver, solver_iterations, solver_tolerance, cone, disable_flags,
  enable_flags (MuJoCo's options; flags are sequences of `<flag>` names)
  node_radius_m, contact_margin_m, self_collision, young_pa, damping (the net)
  start_distance_m, start_distance_mode ('surface' | 'centre')
  replicate, replicate_shift_m (a replicate k > 0 moves the start by replicate_shift_m,
                default 1e-6 m, along a direction drawn from k: the chaos band)
  net.<field>, satellite.<field>, envisat.<field>, orbit.<field>, physics.<field>: any field
                of the scene's settings (`SceneSettings`), resolved by dataclasses.replace;
                a field with a short name above ('net.material' = net,
                'physics.iterations' = solver_iterations, `SCENE_ALIASES`) is that name
  guidance      'paper' (the default) | 'improved' (`suite.guidance`), and dotted overrides
                'fsm.<field>', '<controller>.<field>' for any registered controller's gains
                ('pid.kd', 'smc.boundary', 'smc_printed.slope', ...); 'capture.<field>'
                for the capture criteria (`suite.capture_criteria.CaptureCriteria`)
  static_capture only:    start (index 0..199) or start_direction (3 numbers);
                          start_set ('lattice' | 'random': which 200 directions `start` picks)
  tumbling_capture only:  spin_deg_s, alpha_deg, beta_deg, preset ('envisat_2013'),
                          spin_axis ('major' | 'long': which of Envisat's axes spins)
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from typing import Callable

from debris_suite.jsondata import jsonable
from debris_suite.entities import debris as debris_lib
from debris_suite.entities.net import NetSettings
from debris_suite.suite import composer_task, starts
from debris_suite.suite import scene as scene_lib
from debris_suite.suite import guidance as guidance_presets
from debris_suite.suite.composer_task import TaskSettings
from debris_suite.suite.scene import SceneSettings

_COMMON = {'net', 'nodes', 'controller', 'orbit', 'time_limit_s', 'control_timestep_s',
           'physics_timestep_s', 'start_distance_m', 'start_distance_mode', 'guidance',
           'replicate', 'replicate_shift_m', 'run_state_machine', 'reward'}
_SCENE = SceneSettings()
# The scene's settings groups: any of their fields is a dotted parameter ('net.side_length_m',
# 'physics.iterations', 'satellite.propellant_kg', ...), resolved by dataclasses.replace.
SCENE_GROUPS = tuple(f.name for f in dataclasses.fields(SceneSettings)
                     if dataclasses.is_dataclass(getattr(_SCENE, f.name)))
# The short names users, protocols and stored ids already have, each for exactly one field
# (a dotted parameter with one of these targets is read as its short name, so both spell
# one episode with one id). `nodes` alone sets two fields, net.rows and net.columns, alike.
SCENE_ALIASES = {
    'net': 'net.material', 'orbit': 'orbit.model', 'physics_timestep_s': 'physics.timestep_s',
    'integrator': 'physics.integrator', 'solver': 'physics.solver',
    'solver_iterations': 'physics.iterations', 'solver_tolerance': 'physics.tolerance',
    'cone': 'physics.cone', 'disable_flags': 'physics.disable_flags',
    'enable_flags': 'physics.enable_flags', 'node_radius_m': 'net.node_radius_m',
    'contact_margin_m': 'net.contact_margin_m', 'self_collision': 'net.self_collision',
    'young_pa': 'net.young_pa', 'damping': 'net.damping',
}
_ALIAS_OF = {target: alias for alias, target in SCENE_ALIASES.items()}


def _scene_default(dotted: str):
  group, _, field = dotted.partition('.')
  return getattr(getattr(_SCENE, group), field)


_TASK_DEFAULTS, _STATIC, _TUMBLING = TaskSettings(), starts.StaticStart(), starts.TumblingStart()
# Every parameter's default, read from the settings dataclasses (which hold each default
# once): `settings_for` fills these in and `canonical_params` drops them. A default of None
# means "absent" (drawn from the seed, or no preset).
DEFAULTS = {
    'common': {
        'net': _SCENE.net.material, 'nodes': _SCENE.net.rows,
        'controller': _TASK_DEFAULTS.controller, 'orbit': _SCENE.orbit.model,
        'time_limit_s': _TASK_DEFAULTS.time_limit_s,
        'control_timestep_s': _TASK_DEFAULTS.control_timestep_s,
        'physics_timestep_s': _SCENE.physics.timestep_s,
        'start_distance_m': _STATIC.distance_m, 'start_distance_mode': _STATIC.distance_mode,
        'guidance': guidance_presets.DEFAULT, 'replicate': _STATIC.replicate,
        'replicate_shift_m': _STATIC.replicate_shift_m,
        'run_state_machine': _TASK_DEFAULTS.run_state_machine, 'reward': _TASK_DEFAULTS.reward,
        **{alias: _scene_default(target) for alias, target in SCENE_ALIASES.items()}},
    # Each task's own parameters are added by `register` (its `StartKind.defaults`).
}


def material_defaults(material) -> dict:
  """The parameters net `material` defaults otherwise than DEFAULTS, by the names `load`
  takes (`scene.MATERIAL_DEFAULTS`, short names for fields that have one; empty for most).
  Records made before a material had its own defaults name none of its dotted fields and
  read back as what they ran (`evaluation.record_names`)."""
  if not isinstance(material, str):
    return {}
  return {_ALIAS_OF.get(dotted, dotted): value
          for dotted, value in scene_lib.MATERIAL_DEFAULTS.get(material, {}).items()}


@dataclasses.dataclass(frozen=True)
class StartKind:
  """How a registered task starts its episodes.

  Attributes:
    defaults: The task's own parameters (beyond the common ones) and their defaults; None
      means absent.
    make: `make(take, given, distance)` -> the start settings (`starts.StaticStart`, ...):
      `take(key)` is a parameter's value or default, `given(key)` whether the caller gave it,
      `distance` the keyword arguments every start takes (distance_m, distance_mode,
      replicate, replicate_shift_m).
  """

  defaults: dict
  make: Callable


START_KINDS = {}  # Task name -> its StartKind (`add_task`).


def add_task(name: str, start_kind: StartKind) -> None:
  """Records a task's own parameters and start; `suite.registry.register` calls it."""
  START_KINDS[name] = start_kind
  DEFAULTS[name] = dict(start_kind.defaults)


def _static_start(take, given, distance):
  del given
  return starts.StaticStart(start_index=take('start'), start_direction=take('start_direction'),
                            start_set=take('start_set'), **distance)


def _tumbling_start(take, given, distance):
  preset = take('preset')
  if preset not in (None, 'envisat_2013'):
    raise ValueError(f"preset must be 'envisat_2013' or absent, got {preset!r}")
  if preset and given('spin_deg_s'):
    raise ValueError('preset sets spin_deg_s; give one of them')
  spin = starts.ENVISAT_2013_SPIN_DEG_S if preset else take('spin_deg_s')
  return starts.TumblingStart(spin_deg_s=spin, alpha_deg=take('alpha_deg'),
                              beta_deg=take('beta_deg'), spin_axis=take('spin_axis'),
                              **distance)


STATIC_START = StartKind(
    {'start': _STATIC.start_index, 'start_direction': _STATIC.start_direction,
     'start_set': _STATIC.start_set}, _static_start)
TUMBLING_START = StartKind(
    {'spin_deg_s': _TUMBLING.spin_deg_s, 'alpha_deg': _TUMBLING.alpha_deg,
     'beta_deg': _TUMBLING.beta_deg, 'spin_axis': _TUMBLING.spin_axis, 'preset': None},
    _tumbling_start)
# The settings field each parameter sets, (settings class, field): its type is read from the
# class's annotation (5 and 5.0 are one value of a float field). Scene short names are their
# dotted fields' (`SCENE_ALIASES`); `guidance` and `preset` name a preset and set no field.
_PARAMETER_FIELDS = {
    'nodes': (NetSettings, 'rows'), 'controller': (TaskSettings, 'controller'),
    'time_limit_s': (TaskSettings, 'time_limit_s'),
    'control_timestep_s': (TaskSettings, 'control_timestep_s'),
    'run_state_machine': (TaskSettings, 'run_state_machine'),
    'reward': (TaskSettings, 'reward'),
    'start_distance_m': (starts.StaticStart, 'distance_m'),
    'start_distance_mode': (starts.StaticStart, 'distance_mode'),
    'replicate': (starts.StaticStart, 'replicate'),
    'replicate_shift_m': (starts.StaticStart, 'replicate_shift_m'),
    'start': (starts.StaticStart, 'start_index'),
    'start_direction': (starts.StaticStart, 'start_direction'),
    'start_set': (starts.StaticStart, 'start_set'),
    'spin_deg_s': (starts.TumblingStart, 'spin_deg_s'),
    'alpha_deg': (starts.TumblingStart, 'alpha_deg'),
    'beta_deg': (starts.TumblingStart, 'beta_deg'),
    'spin_axis': (starts.TumblingStart, 'spin_axis'),
}
_PRESET_NAMES = {'guidance': str, 'preset': str | None}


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


@functools.lru_cache(maxsize=None)
def _field_type(settings_class, field: str) -> tuple:
  """The types a settings field's annotation allows (`float | None` -> (float, NoneType))."""
  hint = typing.get_type_hints(settings_class)[field]
  return typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)


def _parameter_type(key: str) -> tuple:
  if key in _PRESET_NAMES:
    hint = _PRESET_NAMES[key]
    return typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
  if key in SCENE_ALIASES:
    return _scene_field_type(SCENE_ALIASES[key])
  return _field_type(*_PARAMETER_FIELDS[key])


def _scene_field_type(dotted: str) -> tuple:
  group, _, field = dotted.partition('.')
  return _field_type(type(getattr(_SCENE, group)), field)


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
  if name not in START_KINDS:
    raise ValueError(f'unknown task {name!r}; available: {", ".join(START_KINDS)}')
  return _COMMON | set(SCENE_ALIASES) | set(DEFAULTS[name])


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


def _normalised_dotted(key: str, value):
  """A dotted guidance override's value: floats for float fields (5 -> 5.0), others as given."""
  field = guidance_presets.dotted_field(key)
  group = key.partition('.')[0]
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
          for key, value in {**DEFAULTS['common'], **DEFAULTS[name]}.items()}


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
  defaults = {**DEFAULTS['common'], **DEFAULTS[name]}
  material = {key: value for key, value in material_defaults(plain.get('net', defaults['net']))
              .items() if key not in plain and key not in scene}
  defaults.update({key: value for key, value in material.items() if '.' not in key})
  scene = {**{key: value for key, value in material.items() if '.' in key}, **scene}
  full = {key: _normalised(key, plain.get(key, defaults[key])) for key in sorted(defaults)}
  if full.get('preset') is not None and 'spin_deg_s' not in plain:
    del full['spin_deg_s']
  guidance = guidance_presets.resolve(full['guidance'], dotted)  # Names each bad field.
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
  distance = dict(distance_m=full['start_distance_m'],
                  distance_mode=full['start_distance_mode'], replicate=full['replicate'],
                  replicate_shift_m=full['replicate_shift_m'])
  start = START_KINDS[name].make(full.get, given.__contains__, distance)
  controller = full['controller']
  return TaskSettings(start=start, controller=controller,
                      control_timestep_s=full['control_timestep_s'],
                      time_limit_s=full['time_limit_s'], criteria=guidance.capture,
                      state_machine=guidance.fsm,
                      controller_gains=guidance.gains.get(controller),  # None: defaults.
                      run_state_machine=full['run_state_machine'],
                      reward=full['reward'])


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
  for group, fields in by_group.items():
    try:
      groups[group] = dataclasses.replace(getattr(scene_settings, group), **fields)
    except TypeError as error:
      raise ValueError(f'{group}: {error}') from None
  return dataclasses.replace(scene_settings, **groups)


def episode_time_limit(task_settings) -> float:
  """The time at which an episode ends, s: the limit less half a control step.

  Half a control step of slack: the summed time step falls just short of the limit
  (300 x 0.02 s = 5.99999... s), which would otherwise cost one extra step.
  """
  return task_settings.time_limit_s - 0.5 * task_settings.control_timestep_s


