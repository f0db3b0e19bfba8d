"""`EpisodeSpec`: one episode to run, as the protocols, the store and the runners name it.

A module of its own so that what describes episodes (protocols, the results store) does not
import what runs them.
"""

from __future__ import annotations

import dataclasses
import json

from debris_suite.jsondata import jsonable
from debris_suite.suite import parameters
from debris_suite.world.settings import Uncertainty


@dataclasses.dataclass(frozen=True)
class EpisodeSpec:
  """One episode: a registered task, its parameters and a seed.

  Attributes:
    task: A registered task name.
    params: Parameters for `debris_suite.load`, as sorted (name, value) pairs.
    seed: The episode's seed (a fresh `np.random.RandomState(seed)`, as a fresh
      environment `load(task, seed=seed)` would use for its first episode).
    protocol: Name of the protocol the episode belongs to ('' when none).
    agent: Name of a user's agent that runs the episode instead of the task's built-in
      controller (`runners.user_agent`, 'module:factory'); '' for the built-in one. Only a
      set agent appears in the id, so episodes without one keep their ids.
  """

  task: str
  params: tuple
  seed: int = 0
  protocol: str = ''
  agent: str = ''

  @classmethod
  def make(cls, task: str, seed: int = 0, protocol: str = '', **params) -> 'EpisodeSpec':
    return cls(task, tuple(sorted(params.items())), seed, protocol)

  @property
  def id(self) -> str:
    """A stable id: protocol/task/name=value,.../seed=N (.../agent=NAME/seed=N with an agent)."""
    values = ','.join(f'{k}={v}' for k, v in self.params)
    agent = f'/agent={self.agent}' if self.agent else ''
    return f'{self.protocol}/{self.task}/{values}{agent}/seed={self.seed}'

  def settings(self):
    return parameters.settings_for(self.task, dict(self.params))


_PERFECT_WORLD = jsonable(dataclasses.asdict(Uncertainty()))


def replaced_settings(settings: dict) -> dict:
  """A record's `settings` less what a user's agent replaces: the controller and every
  tracker's gains (`task.controller`, `task.*_gains`), and with `run_state_machine` False
  the state machine (`task.state_machine`), which then does not run; a perfect world's
  `task.uncertainty` is left out too, as records made before it existed have none. Two episodes of one agent
  with the same task, seed and these settings are one and the same episode."""
  task = {key: value for key, value in settings['task'].items()
          if key != 'controller' and not key.endswith('_gains')}
  if task.get('uncertainty') == _PERFECT_WORLD:  # As records made before it existed.
    task.pop('uncertainty')
  if task.get('run_state_machine') is False:
    task.pop('state_machine', None)
  return dict(settings, task=task)


def episode_key(task: str, seed: int, agent: str, settings: dict) -> str:
  """What identifies an agent's episode: equal keys, identical episodes."""
  return json.dumps([task, seed, agent, replaced_settings(settings)], sort_keys=True)
