"""Run times the study READMEs quote are what their records' finish times give: the span from
the first episode's finish to the last's, less the pauses between sittings (gaps over
5 min), where the README says it ran in sittings (issue 36: one such figure came from an
uncommitted log and did not match)."""

import pathlib

from debris_suite.evaluation import results

ROOT = pathlib.Path(__file__).parents[2]
STUDIES = ROOT / 'studies'
PAUSE_S = 300.0


def _readme(study: str) -> str:
  return ' '.join((STUDIES / study / 'README.md').read_text().split())


def _minutes(folder, keep=lambda params: True, less_pauses=False) -> float:
  times = sorted(r['finished_unix_s'] for r in results.read(STUDIES / folder)
                 if keep(r['params']) and r.get('finished_unix_s') is not None)
  gaps = [b - a for a, b in zip(times, times[1:])]
  paused = sum(g for g in gaps if g > PAUSE_S) if less_pauses else 0.0
  return (times[-1] - times[0] - paused) / 60


def _pauses(folder) -> list:
  times = sorted(r['finished_unix_s'] for r in results.read(STUDIES / folder))
  return [(b - a) / 60 for a, b in zip(times, times[1:]) if b - a > PAUSE_S]


def test_improveds_tables():
  text = _readme('improved_guidance')
  first = _minutes('improved_guidance/results/static_sphere_improved_v1', less_pauses=True)
  [pause] = _pauses('improved_guidance/results/static_sphere_improved_v1')
  assert (f'took {first:.0f} min here (its records\' finish times, less one {pause:.0f} min '
          'pause)') in text
  smc = _minutes('improved_guidance/results/static_sphere_improved',
                 keep=lambda p: p['controller'] == 'smc')
  assert f'the SMC half of this one took {smc:.0f} min with the machine shared' in text


def test_the_legacy_tables_finish_times():
  text = _readme('legacy_reading')
  timed = [r for r in results.read(STUDIES / 'legacy_reading/results/static_sphere')
           if r.get('finished_unix_s') is not None]
  span = _minutes('legacy_reading/results/static_sphere')
  assert (f'only the last {len(timed)} records carry a finish time (written before records '
          f'kept one), and those lie {span:.1f} min apart') in text


def test_the_tumbling_grids():
  text = _readme('tumbling')
  paper = _minutes('tumbling/results/tumbling_paper', less_pauses=True)
  assert len(_pauses('tumbling/results/tumbling_paper')) == 1  # Two sittings.
  assert f'Run in two sittings, about {paper:.0f} min in all' in text
  improved = _minutes('tumbling/results/tumbling_improved', less_pauses=True)
  assert f'about {improved:.0f} min on the 2 shared cores' in text


def test_the_ten_metre_cell():
  minutes = _minutes('ten_metres/results/static_sphere_10m')
  assert f'Run: 2.70 M steps in {minutes:.1f} min' in _readme('ten_metres')
