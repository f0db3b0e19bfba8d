"""A committed script (a study's or a bench's) loaded as a module by its path, for the tests
that hold its output to what is committed."""

import importlib.util
import pathlib
import sys


def load(path: pathlib.Path, name: str | None = None):
  """The module in the file `path` (named `name`, default its stem), executed once and
  entered in `sys.modules` (where dataclasses look their module up) under `script_` + its
  name, which no test package shadows (a bench named like a test folder would)."""
  spec = importlib.util.spec_from_file_location(f'script_{name or path.stem}', path)
  module = importlib.util.module_from_spec(spec)
  sys.modules[spec.name] = module
  spec.loader.exec_module(module)
  return module
