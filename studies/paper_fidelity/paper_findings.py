"""The paper's qualitative findings, checked on committed full runs.

Run: `python studies/paper_fidelity/paper_findings.py [FOLDER ...]` ->
`studies/paper_fidelity/paper_findings.md` (default folders: every committed full run of
`DEFAULT_RUNS` found in a study's `results/`: `static_sphere`
(legacy), `static_sphere_paper` and its 1 um replicate `static_sphere_paper_r1`,
`static_sphere_paper_spread_adjacent` (the 8 m rule between neighbours) and its SMC
replicate, `static_sphere_array_offset` (the solar array raised 1.3 m, a sensitivity run),
its 1 um replicate and `static_sphere_array_offset_down` (lowered 1.3 m),
`static_sphere_improved`, `static_sphere_10m`, the random start set, the tumbling runs).

The paper's findings ("Results", static case), one table each:
1. SMC captures more often than PID, in every material.
2. More compliance captures more often: edges < shell < elasticity ("the Saint-Venant
   formulation reaching up to 100 %").
3. SMC is slower than PID and meets Envisat with a larger effective area.
4. SMC is much slower "when approaching Envisat from above and from the sides", less so from
   below (the paper attributes this to the solar array): the table's last row is SMC's mean
   time to capture less PID's, per band, with a 95 % normal interval (unequal variances).

The tumbling findings ("Results", tumbling case), for a run of `tumbling_capture` episodes:
5. PID keeps a much higher capture rate than SMC "for all scenarios tested"; its drop with
   the spin rate appears "only for tumbling speeds above 2 deg/s", SMC's "as early as 1 deg/s".
6. Both struggle when the spin axis is perpendicular to the approach (alpha near 90 deg).

Rates carry 95 % Wilson intervals; means of time and area carry a 95 % normal interval
(1.96 standard errors). "Above" is a start direction more than 30 deg above Envisat's
horizontal plane (unit z > 0.5), "below" more than 30 deg under it, "sides" the rest.
"""

from __future__ import annotations

import argparse
import collections
import math
import pathlib

from debris_suite.evaluation import compare, stats
from debris_suite.evaluation.compare import BANDS, band
from debris_suite.evaluation.report import distinct

HERE = pathlib.Path(__file__).resolve().parent
STUDIES = HERE.parent  # Each study's results are in studies/<study>/results/<run>/.
DEFAULT_RUNS = ('static_sphere', 'static_sphere_paper', 'static_sphere_paper_r1',
                'static_sphere_paper_spread_adjacent', 'static_sphere_paper_spread_adjacent_r1',
                'static_sphere_array_offset', 'static_sphere_array_offset_r1',
                'static_sphere_array_offset_down', 'static_sphere_improved',
                'static_sphere_improved_v1', 'static_sphere_10m', 'static_sphere_random_sample',
                'tumbling_paper', 'tumbling_paper_long_axis')
# A run shown again on the nets of another (its same cells): the major-axis tumbling run on
# the long-axis run's shell net; the array-offset run's baseline and its replicate on edges.
SAME_CELLS = (('tumbling_paper', 'tumbling_paper_long_axis'),
              ('static_sphere_paper_spread_adjacent', 'static_sphere_array_offset'),
              ('static_sphere_paper_spread_adjacent_r1', 'static_sphere_array_offset'))
NETS = ('edges', 'shell', 'elasticity')
CONTROLLERS = ('pid', 'smc')


def committed_runs(name: str) -> list:
  """The committed results folders of a run, in every study that holds one (the headline's
  live run and an older study's run of the same protocol are both shown)."""
  return [found.parent for found in sorted(STUDIES.glob(f'*/results/{name}/episodes.jsonl'))]


def _label(folder: pathlib.Path) -> str:
  return f'{folder.parents[1].name}/{folder.name}'  # study/run


def _mean_and_error(values) -> tuple[float, float]:
  """The mean of two or more values and its squared standard error."""
  mean = sum(values) / len(values)
  return mean, sum((v - mean) ** 2 for v in values) / (len(values) - 1) / len(values)


def _mean(values) -> str:
  """'mean [low, high]' with a 95 % normal interval, or '-' for no values."""
  if not values:
    return '-'
  if len(values) < 2:
    return f'{sum(values) / len(values):.1f}'
  mean, error2 = _mean_and_error(values)
  half = 1.96 * math.sqrt(error2)
  return f'{mean:.1f} [{mean - half:.1f}, {mean + half:.1f}]'


def _difference(values, others) -> str:
  """'mean(values) - mean(others) [low, high]', a 95 % normal interval with unequal variances
  (1.96 standard errors of the difference), or '-'."""
  if len(values) < 2 or len(others) < 2:
    return '-'
  (a, error2_a), (b, error2_b) = _mean_and_error(values), _mean_and_error(others)
  half = 1.96 * math.sqrt(error2_a + error2_b)
  return f'{a - b:+.1f} [{a - b - half:+.1f}, {a - b + half:+.1f}]'


def _rate(records) -> str:
  if not records:
    return '-'  # Not run.
  return stats.format_rate(sum(bool(r['metrics']['captured']) for r in records), len(records))


def findings(name: str, records: list) -> list:
  """Markdown lines of the four findings for one run's records."""
  by = collections.defaultdict(list)
  for record in records:
    p = record['params']
    by[p['controller'], p['net']].append(record)
    by[p['controller'], None].append(record)
    by[None, p['net']].append(record)
    by[p['controller'], band(record['metrics']['start_position_m'])].append(record)
  captured = lambda rs: [r for r in rs if r['metrics']['captured']]  # noqa: E731
  lines = [f'## {name} ({len(records)} episodes)', '',
           '1-2. Capture rate by controller and material:', '',
           '| controller | ' + ' | '.join(NETS) + ' | all |', '|---' * (len(NETS) + 2) + '|']
  for controller in CONTROLLERS:
    lines.append(f'| {controller.upper()} | ' + ' | '.join(
        _rate(by[controller, net]) for net in NETS) + f' | {_rate(by[controller, None])} |')
  lines.append('| both | ' + ' | '.join(_rate(by[None, net]) for net in NETS) + ' | |')
  lines += ['', '3. Captures only: time to capture and effective area at first contact:', '',
            '| controller | captures | time to capture s | effective area m^2 |',
            '|---|---|---|---|']
  for controller in CONTROLLERS:
    won = captured(by[controller, None])
    lines.append(f'| {controller.upper()} | {len(won)} | '
                 f'{_mean([r["metrics"]["time_to_capture_s"] for r in won])} | '
                 f'{_mean([r["metrics"]["effective_area_m2"] for r in won])} |')
  lines += ['', '4. By start direction (all materials): capture rate and time to capture s:', '',
            '| controller | ' + ' | '.join(f'{b} captured | {b} time s' for b in BANDS) + ' |',
            '|---' * (2 * len(BANDS) + 1) + '|']
  for controller in CONTROLLERS:
    cells = []
    for b in BANDS:
      group = by[controller, b]
      cells += [_rate(group),
                _mean([r['metrics']['time_to_capture_s'] for r in captured(group)])]
    lines.append(f'| {controller.upper()} | ' + ' | '.join(cells) + ' |')
  times = {key: [r['metrics']['time_to_capture_s'] for r in captured(by[key])]
           for key in by}
  lines.append('| SMC - PID | ' + ' | '.join(
      f' | {_difference(times.get(("smc", b), []), times.get(("pid", b), []))}'
      for b in BANDS) + ' |')
  return lines + ['']


def _axis(values) -> list:
  return sorted({float(v) for v in values})


def tumbling_findings(name: str, records: list) -> list:
  """Markdown lines of the tumbling findings (5, 6) for one run's records.

  At alpha 0 the four betas are one episode: it is counted once (`distinct`).
  """
  run = len(records)
  records = distinct(records)
  by = collections.defaultdict(list)
  for record in records:
    p = record['params']
    by[p['controller'], float(p['spin_deg_s'])].append(record)
    by[p['controller'], float(p['spin_deg_s']), float(p['alpha_deg'])].append(record)
    by[p['controller'], None, float(p['alpha_deg'])].append(record)
  spins = _axis(r['params']['spin_deg_s'] for r in records)
  alphas = _axis(r['params']['alpha_deg'] for r in records)
  nets = sorted({r['params']['net'] for r in records}, key=NETS.index)
  controllers = [c for c in CONTROLLERS if by[c, spins[0]]]
  header = lambda first, values, unit: (  # noqa: E731
      [f'| {first} | ' + ' | '.join(f'{v:g} {unit}' for v in values) + ' |',
       '|---' * (len(values) + 1) + '|'])
  lines = [f'## {name} ({run} episodes, {len(records)} distinct: at alpha 0 every beta runs '
           f'the same episode, counted once; nets: {", ".join(nets)})', '',
           '5. Capture rate by spin rate (all alpha, beta and materials run):', '',
           *header('controller', spins, 'deg/s')]
  for controller in controllers:
    lines.append(f'| {controller.upper()} | ' + ' | '.join(
        _rate(by[controller, spin]) for spin in spins) + ' |')
  lines += ['', '6. Capture rate by alpha, the spin axis from the approach direction (all '
            'spin rates, beta and materials run; then spin rates of 1 deg/s and more):', '',
            *header('controller, spin', alphas, 'deg')]
  for controller in controllers:
    lines.append(f'| {controller.upper()}, all | ' + ' | '.join(
        _rate(by[controller, None, alpha]) for alpha in alphas) + ' |')
    lines.append(f'| {controller.upper()}, >= 1 deg/s | ' + ' | '.join(
        _rate([r for spin in spins if spin >= 1.0 for r in by[controller, spin, alpha]])
        for alpha in alphas) + ' |')
  return lines + ['']


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('folders', nargs='*', help='results folders (default: the committed runs)')
  parser.add_argument('--out', default=str(HERE / 'paper_findings.md'))
  args = parser.parse_args()
  text = findings_text([pathlib.Path(f) for f in args.folders])
  pathlib.Path(args.out).write_text(text)
  print(text)


def findings_text(folders=()) -> str:
  """paper_findings.md's text for `folders` (default: the committed runs)."""
  folders = list(folders) or [folder for name in DEFAULT_RUNS for folder in committed_runs(name)]
  lines = ['# The paper\'s qualitative findings on full runs', '',
           'From `python studies/paper_fidelity/paper_findings.py` (see its docstring for the '
           'definitions).', '']
  loaded = {}
  for folder in folders:
    records = loaded[folder] = list(compare.load(folder).values())
    tumbling = [r for r in records if r['task'] == 'tumbling_capture']
    lines += (tumbling_findings(_label(folder), tumbling) if tumbling
              else findings(_label(folder), records))
  for run, other in SAME_CELLS:  # Within one study.
    for folder in loaded:
      if folder.name == run and folder.parent / other in loaded:
        nets = {r['params']['net'] for r in loaded[folder.parent / other]}
        same = [r for r in loaded[folder] if r['params']['net'] in nets]
        show = tumbling_findings if same and same[0]['task'] == 'tumbling_capture' else findings
        lines += show(f'{_label(folder)} on the nets of {other}', same)
  return '\n'.join(lines)


if __name__ == '__main__':
  main()
