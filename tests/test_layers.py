"""Layers import downward only, and no modules import each other: import-linter's contracts.

The contracts are in setup.cfg (`[importlinter]`), highest layer first; this file runs them
(`lint-imports setup.cfg` does the same by hand). Lowest first, the layers are:

  0  constants, validation, geometry, limits, batch_state, jsondata   (the leaves: they may
     import each other)
  1  entities/
  2  physics/
  3  agents/
  4  suite/
  5  checks/
  6  runners/
  7  evaluation/ | render/   (independent: neither imports the other)
  8  gym/   (the Gymnasium environments: they import runners and render)
  9  the package's own `__init__` (the public API: load, ALL, TAGS, make_agent; it registers
     the Gymnasium ids)
  10 cli.py
  11 __main__.py

A module imports its own package and lower layers only; every module has a layer (the
contract is exhaustive); only `cli` imports the package's `__init__`; and no two sibling
modules or packages, at any depth, import each other (`acyclic_siblings`: module level, so
`evaluation.protocol` and `evaluation.results` may not import each other either).
import-linter (grimp) reads every import statement in the source, function-local and
`if`-guarded ones included, so a lazy import cannot hide an upward dependency:
`test_a_function_local_import_breaks_the_contract` shows it on a copy of the package.
"""

import ast
import importlib
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'debris_suite'


def _modules():
  return sorted(path for path in PACKAGE.rglob('*.py') if 'assets' not in path.parts)


def _lint_imports(folder: pathlib.Path) -> subprocess.CompletedProcess:
  """Runs import-linter on the package in `folder` with the contracts of its setup.cfg.

  Args:
    folder: A folder holding `setup.cfg` and `debris_suite/`; lint-imports puts the working
      folder first on the path, so it reads that copy, not the installed one.

  Returns:
    The finished process (return code 0 when every contract is kept; its report in stdout).
  """
  command = [sys.executable, '-c', 'from importlinter.cli import lint_imports_command; '
             'lint_imports_command()', '--no-cache', '--no-logo', 'setup.cfg']
  return subprocess.run(command, cwd=folder, capture_output=True, text=True, timeout=120,
                        check=False)


def test_import_contracts_are_kept():
  result = _lint_imports(ROOT)
  assert result.returncode == 0, f'import-linter (setup.cfg):\n{result.stdout}{result.stderr}'
  assert '0 broken' in result.stdout and 'Contracts: 4 kept' in result.stdout, result.stdout


def test_a_function_local_import_breaks_the_contract(tmp_path):
  """A lazy upward import (inside a function, under an `if`) is still an import to the
  contract, as are a lazy import of the public API and a hidden cycle."""
  shutil.copy(ROOT / 'setup.cfg', tmp_path)
  shutil.copytree(PACKAGE, tmp_path / 'debris_suite',
                  ignore=shutil.ignore_patterns('__pycache__', 'assets'))
  with open(tmp_path / 'debris_suite' / 'geometry.py', 'a', encoding='utf-8') as leaf:
    leaf.write('\n\ndef _lazy():\n  if True:\n'
               '    from debris_suite.evaluation import report\n    return report\n')
  with open(tmp_path / 'debris_suite' / 'runners' / 'batch.py', 'a', encoding='utf-8') as low:
    low.write('\n\ndef _lazy_api():\n  import debris_suite\n  return debris_suite.load\n')
  with open(tmp_path / 'debris_suite' / 'evaluation' / 'protocol.py', 'a',
            encoding='utf-8') as sibling:
    sibling.write('\n\ndef _lazy_sibling():\n'
                  '  from debris_suite.evaluation import results\n  return results\n')
  result = _lint_imports(tmp_path)
  assert result.returncode != 0, result.stdout
  report = result.stdout
  assert 'debris_suite.geometry is not allowed to import debris_suite.evaluation' in report
  assert 'debris_suite.runners.batch -> debris_suite (' in report
  assert 'No cycles are allowed in debris_suite.evaluation.' in report
  assert 'Contracts: 1 kept, 3 broken.' in report, report


def test_no_relative_imports():
  for path in _modules():
    for node in ast.walk(ast.parse(path.read_text())):
      if isinstance(node, ast.ImportFrom):
        assert node.level == 0, f'{path}:{node.lineno}: use an absolute import'


@pytest.mark.parametrize('path', [p for p in _modules() if p.name != '__main__.py'],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_every_module_imports(path):
  """The fast tier (`-m "not slow"`) at least imports every module (`__main__` runs the CLI:
  tests/test_cli_errors.py runs it). A module of an extra the test install leaves out
  (`OPTIONAL_PACKAGES`) is skipped, naming the extra, where its package is missing; any
  other missing module fails."""
  relative = path.relative_to(PACKAGE.parent).with_suffix('')
  name = '.'.join(part for part in relative.parts if part != '__init__')
  try:
    importlib.import_module(name)
  except ModuleNotFoundError as error:
    missing = (error.name or '').split('.')[0]
    if missing not in OPTIONAL_PACKAGES:
      raise
    pytest.skip(f'{name} needs {missing} (extra {OPTIONAL_PACKAGES[missing]!r})')


# Packages of extras outside the `test` extra (setup.cfg), by the extra that brings them.
OPTIONAL_PACKAGES = {'stable_baselines3': 'rl', 'mujoco_warp': 'gpu', 'warp': 'gpu'}
