"""What ran an episode: the library versions, the code's commit and the platform.

Every record carries `versions()` (`evaluation.results`), so a result says which MuJoCo,
dm_control and numpy made it: a chaotic episode can change with any of them
(README, "Reproducing the results"). `differences` names what two version sets disagree on,
for `report` and `compare`.
"""

from __future__ import annotations

import functools
import importlib.metadata
import pathlib
import platform
import subprocess

# The libraries whose versions decide an episode's numbers, by distribution name.
LIBRARIES = ('mujoco', 'dm-control', 'numpy')
# The keys of a version set, in the order they are printed.
KEYS = ('debris_suite', 'commit', 'dirty', 'python', 'mujoco', 'dm_control', 'numpy',
        'platform')


def _distribution_version(name: str) -> str | None:
  try:
    return importlib.metadata.version(name)
  except importlib.metadata.PackageNotFoundError:
    return None


def _git(*args) -> str | None:
  """`git args` run in the package's folder; None outside a checkout or without git."""
  folder = pathlib.Path(__file__).resolve().parents[2]
  try:
    result = subprocess.run(('git', '-C', str(folder)) + args, capture_output=True, text=True,
                            timeout=10, check=False)
  except (OSError, subprocess.SubprocessError):
    return None
  return result.stdout.strip() if result.returncode == 0 else None


@functools.cache
def versions() -> dict:
  """This process's version set (computed once): package, commit, libraries, platform.

  `commit` is the checkout's HEAD and `dirty` whether tracked files differ from it (both
  None for an installed copy outside a git checkout).
  """
  commit = _git('rev-parse', 'HEAD')
  dirty = None
  if commit is not None:
    status = _git('status', '--porcelain', '--untracked-files=no')
    dirty = None if status is None else bool(status)
  return {
      'debris_suite': _distribution_version('debris_suite'), 'commit': commit, 'dirty': dirty,
      'python': platform.python_version(),
      **{name.replace('-', '_'): _distribution_version(name) for name in LIBRARIES},
      'platform': f'{platform.system()}-{platform.machine()}',
  }


# The libraries and interpreter whose change can change a chaotic episode's numbers. The
# commit is shown but not compared: what the code ran is compared as the records' settings.
COMPARED = ('mujoco', 'dm_control', 'numpy', 'python')


def label(version_set: dict | None, commit: bool = True) -> str:
  """One line: `mujoco 4.0.1, dm_control 1.0.52, numpy 2.4.6, python 3.11.7, commit abc1234`
  (without the commit when `commit` is False)."""
  if not version_set:
    return 'versions not recorded'
  parts = [f'{key} {version_set.get(key) or "not recorded"}' for key in COMPARED]
  commit = commit and version_set.get('commit')
  if commit:
    parts.append(f'commit {commit[:7]}{" (dirty)" if version_set.get("dirty") else ""}')
  return ', '.join(parts)


def differences(first: dict | None, second: dict | None) -> list:
  """The keys of `COMPARED` on which two version sets differ, as 'key a -> b' lines."""
  first, second = first or {}, second or {}
  return [f'{key} {first.get(key)} -> {second.get(key)}' for key in COMPARED
          if first.get(key) != second.get(key)]
