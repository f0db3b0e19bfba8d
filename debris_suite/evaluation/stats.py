"""Binomial intervals for capture rates, and a verdict on whether two runs differ.

Capture outcomes are chaotic (a 1 um shift of the start flips many), so a rate is only worth
its interval, and a change only counts when it moves the rate beyond both the sampling
interval and the replicate (chaos) band.
"""

from __future__ import annotations

import dataclasses
import math

Z_95 = 1.959963984540054  # Two-sided 95 % normal quantile.


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple:
  """Wilson score interval of a binomial proportion, as (low, high) fractions.

  Raises:
    ValueError: For negative counts or more successes than trials.
  """
  if not (isinstance(successes, int) and isinstance(trials, int)) or successes < 0 or \
      trials < 0 or successes > trials:
    raise ValueError(f'need integers 0 <= successes <= trials, got {successes!r}, {trials!r}')
  if trials == 0:
    return (0.0, 1.0)
  p = successes / trials
  denominator = 1.0 + z * z / trials
  centre = (p + z * z / (2 * trials)) / denominator
  half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
  low = 0.0 if successes == 0 else max(0.0, centre - half)
  high = 1.0 if successes == trials else min(1.0, centre + half)
  return (low, high)


def format_rate(successes: int, trials: int) -> str:
  """'87.5 % [74.4, 94.5]': the rate in percent and its 95 % Wilson interval."""
  low, high = wilson_interval(successes, trials)
  rate = 100.0 * successes / trials if trials else float('nan')
  return f'{rate:.1f} % [{100 * low:.1f}, {100 * high:.1f}]'


@dataclasses.dataclass(frozen=True)
class Comparison:
  """Two runs of the same episodes compared.

  Attributes:
    captured_a, captured_b: Captures in each run.
    episodes: Episodes they share.
    flips: Episodes whose outcome differs between the runs.
    differ: Whether the rates differ beyond both the sampling interval (the two Wilson
      intervals do not overlap) and, when a replicate band is given, the chaos band (the
      difference in captures exceeds the replicate's flips).
    verdict: One line saying so.
  """

  captured_a: int
  captured_b: int
  episodes: int
  flips: int
  differ: bool
  verdict: str


def compare(outcomes_a, outcomes_b, replicate_flips: int | None = None) -> Comparison:
  """Compares paired outcomes (sequences of bools of the same episodes).

  Args:
    outcomes_a, outcomes_b: Captured or not, episode by episode.
    replicate_flips: Outcomes that flip between the baseline and its replicate (the same
      starts moved by a tiny shift): the chaos band. None if not measured.
  """
  if len(outcomes_a) != len(outcomes_b):
    raise ValueError('outcomes_a and outcomes_b must be the same episodes')
  a, b = sum(map(bool, outcomes_a)), sum(map(bool, outcomes_b))
  n = len(outcomes_a)
  flips = sum(bool(x) != bool(y) for x, y in zip(outcomes_a, outcomes_b))
  low_a, high_a = wilson_interval(a, n)
  low_b, high_b = wilson_interval(b, n)
  beyond_sampling = high_a < low_b or high_b < low_a
  beyond_chaos = replicate_flips is None or abs(a - b) > replicate_flips
  differ = beyond_sampling and beyond_chaos
  band = '' if replicate_flips is None else f', replicate band {replicate_flips} flips'
  verdict = (f'{"differ" if differ else "no difference shown"}: {a}/{n} against {b}/{n} '
             f'({flips} outcomes flip{band}; intervals '
             f'{"do not overlap" if beyond_sampling else "overlap"})')
  return Comparison(a, b, n, flips, differ, verdict)
