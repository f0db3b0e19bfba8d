"""Capture-rate intervals and the two-run verdict."""

import pytest

from debris_suite.evaluation import stats


def test_wilson_interval_known_values():
  # 177 of 200 (the paper's PID-edges cell, 88.5 %): Wilson 95 % interval 83.3-92.2 %.
  low, high = stats.wilson_interval(177, 200)
  assert low == pytest.approx(0.8334, abs=5e-4) and high == pytest.approx(0.9223, abs=5e-4)
  assert stats.wilson_interval(0, 10)[0] == 0.0 and stats.wilson_interval(10, 10)[1] == 1.0
  assert stats.wilson_interval(200, 200)[0] == pytest.approx(0.9812, abs=5e-4)
  assert stats.format_rate(35, 40) == '87.5 % [73.9, 94.5]'
  for bad in ((5, 4), (-1, 4), (1.5, 4)):
    with pytest.raises(ValueError):
      stats.wilson_interval(*bad)


def test_compare_needs_both_the_interval_and_the_replicate_band():
  low = [True] * 20 + [False] * 20
  high = [True] * 39 + [False]
  assert stats.compare(low, high).differ
  assert not stats.compare(low, high, replicate_flips=25).differ  # Within the chaos band.
  near = [True] * 22 + [False] * 18
  result = stats.compare(low, near, replicate_flips=1)
  assert not result.differ and 'overlap' in result.verdict and result.flips == 2
  with pytest.raises(ValueError):
    stats.compare(low, high[:-1])
