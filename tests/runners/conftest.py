"""Fixtures of the Warp kernels' tests: a recording of real batch-runner states."""

import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).parents[2]
sys.path.insert(0, str(ROOT / 'benchmarks'))
import host_floor  # noqa: E402  (benchmark script)


@pytest.fixture(scope='session')
def recording():
  """The host-floor bench's recording of three static_sphere starts (every phase, the net in
  contact in about a quarter of the frames), as the float32 state MuJoCo Warp holds, read
  back in float64 by both paths."""
  recorded = host_floor.Recording('shell', 'smc', [0, 17, 80], 600, 10)
  recorded.qpos = recorded.qpos.astype(np.float32).astype(np.float64)
  recorded.qvel = recorded.qvel.astype(np.float32).astype(np.float64)
  return recorded
