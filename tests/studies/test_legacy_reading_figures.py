"""The legacy-reading README's figures, recomputed from the committed records (issue 36):
the full table (a copy of what `report` makes of `results/static_sphere/`), the comparison
with the paper's rates, the propellant, the step counts, the stream runner's sample (the
full run's every 5th start) and the tumbling slice."""

import pathlib
import statistics

from debris_suite.evaluation import report, results

STUDY = pathlib.Path(__file__).parents[2] / 'studies' / 'legacy_reading'
TEXT = (STUDY / 'README.md').read_text()
README = ' '.join(TEXT.split())
FULL = results.read(STUDY / 'results' / 'static_sphere')
ROWS = report.summary(FULL)


def _cell(controller, net):
  return next(row for row in ROWS if (row['controller'], row['net']) == (controller, net))


def test_the_table_is_the_records():
  for row in ROWS:
    low, high = row['capture_interval_percent']
    line = (f'| {row["controller"].upper()} | {row["net"]} | {row["capture_percent"]:.1f} '
            f'[{low:.1f}, {high:.1f}] | {row["paper_capture_percent"]:.1f} | '
            f'{row["mean_time_to_capture_s"]:.1f} | {row["mean_propellant_kg"]:.2f} / '
            f'{row["max_propellant_kg"]:.2f} | {row["mean_effective_area_m2"]:.1f} |')
    assert line in TEXT, line
  assert {row['diverged'] for row in ROWS} == {0} and 'No episode diverged.' in README


def test_the_paper_s_ordering_and_our_shortfall():
  nets = ('edges', 'shell', 'elasticity')
  for net in nets:  # SMC more often, longer, wider at contact.
    pid, smc = _cell('pid', net), _cell('smc', net)
    assert smc['capture_percent'] > pid['capture_percent']
    assert smc['mean_time_to_capture_s'] > pid['mean_time_to_capture_s']
    assert smc['mean_effective_area_m2'] > pid['mean_effective_area_m2']
  for controller in ('pid', 'smc'):  # The membrane does best for both.
    assert max(nets, key=lambda n: _cell(controller, n)['capture_percent']) == 'elasticity'
  gaps = [row['paper_capture_percent'] - row['capture_percent'] for row in ROWS]
  assert f'our rates are {min(gaps):g}-{max(gaps):g} points lower' in README
  assert all(row['paper_capture_percent'] > row['capture_interval_percent'][1] for row in ROWS)
  assert 'Every paper cell lies above our interval.' in README
  kg = [r['metrics']['total_propellant_kg'] for r in FULL if r['metrics']['captured']]
  assert (f'{statistics.mean(kg):.2f} kg on average (maximum {max(kg):.1f} kg) against the '
          "paper's 0.49 kg" in README)


def test_the_steps():
  steps = sum(r['steps'] for r in FULL)
  failed = [r for r in FULL if not r['metrics']['captured']]
  assert all(r['steps'] == 30000 for r in failed)  # The full 600 s at 20 ms.
  assert (f'The 1200 episodes are {steps / 1e6:.1f} million physics steps '
          f'({sum(r["steps"] for r in failed) / 1e6:.1f} million of them in the {len(failed)} '
          'episodes that run the full 600 s without capture)' in README)
  sample = [r for r in FULL if r['params']['start'] % 5 == 0]
  assert (f'(every 5th start, {len(sample)} episodes, the full run\'s ids) in 20.3 min: '
          f'{sum(r["steps"] for r in sample) / 1e6:.2f} million steps' in README)
  per_second = round(steps / 3600, -2)  # An hour's steps, to hundreds.
  assert (f'One hour needs about {per_second:.0f} steps/s, {round(per_second / 2, -2):.0f} per '
          'core' in README)
  # The sample's summary is the full run's every 5th start (the runs are bit-identical).
  summary = (STUDY / 'results' / 'static_sphere_sample' / 'summary.md').read_text()
  assert summary.split('| episodes | ran on |')[0].rstrip() == report.summary_text(
      sample).split('| episodes | ran on |')[0].rstrip()


def test_the_tumbling_slice():
  records = results.read(STUDY / 'results' / 'tumbling_sample')
  assert len(records) == 42 and 'holds a 42-episode slice of `tumbling`' in README
  def rate(controller):
    own = [r for r in records if r['params']['controller'] == controller]
    return 100 * sum(r['metrics']['captured'] for r in own) / len(own)
  failed = sorted((r['params']['controller'], r['params']['spin_deg_s'], r['params']['alpha_deg'])
                  for r in records if not r['metrics']['captured'])
  assert failed == [('pid', 2.0, 0.0), ('pid', 3.0, 0.0), ('smc', 0.0, 90.0)]
  assert (f'PID captured {rate("pid"):.1f} % (failing at 2 and 3 deg/s with alpha 0) and SMC '
          f'{rate("smc"):.1f} % (failing once, at rest with alpha 90 deg)' in README)
