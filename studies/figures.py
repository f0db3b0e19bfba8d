"""Tables a study README quotes from its committed records, kept in step by a test.

A block in any `studies/*/README.md`

    <!-- table: static studies/STUDY/results/RUN -->
    ...
    <!-- /table -->

holds exactly what `render('static', folder)` makes of that folder's records
(`tests/studies/test_figure_blocks.py` fails when it does not). Run
`python studies/figures.py` to rewrite every block from the records.
"""

from __future__ import annotations

import pathlib
import re

from debris_suite.evaluation import report, results

ROOT = pathlib.Path(__file__).parent
BLOCK = re.compile(r'(<!-- table: (\w+) (\S+) -->\n)(.*?)(<!-- /table -->)', re.S)


def static_table(folder) -> str:
  """The static sphere's table: per cell the capture rate with its 95 % interval beside the
  paper's, mean time to capture s, mean / max propellant kg, mean effective area m^2."""
  lines = ['| controller | net | captured % [95 % interval] | paper % | mean time to capture s | '
           'mean / max propellant kg | mean effective area m^2 |',
           '|---|---|---|---|---|---|---|']
  rows = report.summary(results.read(ROOT.parent / folder))
  for row in sorted(rows, key=lambda r: (r['controller'],
                                         report.MATERIAL_ORDER.index(r['net']))):
    low, high = row['capture_interval_percent']
    paper = row.get('paper_capture_percent')
    lines.append(
        f'| {row["controller"].upper()} | {row["net"]} | {row["capture_percent"]:.1f} '
        f'[{low:.1f}, {high:.1f}] | {"-" if paper is None else f"{paper:.1f}"} | '
        f'{row["mean_time_to_capture_s"]:.1f} | {row["mean_propellant_kg"]:.2f} / '
        f'{row["max_propellant_kg"]:.2f} | {row["mean_effective_area_m2"]:.1f} |')
  return '\n'.join(lines)


KINDS = {'static': static_table}


def render(kind: str, folder: str) -> str:
  if kind not in KINDS:
    raise ValueError(f'table kind {kind!r} is not one of {sorted(KINDS)}')
  return KINDS[kind](folder)


def rewritten(text: str) -> str:
  """`text` with every table block made anew from its records."""
  return BLOCK.sub(lambda m: m.group(1) + render(m.group(2), m.group(3)) + '\n' + m.group(5),
                   text)


def readmes() -> list:
  return sorted(ROOT.glob('*/README.md'))


def main() -> None:
  for path in readmes():
    text = path.read_text()
    new = rewritten(text)
    if new != text:
      path.write_text(new)
      print(f'rewrote {path.relative_to(ROOT.parent)}')


if __name__ == '__main__':
  main()
