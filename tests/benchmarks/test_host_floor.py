"""The host-floor bench runs the batched control step over replayed states, and the docs
quote its committed figures, not typed ones."""

import pathlib
import re
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).parents[2]
sys.path.insert(0, str(ROOT / 'benchmarks'))
import host_floor  # noqa: E402  (benchmark script)

_FLOOR = re.compile(r'host floor: ([0-9.]+) us per world-step at ([0-9]+) worlds')


def _committed_floors() -> dict:
  text = (ROOT / 'benchmarks' / 'results' / 'host_floor.md').read_text()
  return {int(n): x for x, n in _FLOOR.findall(text)}


def test_the_replayed_control_step_runs_every_part_and_keeps_the_clock():
  recording = host_floor.Recording('shell', 'pid', [0, 80], 12, 4)
  rows = host_floor.ReplayRows(recording, 5)
  host_floor.control_steps(rows, 3)
  np.testing.assert_allclose(rows.time, 3 * rows.control.physics_steps * rows.dt)
  floor, parts, shares, _, host_share, _ = host_floor.measure(recording, 3, 2, 1)
  assert floor > 0 and abs(sum(shares) - 1.0) < 1e-9 and host_share == floor
  assert {'tracker (PID/SMC)', 'health.step_causes', 'CaptureLogic.after_physics',
          'CaptureLogic.control (state machine)', 'orbital force, total force'} <= set(parts)


def test_the_warp_paths_host_share_replaces_each_launch_by_its_cost_without_work():
  """The Warp path's host share: the floor less the time inside the kernel launches, plus
  the same launches over one world. Over many worlds the kernels' work dominates the floor on
  the CPU device, so the share is under it; every kernel of the step is launched."""
  pytest.importorskip('mujoco_warp')
  recording = host_floor.Recording('shell', 'smc', [0, 80], 40, 4)
  floor, parts, _, _, host_share, split = host_floor.measure(recording, 512, 2, 1, device=True)
  assert 0 < host_share < floor
  assert split['launch: track'] > 0 and split['the rest: numpy, copies, loop'] > 0
  assert {'kernel: tracker (PID/SMC)', 'kernel: state machine',
          'kernels: thrust clipping, orbit (Kepler), xfrc'} <= set(parts)
  assert 'tracker (PID/SMC)' not in parts  # No host tracker runs.
  rows = host_floor.DeviceReplayRows(recording, 4)
  clock = host_floor.LaunchClock(rows.wp)
  with clock.counting():
    host_floor.control_steps(rows, 1)
  kernels = {kernel.func.__name__ for kernel, *_ in clock.launches}
  assert {'track', 'machine', 'after_physics', 'health', 'forces', 'clip', 'spend'} <= kernels
  costs = clock.kernel_costs(repeats=5)
  assert set(costs) == {id(kernel) for kernel, *_ in clock.launches}


def test_the_static_table_projection_counts_200_worlds_per_configuration():
  table = host_floor.static_table()
  longest = sum(v[1] for k, v in table.items() if k != 'world_steps')
  assert table['world_steps'] == 200 * longest
  assert host_floor.projected_s(1e6, 1.5, 0.5) == 2.0


def test_the_docs_quote_the_committed_host_floor():
  floors = _committed_floors()
  assert 8192 in floors
  quoted = f'{floors[8192]} us per world-step at 8192 worlds'
  for doc in ('README.md', 'docs/performance.md', 'docs/gpu.md'):
    assert quoted in (ROOT / doc).read_text(), f'{doc} does not quote "{quoted}"'


_WARP_FLOOR = re.compile(r'host floor, Warp path \(kernels on the CPU device\): ([0-9.]+) us '
                        r'per world-step at ([0-9]+) worlds')


def test_the_docs_quote_the_committed_warp_path_floor():
  text = (ROOT / 'benchmarks' / 'results' / 'host_floor.md').read_text()
  floors = {int(n): x for x, n in _WARP_FLOOR.findall(text)}
  assert 8192 in floors
  quoted = f'{floors[8192]} us per world-step at 8192 worlds'
  for doc in ('README.md', 'docs/performance.md', 'docs/gpu.md'):
    assert f'Warp path (kernels on the CPU device): {quoted}' in (ROOT / doc).read_text(), doc


def test_the_docs_quote_the_before_and_after_ratio_of_its_file():
  text = (ROOT / 'benchmarks' / 'results' / 'host_floor_before_after.md').read_text()
  before, after = (dict((int(n), float(x)) for x, n in _FLOOR.findall(part))
                   for part in text.split('## After'))
  ratios = [before[n] / after[n] for n in before]
  quoted = f'{min(ratios):.0f}-{max(ratios):.0f}x'
  for doc in ('docs/performance.md', 'docs/gpu.md'):
    assert quoted in (ROOT / doc).read_text(), f'{doc} does not quote "{quoted}"'


_HOST_SHARE = re.compile(r"host's share, Warp path \(the kernels' work left to the device\): "
                         r'([0-9.]+) us per world-step at ([0-9]+) worlds')


def test_the_docs_quote_the_committed_host_share_and_it_meets_two_microseconds():
  """Issue 27's target, 2 us per world-step at 8192 worlds, read from the committed run."""
  text = (ROOT / 'benchmarks' / 'results' / 'host_floor.md').read_text()
  shares = {int(n): x for x, n in _HOST_SHARE.findall(text)}
  assert float(shares[8192]) <= 2.0
  quoted = f"host's share, Warp path (the kernels' work left to the device): {shares[8192]} us"
  for doc in ('README.md', 'docs/performance.md', 'docs/gpu.md'):
    assert quoted in (ROOT / doc).read_text(), doc
