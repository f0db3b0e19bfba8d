"""The propellant-phases README's figures: the runs' propellant per capture from the
committed records, and the phase split from `propellant_phases.md` (written by
`propellant_phases.py`, which reruns episodes, so it is read here, not regenerated), whose
episodes are the committed records' own (issue 36: "2.27 kg with the spread between
neighbours" was the mean of PID's and SMC's means; over the run's captures it is 2.26)."""

import decimal
import math
import pathlib
import re
import statistics

from debris_suite.evaluation import report, results

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'propellant_phases'
PAPER = ROOT / 'studies' / 'paper_fidelity' / 'results'
README = ' '.join((STUDY / 'README.md').read_text().split())
PHASES = (STUDY / 'propellant_phases.md').read_text()


def _kg(records) -> float:
  return statistics.mean(r['metrics']['total_propellant_kg'] for r in records
                         if r['metrics']['captured'])


def _half_up(text: str, places: int = 0) -> str:
  """A table's printed value rounded as a reader rounds it (28.5 -> 29)."""
  return str(decimal.Decimal(text).quantize(decimal.Decimal(1).scaleb(-places),
                                            rounding=decimal.ROUND_HALF_UP))


def _section(controller: str):
  """(captured, episodes, kg per capture, rows by phase) of `propellant_phases.md`."""
  head = re.search(rf'## {controller}: (\d+) of (\d+) captured, ([\d.]+) kg per capture', PHASES)
  body = PHASES[head.end():].split('## ')[0]
  rows = {}
  for line in body.splitlines()[3:]:
    cells = [c.strip() for c in line.strip('|').split('|')]
    if len(cells) == 5:
      rows[cells[0]] = dict(kg=cells[1], share=cells[2].rstrip('%'), s=cells[3], thrust=cells[4])
  return int(head[1]), int(head[2]), head[3], rows


def test_the_runs_propellant_per_capture():
  paper = results.read(PAPER / 'static_sphere_paper')
  adjacent = results.read(PAPER / 'static_sphere_paper_spread_adjacent')
  improved = results.read(ROOT / 'studies/improved_guidance/results/static_sphere_improved')
  paper_kg, adjacent_kg, improved_kg = (f'{_kg(r):.2f}' for r in (paper, adjacent, improved))
  assert (paper_kg, adjacent_kg) == ('2.44', '2.26')
  assert f'({paper_kg} kg; {adjacent_kg} kg with the 8 m rule between neighbours)' in README
  assert (f'{paper_kg} kg per capture under `paper` and {adjacent_kg} kg with the spread '
          f'between neighbours' in README)
  assert f'`improved` spends {improved_kg} kg' in README


def test_the_paper_gains_and_smc_times():
  gains = results.read(PAPER / 'static_sphere_paper')[0]['settings']['task']['pid_gains']
  zeta = gains['kd'] / (2 * math.sqrt(gains['kp']))  # Per unit mass: x'' + kd x' + kp x.
  assert gains['per_unit_mass'] and f'the PID rings (damping ratio {zeta:.3f})' in README
  times = [row['mean_time_to_capture_s'] for name in ('static_sphere_paper',
                                                      'static_sphere_paper_spread_adjacent')
           for row in report.summary(results.read(PAPER / name)) if row['controller'] == 'smc']
  low, high = (round(min(times), -1), round(max(times), -1))  # Cells' means, to tens.
  assert f"SMC's captures take {low:.0f}-{high:.0f} s" in README


def test_the_phase_split():
  adjacent = results.read(PAPER / 'static_sphere_paper_spread_adjacent')
  sections = {}
  for controller in ('PID', 'SMC'):
    captured, episodes, kg, rows = _section(controller)
    sample = [r for r in adjacent if r['params']['controller'] == controller.lower()
              and r['params']['start'] % 20 == 0]
    # The script's episodes are the committed run's own: the same captures and propellant.
    assert (captured, episodes) == (sum(r['metrics']['captured'] for r in sample), len(sample))
    assert kg == f'{_kg(sample):.2f}'
    sections[controller] = captured, episodes, kg, rows
  (pid_n, pid_of, pid_kg, pid), (smc_n, smc_of, smc_kg, smc) = sections['PID'], sections['SMC']
  assert (f'{pid_n} of {pid_of} PID and {smc_n} of {smc_of} SMC episodes captured' in README)
  closing = pid['capturing, closing']
  assert (f'PID spends {pid_kg} kg per capture, {closing["share"]} % of it closing '
          f'({_half_up(closing["s"])} s at {closing["thrust"]} N per satellite' in README)
  assert f'lasts {pid["capturing, held"]["s"]} s' in README
  def phase(name):
    row = smc[name]
    return f'{row["share"]} % {{}} ({_half_up(row["s"])} s at {row["thrust"]} N)'
  assert (f'SMC spends {smc_kg} kg, {phase("orienting").format("orienting")}, '
          f'{phase("approaching").format("approaching")} and '
          f'{phase("capturing, closing").format("closing")}, '
          f'{smc["capturing, held"]["share"]} % held' in README)
