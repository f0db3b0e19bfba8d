"""The tumbling study's figures on its full runs, recomputed from the committed records (each
distinct episode once, `report.distinct`, where the README says so)."""

import pathlib

from debris_suite.evaluation import report, results, stats

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'tumbling'
README = ' '.join((STUDY / 'README.md').read_text().split())
NETS = ('edges', 'shell', 'elasticity')


def _distinct(name: str) -> list:
  return report.distinct(results.read(STUDY / 'results' / name))


def _captured(records) -> tuple:
  return sum(bool(r['metrics']['captured']) for r in records), len(records)


def _kg(records) -> float:
  spent = [r['metrics']['total_propellant_kg'] for r in records if r['metrics']['captured']]
  return sum(spent) / len(spent)


def _where(records, **params) -> list:
  return [r for r in records if all(float(r['params'][k]) == v if isinstance(v, float)
                                    else r['params'][k] == v for k, v in params.items())]


def _span(values, digits=1, sep='-') -> str:
  return f'{min(values):.{digits}f}{sep}{max(values):.{digits}f}'


def test_improved_over_the_full_grid():
  records = _distinct('tumbling_improved')
  won, n = _captured(records)
  assert f'{won} of {n} captured, {stats.format_rate(won, n)}' in README
  cells = {(c, net): _where(records, controller=c, net=net) for c in ('pid', 'smc')
           for net in NETS}
  rates = [100 * _captured(v)[0] / len(v) for v in cells.values()]
  assert f'per cell {_span(rates)} %' in README
  lowest = min(cells.values(), key=lambda v: _captured(v)[0])
  assert f'(the lowest interval {stats.format_rate(*_captured(lowest)).split(" ", 2)[2]})' in README
  spins = sorted({float(r['params']['spin_deg_s']) for r in records})
  per_rate = [100 * _captured(v)[0] / len(v) for c in ('pid', 'smc') for s in spins
              for v in [_where(records, controller=c, spin_deg_s=s)]]
  assert (f'at every spin rate {min(per_rate):.1f}-{max(per_rate):.0f} % for each controller'
          in README)
  lows = [stats.wilson_interval(*_captured(v))[0] for c in ('pid', 'smc') for s in spins
          for v in [_where(records, controller=c, spin_deg_s=s)]]
  assert f"(each rate's interval from {100 * min(lows):.1f} % or higher)" in README
  kg = [_kg(v) for v in cells.values()]
  assert f'{_span(kg, 2)} kg per capture per cell ({_kg(records):.2f} over the grid)' in README
  times = [sum(r['metrics']['time_to_capture_s'] for r in v if r['metrics']['captured']) /
           _captured(v)[0] for v in cells.values()]
  assert f'{_span(times, 0)} s to capture' in README
  every = [r for r in results.read(STUDY / 'results/tumbling_improved')
           if r['params']['controller'] == 'pid' and r['params']['net'] == 'shell']
  assert f'PID on the shell net spends {_kg(every):.2f} kg per capture' in README


def test_paper_over_the_full_grid():
  every = results.read(STUDY / 'results/tumbling_paper')
  for controller in ('pid', 'smc'):
    edges, shell, membrane = (stats.format_rate(*_captured(_where(
        every, controller=controller, net=net))) for net in NETS)
    assert (f'{controller.upper()}: edges {edges}, shell {shell}, membrane {membrane};'
            in README)
  records = _distinct('tumbling_paper')
  cells = {(c, net): _where(records, controller=c, net=net) for c in ('pid', 'smc')
           for net in NETS}
  for controller in ('pid', 'smc'):
    rates = ' / '.join(stats.format_rate(*_captured(cells[(controller, n)])) for n in NETS)
    assert f'{controller.upper()} {rates}' in README
  pid = {s: _captured(_where(records, controller='pid', spin_deg_s=s))
         for s in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)}
  assert all(pid[s][0] == pid[s][1] for s in (0.0, 0.5, 1.0))
  assert f'({stats.format_rate(*pid[0.0])} each)' in README
  later = [100 * pid[s][0] / pid[s][1] for s in (1.5, 2.0, 2.5, 3.0)]
  assert f'then {_span(later)} % from 1.5 deg/s' in README
  assert pid[1.5] == pid[2.5] and 100 * pid[1.5][0] / pid[1.5][1] == min(later)
  assert f'({stats.format_rate(*pid[1.5])} at 1.5 and at 2.5 deg/s)' in README
  smc = {s: _captured(_where(records, controller='smc', spin_deg_s=s)) for s in pid}
  assert (f'It stays at {_span([100 * w / n for w, n in smc.values()])} % at every spin rate'
          in README)
  assert f'({stats.format_rate(*smc[3.0])} at 3 deg/s)' in README
  paper_cells = {c: [100 * _captured(v)[0] / len(v) for k, v in cells.items() if k[0] == c]
                 for c in ('pid', 'smc')}
  assert (f'(PID {_span(paper_cells["pid"])} %, SMC {_span(paper_cells["smc"])} %, '
          f'{_span([_kg(v) for v in cells.values()], 2)} kg)') in README


def test_paper_by_alpha_at_one_degree_per_second_or_more():
  records = [r for r in _distinct('tumbling_paper') if float(r['params']['spin_deg_s']) >= 1.0]
  def rate(controller, alpha):
    return stats.format_rate(*_captured(_where(records, controller=controller, alpha_deg=alpha)))
  assert (f'PID captures {rate("pid", 0.0)} at alpha 0 and {rate("pid", 15.0)} at 15 deg, and '
          f'{rate("pid", 90.0)} at 90 deg; SMC {rate("smc", 0.0)} at alpha 0 and '
          f'{rate("smc", 90.0)} at 90 deg') in README


def test_improved_off_the_grid_and_its_replicate():
  off = _distinct('tumbling_improved_off_grid')
  won, n = _captured(off)
  assert (f'{won} of {n} captured, {stats.format_rate(won, n)}, {_kg(off):.2f} kg per capture '
          f'(SMC on edges {_kg(_where(off, controller="smc", net="edges")):.2f} kg') in README
  assert f'PID on the membrane {_kg(_where(off, controller="pid", net="elasticity")):.2f})' \
      in README
  grid = [r for r in _distinct('tumbling_improved') if float(r['params']['spin_deg_s']) >= 1.0]
  g_won, g_n = _captured(grid)
  assert f'spins of 1 deg/s and more give {g_won} of {g_n}, {stats.format_rate(g_won, g_n)}' \
      in README
  import scipy.stats  # pylint: disable=import-outside-toplevel
  p = scipy.stats.fisher_exact([[won, n - won], [g_won, g_n - g_won]]).pvalue
  assert f'(two-sided Fisher test, p = {p:.2g})' in README
  low = _where(off, alpha_deg=7.5)
  assert {float(r['params']['alpha_deg']) for r in off if not r['metrics']['captured']} == {7.5}
  assert f'captures {_captured(low)[0]} of {len(low)}, {stats.format_rate(*_captured(low))}' \
      in README
  at = {a: _captured(_where(_distinct('tumbling_improved'), alpha_deg=a)) for a in (0.0, 15.0)}
  assert (f'against {at[0.0][0]} of {at[0.0][1]} at alpha 0 and {at[15.0][0]} of {at[15.0][1]} '
          'at alpha 15 on the grid') in README
  rest = [r for r in off if float(r['params']['alpha_deg']) > 7.5]
  assert f'alphas 37.5-82.5 capture {_captured(rest)[0]} of {len(rest)}' in README
  again = _distinct('tumbling_improved_alpha7p5_replicate')
  def key(record):
    p = record['params']
    return p['controller'], p['net'], p['spin_deg_s'], p['beta_deg']
  before = {key(r): bool(r['metrics']['captured']) for r in low}
  after = {key(r): bool(r['metrics']['captured']) for r in again}
  flipped = sum(before[k] != after[k] for k in after)
  assert (f'{_captured(again)[0]} of {len(again)} captured, and {flipped} of the 36 outcomes '
          'flip') in README
  pooled = _captured(low)[0] + _captured(again)[0]
  assert (f'alpha 7.5 captures {pooled} of 72, {stats.format_rate(pooled, 72)}, with a chaos '
          f'band of {flipped} in 36') in README
  assert (f'its captures take {_kg(low):.2f} and {_kg(again):.2f} kg each in the two runs'
          in README)
  assert f'off-grid sample\'s {_captured(rest)[0]} captures take {_kg(rest):.2f} kg' in README
  grid_all = _distinct('tumbling_improved')
  assert (f'({_kg(_where(grid_all, alpha_deg=0.0)):.2f} kg per capture at alpha 0, '
          f'{_kg(_where(grid_all, alpha_deg=15.0)):.2f} kg at alpha 15)') in README


def test_the_long_axis_paragraph_is_the_records():
  long_axis = _distinct('tumbling_paper_long_axis')
  major = [r for r in _distinct('tumbling_paper') if r['params']['net'] == 'shell']
  def by_alpha(records, controller):
    alphas = sorted({float(r['params']['alpha_deg']) for r in records})
    return {a: _captured(_where(records, controller=controller, alpha_deg=a)) for a in alphas}
  pid, smc = by_alpha(long_axis, 'pid'), by_alpha(long_axis, 'smc')
  assert all(pid[a][0] == pid[a][1] for a in pid if a <= 45)
  high = [100 * pid[a][0] / pid[a][1] for a in pid if a >= 60]
  assert f'PID captured every episode at alpha 0-45 deg and {_span(high)} % at 60-90 deg' in README
  assert all(smc[a][0] == smc[a][1] for a in smc if a <= 75)
  assert f'SMC captured every episode up to 75 deg and {stats.format_rate(*smc[90.0])}' in README
  m_pid, m_smc = by_alpha(major, 'pid'), by_alpha(major, 'smc')
  assert all(m_pid[a][0] == m_pid[a][1] for a in m_pid if a >= 75)
  assert (f'PID gets {100 * m_pid[0.0][0] / m_pid[0.0][1]:.1f} % at alpha 0 and 100 % at 75-90 '
          f'deg, and SMC {100 * m_smc[0.0][0] / m_smc[0.0][1]:.1f} % at alpha 0') in README
  spins = sorted({float(r['params']['spin_deg_s']) for r in long_axis})
  rates = {c: [100 * w / n for s in spins
               for w, n in [_captured(_where(long_axis, controller=c, spin_deg_s=s))]]
           for c in ('pid', 'smc')}
  assert (f'PID captures {min(rates["pid"]):.0f}-{max(rates["pid"]):.0f} % and SMC '
          f'{min(rates["smc"]):.0f}-{max(rates["smc"]):.0f} % at every spin rate') in README


def test_improveds_three_failures_are_their_traces():
  import trace_tables  # pylint: disable=import-outside-toplevel
  folder = STUDY / 'results' / 'tumbling_improved'
  rows = trace_tables.table(folder / 'pid_failures.md') + trace_tables.table(
      folder / 'smc_failures.md')
  failed = [r for r in _distinct('tumbling_improved') if not r['metrics']['captured']]
  assert len(rows) == len(failed) == 3 and {row['over'] for row in rows} == {'broadside'}
  along = trace_tables.column(rows, 'net centre along the bus m')
  assert f'(its centre {trace_tables.span(along, absolute=True)} m from the bus\'s middle)' \
      in README
  contact = [100 * v for v in trace_tables.column(rows, 'contact')]
  assert f'in contact {trace_tables.span(contact, ".0f")} % of the capture phase' in README
  speed = trace_tables.column(rows, 'relative speed m/s')
  within = [100 * v for v in trace_tables.column(rows, 'speeds within 0.1 m/s')]
  assert (f'(relative speed {trace_tables.span(speed, ".2f")} m/s, within 0.1 m/s '
          f'{trace_tables.span(within, ".0f")} % of the time)') in README
  closest = trace_tables.column(rows, 'spread m min / mean', 0)
  assert f'({trace_tables.span(closest)} m at their closest)' in README
  assert set(trace_tables.column(rows, 'satellites within 8 m')) == {0.0}
  retries = {r['params']['controller']: r['metrics']['retries'] for r in failed
             if r['params']['controller'] == 'pid'}
  assert retries == {'pid': 4} and "PID's episode retries four times and ends capturing" in README
