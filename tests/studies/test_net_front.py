"""`studies/net_stretch/front.py`: the `edges` work-precision front is what its committed
records and the side-by-side bench make of it, and its paired test counts flips each way."""

import pathlib

import pytest

from scripts import load

ROOT = pathlib.Path(__file__).resolve().parents[2]
front = load(ROOT / 'studies' / 'net_stretch' / 'front.py')


def test_the_committed_front_is_what_the_records_and_the_bench_give():
  committed = (ROOT / 'studies' / 'net_stretch' / 'results' / 'front.md').read_text()
  assert committed == '\n'.join(front.all_lines()) + '\n'


def test_the_paired_test_counts_each_direction_and_gives_the_exact_p():
  base = {('pid', 0): True, ('pid', 10): False, ('smc', 0): False, ('smc', 10): True}
  other = {('pid', 0): False, ('pid', 10): True, ('smc', 0): True, ('smc', 10): True}
  to_capture, to_failure, p = front.paired(base, other)
  assert (to_capture, to_failure) == (2, 1)
  assert p == pytest.approx(1.0)  # 2 against 1 of 3 discordant pairs: p = 1.
  assert front.paired(base, base) == (0, 0, 1.0)
  many = {(c, s): False for c in ('pid', 'smc') for s in range(10)}
  assert front.paired(many, {k: True for k in many})[2] == pytest.approx(2 * 0.5 ** 20)


def test_the_study_readme_quotes_the_front():
  text = (ROOT / 'studies' / 'net_stretch' / 'README.md').read_text()
  for marker, lines in (('front', front.readme_block()),
                        ('tumbling', front.tumbling_readme_block()), ('nets', front.nets_block())):
    block = text.split(f'<!-- {marker} -->\n')[1].split(f'\n<!-- /{marker} -->')[0]
    assert block.splitlines() == lines
  bench, _ = front._bench()  # pylint: disable=protected-access
  for runner in ('composer', 'batch, 1 thread'):
    assert f"{bench['stiff_10ms'][runner]['wall_ratio']:.2f}x" in text
  committed = (ROOT / 'studies' / 'net_stretch' / 'results' / 'front.md').read_text()
  pooled = committed.split('is `stiff_10ms`: ')[1].split(' %')[0]
  assert f'to {float(pooled):.2f} % pooled' in text


def test_the_study_readme_quotes_the_whip_from_its_results():
  """Section 4's whip figures (start 120) are `results/whip.md`'s."""
  text = ' '.join((ROOT / 'studies' / 'net_stretch' / 'README.md').read_text().split())
  rows = {}
  for line in (ROOT / 'studies' / 'net_stretch' / 'results' / 'whip.md').read_text().splitlines():
    if line.startswith('| mujoco_20ms') or line.startswith('| stiff_'):
      cells = [cell.strip() for cell in line.strip('|').split('|')]
      strain, speed = cells[1].split(' / ')  # Start 120, the first column.
      rows[cells[0]] = (float(strain.split()[0]), float(speed.split()[0]))
  old, stiff, fine = rows['mujoco_20ms'], rows['stiff_20ms'], rows['stiff_2p5ms']
  assert (f'{stiff[0]:.1f} against {old[0]:.1f} % on that start, {stiff[1]:.1f} against '
          f'{old[1]:.1f} m/s') in text
  assert f'as fast ({fine[1]:.1f} m/s) and the strain {fine[0]:.2f} %' in text


def test_section_4s_prose_is_the_front():
  """The pick's paragraph: episode lengths, the pooled median and largest strain before and
  at the pick, its flips and the replicate's, all from `front_points`."""
  text = ' '.join((ROOT / 'studies' / 'net_stretch' / 'README.md').read_text().split())
  points = {point.name: point for point in front.front_points()}
  before, pick = points['mujoco_20ms'], points['stiff_10ms']
  sooner = 100 * (1 - pick.mean_length_s / before.mean_length_s)
  assert (f'{sooner:.0f} % sooner on this sample ({pick.mean_length_s:.1f} against '
          f'{before.mean_length_s:.1f} s), hence {pick.per_episode_ratio:.2f}x per '
          'episode') in text
  largest = {name: max(max(p.strains['pid']), max(p.strains['smc'])) for name, p in
             (('before', before), ('pick', pick))}
  fold = before.pooled_median / pick.pooled_median
  assert (f'the median falls {fold:.1f}-fold ({before.pooled_median:.2f} to '
          f'{pick.pooled_median:.2f} % pooled;') in text
  assert f'the largest from {largest["before"]:.1f} to {largest["pick"]:.1f} %' in text
  to_capture, to_failure, p = pick.flips
  outcomes = front._base_outcomes  # pylint: disable=protected-access
  replicate = front.paired(outcomes(front.BASE),
                           outcomes(front.BASE.with_name(front.BASE.name + '_r1')))
  assert (f'({to_capture} / {to_failure} flips, p = {p:.2f}, against the replicate\'s '
          f'{replicate[0]} / {replicate[1]})') in text
  assert f'for {pick.per_episode_ratio:.2f}x per episode' in text
  assert f'per simulated second it is over it ({pick.composer_ratio:.2f}x)' in text
