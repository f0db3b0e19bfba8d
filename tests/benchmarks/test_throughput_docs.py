"""The README and the docs quote the vector environment's committed throughput, not typed figures."""

import pathlib
import re

ROOT = pathlib.Path(__file__).parents[2]
_ROW = re.compile(r'\| gym vector env, N = (\d+), 1 thread, PD policy \| \d+ \| ([0-9.]+) \|')


def _vector_ratio(name: str) -> tuple:
  text = (ROOT / 'benchmarks' / 'results' / name).read_text()
  (worlds, ratio), = _ROW.findall(text)
  return int(worlds), ratio


def test_the_committed_rows_are_the_sizes_the_docs_name():
  assert _vector_ratio('throughput_16.md')[0] == 16
  assert _vector_ratio('throughput.md')[0] == 8


def test_readme_and_docs_quote_the_committed_vector_env_ratios():
  _, at_16 = _vector_ratio('throughput_16.md')
  _, at_8 = _vector_ratio('throughput.md')
  readme = (ROOT / 'README.md').read_text()
  docs = (ROOT / 'docs' / 'tasks_and_agents.md').read_text()
  assert f'At 16 worlds it steps at\n{at_16} of bare' in readme
  assert f'PD example policy, {at_16} of bare stepping ({at_8} at N = 8' in docs
