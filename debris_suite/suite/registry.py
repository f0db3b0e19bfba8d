"""The suite registry: `load(name, seed=None, **params)`, `ALL`, `TAGS`.

In dm_control's style: each task name is a thin registered factory around one private
builder. Parameters (all optional):

  net           'edges' | 'shell' | 'elasticity' (net material)
  nodes         nodes per side of the net (>= 2)
  controller    'pid' | 'smc' (the agent `make_agent` builds)
  orbit         'none' | 'cw' | 'ya' | 'nonlinear'
  time_limit_s, control_timestep_s, physics_timestep_s
  integrator, solver, solver_iterations, solver_tolerance, cone, disable_flags,
  enable_flags (MuJoCo's options; flags are sequences of `<flag>` names)
  node_radius_m, contact_margin_m, self_collision, young_pa, damping (the net)
  start_distance_m, start_distance_mode ('surface' | 'centre')
  replicate, replicate_shift_m (a replicate k > 0 moves the start by replicate_shift_m,
                default 1e-6 m, along a direction drawn from k: the chaos band)
  guidance      'legacy' | 'paper' | 'improved' (`suite.guidance`), and dotted overrides
                'fsm.<field>', 'pid.<field>', 'smc.<field>'; 'capture.<field>' for the
                capture criteria (`suite.capture.CaptureCriteria`)
  static_capture only:    start (index 0..199) or start_direction (3 numbers);
                          start_set ('lattice' | 'random': which 200 directions `start` picks)
  tumbling_capture only:  spin_deg_s, alpha_deg, beta_deg, preset ('envisat_2013')
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control import composer
from dm_control.rl import control

from debris_suite import limits
from debris_suite.suite import guidance as guidance_presets
from debris_suite.entities.net import NetSettings
from debris_suite.physics import health
from debris_suite.physics.orbit import OrbitSettings
from debris_suite.suite import capture, capture_task, starts
from debris_suite.suite.capture_task import CaptureTask, TaskSettings
from debris_suite.suite.scene import PhysicsSettings, SceneSettings, build_scene

_FACTORIES = {}
_TAGS = collections.defaultdict(list)

_COMMON = {'net', 'nodes', 'controller', 'orbit', 'time_limit_s', 'control_timestep_s',
           'physics_timestep_s', 'start_distance_m', 'start_distance_mode', 'guidance',
           'replicate', 'replicate_shift_m'}
# Optional settings passed through to PhysicsSettings and NetSettings (name -> field).
_PHYSICS_PARAMS = {'integrator': 'integrator', 'solver': 'solver',
                   'solver_iterations': 'iterations', 'solver_tolerance': 'tolerance',
                   'cone': 'cone', 'disable_flags': 'disable_flags',
                   'enable_flags': 'enable_flags'}
_NET_PARAMS = {'node_radius_m': 'node_radius_m', 'contact_margin_m': 'contact_margin_m',
               'self_collision': 'self_collision', 'young_pa': 'young_pa',
               'damping': 'damping'}
_START_PARAMS = {
    'static_capture': {'start', 'start_direction', 'start_set'},
    'tumbling_capture': {'spin_deg_s', 'alpha_deg', 'beta_deg', 'preset'},
}


_NET_DEFAULTS, _PHYSICS_DEFAULTS = NetSettings(), PhysicsSettings()
# Every parameter's default, once: `settings_for` fills these in and `canonical_params`
# drops them. A default of None means "absent" (drawn from the seed, or no preset).
DEFAULTS = {
    'common': {
        'net': _NET_DEFAULTS.material, 'nodes': _NET_DEFAULTS.rows, 'controller': 'smc',
        'orbit': OrbitSettings().model, 'time_limit_s': 600.0, 'control_timestep_s': 0.02,
        'physics_timestep_s': _PHYSICS_DEFAULTS.timestep_s, 'start_distance_m': 5.0,
        'start_distance_mode': 'surface', 'guidance': guidance_presets.DEFAULT,
        'replicate': 0, 'replicate_shift_m': starts.REPLICATE_SHIFT_M,
        **{key: getattr(_PHYSICS_DEFAULTS, field) for key, field in _PHYSICS_PARAMS.items()},
        **{key: getattr(_NET_DEFAULTS, field) for key, field in _NET_PARAMS.items()}},
    'static_capture': {'start': None, 'start_direction': None, 'start_set': 'lattice'},
    'tumbling_capture': {'spin_deg_s': 1.0, 'alpha_deg': 0.0, 'beta_deg': 0.0,
                         'preset': None},
}
# Parameters whose values are numbers in seconds, metres, degrees, ...: 5 and 5.0 are one value.
_FLOATS = {'time_limit_s', 'control_timestep_s', 'physics_timestep_s', 'start_distance_m',
           'solver_tolerance', 'node_radius_m', 'contact_margin_m', 'young_pa', 'damping',
           'spin_deg_s', 'alpha_deg', 'beta_deg', 'replicate_shift_m'}
_INTS = {'nodes', 'solver_iterations', 'start', 'replicate'}
_STRINGS = {'net', 'controller', 'orbit', 'start_distance_mode', 'integrator', 'solver',
            'cone', 'preset', 'guidance', 'start_set'}
_FLAGS = {'disable_flags', 'enable_flags'}


def _is_number(value) -> bool:
  return isinstance(value, (int, float)) and not isinstance(value, bool)


def _normalised(key: str, value):
  """One canonical value of a parameter; raises ValueError naming it for a wrong type."""
  if value is None and key in ('start', 'start_direction', 'preset'):
    return None
  if key in _FLOATS:
    if not _is_number(value) or not math.isfinite(value):
      raise ValueError(f'{key} must be a finite number, got {value!r}')
    return float(value)
  if key in _INTS:
    if not isinstance(value, int) or isinstance(value, bool):
      raise ValueError(f'{key} must be an integer, got {value!r}')
    return int(value)
  if key in _STRINGS:
    if not isinstance(value, str):
      raise ValueError(f'{key} must be a string, got {value!r}')
    return value
  if key in _FLAGS:
    if isinstance(value, str) or not isinstance(value, (tuple, list)) or not all(
        isinstance(flag, str) for flag in value):
      raise ValueError(f'{key} must be a list of flag names, got {value!r}')
    return tuple(sorted(set(value)))
  if key == 'start_direction':
    if (isinstance(value, str) or not isinstance(value, (tuple, list)) or
        not all(_is_number(v) and math.isfinite(v) for v in value)):
      raise ValueError(f'start_direction must be 3 finite numbers, got {value!r}')
    return tuple(float(v) for v in value)
  if key == 'self_collision':
    if isinstance(value, bool):
      return 'auto' if value else 'none'
    if not isinstance(value, str):
      raise ValueError(f'self_collision must be a mode name or a boolean, got {value!r}')
    return value
  return value


def _allowed(name: str) -> set:
  if name not in _FACTORIES:
    raise ValueError(f'unknown task {name!r}; available: {", ".join(ALL)}')
  return _COMMON | set(_PHYSICS_PARAMS) | set(_NET_PARAMS) | _START_PARAMS[name]


def _dotted(params: dict) -> dict:
  """The dotted overrides among `params` ('fsm.x', 'pid.x', 'smc.x', 'capture.x')."""
  return {key: value for key, value in params.items() if isinstance(key, str) and '.' in key}


def _guidance_and_criteria(name, dotted: dict):
  """The guidance preset with its dotted overrides, and its capture criteria."""
  guidance = guidance_presets.resolve(name, dotted)
  return guidance, guidance.capture


def _normalised_dotted(key: str, value):
  """A dotted override's value: floats for float fields (5 -> 5.0), others as given."""
  if _is_number(value) and not isinstance(value, bool) and isinstance(value, int):
    group, _, field = key.partition('.')
    default = (getattr(capture.CaptureCriteria(), field, None) if group == 'capture' else
               getattr(getattr(guidance_presets.Guidance(), group, None), field, None))
    if isinstance(default, float) or (default is None and not field.endswith('_steps')):
      return float(value)
  return value


def full_params(name: str, params: dict) -> dict:
  """Every parameter of task `name`, normalised, with the defaults filled in.

  A preset replaces `spin_deg_s`, which is then absent. Dotted overrides ('fsm.x', 'pid.x',
  'smc.x', 'capture.x') are checked and kept as given. The result is accepted by `load`.

  Raises:
    ValueError: For an unknown name or parameter, or a value of the wrong type (named).
  """
  allowed = _allowed(name)
  dotted = _dotted(params)
  unknown = sorted(set(params) - allowed - set(dotted))
  if unknown:
    raise ValueError(f'unknown parameter(s) {", ".join(map(repr, unknown))} for {name!r}; '
                     f'allowed: {", ".join(sorted(allowed))}')
  defaults = {**DEFAULTS['common'], **DEFAULTS[name]}
  out = {key: _normalised(key, params.get(key, defaults[key])) for key in sorted(defaults)}
  if out.get('preset') is not None and 'spin_deg_s' not in params:
    del out['spin_deg_s']
  if dotted:
    _guidance_and_criteria(out['guidance'], dotted)  # Names each unknown or bad field.
    out.update({key: _normalised_dotted(key, value) for key, value in sorted(dotted.items())})
  return out


def canonical_params(name: str, params: dict) -> dict:
  """The parameters that differ from their defaults, normalised (5 -> 5.0 for floats).

  Two parameter sets describe the same episode exactly when their canonical forms are
  equal: a default given explicitly and one left out give the same result.
  """
  defaults = {key: _normalised(key, value) if value is not None else None
              for key, value in {**DEFAULTS['common'], **DEFAULTS[name]}.items()}
  return {key: value for key, value in full_params(name, params).items()
          if key not in defaults or value != defaults[key]}


def _register(name, *tags):
  def decorator(factory):
    _FACTORIES[name] = factory
    for tag in tags:
      _TAGS[tag].append(name)
    return factory
  return decorator


def settings_for(name: str, params: dict):
  """The (SceneSettings, TaskSettings) a task name and parameters describe.

  Raises:
    ValueError: For an unknown name, or an unknown or invalid parameter (named).
  """
  full_params(name, params)  # Names and types, each error naming its parameter.
  dotted = _dotted(params)
  p = {key: value for key, value in params.items() if key not in dotted}
  for key in ('time_limit_s', 'control_timestep_s'):
    if key in p:
      (limits.require_time_limit if key == 'time_limit_s' else limits.require_timestep)(
          key, p[key])
  guidance, criteria = _guidance_and_criteria(p.pop('guidance', guidance_presets.DEFAULT),
                                              dotted)
  nodes = p.pop('nodes', 10)
  net_fields = {field: p.pop(key) for key, field in _NET_PARAMS.items() if key in p}
  physics_fields = {field: p.pop(key) for key, field in _PHYSICS_PARAMS.items() if key in p}
  scene_settings = SceneSettings(
      net=NetSettings(material=p.pop('net', 'shell'), rows=nodes, columns=nodes,
                      **net_fields),
      orbit=OrbitSettings(model=p.pop('orbit', 'ya')),
      physics=PhysicsSettings(timestep_s=p.pop('physics_timestep_s', 0.02), **physics_fields))
  distance = dict(distance_m=p.pop('start_distance_m', 5.0),
                  distance_mode=p.pop('start_distance_mode', 'surface'),
                  replicate=p.pop('replicate', 0),
                  replicate_shift_m=p.pop('replicate_shift_m', starts.REPLICATE_SHIFT_M))
  if name == 'static_capture':
    start = starts.StaticStart(start_index=p.pop('start', None),
                               start_direction=p.pop('start_direction', None),
                               start_set=p.pop('start_set', 'lattice'), **distance)
  else:
    preset = p.pop('preset', None)
    if preset not in (None, 'envisat_2013'):
      raise ValueError(f"preset must be 'envisat_2013' or absent, got {preset!r}")
    spin = starts.ENVISAT_2013_SPIN_DEG_S if preset else p.pop('spin_deg_s', 1.0)
    if preset and 'spin_deg_s' in p:
      raise ValueError('preset sets spin_deg_s; give one of them')
    start = starts.TumblingStart(spin_deg_s=spin, alpha_deg=p.pop('alpha_deg', 0.0),
                                 beta_deg=p.pop('beta_deg', 0.0), **distance)
  task_settings = TaskSettings(start=start, controller=p.pop('controller', 'smc'),
                               control_timestep_s=p.pop('control_timestep_s', 0.02),
                               time_limit_s=p.pop('time_limit_s', 600.0),
                               criteria=criteria, state_machine=guidance.fsm,
                               pid_gains=guidance.pid,
                               smc_gains=guidance.smc)
  capture_task.physics_steps_per_control_step(task_settings.control_timestep_s,
                                              scene_settings.physics.timestep_s)
  return scene_settings, task_settings


def episode_time_limit(task_settings) -> float:
  """The time at which an episode ends, s: the limit less half a control step.

  Half a control step of slack: the summed time step falls just short of the limit
  (300 x 0.02 s = 5.99999... s), which would otherwise cost one extra step.
  """
  return task_settings.time_limit_s - 0.5 * task_settings.control_timestep_s


class CaptureEnvironment(composer.Environment):
  """A composer environment whose physics errors name the episode, the time and the cause.

  dm_control raises a bare `PhysicsError` ("Physics state is invalid") when MuJoCo warns of
  an instability, after MuJoCo has already reset the state (and its clock); the task's own
  check raises `SimulationDivergedError` without knowing the episode. Both become a
  `SimulationDivergedError` (a `PhysicsError`) naming the episode (task, seed, parameters,
  episode number) and the time at which the failing physics step began.
  """

  def __init__(self, task, label: str, **kwargs):
    super().__init__(task, **kwargs)
    self._label = label
    self._episode = 0

  def reset(self):
    self._episode += 1
    return super().reset()

  def step(self, action):
    try:
      return super().step(action)
    except control.PhysicsError as error:
      cause = (error.cause if isinstance(error, health.SimulationDivergedError)
               else str(error))
      # MuJoCo may have reset the clock: the time is the start of the step that failed.
      raise health.SimulationDivergedError(
          self.task.healthy_time_s, cause,
          episode=f'{self._episode} of {self._label}') from error


def build_environment(name: str, seed=None, params: dict | None = None,
                      recompile_mjcf_every_episode: bool = False) -> composer.Environment:
  """The one builder behind every registered factory.

  Args:
    name: A registered task name.
    seed: Seed of the environment's random state.
    params: Task parameters (see the module docstring).
    recompile_mjcf_every_episode: dm_control recompiles the model at every reset by
      default; no capture task changes its MJCF between episodes, so it is compiled once
      (bench/skips.py measures the saving and checks the episodes are bit-identical).
  """
  if not (seed is None or isinstance(seed, np.random.RandomState) or (
      isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and
      0 <= seed < 2**32)):
    raise ValueError(f'seed must be None or an integer in [0, 2**32), got {seed!r}')
  scene_settings, task_settings = settings_for(name, dict(params or {}))
  task = CaptureTask(build_scene(scene_settings), task_settings)
  label = f'{name}(seed={seed}' + ''.join(f', {k}={v!r}' for k, v in sorted(
      (params or {}).items())) + ')'
  return CaptureEnvironment(task, label, time_limit=episode_time_limit(task_settings),
                              random_state=seed,
                              recompile_mjcf_every_episode=recompile_mjcf_every_episode,
                              strip_singleton_obs_buffer_dim=True, legacy_step=False)


@_register('static_capture', 'static')
def static_capture(seed=None, **params):
  """Envisat at rest, the net starting on a sphere around it (paper's first experiment)."""
  return build_environment('static_capture', seed, params)


@_register('tumbling_capture', 'tumbling')
def tumbling_capture(seed=None, **params):
  """Envisat spinning about its major axis, the net 5 m above (paper's second experiment)."""
  return build_environment('tumbling_capture', seed, params)


ALL = tuple(_FACTORIES)
TAGS = {tag: tuple(names) for tag, names in _TAGS.items()}


def load(name: str, seed=None, **params) -> composer.Environment:
  """Builds a registered task's environment.

  Raises:
    ValueError: For an unknown name (the message lists the available ones) or an unknown or
      invalid parameter (the message names it).
  """
  if name not in _FACTORIES:
    raise ValueError(f'unknown task {name!r}; available: {", ".join(ALL)}')
  return _FACTORIES[name](seed=seed, **params)
