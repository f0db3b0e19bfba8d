"""The MuJoCo Warp backend on Warp's CPU device, against CPU MuJoCo and the batch runner.

Needs the `gpu` extra (`pip install '.[gpu]'`); without it every test that steps MuJoCo Warp
is skipped. The first run compiles Warp's kernels (about 80 s per net material on the CPU
device), later runs load them from Warp's cache; so every test that steps MuJoCo Warp is
`slow` (`COMPILES`), and the fast tier keeps only the checks that compile nothing.
"""

import numpy as np
import pytest

from debris_suite import cli
from debris_suite.evaluation import protocol as protocols
from debris_suite.evaluation import results
from debris_suite.physics import health
from debris_suite.physics.dynamics import SpacecraftDynamics
from debris_suite.runners import batch
from debris_suite.runners.spec import EpisodeSpec
from debris_suite.suite import starts
from debris_suite.suite.scene import build_scene

MATERIALS = ('edges', 'shell', 'elasticity')
FREE_FLIGHT_STEPS = 50  # 1 s at 20 ms: the net 5 m from Envisat's surface touches nothing.
# Bound on any point mass's position difference to CPU MuJoCo (float64) after
# FREE_FLIGHT_STEPS under thrust (random commands, clipped at 20 N) and orbital forces;
# measured 2.7e-6 to 4.1e-6 m (edges, shell), 6.3e-7 m (elasticity).
FREE_FLIGHT_POSITION_BOUND_M = 1e-5
FLOAT32 = dict(rtol=2e-6, atol=1e-9)
# The orbital force along the Warp and CPU trajectories, as a fraction of its largest
# component: they differ by the float32 state (velocities enter through 2 w v).
ORBITAL_FORCE_BOUND = 2e-4  # Measured 4.5e-5.
# Steps MuJoCo Warp on the CPU device: compiles its kernels (about 80 s per material cold).
COMPILES = pytest.mark.slow


def _warp():
  pytest.importorskip('mujoco_warp')
  from debris_suite.runners import warp  # pylint: disable=import-outside-toplevel
  return warp


def _spec(material, seed=0, **params):
  return EpisodeSpec.make('static_capture', seed=seed, net=material, controller='pid',
                                **dict(dict(start=0, time_limit_s=2.0), **params))


def _cpu_start(spec):
  """A CPU MuJoCo physics in `spec`'s start state, with its `SpacecraftDynamics`."""
  scene_settings, task_settings = spec.settings()
  scene = build_scene(scene_settings)
  physics = scene.compile()
  physics.reset()
  starts.initialize(physics, scene, task_settings.start, np.random.RandomState(spec.seed))
  return physics, SpacecraftDynamics(scene, physics)


def _group(warp, spec, nworld):
  scene_settings, task_settings = spec.settings()
  group = warp.WarpGroup(scene_settings, task_settings, nworld, device='cpu')
  for row in range(nworld):
    group.start(row, spec, task_settings)
  group.upload_state(np.ones(nworld, bool))
  return group


def _commands(nworld, steps):
  """Thrust commands per step, (steps, nworld, 4, 3) N: over the 20 N limit half the time."""
  rng = np.random.RandomState(3)
  return rng.uniform(-30.0, 30.0, size=(steps, nworld, 4, 3))


def _assert_same_outcomes(expected: dict, got: dict) -> None:
  """Two runs' outcomes, by spec id: the same status, steps, captured, retries and phase,
  and the propellant used within 1e-5 (the host's and the device's logic on float32 physics)."""
  assert set(got) == set(expected)
  for spec_id, outcome in expected.items():
    other = got[spec_id]
    assert (other.status, other.steps) == (outcome.status, outcome.steps)
    for name in ('captured', 'retries', 'phase'):
      assert other.metrics[name] == outcome.metrics[name]
    np.testing.assert_allclose(other.metrics['propellant_used_kg'],
                               outcome.metrics['propellant_used_kg'], rtol=1e-5)


def _warp_step(group, command):
  """One physics step of every world under `command`, through the host step path
  (`apply_forces`, the step, `spend_propellant`); (total, orbital) force."""
  spacecraft = group.spacecraft
  group.thrust, orbital, total = spacecraft.apply_forces(
      command, group.propellant, group.qpos, group.qvel, group.body_mass, group.time,
      group.xfrc)
  group.step()
  group.time = group.time + group.dt
  group.propellant = spacecraft.spend_propellant(group.propellant, group.thrust,
                                                 group.body_mass, group.body_inertia)
  return total, orbital


@COMPILES
@pytest.mark.parametrize('material', MATERIALS)
def test_free_flight_agrees_with_cpu_mujoco(material):
  warp = _warp()
  spec = _spec(material)
  commands = _commands(2, FREE_FLIGHT_STEPS)
  group = _group(warp, spec, 2)
  for command in commands:
    _warp_step(group, command)
  assert not (group.overflow & group.overflow_mask).any()
  for world in range(2):
    physics, dynamics = _cpu_start(spec)
    for command in commands:
      dynamics.step(physics, command[world])
    assert physics.data.ncon == 0  # Free flight.
    index = dynamics.index
    error = np.abs(index.positions(group.qpos[world]) -
                   index.positions(physics.data.qpos)).max()
    print(f'{material} world {world}: position error {error:.2e} m after {FREE_FLIGHT_STEPS} steps')
    assert error < FREE_FLIGHT_POSITION_BOUND_M, (material, world, error)
    np.testing.assert_allclose(group.propellant[world], dynamics.propellant_kg, **FLOAT32)


@COMPILES
def test_forces_clipping_propellant_and_masses_equal_the_cpu_code():
  """Orbital force, clipped thrust, propellant and the per-world masses written to the
  device equal the CPU step path's to float32 precision, tanks running dry included. The
  shell net: the edges net's stiff 10 ms constraint (its own defaults) parts the float32 and
  float64 trajectories faster, which this test of the spacecraft's step path is not about."""
  warp = _warp()
  spec = _spec('shell')
  steps = 20
  commands = _commands(2, steps)
  group = _group(warp, spec, 2)
  group.propellant[1] = 3e-4  # 3e-4 kg: 0.74 N s at Isp 250 s, dry within a few steps.
  reference = []
  for world in range(2):
    physics, dynamics = _cpu_start(spec)
    dynamics.physics_step.propellant[:] = group.propellant[world]
    stepper = dynamics.stepper(physics)
    dynamics.spacecraft.write_masses(dynamics.propellant_kg[None], stepper.body_mass,
                                     stepper.body_inertia)
    group.body_mass[world] = physics.model.body_mass
    group.body_inertia[world] = physics.model.body_inertia
    cpu = []
    for command in commands:
      dynamics.before_step(physics, command[world])
      thrust, orbital = dynamics.thrust_n.copy(), dynamics.orbital_force_n.copy()
      xfrc = physics.data.xfrc_applied.copy()
      physics.step()
      dynamics.after_step(physics)
      cpu.append((thrust, orbital, xfrc, dynamics.propellant_kg.copy(),
                  physics.model.body_mass.copy()))
    reference.append(cpu)
  limit = group.spacecraft.satellite.thrust_limit_n
  body_ids = group.spacecraft.index.body_ids
  worst = 0.0
  for step, command in enumerate(commands):
    total, orbital = _warp_step(group, command)
    device_xfrc = group.mjw_data.xfrc_applied.numpy()
    for world in range(2):
      thrust, orbital_cpu, xfrc, propellant, mass = reference[world][step]
      assert np.all(np.linalg.norm(group.thrust[world], axis=-1) <= limit + 1e-9)
      np.testing.assert_allclose(group.thrust[world], thrust, **FLOAT32)
      # The orbital force along the two trajectories: they differ only by the float32 state.
      scale = np.abs(orbital_cpu).max()
      worst = max(worst, np.abs(orbital[world] - orbital_cpu).max() / scale)
      np.testing.assert_allclose(orbital[world], orbital_cpu, rtol=0,
                                 atol=ORBITAL_FORCE_BOUND * scale)
      np.testing.assert_allclose(device_xfrc[world], xfrc, rtol=2 ** -23,
                                 atol=ORBITAL_FORCE_BOUND * scale)
      # What reached the device is the host's float64 force rounded to float32.
      np.testing.assert_allclose(device_xfrc[world][body_ids, :3], total[world],
                                 rtol=2 ** -24, atol=1e-30)
      np.testing.assert_allclose(group.propellant[world], propellant, **FLOAT32)
      np.testing.assert_allclose(group.body_mass[world], mass, **FLOAT32)
  group.upload_masses()  # Each step uploads them first.
  device_mass = group.mjw_model.body_mass.numpy()
  for world in range(2):
    np.testing.assert_allclose(device_mass[world], reference[world][-1][4], rtol=2e-7)
    assert device_mass[world][group.dynamics.satellite_ids].min() < \
        group.m0_mass[group.dynamics.satellite_ids].min()
  print(f'orbital force: worst difference {worst:.2e} of the largest')
  assert np.all(group.propellant[1] == 0.0)  # Ran dry, exactly, on both.
  assert np.all(reference[1][-1][3] == 0.0)
  assert np.all(group.thrust[1] == 0.0)


@COMPILES
def test_per_world_masses_give_what_cpu_mujoco_gives_with_that_mass():
  """Worlds of one model with different satellite masses step like CPU MuJoCo models with
  those masses (`body_mass`/`body_inertia` have a world axis in MuJoCo Warp)."""
  warp = _warp()
  spec = _spec('edges')
  factors = (1.0, 0.5, 2.0)
  group = _group(warp, spec, len(factors))
  satellites = group.dynamics.satellite_ids
  command = np.full((len(factors), 4, 3), 10.0)
  total = None
  for world, factor in enumerate(factors):
    group.body_mass[world, satellites] *= factor
    group.body_inertia[world, satellites] *= factor
  xfrc = np.zeros_like(group.xfrc)
  for _ in range(10):
    total, _ = group.spacecraft.forces(group.qpos, group.qvel, group.body_mass, group.time,
                                       command)
    xfrc[:, group.spacecraft.index.body_ids, :3] = total
    group.xfrc = xfrc
    group.step()
  moved = []
  for world, factor in enumerate(factors):
    physics, dynamics = _cpu_start(spec)
    physics.model.body_mass[satellites] *= factor
    physics.model.body_inertia[satellites] *= factor
    for _ in range(10):
      total, _ = dynamics.spacecraft.forces(physics.data.qpos[None], physics.data.qvel[None],
                                       physics.model.body_mass[None],
                                       np.array([physics.data.time]), command[:1])
      physics.data.xfrc_applied[dynamics.index.body_ids, :3] = total[0]
      physics.step()
    index = dynamics.index
    positions = index.positions(group.qpos[world])
    error = np.abs(positions - index.positions(physics.data.qpos)).max()
    assert error < FREE_FLIGHT_POSITION_BOUND_M, (factor, error)
    moved.append(positions[dynamics.corner_rows])
  # The masses matter: a lighter satellite moves further under the same force.
  start = index.positions(_cpu_start(spec)[0].data.qpos)[dynamics.corner_rows]
  travel = [np.linalg.norm(m - start, axis=-1).mean() for m in moved]
  assert travel[1] > 1.5 * travel[0]
  assert travel[0] > 1.5 * travel[2]


@COMPILES
@pytest.mark.parametrize('logic', ['host', 'device'])
def test_a_diverging_world_is_reported_and_the_others_go_on(monkeypatch, logic):
  warp = _warp()
  specs = [_spec('edges', start=s, seed=s, time_limit_s=1.0) for s in range(3)]
  original = warp.WarpGroup.start

  def poisoned_start(self, row, spec, task_settings, **kwargs):
    original(self, row, spec, task_settings, **kwargs)
    if spec.seed == 1:
      self.qvel[row, 5] = np.nan

  monkeypatch.setattr(warp.WarpGroup, 'start', poisoned_start)
  outcomes = {o.spec.seed: o for o in warp.run(specs, nworld=2, device='cpu', step_logic=logic)}
  assert outcomes[1].status == 'diverged'
  assert outcomes[1].reason.startswith(health.NON_FINITE_STATE)  # The runners' one rule set.
  assert outcomes[0].status == outcomes[2].status == 'done'
  steps = round(1.0 / specs[0].settings()[0].physics.timestep_s)  # Physics steps in 1 s.
  assert outcomes[0].steps == outcomes[2].steps == steps


@COMPILES
def test_a_protocol_runs_end_to_end_through_backend_warp(tmp_path):
  _warp()
  protocol = tmp_path / 'tiny.toml'
  protocol.write_text('\n'.join([
      'name = "tiny"', 'task = "static_capture"', 'description = "warp smoke"', 'seed = 0',
      '[fixed]', 'time_limit_s = 2.0', 'net = "edges"', 'controller = "pid"',
      '[grid]', 'start = [0, 100]', '']))
  out = tmp_path / 'results'
  assert cli.main(['evaluate', str(protocol), '--out', str(out), '--backend', 'warp',
                   '--nsim', '1']) == 0
  records = {r['id']: r for r in results.read(out)}
  assert len(records) == 2 and all(r['status'] == 'done' for r in records.values())
  specs = protocols.load(protocol).episodes()
  cpu = {o.spec.id: o for o in batch.run(specs, nsim=2, nthread=1)}
  for spec_id, outcome in cpu.items():
    record = records[spec_id]
    assert record['steps'] == outcome.steps
    assert record['metrics']['captured'] == outcome.metrics['captured']
    np.testing.assert_allclose(record['metrics']['total_propellant_kg'],
                               outcome.metrics['total_propellant_kg'], rtol=1e-4)
  # A rerun finds everything done.
  assert cli.main(['evaluate', str(protocol), '--out', str(out), '--backend', 'warp',
                   '--nsim', '2']) == 0


def test_backend_warp_without_mujoco_warp_is_one_line_and_no_folder(tmp_path, monkeypatch,
                                                                    capsys):
  import sys  # pylint: disable=import-outside-toplevel
  monkeypatch.setitem(sys.modules, 'mujoco_warp', None)  # `import mujoco_warp` fails.
  out = tmp_path / 'results'
  with pytest.raises(SystemExit) as exit_:
    cli.main(['evaluate', 'tasks/smoke.toml', '--out', str(out), '--backend', 'warp'])
  assert exit_.value.code == 4
  assert "pip install '.[gpu]'" in capsys.readouterr().err
  assert not out.exists()


def test_run_checks_its_arguments_before_compiling_anything():
  warp = _warp()
  with pytest.raises(ValueError, match='step_logic'):
    next(warp.run([_spec('edges')], step_logic='gpu'))
  with pytest.raises(ValueError, match='nworld'):
    next(warp.run([_spec('edges')], nworld=0))


@COMPILES
def test_device_kernels_equal_the_host_step_logic():
  """`DeviceSpacecraft` (Warp kernels) gives what the host step path gives
  (`SpacecraftModel.apply_forces`, `spend_propellant`): the clipped thrust and propellant bit
  for bit, the forces and masses to float32 rounding, with a tank running dry and an idle
  world (held: no force, as the runner's host path sends it)."""
  warp = _warp()
  spec = _spec('edges')
  group = _group(warp, spec, 3)
  group.propellant[2] = 3e-4
  device = warp.DeviceSpacecraft(group)
  device.load(group.propellant)
  spacecraft = group.spacecraft
  rows = np.array([True, False, True])
  for command in _commands(3, 6):
    xfrc = np.zeros_like(group.xfrc)
    thrust, _, total = spacecraft.apply_forces(command, group.propellant, group.qpos,
                                               group.qvel, group.body_mass, group.time, xfrc,
                                               rows=rows)
    xfrc[~rows] = 0.0  # What `warp.episodes` sends for a world without a stepping episode.
    device.before_step(command, rows)
    np.testing.assert_array_equal(device.thrust_numpy(), thrust)
    np.testing.assert_allclose(group.mjw_data.xfrc_applied.numpy(), xfrc, rtol=2 ** -23,
                               atol=2 ** -23 * np.abs(total).max())
    group.step_device(upload=False)
    device.after_step()
    group.time = group.time + group.dt
    group.propellant = spacecraft.spend_propellant(group.propellant, thrust, group.body_mass,
                                                   group.body_inertia, rows=rows)
    np.testing.assert_array_equal(device.propellant_numpy(), group.propellant)
    np.testing.assert_allclose(group.mjw_model.body_mass.numpy(), group.body_mass,
                               rtol=2 ** -24)
    np.testing.assert_allclose(group.mjw_model.body_inertia.numpy(), group.body_inertia,
                               rtol=2 ** -24)
  assert np.all(group.propellant[2] == 0.0)


@COMPILES
def test_step_logic_device_gives_the_host_runs_metrics():
  warp = _warp()
  specs = [_spec('edges', start=s, seed=s, time_limit_s=2.0) for s in range(3)]
  host = {o.spec.id: o for o in warp.run(specs, nworld=2, device='cpu', step_logic='host')}
  device = {o.spec.id: o for o in warp.run(specs, nworld=2, device='cpu', step_logic='device')}
  _assert_same_outcomes(host, device)
  steps = round(2.0 / specs[0].settings()[0].physics.timestep_s)  # Physics steps in 2 s.
  assert all((o.status, o.steps) == ('done', steps) for o in host.values())


@COMPILES
def test_an_uncertain_world_runs_its_stages_on_the_host_beside_warp_physics():
  """`auto` picks the host step logic for an uncertain world: the same stages and draws as
  the batch runner's (float32 physics apart); `device` refuses it in one line."""
  warp = _warp()
  specs = [_spec('shell', start=s, seed=s, uncertainty='realistic') for s in range(2)]
  on_warp = {o.spec.id: o for o in warp.run(specs, nworld=2, device='cpu')}
  on_batch = {o.spec.id: o for o in batch.run(specs, nsim=2, nthread=1)}
  perfect = {o.spec.seed: o for o in batch.run(
      [_spec('shell', start=s, seed=s) for s in range(2)], nsim=2, nthread=1)}
  for spec in specs:
    kg, reference = (on_warp[spec.id].metrics['total_propellant_kg'],
                     on_batch[spec.id].metrics['total_propellant_kg'])
    assert kg == pytest.approx(reference, rel=0.05)
    assert abs(kg - reference) < 0.5 * abs(
        reference - perfect[spec.seed].metrics['total_propellant_kg'])
  with pytest.raises(ValueError, match="step_logic='device' runs the perfect world only"):
    next(warp.run(specs, nworld=2, device='cpu', step_logic='device'))


@COMPILES
def test_a_world_that_restarts_beside_a_running_one_gives_the_host_runs_metrics():
  """Staggered episodes on two worlds: with the tracker on the device the state stays there,
  and a world that starts writes only its own rows up (`upload_state`), so the episode
  running beside it goes on from the device's state, not from the host's stale copy."""
  import collections  # pylint: disable=import-outside-toplevel
  from debris_suite.runners import warp_tracking  # pylint: disable=import-outside-toplevel
  warp = _warp()
  specs = [_spec('edges', start=s, seed=s, time_limit_s=limit)
           for s, limit in ((0, 1.0), (1, 0.4), (2, 1.0), (3, 0.4))]
  scene_settings, task_settings = specs[0].settings()
  outcomes = {}
  for logic in ('host', 'device'):
    group = warp.WarpGroup(scene_settings, task_settings, 2, device='cpu')
    members = collections.deque((spec, spec.settings()[1]) for spec in specs)
    outcomes[logic] = {o.spec.id: o for o in warp.episodes(group, members, step_logic=logic)}
    on_device = isinstance(group.control, warp_tracking.DeviceControlStep)
    assert on_device == (logic == 'device') and group.host_reads_state != on_device
  _assert_same_outcomes(outcomes['host'], outcomes['device'])


@COMPILES
def test_one_group_runs_the_host_step_logic_again_after_the_device_one():
  """The benches run both step logics on one group: after a 'device' run (tracker on the
  device, the state left there), `episodes(..., 'host')` puts the host's numpy back and its
  episodes give what a fresh group's host run gives."""
  import collections  # pylint: disable=import-outside-toplevel
  warp = _warp()
  specs = [_spec('edges', start=s, seed=s, time_limit_s=1.0) for s in range(3)]
  scene_settings, task_settings = specs[0].settings()
  group = warp.WarpGroup(scene_settings, task_settings, 2, device='cpu')
  members = lambda: collections.deque((spec, spec.settings()[1]) for spec in specs)  # noqa: E731
  list(warp.episodes(group, members(), step_logic='device'))
  assert not group.host_reads_state
  again = {o.spec.id: o for o in warp.episodes(group, members(), step_logic='host')}
  assert group.host_reads_state and group.device_propulsion is None
  fresh = {o.spec.id: o for o in warp.run(specs, nworld=2, device='cpu', step_logic='host')}
  _assert_same_outcomes(fresh, again)


@COMPILES
@pytest.mark.parametrize('material', MATERIALS)
def test_the_net_meets_envisat_when_cpu_mujoco_says_it_does(material):
  """The net thrown at Envisat (0.5 m off, 0.5 m/s, no thrust): the net's contacts with
  Envisat that reach the capture logic follow CPU MuJoCo's sensors, first contact in the
  same step. MuJoCo Warp 4.0.0's own contact sensors counted a flex contact with Envisat as
  Envisat against a satellite too, so the net's count came out 0; the backend counts from
  `Data.contact` instead."""
  warp = _warp()
  spec = _spec(material, start_distance_m=0.5)
  group = _group(warp, spec, 1)
  physics, dynamics = _cpu_start(spec)
  index = dynamics.index
  towards = -index.positions(physics.data.qpos)[1:].mean(axis=0)
  towards /= np.linalg.norm(towards)
  velocity = physics.data.qvel.copy()
  velocity[index.qvel_addresses[1:]] = 0.5 * towards  # Every net node and satellite.
  physics.data.qvel[:] = velocity
  group.qvel[0] = velocity
  group.upload_state(np.ones(1, bool))
  addresses = group.contact_addresses
  cpu_counts, warp_counts = [], []
  for _ in range(round(1.6 / spec.settings()[0].physics.timestep_s)):  # 0.8 m at 0.5 m/s.
    dynamics.step(physics, np.zeros((4, 3)))
    _warp_step(group, np.zeros((1, 4, 3)))
    found = physics.data.sensordata[addresses]
    cpu_counts.append(found[0] - found[1:].sum())
    warp_counts.append(group.logic.net_contacts(group.sensordata)[0])
  cpu_counts, warp_counts = np.array(cpu_counts), np.array(warp_counts)
  assert cpu_counts.max() > 0
  assert np.argmax(warp_counts > 0) == np.argmax(cpu_counts > 0)
  touching = cpu_counts > 0
  # The float32 and float64 nets part as they touch, and contact flickers at the edge of
  # touching: the edges net's stiff constraint (its own defaults since issue 35) parts them
  # sooner, 0.94 of its steps agreeing (2026-12-22), the other nets 0.95 or more.
  assert np.mean((warp_counts > 0) == touching) >= (0.9 if material == 'edges' else 0.95)


@COMPILES
@pytest.mark.parametrize('logic', ['host', 'device'])
def test_a_batched_policy_commands_the_warp_worlds(logic):
  """`--agent` with a batched policy on the warp backend: the policy sees the one
  observation table (`control_step.OBSERVATIONS`) for every world and its thrust is what
  flies (zero thrust spends no propellant; the tracker's spends some)."""
  from debris_suite.suite import control_step  # pylint: disable=import-outside-toplevel
  warp = _warp()
  seen = []

  def factory():
    def policy(observations):
      seen.append({name: value.shape for name, value in observations.items()})
      return np.zeros((len(observations['phase']), 12))
    return policy
  factory.batched = True
  specs = [_spec('edges', start=start, time_limit_s=0.2) for start in (0, 1, 2)]
  coasting = list(warp.run(specs, nworld=2, device='cpu', step_logic=logic, policy=factory))
  tracked = list(warp.run(specs, nworld=2, device='cpu', step_logic=logic))
  assert sorted(o.spec.id for o in coasting) == sorted(s.id for s in specs)
  assert all(o.metrics['total_propellant_kg'] == 0.0 for o in coasting)
  assert all(o.metrics['total_propellant_kg'] > 0.0 for o in tracked)
  assert set(seen[0]) == set(control_step.OBSERVATIONS)
  assert seen[0]['corner_positions'] == (2, 4, 3) and seen[0]['phase'] == (2, 1)
