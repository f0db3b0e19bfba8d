"""The one dm_env episode loop, with observers: recording, rendering and viewing watch it.

`run_episode(env, agent, observers=...)` resets the environment, steps it with the agent to
the end, and calls each `Observer` after the reset and after every step; rendering
(`render.video`), the trajectory recorder (`evaluation.report`) and the interactive viewer
(`render.viewer`) are observers of this loop rather than loops of their own. Observers only
read the simulation, so an observed episode is the same as an unobserved one.
"""

from __future__ import annotations

import dataclasses
import time


@dataclasses.dataclass
class EpisodeResult:
  """What one episode gave.

  Attributes:
    metrics: The task's metrics (see the README's "Capture tasks").
    steps: Control steps taken.
    wall_s: Wall-clock time of the loop, s.
    phases: The state machine's phase after each step (with `record_phases`), else empty.
    total_reward: Sum of rewards.
  """

  metrics: dict
  steps: int
  wall_s: float
  phases: list
  total_reward: float


class Observer:
  """Watches one episode of `run_episode`; override what you need.

  `begin` is called after the reset, `step` after every `env.step` (with the control steps
  taken so far), `end` after the last step. A `step` that returns True ends the episode
  there (the viewer does, when its window closes).
  """

  def begin(self, env, timestep) -> None:
    """After `env.reset()`."""

  def step(self, env, timestep, steps: int) -> bool | None:
    """After each `env.step`; True stops the episode."""

  def end(self, env, timestep, steps: int) -> None:
    """After the last step."""


class _PhaseRecorder(Observer):
  """The state machine's phase after each step."""

  def __init__(self):
    self.phases = []

  def step(self, env, timestep, steps):
    self.phases.append(int(timestep.observation['phase'][0]))


def run_episode(env, agent, record_phases: bool = False, observers=()) -> EpisodeResult:
  """Resets `env` and steps it with `agent` (a TimeStep -> action callable) to the end.

  Args:
    env: A dm_env environment (a capture task's, for `metrics`).
    agent: A TimeStep -> action callable.
    record_phases: Keep the phase after each step in `EpisodeResult.phases`.
    observers: `Observer`s called after the reset and every step, in order.
  """
  recorder = _PhaseRecorder() if record_phases else None
  observers = tuple(observers) + ((recorder,) if recorder else ())
  timestep = env.reset()
  for observer in observers:
    observer.begin(env, timestep)
  steps, total = 0, 0.0
  start = time.perf_counter()
  while not timestep.last():
    timestep = env.step(agent(timestep))
    steps += 1
    total += float(timestep.reward or 0.0)
    stop = [observer.step(env, timestep, steps) for observer in observers]
    if any(stop):
      break
  for observer in observers:
    observer.end(env, timestep, steps)
  return EpisodeResult(env.task.metrics(), steps, time.perf_counter() - start,
                       recorder.phases if recorder else [], total)
