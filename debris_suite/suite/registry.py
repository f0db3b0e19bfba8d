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
  guidance      'legacy' | 'paper' | 'improved' (`agents.guidance`), and dotted overrides
                'fsm.<field>', 'pid.<field>', 'smc.<field>'; 'capture.<field>' for the
                capture criteria (`suite.capture.CaptureCriteria`)
  static_capture only:    start (index 0..199) or start_direction (3 numbers);
                          start_set ('lattice' | 'random': which 200 directions `start` picks)
  tumbling_capture only:  spin_deg_s, alpha_deg, beta_deg, preset ('envisat_2013')
"""

from __future__ import annotations

import collections
import dataclasses

from dm_control import composer
from dm_control.rl import control

from debris_suite.agents import guidance as guidance_presets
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
  if name not in _FACTORIES:
    raise ValueError(f'unknown task {name!r}; available: {", ".join(ALL)}')
  allowed = _COMMON | set(_PHYSICS_PARAMS) | set(_NET_PARAMS) | _START_PARAMS[name]
  dotted = {key: value for key, value in params.items() if isinstance(key, str) and '.' in key}
  unknown = sorted(set(params) - allowed - set(dotted))
  if unknown:
    raise ValueError(f'unknown parameter(s) {", ".join(map(repr, unknown))} for {name!r}; '
                     f'allowed: {", ".join(sorted(allowed))}')
  p = {key: value for key, value in params.items() if key not in dotted}
  criteria_fields = {key.split('.', 1)[1]: dotted.pop(key) for key in list(dotted)
                     if key.startswith('capture.')}
  guidance = guidance_presets.resolve(p.pop('guidance', guidance_presets.DEFAULT), dotted)
  try:
    criteria = dataclasses.replace(capture.CaptureCriteria(), **criteria_fields)
  except TypeError:
    names = sorted(f.name for f in dataclasses.fields(capture.CaptureCriteria))
    raise ValueError(f'unknown capture. parameter among {sorted(criteria_fields)}; '
                     f'capture. fields: {", ".join(names)}') from None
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
