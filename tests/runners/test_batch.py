"""The batch runner gives the composer environment's metrics, bit for bit, and isolates
a diverging simulation."""

import threading

import numpy as np
import pytest

import debris_suite
from debris_suite.runners import batch
from debris_suite.runners.episode import run_episode
from debris_suite.suite import composer_task


def _composer(spec):
  env = debris_suite.load(spec.task, seed=spec.seed, **dict(spec.params))
  return run_episode(env, debris_suite.make_agent(env))


SPECS = [
    batch.EpisodeSpec.make('static_capture', seed=seed, net=net, controller=controller,
                           time_limit_s=limit, **start)
    for net in ('edges', 'shell', 'elasticity')
    for seed, controller, limit, start in (
        (0, 'pid', 50.0, dict(start=0)),  # Captures at about 28-45 s.
        (1, 'smc', 12.0, dict(start=17)),
        (5, 'pid', 12.0, dict()))]  # Start drawn from the seed.
SPECS.append(batch.EpisodeSpec.make('tumbling_capture', seed=0, net='shell', controller='pid',
                                    spin_deg_s=2.0, alpha_deg=45.0, time_limit_s=12.0))
# The paper and improved readings (envelop-and-hold, off-target test, anchored orienting) and a
# replicate shift go through the same path on both runners.
SPECS += [batch.EpisodeSpec.make('static_capture', seed=0, net='shell', controller=controller,
                                 time_limit_s=limit, start=0, guidance=mode, replicate=1)
          for controller, limit, mode in (('pid', 50.0, 'paper'), ('smc', 12.0, 'improved'))]


@pytest.mark.slow
def test_batch_metrics_equal_the_composer_environment_bit_for_bit():
  outcomes = {o.spec.id: o for o in batch.run(SPECS, nsim=2, nthread=2)}
  assert len(outcomes) == len(SPECS)
  captured = 0
  for spec in SPECS:
    reference = _composer(spec)
    outcome = outcomes[spec.id]
    assert outcome.status == 'done'
    assert outcome.metrics == reference.metrics, spec.id
    assert outcome.metrics['peak_edge_strain_pct'] is not None  # The net's measures too.
    scene, task = spec.settings()  # Records count physics steps, the dm_env loop control steps.
    assert outcome.steps == reference.steps * composer_task.physics_steps_per_control_step(
        task.control_timestep_s, scene.physics.timestep_s)
    captured += reference.metrics['captured']
  assert captured >= 2  # The comparison covers episodes that end on capture.


def test_a_diverging_simulation_is_reported_and_the_others_go_on(monkeypatch):
  specs = [batch.EpisodeSpec.make('static_capture', seed=s, net='edges', controller='pid',
                                  time_limit_s=3.0, start=s) for s in range(3)]
  clean = {o.spec.id: o for o in batch.run(specs, nsim=3, nthread=1)}
  original = batch._Group.start

  def poisoned_start(self, row, spec, task_settings):
    original(self, row, spec, task_settings)
    if spec.seed == 1:
      self.qvel[row, 5] = np.nan  # A node's velocity becomes NaN.

  monkeypatch.setattr(batch._Group, 'start', poisoned_start)
  outcomes = {o.spec.id: o for o in batch.run(specs, nsim=3, nthread=1)}
  bad = outcomes[specs[1].id]
  assert bad.status == 'diverged' and bad.steps == 0
  assert 'at t = ' in bad.reason
  for spec in (specs[0], specs[2]):
    assert outcomes[spec.id].status == 'done'
    assert outcomes[spec.id].metrics == clean[spec.id].metrics


@pytest.mark.slow
def test_batch_refills_rows_and_keeps_order_independent_results():
  specs = [batch.EpisodeSpec.make('static_capture', seed=0, net='elasticity', controller='pid',
                                  time_limit_s=limit, start=k)
           for k, limit in ((0, 2.0), (40, 6.0), (80, 2.0), (120, 4.0), (160, 2.0))]
  wide = {o.spec.id: o.metrics for o in batch.run(specs, nsim=5, nthread=1)}
  narrow = {o.spec.id: o.metrics for o in batch.run(specs, nsim=2, nthread=1)}
  assert wide == narrow  # Rows reused for later episodes give the same results.
  # Two streams (two batches stepped by two Python threads, sharing one queue and moving on
  # to the next group): the same values, in whatever order they finish.
  other_group = [batch.EpisodeSpec.make('static_capture', seed=0, net='edges', controller='pid',
                                        time_limit_s=2.0, start=k) for k in (5, 6)]
  streamed = {o.spec.id: o.metrics
              for o in batch.run(specs + other_group, nsim=4, nthread=2, streams=2)}
  single = {o.spec.id: o.metrics for o in batch.run(other_group, nsim=2, nthread=1)}
  assert streamed == dict(wide, **single)


def test_a_physics_step_longer_than_the_control_step_is_refused():
  spec = batch.EpisodeSpec.make('static_capture', physics_timestep_s=0.04)
  with pytest.raises(ValueError, match='control_timestep_s'):
    list(batch.run([spec], nsim=1, nthread=1))


def test_stopping_early_ends_the_streams():
  specs = [batch.EpisodeSpec.make('static_capture', seed=0, net='edges', controller='pid',
                                  time_limit_s=1.0, start=k) for k in range(6)]
  before = threading.active_count()
  outcomes = batch.run(specs, nsim=2, nthread=2, streams=2)
  first = next(outcomes)
  outcomes.close()  # As a KeyboardInterrupt in the consumer would.
  assert first.status == 'done'
  assert threading.active_count() == before


def test_mujocos_silent_reset_is_caught_by_its_clock(monkeypatch):
  """After a bad acceleration MuJoCo resets a simulation and only counts a warning; the
  runner sees the clock go back and reports the episode as diverged."""
  specs = [batch.EpisodeSpec.make('static_capture', seed=s, net='edges', controller='pid',
                                  time_limit_s=2.0, start=s) for s in range(2)]
  real_step = batch.mujoco.batch.Batch.step
  calls = {'n': 0}

  def step_with_reset(self, ids=None, nstep=1, stage=0):
    real_step(self, ids=ids, nstep=nstep, stage=stage)
    calls['n'] += 1
    if calls['n'] == 20:
      self.bind('time')[1] = 0.02  # As MuJoCo leaves it after mj_resetData and one step.

  monkeypatch.setattr(batch.mujoco.batch.Batch, 'step', step_with_reset)
  outcomes = {o.spec.id: o for o in batch.run(specs, nsim=2, nthread=1)}
  assert outcomes[specs[1].id].status == 'diverged'
  assert 'clock went back' in outcomes[specs[1].id].reason
  assert outcomes[specs[0].id].status == 'done'
