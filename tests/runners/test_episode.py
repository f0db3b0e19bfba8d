"""The one episode loop: observers watch it without changing it, and may stop it."""

import debris_suite
from debris_suite.runners.episode import Observer, run_episode


class _Counter(Observer):
  def __init__(self, stop_at=None):
    self.calls, self.stop_at = [], stop_at

  def begin(self, env, timestep):
    self.calls.append(('begin', timestep.first()))

  def step(self, env, timestep, steps):
    self.calls.append(('step', steps))
    return steps == self.stop_at

  def end(self, env, timestep, steps):
    self.calls.append(('end', steps))


def _env():
  return debris_suite.load('static_capture', controller='pid', start=3, time_limit_s=0.4,
                           nodes=3, seed=0)


def test_observers_see_every_step_and_change_nothing():
  env = _env()
  plain = run_episode(env, debris_suite.make_agent(env), record_phases=True)
  counter = _Counter()
  env = _env()
  watched = run_episode(env, debris_suite.make_agent(env), record_phases=True,
                        observers=(counter,))
  assert watched.metrics == plain.metrics and watched.phases == plain.phases
  assert counter.calls == ([('begin', True)] + [('step', k) for k in range(1, plain.steps + 1)]
                           + [('end', plain.steps)])


def test_an_observer_can_stop_the_episode():
  env = _env()
  result = run_episode(env, debris_suite.make_agent(env), observers=(_Counter(stop_at=5),))
  assert result.steps == 5
