"""The failure-anatomy README's figures: the failures' counts and retries from the committed
records, and every range it quotes from the committed trace tables (`trace_failures.py`'s
outputs, which rerun episodes and so are not regenerated here) read back from those tables
(issue 36: the retries were first "all with no retry"; 5 of the 26 retry)."""

import collections
import pathlib

from debris_suite.evaluation import report, results

from trace_tables import column as _column, span as _range, table as _table

ROOT = pathlib.Path(__file__).parents[2]
PAPER = ROOT / 'studies' / 'paper_fidelity' / 'results'
TUMBLING = ROOT / 'studies' / 'tumbling' / 'results'
README = ' '.join((ROOT / 'studies' / 'failure_anatomy' / 'README.md').read_text().split())


def _bullet(start: str) -> str:
  """The README's findings bullet that begins with `start`."""
  assert README.count(f'- **{start}') == 1, start
  return README.split(f'- **{start}')[1].split(' - **')[0]


def _failed(folder, keep=lambda p: True, distinct=False):
  records = results.read(folder)
  records = report.distinct(records) if distinct else records
  return [r for r in records if keep(r['params']) and not r['metrics']['captured']]


def _controller(name):
  return lambda p: p['controller'] == name


def test_why_smc_falls_short_under_paper():
  failed = _failed(PAPER / 'static_sphere_paper', _controller('smc'))
  retries = collections.Counter(r['metrics']['retries'] for r in failed)
  assert {r['metrics']['phase'] for r in failed} == {'capturing'}
  text = _bullet('Why SMC falls short under `paper`.')
  assert (f'All {len(failed)} SMC failures end in the capture phase, {retries[0]} with no '
          f'retry, {retries[1]} after one and {retries[2]} after two (median 0)' in text)
  assert sum(retries.values()) == retries[0] + retries[1] + retries[2]
  rows = _table(PAPER / 'static_sphere_paper/smc_failures.md')
  assert len(rows) == 4 and {row['from'] for row in rows} == {'above', 'below', 'sides'}
  assert 'Four were traced' in text and f'(4 of {len(failed)} SMC' in README
  assert len(_table(PAPER / 'static_sphere_paper/smc_captures.md')) == 8
  assert '`smc_captures.md` (8 captures' in README
  contact = [100 * v for v in _column(rows, 'contact')]
  assert f'the net touched Envisat ({_range(contact, ".0f")} % of steps)' in text
  assert max(_column(rows, 'relative speed m/s')) <= 0.002  # "about 1 mm/s"
  assert 'the relative barycentre speed was about 1 mm/s' in text
  thrust = _column(rows, 'thrust N per satellite')
  assert f'the corners pressed at {_range(thrust, ".0f")} N each' in text
  assert set(_column(rows, 'satellites within 8 m')) == {0.0}
  spread = _column(rows, 'spread m min / mean', 0) + _column(rows, 'spread m min / mean', 1)
  assert f'their spread held at {_range(spread, ".2f")} m' in text
  assert {row['over'] for row in rows} == {'broadside'}
  along = _column(rows, 'net centre along the bus m')
  assert (f'All four failures lie broadside, {_range(along, ".2f", absolute=True)} m from the '
          f'bus\'s '
          f'middle' in text)


def test_a_14_m_net():
  rows = _table(PAPER / 'static_sphere_paper_side_14/smc_failures.md')
  failed = _failed(PAPER / 'static_sphere_paper_side_14', _controller('smc'))
  assert (len(rows), len(failed)) == (4, 13)
  text = _bullet('A 14 m net')
  assert {row['over'] for row in rows} == {'broadside'}
  along = _column(rows, 'net centre along the bus m')
  assert f'all lie broadside on the bus, {_range(along, absolute=True)} m from its middle' in text
  speed = max(_column(rows, 'relative speed m/s'))
  assert f'(relative speed at most {1000 * speed:.0f} mm/s)' in text
  thrust = _column(rows, 'thrust N per satellite')
  assert (min(thrust), max(thrust)) == (11.5, 13.0)
  assert 'the corners pressing at 11.5-13 N each' in text
  spread = _column(rows, 'spread m min / mean', 0) + _column(rows, 'spread m min / mean', 1)
  assert f'the satellites {_range(spread)} m apart, never within 8 m' in text
  assert set(_column(rows, 'satellites within 8 m')) == {0.0}


def test_between_neighbours():
  folder = PAPER / 'static_sphere_paper_spread_adjacent'
  failed = _failed(folder, _controller('smc'))
  rows = _table(folder / 'smc_failures.md')
  assert len(rows) == len(failed) == 5
  text = _bullet('Between neighbours')
  assert f'the {len(failed)} SMC failures left' in text
  start_80 = [row for row in rows if row['start'] == '80']
  assert sorted(row['net'] for row in start_80) == ['edges', 'elasticity', 'shell']
  assert 'start 80 (a side start), in all three materials' in text
  along = _column(start_80, 'net centre along the bus m')
  assert f'broadside, {_range(along, absolute=True)} m from the bus\'s middle' in text
  assert {round(v) for v in _column(start_80, 'thrust N per satellite')} == {13}
  assert 'pressing at 13 N per satellite' in text
  assert set(_column(start_80, 'spread m min / mean', 0) + _column(
      start_80, 'spread over every pair at the end m')) == {11.0}
  assert 'two satellites 11.00 m apart under either measure' in text
  others = [row for row in rows if row['start'] != '80']
  assert sorted((row['start'], row['net']) for row in others) == [('106', 'elasticity'),
                                                                  ('195', 'shell')]
  assert 'Starts 106 (elasticity) and 195 (shell)' in text
  assert set(_column(others, 'satellites within 8 m')) == {1.0}
  assert set(_column(others, 'speeds within 0.1 m/s')) == {1.0}
  contact = [100 * v for v in _column(others, 'contact')]
  assert f'the net touches Envisat in {_range(contact, ".0f")} % of the last 300 s' in text


def test_closing_on_the_contact_centroid():
  folder = PAPER / 'paper_screens/paper_contact_centroid'
  rows = _table(folder / 'smc_failures.md')
  assert len(rows) == len(_failed(folder, _controller('smc'))) == 3
  contact = [100 * v for v in _column(rows, 'contact')]
  assert (f'the net touching Envisat in {_range(contact, ".0f")} % of the last 300 s'
          in _bullet('Closing on the contact centroid'))


def test_tumbling():
  text = _bullet('Tumbling, alpha 0')
  rows = _table(TUMBLING / 'tumbling_paper/pid_alpha0_failures.md')
  failed = _failed(TUMBLING / 'tumbling_paper',
                   lambda p: p['controller'] == 'pid' and p.get('alpha_deg') == 0, distinct=True)
  assert len(rows) == len(failed) == 3
  assert f'the PID failures ({len(failed)} distinct episodes)' in text
  assert {r['metrics']['retries'] for r in failed} == {0}
  assert {r['metrics']['phase'] for r in failed} == {'capturing'}
  assert {row['over'] for row in rows} == {'broadside'}
  assert set(_column(rows, 'contact')) == {1.0}
  along = _column(rows, 'net centre along the bus m')
  assert f'broadside and centred ({_range(along, absolute=True)} m from the bus\'s middle)' in text
  spread = _column(rows, 'spread m min / mean', 0) + _column(rows, 'spread m min / mean', 1)
  assert f'the satellites {_range(spread)} m apart' in text
  rows = _table(TUMBLING / 'tumbling_paper/pid_alpha90_captures.md')
  assert len(rows) == 4 and {row['captured on rerun'] for row in rows} == {'True'}
  assert f'within {_range(_column(rows, "spread m min / mean", 0))} m' in text
  rows = _table(TUMBLING / 'tumbling_paper_long_axis/pid_alpha90_failures.md')
  assert len(rows) == 3 and set(_column(rows, 'contact')) == {1.0}
  assert {row['over'] for row in rows} == {'broadside'}
  along = _column(rows, 'net centre along the bus m')
  spread = _column(rows, 'spread m min / mean', 0) + _column(rows, 'spread m min / mean', 1)
  assert (f'3 PID failures at alpha 90 each end with the net on the bus broadside, '
          f'{_range(along, absolute=True)} m from its middle, in contact, and the satellites '
          f'{_range(spread)} m apart' in text)


def test_the_contact_centroid_failures_in_the_paper_fidelity_readings():
  """The readings table's sentence on the same three traced failures."""
  readme = ' '.join((ROOT / 'studies/paper_fidelity/README.md').read_text().split())
  rows = _table(PAPER / 'paper_screens/paper_contact_centroid/smc_failures.md')
  contact = [100 * v for v in _column(rows, 'contact')]
  means = [float(row['spread m min / mean'].split(' / ')[1]) for row in rows]
  capturing = _column(rows, 's capturing')
  assert (f'(all of it where an attempt was shorter: {_range(capturing, ".0f")} s) the net '
          f'touches Envisat in only {_range(contact, ".0f")} % of the steps while the corners '
          f'stay {_range(means, ".1f")} m apart on average') in readme


def test_the_traced_captures_spreads_in_the_paper_fidelity_readings():
  readme = ' '.join((ROOT / 'studies/paper_fidelity/README.md').read_text().split())
  rows = _table(PAPER / 'static_sphere_paper/smc_captures.md')
  centre = _column(rows, 'net centre along the bus m')
  closest = _column(rows, 'spread m min / mean', part=0)
  centred = [m for c, m in zip(centre, closest) if abs(c) < 2.0]
  off = sorted((m, abs(c)) for c, m in zip(centre, closest) if abs(c) >= 2.0)
  assert (len(rows), len(centred), len(off)) == (8, 4, 4)
  assert (f'the four centred ones (within {max(abs(c) for c in centre if abs(c) < 2):.1f} m of '
          f'the middle) squeeze to {_range(centred)} m') in readme
  assert (f'of the four off-centre ones ({_range([c for _, c in off])} m off) two reach '
          f'{_range([m for m, _ in off[:2]])} m and two {_range([m for m, _ in off[2:]])}'
          .replace('7.7-7.7', '7.7')) in readme
