"""Layers import downward only: a module never imports one of a higher layer.

The order (README, "Layout"), lowest first; a module may import its own layer's package and
any lower layer, never a higher one nor a sibling package of its own layer:

  0  constants, validation, geometry, limits, batch_state, jsondata   (the package's leaves)
  1  entities/
  2  physics/
  3  agents/
  4  suite/
  5  checks/
  6  runners/
  7  evaluation/, render/
  8  the package's own `__init__` (the public API: load, ALL, TAGS, make_agent)
  9  cli.py
  10 __main__.py

Imports are read from the source (`ast`), function-local ones included, so a lazy import
cannot hide an upward dependency.
"""

import ast
import importlib
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'debris_suite'

LAYERS = {
    'constants': 0, 'validation': 0, 'geometry': 0, 'limits': 0, 'jsondata': 0,
    'batch_state': 0,
    'entities': 1,
    'physics': 2,
    'agents': 3,
    'suite': 4,
    'checks': 5,
    'runners': 6,
    'evaluation': 7, 'render': 7,
    '__init__': 8, 'cli': 9, '__main__': 10,
}
_LEAF = {name for name, layer in LAYERS.items() if layer == 0}


def _modules():
  return sorted(path for path in PACKAGE.rglob('*.py') if 'assets' not in path.parts)


def _unit(path: pathlib.Path) -> str:
  """The layer unit of a module file: its package folder, or its own name at the top."""
  relative = path.relative_to(PACKAGE)
  return relative.parts[0] if len(relative.parts) > 1 else relative.stem


def _unit_of_import(name: str) -> str | None:
  """The unit `debris_suite.<name>` belongs to (None for other packages)."""
  parts = name.split('.')
  if parts[0] != 'debris_suite':
    return None
  if len(parts) == 1:
    return '__init__'
  return parts[1]


def _imported_units(path: pathlib.Path):
  """(line, unit) of every debris_suite import in a module."""
  tree = ast.parse(path.read_text(), filename=str(path))
  for node in ast.walk(tree):
    if isinstance(node, ast.Import):
      for alias in node.names:
        unit = _unit_of_import(alias.name)
        if unit is not None:
          yield node.lineno, unit
    elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
      if node.module == 'debris_suite':  # from debris_suite import limits, load, ...
        for alias in node.names:
          yield node.lineno, alias.name if alias.name in LAYERS else '__init__'
      else:
        unit = _unit_of_import(node.module)
        if unit is not None:
          yield node.lineno, unit


def test_every_module_has_a_layer():
  missing = sorted({_unit(path) for path in _modules()} - set(LAYERS))
  assert not missing, f'give these a layer in LAYERS and the README: {missing}'


def test_no_relative_imports():
  for path in _modules():
    for node in ast.walk(ast.parse(path.read_text())):
      if isinstance(node, ast.ImportFrom):
        assert node.level == 0, f'{path}:{node.lineno}: use an absolute import'


@pytest.mark.parametrize('path', _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_downward(path):
  unit = _unit(path)
  layer = LAYERS[unit]
  wrong = []
  for line, imported in _imported_units(path):
    if imported == unit or (imported in _LEAF and unit in _LEAF):
      continue
    if LAYERS[imported] >= layer:
      wrong.append(f'line {line}: {unit} (layer {layer}) imports {imported} '
                   f'(layer {LAYERS[imported]})')
  assert not wrong, f'{path.relative_to(PACKAGE)}:\n' + '\n'.join(wrong)


@pytest.mark.parametrize('path', [p for p in _modules() if p.name != '__main__.py'],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_every_module_imports(path):
  """The fast tier (`-m "not slow"`) at least imports every module (`__main__` runs the CLI:
  tests/test_cli_errors.py runs it)."""
  relative = path.relative_to(PACKAGE.parent).with_suffix('')
  name = '.'.join(part for part in relative.parts if part != '__init__')
  importlib.import_module(name)
