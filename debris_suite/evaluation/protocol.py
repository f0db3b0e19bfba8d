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
error names the file, the key and what is allowed. `name` must be a plain identifier (it
names the results folder). Values are normalised (5 and 5.0 are one time limit) and episode
ids name only the parameters that differ from their defaults, so a default written out and
one left out give the same id; duplicate grid values are refused. The number of episodes is
counted before any is built and bounded by `limits.MAX_EPISODES`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import pathlib
import re

try:
  import tomllib
except ModuleNotFoundError:  # Python 3.10.
  import tomli as tomllib

import numpy as np

from debris_suite import limits
from debris_suite.entities import debris
from debris_suite.jsondata import jsonable
from debris_suite.runners.spec import EpisodeSpec
from debris_suite.suite import parameters, registry

_TOP_LEVEL = {'name', 'task', 'description', 'seed', 'fixed', 'grid'}
# The parameter naming a mesh file: a relative path is the protocol file's folder's.
MESH_KEY = 'debris.mesh_path'
_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')


class ProtocolError(ValueError):
  """A protocol file is malformed; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class PlannedEpisode:
  """One episode of a protocol, as its expansion gives it.

  Attributes:
    point: Its grid point: grid key -> value, as the file gives it.
    spec: Its `EpisodeSpec` (canonical parameters: defaults left out; its id).
    params: Every parameter with its default filled in (`parameters.full_params`).
  """

  point: dict
  spec: EpisodeSpec
  params: dict


_EXPANSIONS = {}  # (task, seed, name, grid JSON, fixed JSON) -> PlannedEpisode tuple.
_EXPANSIONS_KEPT = 8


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

  def expanded(self) -> tuple:
    """The protocol's episodes, expanded once: `PlannedEpisode`s (grid point, spec, full
    parameters) in a stable order (grid keys sorted, values in file order). The episode
    list, the fingerprint, the store's check of old records and an agent's collapsed axes
    all read this one expansion (kept for the last few protocols).

    Raises:
      ValueError: For a parameter `load` refuses (named).
    """
    key = (self.task, self.seed, self.name,
           json.dumps({k: jsonable(list(v)) for k, v in sorted(self.grid.items())}),
           json.dumps(jsonable(self.fixed), sort_keys=True))
    if key not in _EXPANSIONS:
      keys = sorted(self.grid)
      planned = []
      for values in itertools.product(*(self.grid[k] for k in keys)):
        point = dict(zip(keys, values))
        built = parameters.build(self.task, {**self.fixed, **point})  # Parsed once.
        planned.append(PlannedEpisode(point, EpisodeSpec.make(
            self.task, seed=self.seed, protocol=self.name, **built.canonical), built.params))
      while len(_EXPANSIONS) >= _EXPANSIONS_KEPT:
        _EXPANSIONS.pop(next(iter(_EXPANSIONS)))
      _EXPANSIONS[key] = tuple(planned)
    return _EXPANSIONS[key]

  def episodes(self) -> list:
    """The episode specs (`expanded`): each holds the canonical parameters (normalised,
    defaults left out), so its id is the same however a default or a number was written."""
    return [planned.spec for planned in self.expanded()]

  def with_guidance(self, guidance: str) -> 'Protocol':
    """The protocol under another guidance preset (`evaluate --guidance`): its episodes run
    with `guidance` fixed, under the name `NAME_GUIDANCE` (so its results and ids do not
    mix with the protocol's own); itself when the protocol already runs `guidance`.

    Raises:
      ProtocolError: For an unknown preset, or a protocol whose grid varies the guidance.
    """
    from debris_suite.suite import guidance as presets
    if guidance not in presets.PRESETS:
      raise ProtocolError(f'`guidance` must be one of {", ".join(presets.PRESETS)}, got '
                          f'{guidance!r}')
    if 'guidance' in self.grid:
      raise ProtocolError(f'{self.path}: [grid].guidance varies the guidance already; drop '
                          f'`guidance` or that grid key')
    if self.fixed.get('guidance', presets.DEFAULT) == guidance:
      return self
    return dataclasses.replace(self, name=f'{self.name}_{guidance}',
                               fixed={**self.fixed, 'guidance': guidance})

  def count(self) -> int:
    """The number of episodes, without building them."""
    return math.prod(len(values) for values in self.grid.values())

  def meshes(self) -> dict:
    """Each mesh file the episodes name (`debris.mesh_path`) -> its bytes' SHA-256."""
    paths = [self.fixed.get(MESH_KEY)] + list(self.grid.get(MESH_KEY, ()))
    return {path: debris.mesh_digest(path) for path in sorted({p for p in paths if p})}

  def description_for_fingerprint(self) -> dict:
    """What the fingerprint covers, in a form whose differences can be named."""
    description = dict(name=self.name, task=self.task, seed=self.seed,
                       fixed=jsonable(parameters.canonical_params(self.task, self.fixed)),
                       grid={key: jsonable(list(values))
                             for key, values in sorted(self.grid.items())})
    meshes = self.meshes()
    return dict(description, meshes=meshes) if meshes else description

  def fingerprint(self) -> str:
    """SHA-256 of the expanded episodes: every id with its full parameters (defaults in,
    less those added later at their former behaviour, `parameters.ADDED_LATER`), and the
    content of every mesh they name (a protocol without meshes: as before)."""
    digest = hashlib.sha256()
    for planned in self.expanded():
      digest.update(json.dumps([planned.spec.id, jsonable(parameters.without_added_later(
          planned.params))], sort_keys=True).encode() + b'\n')
    episodes = digest.hexdigest()
    meshes = self.meshes()
    if not meshes:
      return episodes
    return hashlib.sha256((episodes + json.dumps(meshes, sort_keys=True)).encode()).hexdigest()


def changes(old: dict, new: dict) -> list:
  """Lines naming what differs between two `description_for_fingerprint` dicts."""
  lines = []
  for key in ('name', 'task', 'seed'):
    if old.get(key) != new.get(key):
      lines.append(f'{key}: {old.get(key)!r} -> {new.get(key)!r}')
  for table in ('fixed', 'grid', 'meshes'):
    a, b = old.get(table, {}), new.get(table, {})
    for key in sorted(set(a) | set(b)):
      if a.get(key) != b.get(key):
        lines.append(f'[{table}].{key}: {_short(a.get(key, "(default)"))} -> '
                     f'{_short(b.get(key, "(default)"))}')
  return lines


def _short(value) -> str:
  text = repr(value)
  if isinstance(value, list) and len(text) > 60:
    text = f'{len(value)} values {_short(value[:3])[:-1]}, ...]'
  return text


def _listed_values(where, value):
  if not value:
    raise ProtocolError(f'{where}: the list of values is empty')
  if len(value) > limits.MAX_EPISODES:
    raise ProtocolError(f'{where}: {len(value)} values, more than the bound of '
                        f'{limits.MAX_EPISODES} episodes')
  return tuple(value)


def _is_integer(value) -> bool:
  return isinstance(value, int) and not isinstance(value, bool)


def _range_values(where, bounds):
  if (not isinstance(bounds, list) or len(bounds) not in (2, 3) or
      not all(_is_integer(b) for b in bounds) or
      bounds[0] >= bounds[1] or (len(bounds) == 3 and bounds[2] < 1)):
    raise ProtocolError(f'{where}: range must be [first, stop) or [first, stop, step] '
                        f'integers with first < stop and step >= 1, got {bounds!r}')
  if len(range(*bounds)) > limits.MAX_EPISODES:
    raise ProtocolError(f'{where}: range {bounds!r} has {len(range(*bounds))} values, more '
                        f'than the bound of {limits.MAX_EPISODES} episodes')
  return tuple(range(*bounds))


def _linspace_values(where, spec):
  finite = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
  if (not isinstance(spec, list) or len(spec) != 3 or not _is_integer(spec[2]) or
      spec[2] < 1 or not all(finite(v) for v in spec[:2])):
    raise ProtocolError(f'{where}: linspace must be [start, stop, count >= 1] with finite '
                        f'numbers start and stop and an integer count, got {spec!r}')
  if spec[2] > limits.MAX_EPISODES:
    raise ProtocolError(f'{where}: linspace count {spec[2]} is more than the bound of '
                        f'{limits.MAX_EPISODES} episodes')
  return tuple(float(v) for v in np.linspace(spec[0], spec[1], spec[2]))


# A grid value's forms: { range = [...] } and { linspace = [...] }, by their one key.
_GRID_FORMS = {'range': _range_values, 'linspace': _linspace_values}


def _grid_values(path, key, value):
  where = f'{path}: [grid].{key}'
  if isinstance(value, list):
    return _listed_values(where, value)
  if isinstance(value, dict) and len(value) == 1 and next(iter(value)) in _GRID_FORMS:
    (form, spec), = value.items()
    return _GRID_FORMS[form](where, spec)
  raise ProtocolError(f'{where}: must be a list of values, {{ range = [a, b] }} or '
                      f'{{ linspace = [a, b, n] }}, got {value!r}')


def _read_toml(path: pathlib.Path) -> dict:
  """The TOML table of a protocol file; ProtocolError naming the file for what is wrong."""
  try:
    if path.is_dir():
      raise ProtocolError(f'{path}: is a directory, not a protocol file')
    with open(path, 'rb') as handle:
      raw = handle.read(limits.MAX_PROTOCOL_BYTES + 1)
    if len(raw) > limits.MAX_PROTOCOL_BYTES:
      raise ProtocolError(f'{path}: larger than the bound of {limits.MAX_PROTOCOL_BYTES} bytes')
    return tomllib.loads(raw.decode('utf-8'))
  except FileNotFoundError:
    raise ProtocolError(f'{path}: no such protocol file') from None
  except UnicodeDecodeError as error:
    raise ProtocolError(f'{path}: not UTF-8 text (byte {error.start}); protocol files are '
                        f'UTF-8 TOML') from None
  except OSError as error:
    raise ProtocolError(f'{path}: cannot read the protocol file: '
                        f'{error.strerror or error}') from None
  except tomllib.TOMLDecodeError as error:
    raise ProtocolError(f'{path}: not valid TOML: {error}') from None


def _check_top_level(path, data: dict) -> None:
  """The top-level keys: known ones only, `name`, `task`, `seed` and `description` valid."""
  unknown = sorted(set(data) - _TOP_LEVEL)
  if unknown:
    raise ProtocolError(f'{path}: unknown key(s) {", ".join(unknown)}; allowed: '
                        f'{", ".join(sorted(_TOP_LEVEL))}')
  for key in ('name', 'task'):
    if not isinstance(data.get(key), str) or not data[key]:
      raise ProtocolError(f'{path}: {key} must be a non-empty string')
  if not _NAME.match(data['name']):
    raise ProtocolError(f'{path}: name must be a plain identifier (letters, digits, _; it '
                        f'names the results folder), got {data["name"]!r}')
  if data['task'] not in registry.SUITE:
    raise ProtocolError(f'{path}: task must be one of {", ".join(registry.SUITE)}, '
                        f'got {data["task"]!r}')
  seed = data.get('seed', 0)
  if not _is_integer(seed) or not 0 <= seed < 2**32:
    raise ProtocolError(f'{path}: seed must be an integer in [0, 2**32), got {seed!r}')
  if not isinstance(data.get('description', ''), str):
    raise ProtocolError(f'{path}: description must be a string')


def _tables(path, data: dict):
  """([fixed], [grid] expanded to tuples of values), each checked as a table of parameters."""
  fixed = data.get('fixed', {})
  grid_table = data.get('grid', {})
  for table, value in (('fixed', fixed), ('grid', grid_table)):
    if not isinstance(value, dict):
      raise ProtocolError(f'{path}: [{table}] must be a table')
  _refuse_tables(path, 'fixed', fixed)
  _refuse_tables(path, 'grid', grid_table)
  both = sorted(set(fixed) & set(grid_table))
  if both:
    raise ProtocolError(f'{path}: {", ".join(both)} in both [fixed] and [grid]')
  grid = {key: _grid_values(path, key, value) for key, value in grid_table.items()}
  count = math.prod(len(values) for values in grid.values())
  if count > limits.MAX_EPISODES:
    raise ProtocolError(f'{path}: the grid expands to {count} episodes ('
                        f'{" x ".join(str(len(v)) for v in grid.values())}), more than the '
                        f'bound of {limits.MAX_EPISODES}')
  return fixed, grid


def _distinct_values(path, task, key, values) -> tuple:
  """A grid key's values, normalised; ProtocolError for two that are one value."""
  canonical = tuple(_normalised(path, f'[grid].{key}', task, key, v) for v in values)
  seen = {}
  for value, given in zip(canonical, values):
    marker = json.dumps(jsonable(value))
    if marker in seen:
      raise ProtocolError(f'{path}: [grid].{key}: duplicate value {given!r} (same as '
                          f'{seen[marker]!r}); each episode must be distinct')
    seen[marker] = given
  return canonical


def _validate(path, task, fixed: dict, grid: dict) -> None:
  """Every value through the registry, naming the key: [fixed] as a whole (an error blamed
  on the first key that fails alone, else on the keys together), then each grid value with
  it."""
  try:
    parameters.settings_for(task, fixed)
  except ValueError as error:
    for key, value in fixed.items():
      try:
        parameters.settings_for(task, {key: value})
      except ValueError as alone:
        raise ProtocolError(f'{path}: [fixed].{key} = {value!r}: {alone}') from None
    raise ProtocolError(f'{path}: [fixed] {", ".join(fixed)} together: {error}') from None
  for key, values in grid.items():
    for value in values:
      try:
        parameters.settings_for(task, {**fixed, key: value})
      except ValueError as error:
        raise ProtocolError(f'{path}: [grid].{key} = {value!r}: {error}') from None


def load(path) -> Protocol:
  """Reads and validates a protocol file.

  Raises:
    ProtocolError: Naming the file, the key and the allowed values.
  """
  path = pathlib.Path(path)
  data = _read_toml(path)
  _check_top_level(path, data)
  fixed, grid = _tables(path, data)
  fixed, grid = _meshes_beside(path, fixed), _meshes_beside(path, grid)
  task = data['task']
  fixed = {key: _normalised(path, f'[fixed].{key}', task, key, value)
           for key, value in fixed.items()}
  grid = {key: _distinct_values(path, task, key, values) for key, values in grid.items()}
  _validate(path, task, fixed, grid)
  return Protocol(data['name'], task, data.get('description', ''), data.get('seed', 0), fixed,
                  grid, str(path))


def _meshes_beside(path: pathlib.Path, table: dict) -> dict:
  """The table with a relative `debris.mesh_path` (or each in a list) made the protocol
  folder's: a protocol names its mesh wherever it is run from."""
  def beside(value):
    if isinstance(value, str) and value and not pathlib.Path(value).is_absolute():
      return str(path.resolve().parent / value)
    return value
  if MESH_KEY not in table:
    return table
  value = table[MESH_KEY]
  return {**table, MESH_KEY: [beside(v) for v in value] if isinstance(value, list)
          else beside(value)}


def _refuse_tables(path, table: str, values: dict) -> None:
  """Raises for a table inside [fixed] or [grid] (but a grid's range or linspace): TOML reads
  an unquoted dotted key, `net.side_length_m = 14.0`, as a table `net` holding
  `side_length_m`, while a dotted parameter is one key, quoted."""
  for key, value in values.items():
    if not isinstance(value, dict) or (table == 'grid' and set(value) <= {'range', 'linspace'}
                                       and value):
      continue
    dotted = []

    def flatten(prefix, item):
      if isinstance(item, dict) and item:
        for name, inner in item.items():
          flatten(f'{prefix}.{name}', inner)
      else:
        dotted.append((prefix, item))
    flatten(key, value)
    name, example = dotted[0] if dotted else (key, value)
    raise ProtocolError(
        f'{path}: [{table}].{key} is a table ({_short(value)}): TOML reads an unquoted '
        f'dotted key as a table. Quote a dotted parameter: "{name}" = {_toml(example)}')


def _toml(value) -> str:
  """A value as TOML writes it, for a hint."""
  if isinstance(value, bool):
    return 'true' if value else 'false'
  if isinstance(value, str):
    return json.dumps(value)
  if isinstance(value, (list, tuple)):
    return '[' + ', '.join(_toml(v) for v in value) + ']'
  if isinstance(value, dict):
    return '{ ' + ', '.join(f'{k} = {_toml(v)}' for k, v in value.items()) + ' }'
  return repr(value)


def _normalised(path, where, task, key, value):
  """A parameter's canonical value (5 -> 5.0 for floats); errors name file and key."""
  try:
    full = parameters.normalised_params(task, {key: value})
  except ValueError as error:
    raise ProtocolError(f'{path}: {where} = {value!r}: {error}') from None
  return full.get(key, value)
