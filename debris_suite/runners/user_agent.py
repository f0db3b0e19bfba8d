"""A user's own agent on any protocol: `--agent module:factory`, two kinds.

* **A dm_env agent** (the default kind): `factory(env)` returns a callable `TimeStep ->
  action` (12 thrust numbers, N, satellite-major x, y, z), as `debris_suite.make_agent`
  does. The episodes run one after the other in the composer environment
  (`runners.episode.run_episode`), one environment for consecutive episodes that differ only
  in their start.
* **A batched policy**: a factory with the attribute `batched = True`. `factory()` returns
  a callable `observations -> thrust`, where `observations` is a dict of arrays with a
  leading batch axis B (`BATCH_OBSERVATIONS`) and `thrust` is (B, 12) or (B, 4, 3) N. It
  may have `reset(rows)` (rows: (B,) bool, the batch rows whose episodes start). Episodes
  run on the batch runner (`runners.batch.run(..., policy=...)`), many at a time.

Either way the thrust is clipped by norm to the satellites' limit, exactly as the built-in
controllers' is, and the task (state machine unless `guidance='off'`, capture test,
metrics) is unchanged. The agent's name ('module:factory') goes into each episode's id and
record (`EpisodeSpec.agent`); episodes without one keep theirs.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Callable, Iterable, Iterator

import numpy as np

from debris_suite.physics import health
from debris_suite.runners.batch import EpisodeOutcome
from debris_suite.runners.episode import run_episode
from debris_suite.runners.spec import EpisodeSpec
from debris_suite.suite import capture_task, registry

# The observations a batched policy gets, each with a leading batch axis B (the composer
# environment's observables of the same names, batched).
BATCH_OBSERVATIONS = {
    'corner_positions': '(B, 4, 3) m, Hill frame',
    'corner_velocities': '(B, 4, 3) m/s',
    'corner_targets': "(B, 4, 3) m, the state machine's targets (the corners themselves "
                      "with guidance='off')",
    'envisat_position': '(B, 3) m',
    'satellite_masses': '(B, 4) kg',
    'propellant': '(B, 4) kg left',
    'net_in_contact': '(B, 1) 1.0 while the net touches the target',
    'phase': '(B, 1) int, 0 orienting, 1 approaching, 2 capturing',
}


@dataclasses.dataclass(frozen=True)
class UserAgent:
  """A resolved user agent.

  Attributes:
    name: 'module:factory', as recorded with each episode.
    factory: The factory (see the module docstring for its two signatures).
    batched: Whether it is a batched policy (runs on the batch runner).
  """

  name: str
  factory: Callable
  batched: bool


def resolve(agent) -> UserAgent:
  """A `UserAgent` from 'module:factory', a factory object, or a `UserAgent`.

  Raises:
    ValueError: Naming `--agent` and what is wrong (no colon, no module, no attribute, not
      callable).
  """
  if isinstance(agent, UserAgent):
    return agent
  if callable(agent):
    name = f'{agent.__module__}:{getattr(agent, "__qualname__", type(agent).__name__)}'
    return UserAgent(name, agent, bool(getattr(agent, 'batched', False)))
  if not isinstance(agent, str) or agent.count(':') != 1 or not all(agent.split(':')):
    raise ValueError(f"--agent must be 'module:factory' (e.g. "
                     f"'debris_suite.agents.examples:make_pd_agent'), got {agent!r}")
  module_name, attribute = agent.split(':')
  try:
    module = importlib.import_module(module_name)
  except ImportError as error:
    raise ValueError(f'--agent {agent}: cannot import {module_name}: {error}') from None
  factory = module
  for part in attribute.split('.'):
    factory = getattr(factory, part, None)
    if factory is None:
      raise ValueError(f'--agent {agent}: {module_name} has no attribute {attribute}')
  if not callable(factory):
    raise ValueError(f'--agent {agent}: {attribute} is not callable')
  return UserAgent(agent, factory, bool(getattr(factory, 'batched', False)))


def dm_env_agent(agent: UserAgent, env) -> Callable:
  """A TimeStep -> action callable for `env`, of either kind.

  A batched policy is given the composer observations with a batch axis of one, so the same
  policy can be watched, rendered or have its trajectory recorded in the composer
  environment.
  """
  if not agent.batched:
    policy = agent.factory(env)
    if not callable(policy):
      raise ValueError(f'--agent {agent.name}: the factory returned {type(policy).__name__}, '
                       'not a TimeStep -> action callable')
    return policy
  policy = agent.factory()
  reset = getattr(policy, 'reset', None)

  def act(timestep):
    if timestep.first() and reset is not None:
      reset(np.ones(1, bool))
    observations = {name: np.asarray(timestep.observation[name])[None]
                    for name in BATCH_OBSERVATIONS}
    return np.asarray(policy(observations), dtype=float).reshape(12)
  return act


def with_agent(specs: Iterable[EpisodeSpec], agent: UserAgent) -> list:
  """The specs, each naming `agent` (its id and record then name it)."""
  return [dataclasses.replace(spec, agent=agent.name) for spec in specs]


def run_composer(specs: Iterable[EpisodeSpec], agent: UserAgent) -> Iterator[EpisodeOutcome]:
  """Runs each episode in a composer environment with `agent.factory(env)`, in order.

  Consecutive episodes that differ only in their start (a protocol's cell) share one
  environment (`CaptureEnvironment.reuse_for`: the same episodes as in environments of
  their own, without building and compiling each); the factory is called for every episode,
  with that shared environment, so a factory that changes the environment (enables an
  observable, edits the model) changes the cell's later episodes too, unless it makes the
  same change every time.

  Yields:
    `EpisodeOutcome`s ('done', or 'diverged' with the reason), steps in physics steps as the
    batch runner counts them.
  """
  env = None
  for spec in specs:
    if env is None or not env.reuse_for(spec.task, spec.seed, dict(spec.params)):
      env = registry.load(spec.task, seed=spec.seed, **dict(spec.params))
    policy = dm_env_agent(agent, env)
    n_sub = capture_task.physics_steps_per_control_step(
        env.control_timestep(), env.task.scene.settings.physics.timestep_s)
    try:
      result = run_episode(env, policy)
    except health.SimulationDivergedError as error:
      steps = int(round(env.physics.data.time / env.task.scene.settings.physics.timestep_s))
      yield EpisodeOutcome(spec, 'diverged', env.task.metrics(), steps, str(error))
      env = None  # The next episode gets an environment of its own.
      continue
    yield EpisodeOutcome(spec, 'done', result.metrics, result.steps * n_sub)
