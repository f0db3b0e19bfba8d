"""The solver-choice README's figures: CG against Newton on the same 240 starts, judged pair
by pair (issue 36: the README first quoted the SMC shell rates alone and `comparison.md` held
rates without the paired test); `comparison.md` is what `debris-suite compare` gives."""

import pathlib

from debris_suite.evaluation import compare

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'solver_choice'
CG = STUDY / 'results' / 'static_sphere_sample_cg'
NEWTON = ROOT / 'studies' / 'legacy_reading' / 'results' / 'static_sphere'
README = ' '.join((STUDY / 'README.md').read_text().split())


def test_comparison_md_is_what_compare_gives():
  assert (CG / 'comparison.md').read_text().strip() == compare.compare(CG, NEWTON).strip()


def test_cg_captures_less_often_pair_by_pair():
  base, other = compare.load(NEWTON), compare.load(CG)
  keys = [k for k in other if k in base]
  pooled = compare.paired(keys, base, other)
  assert (pooled.episodes, pooled.captured_b, pooled.captured_a) == (240, 180, 202)
  assert pooled.differ
  assert (f'on {pooled.episodes} static_sphere episodes (every 5th start, all six '
          f'configurations), CG captured {pooled.captured_b} and Newton {pooled.captured_a} on '
          f'the same starts: {pooled.flips.gained} / {pooled.flips.lost} flips to capture / to '
          f'failure, exact McNemar p = {pooled.flips.p_value:.2g}'
          in README)
  by = {}
  for controller in ('pid', 'smc'):
    by[controller] = compare.paired([k for k in keys if k[0] == controller], base, other)
  assert by['smc'].differ and not by['pid'].differ
  assert (f"SMC's {by['smc'].episodes} differ ({by['smc'].flips}), PID's do not "
          f"({by['pid'].flips})" in README)
  cells = {k[:2] for k in keys}
  results = {cell: compare.paired([k for k in keys if k[:2] == cell], base, other)
             for cell in cells}
  assert len(cells) == 6 and not any(r.differ for r in results.values())
  shell = results['smc', 'shell']
  assert (f'no configuration does on its own (SMC on the shell, '
          f'{100 * shell.captured_b / shell.episodes:.0f} % against '
          f'{100 * shell.captured_a / shell.episodes:.0f} %: {shell.flips})' in README)
