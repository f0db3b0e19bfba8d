"""The one-result README's figures beside its generated runs table (`test_one_result.py`) and
the episodes x variants count (`tests/benchmarks/test_arithmetic_docs.py`): the bench's other
counts, read from `benchmarks/results/arithmetic.md`, and the replicate's flips per
controller, from the committed records (issue 36)."""

import pathlib
import re

from debris_suite.evaluation import compare

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'one_result'
README = ' '.join((STUDY / 'README.md').read_text().split())
BENCH = (ROOT / 'benchmarks' / 'results' / 'arithmetic.md').read_text()


def test_the_bench_counts():
  composer, batch, steps = map(int, re.search(
      r'- (\d+) composer episodes \(each task x controller x net x guidance\) and (\d+) '
      r'batch-runner episodes side by side, up to 120 s each: (\d+) control steps', BENCH).groups())
  assert (f'{composer} composer episodes (each task x controller x net x guidance, up to 120 s) '
          f'and {batch} batch-runner episodes' in README)
  assert f'{composer + batch} episodes under' in README
  assert f'({steps:,} control steps each)' in README
  variants = re.findall(r'`(?:OPENBLAS_CORETYPE|NPY_DISABLE_CPU_FEATURES)=(\w+)`', BENCH)
  assert variants == ['Prescott', 'Nehalem', 'Sandybridge', 'Haswell', 'Zen', 'X86_V3']
  assert ('Prescott, Nehalem, Sandybridge, Haswell and Zen, and numpy\'s X86_V3 loops off'
          in README)
  eigh, tanh = re.search(r"`eigh` on fixed matrices gave (\d+) distinct results across them, "
                         r"numpy's `tanh` (\d+)", BENCH).groups()
  assert eigh == tanh
  assert (f"while LAPACK's `eigh` and numpy's `tanh` on fixed data gave {eigh} distinct results "
          f"across the same variants" in README)
  short = (ROOT / 'tests' / 'evaluation' / 'test_arithmetic.py').read_text()
  assert 'assert len(steps) == 10 ' in short
  assert '`tests/evaluation/test_arithmetic.py` does the same for 10 short episodes' in README


def test_the_replicate_flips_two_per_controller():
  paper = ROOT / 'studies' / 'paper_fidelity' / 'results'
  sample = compare.load(STUDY / 'results' / 'static_sample')
  base, replicate = compare.load(paper / 'static_sphere_paper'), compare.load(
      paper / 'static_sphere_paper_r1')
  flips = {}
  for controller in ('pid', 'smc'):
    keys = [k for k in sample if k[0] == controller]
    band = compare.paired(keys, base, sample, replicate).replicate
    flips[controller] = band.gained + band.lost
  assert flips == {'pid': 2, 'smc': 2}
  assert (f'against {sum(flips.values())} flips between the previous run and its own 1 um '
          'replicate on the same episodes (2 per controller)' in README)
