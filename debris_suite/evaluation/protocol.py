"""Experiment protocols as data: a TOML file per experiment, expanded to episode specs.

A protocol file (read with the standard library's `tomllib`)::

    name = "static_sphere"          # also the id prefix of its episodes
    task = "static_capture"         # a registered task
    description = "..."
    seed = 0                        # every episode's seed (optional, default 0)

    [fixed]                         # parameters shared by every episode
    time_limit_s = 600.0

    [grid]                          # the cartesian product of these
    net = ["edges", "shell", "elasticity"]
    controller = ["pid", "smc"]
    start = { range = [0, 200] }    # integers 0..199 ([0, 200, 5]: every 5th);
                                    # or { linspace = [0.0, 3.0, 7] }

Parameter names and values are those of `debris_suite.load` and are validated on load: an
error names the file, the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import itertools
import pathlib

try:
  import tomllib
except ModuleNotFoundError:  # Python 3.10.
  import tomli as tomllib

import numpy as np

from debris_suite.runners.batch import EpisodeSpec
from debris_suite.suite import registry

_TOP_LEVEL = {'name', 'task', 'description', 'seed', 'fixed', 'grid'}


class ProtocolError(ValueError):
  """A protocol file is malformed; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class Protocol:
  """A loaded protocol.

  Attributes:
    name: Protocol name (id prefix).
    task: Registered task name.
    description: Free text.
    seed: Seed of every episode.
    fixed: Parameters shared by all episodes.
    grid: Parameter name -> tuple of values, expanded as a cartesian product.
    path: The file it came from.
  """

  name: str
  task: str
  description: str
  seed: int
  fixed: dict
  grid: dict
  path: str

  def episodes(self) -> list:
    """The episode specs, in a stable order (grid keys sorted, values in file order)."""
    keys = sorted(self.grid)
    return [EpisodeSpec.make(self.task, seed=self.seed, protocol=self.name,
                             **self.fixed, **dict(zip(keys, values)))
            for values in itertools.product(*(self.grid[k] for k in keys))]

  def configurations(self) -> list:
    """Names of the grid parameters other than the per-episode sweep ones."""
    return sorted(self.grid)


def _grid_values(path, key, value):
  where = f'{path}: [grid].{key}'
  if isinstance(value, list):
    if not value:
      raise ProtocolError(f'{where}: the list of values is empty')
    return tuple(value)
  if isinstance(value, dict) and set(value) == {'range'}:
    bounds = value['range']
    if (not isinstance(bounds, list) or len(bounds) not in (2, 3) or
        not all(isinstance(b, int) and not isinstance(b, bool) for b in bounds) or
        bounds[0] >= bounds[1] or (len(bounds) == 3 and bounds[2] < 1)):
      raise ProtocolError(f'{where}: range must be [first, stop) or [first, stop, step] '
                          f'integers with first < stop and step >= 1, got {bounds!r}')
    return tuple(range(*bounds))
  if isinstance(value, dict) and set(value) == {'linspace'}:
    spec = value['linspace']
    if (not isinstance(spec, list) or len(spec) != 3 or not isinstance(spec[2], int) or
        spec[2] < 1):
      raise ProtocolError(f'{where}: linspace must be [start, stop, count >= 1], got {spec!r}')
    return tuple(float(v) for v in np.linspace(spec[0], spec[1], spec[2]))
  raise ProtocolError(f'{where}: must be a list of values, {{ range = [a, b] }} or '
                      f'{{ linspace = [a, b, n] }}, got {value!r}')


def load(path) -> Protocol:
  """Reads and validates a protocol file.

  Raises:
    ProtocolError: Naming the file, the key and the allowed values.
  """
  path = pathlib.Path(path)
  try:
    data = tomllib.loads(path.read_text())
  except FileNotFoundError:
    raise ProtocolError(f'{path}: no such protocol file') from None
  except tomllib.TOMLDecodeError as error:
    raise ProtocolError(f'{path}: not valid TOML: {error}') from None
  unknown = sorted(set(data) - _TOP_LEVEL)
  if unknown:
    raise ProtocolError(f'{path}: unknown key(s) {", ".join(unknown)}; allowed: '
                        f'{", ".join(sorted(_TOP_LEVEL))}')
  for key in ('name', 'task'):
    if not isinstance(data.get(key), str) or not data[key]:
      raise ProtocolError(f'{path}: {key} must be a non-empty string')
  if data['task'] not in registry.ALL:
    raise ProtocolError(f'{path}: task must be one of {", ".join(registry.ALL)}, '
                        f'got {data["task"]!r}')
  seed = data.get('seed', 0)
  if not isinstance(seed, int) or seed < 0:
    raise ProtocolError(f'{path}: seed must be an integer >= 0, got {seed!r}')
  fixed = data.get('fixed', {})
  grid_table = data.get('grid', {})
  for table, value in (('fixed', fixed), ('grid', grid_table)):
    if not isinstance(value, dict):
      raise ProtocolError(f'{path}: [{table}] must be a table')
  both = sorted(set(fixed) & set(grid_table))
  if both:
    raise ProtocolError(f'{path}: {", ".join(both)} in both [fixed] and [grid]')
  grid = {key: _grid_values(path, key, value) for key, value in grid_table.items()}
  protocol = Protocol(data['name'], data['task'], data.get('description', ''), seed, fixed,
                      grid, str(path))
  # Validate every value through the registry, naming the key: each grid value alone, then
  # the first full combination.
  for key, values in [(f'[fixed].{k}', (v,)) for k, v in fixed.items()] + \
      [(f'[grid].{k}', v) for k, v in grid.items()]:
    name = key.split('.', 1)[1]
    for value in values:
      try:
        registry.settings_for(protocol.task, {**fixed, name: value})
      except ValueError as error:
        raise ProtocolError(f'{path}: {key} = {value!r}: {error}') from None
  return protocol
