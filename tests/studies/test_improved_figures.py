"""The study READMEs' figures for `improved` at 10 m and tumbling are the committed records'
counts and rates, not typed ones: each quoted sentence is rebuilt from the records here."""

import pathlib

from debris_suite.evaluation import report, results, stats

STUDIES = pathlib.Path(__file__).parents[2] / 'studies'


def _counts(folder, distinct=False, where=None):
  records = results.read(STUDIES / folder)
  records = report.distinct(records) if distinct else records
  records = [r for r in records if where is None or where(r['params'])]
  return sum(bool(r['metrics']['captured']) for r in records), len(records)


def test_ten_metres_readme_quotes_its_records():
  text = (STUDIES / 'ten_metres' / 'README.md').read_text()
  captured, episodes = _counts('ten_metres/results/static_sphere_10m_improved')
  assert f'{captured} of {episodes}\ncaptured' in text
  captured, episodes = _counts('ten_metres/results/static_sphere_10m_improved_random_sample')
  assert f'{captured}\nof {episodes} captured' in text


def test_tumbling_readme_quotes_its_records():
  text = ' '.join((STUDIES / 'tumbling' / 'README.md').read_text().split())
  captured, episodes = _counts('tumbling/results/tumbling_improved', distinct=True)
  assert f'{captured} of {episodes} captured, {stats.format_rate(captured, episodes)}' in text
  captured, episodes = _counts('tumbling/results/tumbling_improved_off_grid')
  assert f'{captured} of {episodes} captured, {stats.format_rate(captured, episodes)}' in text
  near = _counts('tumbling/results/tumbling_improved_off_grid',
                 where=lambda p: p.get('alpha_deg') == 7.5)
  assert f'captures {near[0]} of {near[1]}' in text
  replicate = _counts('tumbling/results/tumbling_improved_alpha7p5_replicate')
  assert f'{replicate[0]} of {replicate[1]} captured' in text
  pooled = near[0] + replicate[0], near[1] + replicate[1]
  assert (f'captures {pooled[0]} of {pooled[1]}, {stats.format_rate(*pooled)}') in text
