"""The screening table of the paper-fidelity readings, from committed screen results.

Run: `python studies/paper_fidelity/paper_screens.py` -> `results/paper_screens/screens.md`.

Each screen is `protocols/static_sphere_screen.toml`'s sample (every 5th start: an unbiased 40
of the 200, shell net, PID and SMC) run with one guidance variant; `legacy_r0` is the committed
full static_sphere run (the same starts, `studies/legacy_reading/results/static_sphere/`) and
`legacy_r1` the same starts moved by 1 um, so the flips between those two are the chaos band a
variant must beat. A variant's folder is `results/paper_screens/NAME/` (an exported
`episodes.jsonl`); rerun one with `python studies/paper_fidelity/paper_screens.py --run NAME`
(7-20 min on 2 cores) into `NAME.rerun/`. A rerun's episode ids may differ from the committed
ones where a preset has since absorbed an override (`smc.boundary = 0.05` is now part of
`improved`): ids name the overrides given, and `debris-suite compare` pairs episodes by what
they are, not by id.
"""

from __future__ import annotations

import argparse
import pathlib

from debris_suite.evaluation import compare

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE / 'results' / 'paper_screens'
BASE = HERE.parent / 'legacy_reading' / 'results' / 'static_sphere'  # The legacy full run.
# The first reading, `legacy` (no longer a preset), as `paper` with its fields reverted: the
# overrides its migrated records carry (studies/record_migration/).
LEGACY = {'fsm.envelop_spread_m': None, 'fsm.envelop_speed_m_s': None,
          'fsm.loss_distance_m': None, 'fsm.anchor_orienting': False,
          'pid.anti_windup': False, 'capture.contact_distance_m': None}
# Variant -> (guidance, dotted overrides), in the order they were screened.
VARIANTS = {
    'legacy_r1': ('paper', {**LEGACY, 'replicate': 1}),
    'paper_v2': ('paper', {'pid.anti_windup': False}),
    'paper_v2_aw': ('paper', {}),
    'paper_v2_literal': ('paper', {'pid.per_unit_mass': False, 'smc.per_unit_mass': False}),
    'paper_v2_centroid': ('paper', {'fsm.capture_target': 'centroid'}),
    # The barycentre reading: the net's nodes alone instead of the net with its satellites.
    'paper_barycentre_net': ('paper', {'capture.barycentre': 'net'}),
    # The net's side (the paper gives none; ours is 12 m) against the 8 m rule: a 12 m net
    # centred on the bus cannot bring its corners within 8 m (`studies/spread_rule/`).
    'paper_side_14': ('paper', {'net.side_length_m': 14.0}),
    # The capture phase's closing point in the paper's words: "upon contact, the satellites'
    # centroid is determined by their mean position, and they are propelled toward such a
    # centroid" (latched at contact), against Envisat's centre of mass (`paper`'s 'debris').
    'paper_contact_centroid': ('paper', {'fsm.capture_target': 'contact_centroid'}),
    # "the four satellites within 8 m of each other" measured between neighbours along the
    # net's edge (the corner quadrilateral's sides) instead of every pair (its diagonals too).
    'paper_spread_adjacent': ('paper', {'capture.spread': 'adjacent'}),
    # The sliding-mode law as the paper prints it (the controller `smc_printed`), SMC only.
    'paper_smc_printed': ('paper', {}),
    'improved': ('improved', {'fsm.closing_timeout_s': None, 'fsm.retreat_m': 0.0,
                              'smc.boundary': 0.01}),
    'improved_v2': ('improved', {'smc.boundary': 0.01}),
    'improved_v3_smc': ('improved', {'smc.boundary': 0.05}),  # Then the preset's value.
    # The SMC switching gain K and boundary sigma under `improved` (SMC only), against the
    # 1 kg target: K 0.03 m/s^2 (improved_v3_smc) captured 40/40 with 1.22 kg.
    # They ran while `improved` had sigma 0.05 m/s, so that value is pinned here.
    'improved_smc_k01': ('improved', {'smc.switching': 0.01, 'smc.boundary': 0.05}),
    'improved_smc_k01_r1': ('improved', {'smc.switching': 0.01, 'smc.boundary': 0.05,
                                         'replicate': 1}),
    'improved_smc_k015': ('improved', {'smc.switching': 0.015, 'smc.boundary': 0.05}),
    'improved_smc_k02': ('improved', {'smc.switching': 0.02, 'smc.boundary': 0.05}),
    'improved_smc_b02': ('improved', {'smc.boundary': 0.2}),  # Now the preset's own value.
    'improved_smc_k02_b01': ('improved', {'smc.switching': 0.02, 'smc.boundary': 0.1}),
    # Another start set: 40 uniformly random directions (`start_set = "random"`).
    'random_legacy': ('paper', {**LEGACY, 'start_set': 'random'}),
    'random_improved': ('improved', {'start_set': 'random', 'smc.boundary': 0.05}),
    'random_improved_smc_b02': ('improved', {'start_set': 'random'}),  # sigma 0.2 (SMC only).
}
RANDOM_START_RANGE = (0, 40)
# Readings screened once `paper` was settled: judged against the full `paper` run's same starts.
PAPER_BASE = HERE / 'results' / 'static_sphere_paper'
AGAINST_PAPER = ('paper_barycentre_net', 'paper_side_14', 'paper_contact_centroid',
                 'paper_smc_printed', 'paper_spread_adjacent')
CONTROLLERS = {'paper_v2_aw': ('pid',), 'improved_v3_smc': ('smc',),  # Screens of one controller.
               'random_improved_smc_b02': ('smc',), 'paper_smc_printed': ('smc_printed',),
               **{name: ('smc',) for name in VARIANTS if name.startswith('improved_smc_')}}
# Screens of earlier states of the `paper` reading, kept as measured; the code that ran them
# is the commit named (their settings no longer exist as such).
HISTORY = {
    'paper_v1': '243e7fc: envelop-and-hold (7.5 m, 0.1 m/s), retry off target (1 m), '
                'anchored orienting; no hold release, MuJoCo contacts only',
    'paper_release': '947702d: paper_v1 and the hold released after 2 s without contact',
}


def run(name: str) -> None:
  """Runs one variant's screen into `NAME.rerun/` beside the committed one (resumable)."""
  from debris_suite.evaluation import protocol, sweep
  guidance, overrides = VARIANTS[name]
  base = protocol.load(HERE / 'protocols' / 'static_sphere_screen.toml')
  fixed = {**base.fixed, 'guidance': guidance, **overrides}
  grid = {key: values for key, values in base.grid.items() if key != 'replicate'}
  grid['controller'] = CONTROLLERS.get(name, grid['controller'])
  if name.startswith('random_'):
    grid['start'] = tuple(range(*RANDOM_START_RANGE))
  screen = protocol.Protocol(name, base.task, base.description, base.seed, fixed, grid,
                             base.path)
  sweep.evaluate(screen, ROOT / f'{name}.rerun', progress=True)


def _table(base, other, replicate=None) -> str:
  """`compare.table`, or the line saying why nothing pairs (another controller's screen)."""
  try:
    return compare.table(base, other, replicate)
  except compare.NothingPairsError as error:
    return f'Not compared: {error}.'


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('--run', choices=sorted(VARIANTS), help='run this screen first')
  args = parser.parse_args()
  if args.run:
    run(args.run)
  out = text()
  print(out)
  (ROOT / 'screens.md').write_text(out + '\n')


def text() -> str:
  """screens.md's text, from the committed screens."""
  base = compare.load(BASE)
  replicate = compare.load(ROOT / 'legacy_r1')
  lines = ['# Paper-fidelity screens (shell net, 40 starts: every 5th)', '',
           'Base: the committed full run (`legacy`), same starts. The replicate band is the '
           'number of outcomes that flip when those starts move by 1 um (`legacy_r1`).', '']
  titles = {name: f'guidance `{guidance}` {overrides or ""}'
            for name, (guidance, overrides) in VARIANTS.items()}
  titles.update({name: f'commit {text}' for name, text in HISTORY.items()})
  lattice = [n for n in VARIANTS if n != 'legacy_r1' and not n.startswith('random_')]
  for name in ('legacy_r1', *HISTORY, *lattice):
    folder = ROOT / name
    if not folder.exists():
      continue
    lines += [f'## {name}: {titles[name]}', '',
              _table(base, compare.load(folder), replicate), '']
  for name in AGAINST_PAPER:
    if (ROOT / name).exists() and PAPER_BASE.exists():
      lines += [f'## {name} against the full `paper` run (same 40 starts): {titles[name]}', '',
                _table(compare.load(PAPER_BASE), compare.load(ROOT / name)),
                '']
  if (ROOT / 'improved_smc_k01').exists() and (ROOT / 'improved_smc_k01_r1').exists():
    lines += ['## The chaos band under `improved`, K 0.01: the same starts moved by 1 um', '',
              _table(compare.load(ROOT / 'improved_smc_k01'),
                     compare.load(ROOT / 'improved_smc_k01_r1')), '']
  if (ROOT / 'random_legacy').exists() and (ROOT / 'random_improved').exists():
    lines += ['## Another start set: 40 random directions, `improved` against `legacy`', '',
              _table(compare.load(ROOT / 'random_legacy'),
                     compare.load(ROOT / 'random_improved')), '']
  if (ROOT / 'random_legacy').exists() and (ROOT / 'random_improved_smc_b02').exists():
    lines += ['## The same 40 random directions, `improved` with SMC sigma 0.2 (SMC only)', '',
              _table(compare.load(ROOT / 'random_legacy'),
                     compare.load(ROOT / 'random_improved_smc_b02')), '']
  return '\n'.join(lines)


if __name__ == '__main__':
  main()
