"""Shared by the benchmark scripts: where results go, and printing plus writing them."""

import pathlib

RESULTS = pathlib.Path(__file__).parent / 'results'


def default_path(name: str) -> str:
  """benchmarks/results/NAME.md."""
  return str(RESULTS / f'{name}.md')


def publish(lines, path) -> None:
  """Prints the lines and writes them, as one markdown file, to `path`."""
  text = '\n'.join(lines) + '\n'
  print(text)
  out = pathlib.Path(path)
  out.parent.mkdir(parents=True, exist_ok=True)
  out.write_text(text)
