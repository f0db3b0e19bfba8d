"""Each episode's random streams: one generator per batch row and purpose, seeded from the
episode, drawn in arithmetic that gives the same bits on every machine.

A row's streams depend on its episode's seed alone (`reset`), and each draw takes the same
count of numbers whatever the levels are, so a batch of one (the composer task) and a row of
a batch of 32 draw the same numbers, and runs at several scales of one source share their
draws (common random numbers: the study's scale curves are paired). Uniforms come from
numpy's PCG64 (integer arithmetic); normals from Box-Muller through `portable.log` and
`portable.sin_cos`, never numpy's CPU-dispatched loops.
"""

from __future__ import annotations

import math

import numpy as np

from debris_suite import portable

# The purposes, each its own stream (a new draw for one never shifts another's).
PURPOSES = ('episode', 'sensing', 'actuation')
_SEED_WORD = 37  # Joined to the episode's seed: these streams are not the start's.


def episode_seed(random_state: np.random.RandomState, uncertainty) -> int | None:
  """The seed of an episode's streams, drawn from its random state after its start (the
  composer task's and the batch runner's are the same `RandomState(seed)` there); None in
  a perfect world (`uncertainty.perfect`), whose random state is left where it was."""
  if uncertainty.perfect:
    return None
  return int(random_state.randint(0, 2**31 - 1))


class Streams:
  """Generators per batch row and purpose (`PURPOSES`)."""

  def __init__(self, batch: int):
    self._generators = [dict() for _ in range(batch)]

  def reset(self, rows: np.ndarray, seeds) -> None:
    """New episodes in `rows` (indices), seeded with `seeds` (one integer each)."""
    for row, seed in zip(rows, seeds):
      children = np.random.SeedSequence([int(seed), _SEED_WORD]).spawn(len(PURPOSES))
      self._generators[row] = {purpose: np.random.Generator(np.random.PCG64(child))
                               for purpose, child in zip(PURPOSES, children)}

  def uniform(self, purpose: str, rows: np.ndarray, shape: tuple) -> np.ndarray:
    """Uniforms in [0, 1), (len(rows),) + `shape`, each row from its own stream."""
    count = math.prod(shape)
    out = np.empty((len(rows), count))
    for i, row in enumerate(rows):
      out[i] = self._generators[row][purpose].random(count)
    return out.reshape((len(rows),) + tuple(shape))

  def normal(self, purpose: str, rows: np.ndarray, shape: tuple) -> np.ndarray:
    """Standard normals, (len(rows),) + `shape` (Box-Muller: two uniforms per pair)."""
    count = math.prod(shape)
    pairs = (count + 1) // 2
    uniforms = self.uniform(purpose, rows, (2, pairs))
    radius = np.sqrt(-2.0 * portable.log(1.0 - uniforms[:, 0]))  # 1 - u is in (0, 1].
    sine, cosine = portable.sin_cos(2.0 * math.pi * uniforms[:, 1])
    both = np.concatenate([radius * cosine, radius * sine], axis=-1)[:, :count]
    return both.reshape((len(rows),) + tuple(shape))
