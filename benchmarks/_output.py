"""Shared by the benchmark scripts: where results go, and printing plus writing them."""

import pathlib

from debris_suite.evaluation import report

RESULTS = pathlib.Path(__file__).parent / 'results'


def default_path(name: str) -> str:
  """benchmarks/results/NAME.md."""
  return str(RESULTS / f'{name}.md')


def publish(lines, path) -> None:
  """Prints the lines and writes them, as one markdown file, to `path` (`report.publish`)."""
  report.publish('\n'.join(lines) + '\n', path)
