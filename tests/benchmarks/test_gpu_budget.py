"""The GPU benchmark's budget: a section past it writes a 'skipped' row, not a hole."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parents[2] / 'benchmarks'))
import gpu  # noqa: E402  (benchmark script; imports without the gpu extra)


def test_a_spent_budget_writes_a_skipped_row_of_the_table_width():
  lines = []
  assert gpu.Budget(-1.0).skipped(lines, ('shell', 8), 5)
  assert lines == ['| shell | 8 | skipped: budget spent | | | | | |']
  assert lines[0].count('|') == 9  # The throughput table's 8 columns.


def test_a_budget_left_writes_nothing():
  lines = []
  assert not gpu.Budget(600.0).skipped(lines, ('shell',), 2)
  assert lines == []
