"""`BatchState`: a dataclass of arrays over a leading batch axis, updated over its fields.

A subclass declares each field once, with its per-episode initial value (`field`); `initial`,
`reset`, `copy` and `keep` then work over `dataclasses.fields`, so a new field cannot be
forgotten in one of them. Both runners keep their per-episode state this way: the composer
task with a batch of one, the batch runner with one row per simulation.
"""

from __future__ import annotations

import dataclasses

import numpy as np


def field(fill, shape: tuple = (), dtype=None):
  """A `BatchState` field: (B,) + `shape` arrays of `dtype` (default: `fill`'s), set to `fill`
  for a new episode."""
  return dataclasses.field(metadata=dict(fill=fill, shape=tuple(shape), dtype=dtype))


class BatchState:
  """Mixin for dataclasses whose fields are all `field(...)` arrays with the batch axis first."""

  @classmethod
  def initial(cls, batch: int):
    """B new episodes."""
    return cls(**{f.name: np.full((batch,) + f.metadata['shape'], f.metadata['fill'],
                                  dtype=f.metadata['dtype'])
                  for f in dataclasses.fields(cls)})

  def reset(self, rows) -> None:
    """Starts new episodes in `rows` (a boolean mask or indices)."""
    for f in dataclasses.fields(self):
      getattr(self, f.name)[rows] = f.metadata['fill']

  def copy(self):
    return type(self)(**{f.name: getattr(self, f.name).copy() for f in dataclasses.fields(self)})

  def keep(self, rows: np.ndarray, before) -> None:
    """Restores every row outside the boolean mask `rows` to its value in `before`."""
    for f in dataclasses.fields(self):
      new = getattr(self, f.name)
      mask = rows.reshape(rows.shape + (1,) * (new.ndim - 1))
      setattr(self, f.name, np.where(mask, new, getattr(before, f.name)))
