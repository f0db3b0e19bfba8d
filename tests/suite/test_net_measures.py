"""The net's measures in every episode's metrics: the peak edge strain is MuJoCo's own
`flexedge_length` over its rest length, the peak penetration MuJoCo's deepest contact with the
target, neither acts on the episode, and records made before them still read, import and
rerun."""

import mujoco
import numpy as np
import pytest

import debris_suite
from debris_suite.evaluation import record_schema, reproduce
from debris_suite.runners.episode import run_episode
from debris_suite.suite.metrics import EpisodeMetrics, REQUIRED

NEW = ('peak_edge_strain_pct', 'peak_edge_strain_s', 'peak_penetration_mm')


@pytest.fixture(scope='module')
def traced():
  """An `edges` PID episode through its first contacts (at 15.5 s), MuJoCo's own edge
  lengths and target contacts read after every step (on a copy of the state); at the paper's
  20 ms physics step, one per control step, so that every physics step is read here."""
  env = debris_suite.load('static_capture', net='edges', controller='pid', start=17,
                          time_limit_s=24.0, physics_timestep_s=0.02)
  agent = debris_suite.make_agent(env)
  physics = env.physics
  model = physics.model.ptr
  target = physics.bind(env.task.scene.envisat.body).element_id
  strains, depths, times = [], [], []
  step = env.reset()
  while not step.last():
    step = env.step(agent.step(step) if hasattr(agent, 'step') else agent(step))
    copy = mujoco.MjData(model)
    copy.qpos[:] = physics.data.qpos
    mujoco.mj_fwdPosition(model, copy)
    strains.append(float(np.max(copy.flexedge_length / model.flexedge_length0)) - 1.0)
    contacts = physics.data.contact[:physics.data.ncon]
    on_target = [c.dist for c in contacts
                 if target in (model.geom_bodyid[c.geom1] if c.geom1 >= 0 else -1,
                               model.geom_bodyid[c.geom2] if c.geom2 >= 0 else -1)]
    depths.append(max([0.0] + [-d for d in on_target]))
    times.append(float(physics.data.time))
  return env, env.task.metrics(), np.array(strains), np.array(depths), np.array(times)


def test_the_peak_edge_strain_is_mujocos_own_edge_length(traced):
  env, metrics, strains, _, times = traced
  assert env.task.settings.control_timestep_s == env.physics.model.opt.timestep  # Every step.
  assert metrics['peak_edge_strain_pct'] == pytest.approx(100 * strains.max(), rel=1e-12)
  assert metrics['peak_edge_strain_s'] == pytest.approx(times[strains.argmax()])
  assert metrics['peak_edge_strain_pct'] > 0.1  # Stiff edges at 20 ms still stretch.


def test_the_edges_default_takes_two_physics_steps_per_control_step_and_reads_both():
  """The `edges` net's own defaults (a 10 ms step, the stiff edge constraint): the peak is
  read after every physics step, so it is at least what a reader of control steps sees."""
  env = debris_suite.load('static_capture', net='edges', controller='pid', start=17,
                          time_limit_s=20.0)
  assert env.physics.model.opt.timestep == 0.01
  assert list(env.physics.model.eq_solref[0]) == [0.001, 1.0]
  agent, step, seen = debris_suite.make_agent(env), env.reset(), []
  while not step.last():
    step = env.step(agent(step))
    data = env.physics.data
    seen.append(float(np.max(data.flexedge_length / env.physics.model.flexedge_length0)) - 1)
  peak = env.task.metrics()['peak_edge_strain_pct']
  assert 100 * max(seen) <= peak < 2.0


def test_the_peak_penetration_is_the_deepest_contact_and_no_node_passes_through(traced):
  env, metrics, _, depths, _ = traced
  assert metrics['first_contact_s'] is not None
  assert metrics['peak_penetration_mm'] == pytest.approx(1000 * depths.max(), rel=1e-9)
  assert metrics['peak_penetration_mm'] > 0
  # No node sphere sinks past its centre into Envisat.
  assert metrics['peak_penetration_mm'] < 1000 * env.task.scene.net.settings.node_radius_m


def test_the_measures_do_not_act_on_the_episode(monkeypatch):
  """Unmeasured (the logic told there is nothing to measure), the episode is the same."""
  def run():
    env = debris_suite.load('static_capture', net='shell', start=3, time_limit_s=6.0)
    return run_episode(env, debris_suite.make_agent(env)).metrics
  measured = run()
  from debris_suite.suite import episode_rules
  monkeypatch.setattr(episode_rules.CaptureLogic, '_measure_net', lambda *args: None)
  unmeasured = run()
  assert unmeasured['peak_edge_strain_pct'] is None
  assert {k: v for k, v in measured.items() if k not in NEW} == \
      {k: v for k, v in unmeasured.items() if k not in NEW}


def _old_record(metrics: dict) -> dict:
  return dict(id='k', status='done', task='static_capture', params={}, settings={},
              versions={}, steps=10, metrics={k: v for k, v in metrics.items() if k not in NEW})


def test_records_made_before_the_measures_read_import_and_rerun_identical(traced):
  metrics = traced[1]
  assert set(NEW).isdisjoint(REQUIRED)
  old = _old_record(metrics)
  assert record_schema.problem(old) is None
  assert EpisodeMetrics.from_record(old['metrics']).peak_edge_strain_pct is None
  assert reproduce.Rerun(old, 'done', 10, dict(metrics)).identical
  changed = dict(metrics, retries=metrics['retries'] + 1)
  assert 'metrics differ in retries' in reproduce.Rerun(old, 'done', 10, changed).difference()
  # A record that has them is held to them.
  new = dict(old, metrics=dict(metrics))
  assert not reproduce.Rerun(new, 'done', 10, dict(metrics, peak_penetration_mm=0.0)).identical
  assert 'metrics.peak_edge_strain_pct' in record_schema.problem(
      dict(new, metrics=dict(metrics, peak_edge_strain_pct='big')))
