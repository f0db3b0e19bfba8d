"""The live headline's rule (issue 36): a reconstructed, dirty or later-dated record is
refused, a live one stands."""

import copy
import pathlib

import pytest

import scripts

ROOT = pathlib.Path(__file__).parents[2]


def _headline():
  return scripts.load(ROOT / 'studies' / 'headline.py', 'headline')


def test_reconstructed_records_are_refused():
  headline = _headline()
  from debris_suite.evaluation import results  # pylint: disable=import-outside-toplevel
  record = results.read(ROOT / 'studies/paper_fidelity/results/static_sphere_paper')[0]
  assert headline.refusal(record) == 'its versions were reconstructed after the run'
  with pytest.raises(ValueError, match='static_sphere_paper: episode .*reconstructed'):
    headline.live_records(ROOT / 'studies/paper_fidelity/results/static_sphere_paper')


def test_a_live_record_stands_and_a_dirty_or_later_one_does_not():
  headline = _headline()
  from debris_suite.evaluation import results  # pylint: disable=import-outside-toplevel
  live = results.read(ROOT / 'studies/one_result/results/static_sample')[0]
  before = lambda commit: live['finished_unix_s'] - 60.0  # noqa: E731
  assert headline.refusal(live, commit_time=before) is None
  if (ROOT / '.git').exists():  # A checkout with its history: git dates the commit.
    assert headline.refusal(live) is None
  dirty = copy.deepcopy(live)
  dirty['versions']['dirty'] = True
  assert headline.refusal(dirty, commit_time=before) == 'it ran from a dirty tree'
  later = headline.refusal(live, commit_time=lambda commit: live['finished_unix_s'] + 1.0)
  assert later.endswith('is dated after the episode finished')
  bare = copy.deepcopy(live)
  del bare['versions']['arithmetic']
  assert headline.refusal(bare, commit_time=before) == 'its versions name no arithmetic'


def _cell_flips(other, base) -> dict:
  """(controller, net) -> 'gained / lost, p = ...' of two runs of the same episodes."""
  from debris_suite.evaluation import compare  # pylint: disable=import-outside-toplevel
  base_run, other_run = compare.load(ROOT / base), compare.load(ROOT / other)
  cells = {}
  for key in set(base_run) & set(other_run):
    cells.setdefault(key[:2], []).append(key)
  return {cell: compare.paired(keys, base_run, other_run).flips for cell, keys in cells.items()}


def test_the_live_replicate_sentences_are_its_records():
  from debris_suite.evaluation import report, results  # pylint: disable=import-outside-toplevel
  live = 'studies/headline/results/'
  text = ' '.join((ROOT / 'studies/headline/README.md').read_text().split())
  for name in ('static_sphere_paper', 'static_sphere_paper_r1'):
    records = results.read(ROOT / live / name)
    assert len(records) == 1200
    assert {(r['versions']['commit'][:7], r['versions']['dirty']) for r in records} == {
        ('9a498a9', False)}
    rates = {(row['controller'], row['net']): f'{100 * row["captured"] / row["episodes"]:.1f}'
             for row in report.summary(records)}
    pid, smc = (' / '.join(rates[(controller, net)] for net in ('edges', 'shell', 'elasticity'))
                for controller in ('pid', 'smc'))
    assert f'PID {pid} %, SMC {smc} %' in text
  flips = _cell_flips(live + 'static_sphere_paper_r1', live + 'static_sphere_paper')
  assert str(flips[('pid', 'edges')]) == '13 / 25, p = 0.073'
  counts = {key: str(value).split(',')[0] for key, value in flips.items()}
  assert ('PID 13 / 25 (edges, exact McNemar p = 0.073), '
          f'{counts[("pid", "shell")]}, {counts[("pid", "elasticity")]} and SMC '
          f'{counts[("smc", "edges")]}, {counts[("smc", "shell")]}, '
          f'{counts[("smc", "elasticity")]}.') in text
  assert 'no cell differs' in text and all(value.p_value >= 0.05 for value in flips.values())


def _live_static(live) -> tuple:
  """(records, README text, (controller, net) -> summary row) of a live static folder, after
  checking it holds the protocol's 1200 records, all at 9a498a9, clean."""
  from debris_suite.evaluation import report, results  # pylint: disable=import-outside-toplevel
  records = results.read(ROOT / live)
  assert len(records) == 1200
  assert {(r['versions']['commit'][:7], r['versions']['dirty']) for r in records} == {
      ('9a498a9', False)}
  text = ' '.join((ROOT / 'studies/headline/README.md').read_text().split())
  return records, text, {(row['controller'], row['net']): row for row in report.summary(records)}


def _per_net(rows, field: str, form: str) -> dict:
  """controller -> 'edges / shell / membrane' values of one summary field."""
  return {c: ' / '.join(format(rows[(c, n)][field], form) for n in ('edges', 'shell', 'elasticity'))
          for c in ('pid', 'smc')}


def _captured_pairs(older, live, cell) -> tuple:
  """(older run, live run, the keys of `cell`'s episodes both runs capture)."""
  from debris_suite.evaluation import compare  # pylint: disable=import-outside-toplevel
  base_run, other_run = compare.load(ROOT / older), compare.load(ROOT / live)
  return base_run, other_run, [k for k in set(base_run) & set(other_run) if k[:2] == cell and
                               base_run[k]['metrics']['captured'] and
                               other_run[k]['metrics']['captured']]


def _kg_sign_test(older, live, cell) -> tuple:
  """(more, less, pairs, 'p = ...'): of the episodes of `cell` both runs capture, how many
  the live run spends more and less propellant on, and the exact sign test."""
  from debris_suite.evaluation import stats  # pylint: disable=import-outside-toplevel
  base_run, other_run, both = _captured_pairs(older, live, cell)
  change = [other_run[k]['metrics']['total_propellant_kg'] -
            base_run[k]['metrics']['total_propellant_kg'] for k in both]
  more, less = sum(d > 0 for d in change), sum(d < 0 for d in change)
  return more, less, len(both), stats.format_p(stats.mcnemar_exact(more, less))


def test_the_live_improved_sentence_is_its_records():
  _, text, rows = _live_static('studies/headline/results/static_sphere_improved')
  nets = ('edges', 'shell', 'elasticity')
  rate = {c: ' / '.join(f'{100 * rows[(c, n)]["captured"] / 200:.1f}' for n in nets)
          for c in ('pid', 'smc')}
  kg = {c: [f'{rows[(c, n)]["mean_propellant_kg"]:.2f}' for n in nets] for c in ('pid', 'smc')}
  assert f'PID {rate["pid"]} %, SMC {rate["smc"]} %' in text
  assert (f'{kg["pid"][0]}, {kg["pid"][1]} and {kg["pid"][2]} kg per capture for PID, '
          f'{kg["smc"][0]}, {kg["smc"][1]} and {kg["smc"][2]} for SMC') in text


def test_the_static_headline_reads_only_live_folders():
  headline = _headline()
  for name, folder in headline.STATIC.items():
    if (folder / 'episodes.jsonl').exists():
      assert headline.live_records(folder), name


def test_a_column_reads_its_live_folder_once_landed_and_its_older_one_says_so(tmp_path):
  headline = _headline()
  from debris_suite.evaluation import results  # pylint: disable=import-outside-toplevel
  live, older = tmp_path / 'live', ROOT / 'studies/paper_fidelity/results/static_sphere_paper'
  headline.OLDER[live] = older
  column, live_note = headline._column, headline._live_note  # pylint: disable=protected-access
  header, records = column('paper', live)
  assert header == '`paper`, older records' and len(records) == len(results.read(older))
  assert live_note({'paper': live}).startswith('`paper` not yet live')
  live.mkdir()
  (live / results.FILE_NAME).write_text((older / results.FILE_NAME).read_text())
  with pytest.raises(ValueError, match='reconstructed'):  # Landed: the live rule applies.
    column('paper', live)
  assert live_note({'paper': live}).startswith('every record run live')
  assert column('paper', tmp_path / 'none') == (None, None)


REPRODUCED = ROOT / 'studies' / 'headline' / 'reproduce'


def test_every_reproduce_check_reran_its_folder_bit_for_bit():
  from debris_suite.evaluation import results  # pylint: disable=import-outside-toplevel
  text = (ROOT / 'studies' / 'headline' / 'README.md').read_text()
  outputs = sorted(REPRODUCED.glob('*.txt'))
  landed = sorted(p.name for p in (ROOT / 'studies/headline/results').iterdir() if p.is_dir())
  assert len(landed) >= 4  # Every headline folder in, each with its check and its row.
  assert {f'`studies/headline/results/{name}`' for name in landed} <= {
      line.split(' | ')[0].strip('| ') for line in text.splitlines()}
  assert {name for name in landed} <= {output.stem for output in REPRODUCED.glob('*.txt')}
  for output in outputs:
    lines = output.read_text().splitlines()
    folder = lines[0].split(':')[0]
    assert pathlib.Path(folder).name == output.stem, output
    commits = {r['versions']['commit'][:7] for r in results.read(ROOT / folder)}
    assert len(commits) == 1 and f'commit {commits.pop()} (' in lines[0], output
    reran = int(lines[0].split('rerunning ')[1].split(' of ')[0])
    assert sum(line.startswith('  identical ') for line in lines) == reran > 0, output
    assert not any('DIFFERS' in line for line in lines), output
    assert lines[-1] == f'{reran} of {reran} episodes rerun bit for bit', output
    assert any('-> openblas' in line and 'Katmai' in line.split('->')[1] for line in lines), (
        f'{output}: not rerun with OpenBLAS forced to another kernel (OPENBLAS_CORETYPE)')
    assert f'| `{folder}` | {reran} | {reran} of {reran} |' in text, output


def _live_tumbling(live) -> tuple:
  """(records, README text, (controller, net) -> distinct summary row) of a live tumbling
  folder, after checking it holds the grid's 1176 records, all at 9a498a9, clean."""
  from debris_suite.evaluation import report, results  # pylint: disable=import-outside-toplevel
  records = results.read(ROOT / live)
  assert len(records) == 1176
  assert {(r['versions']['commit'][:7], r['versions']['dirty']) for r in records} == {
      ('9a498a9', False)}
  text = ' '.join((ROOT / 'studies/headline/README.md').read_text().split())
  rows = {(row['controller'], row['net']): row
          for row in report.summary(report.distinct(records))}
  return records, text, rows


def test_the_live_tumbling_paper_sentences_are_its_records():
  from debris_suite.evaluation import report, results  # pylint: disable=import-outside-toplevel
  live = 'studies/headline/results/tumbling_paper'
  records, text, rows = _live_tumbling(live)
  assert sum(row['episodes'] for row in rows.values()) == 1050
  pid, smc = (' / '.join(f'{100 * rows[(c, n)]["captured"] / rows[(c, n)]["episodes"]:.1f}'
                         for n in ('edges', 'shell', 'elasticity')) for c in ('pid', 'smc'))
  assert f'Each distinct episode once (1050): PID {pid} %, SMC {smc} %' in text
  flips = _cell_flips(live, 'studies/tumbling/results/tumbling_paper')
  assert {cell for cell, value in flips.items() if value.p_value < 0.05} == {
      ('pid', 'edges'), ('smc', 'edges')}
  short = {cell: str(value).split(',')[0] for cell, value in flips.items()}
  assert (f'PID gains {short[("pid", "edges")]} (to capture / to failure, exact McNemar '
          f'{str(flips[("pid", "edges")]).split(", ")[1]}) and SMC loses '
          f'{short[("smc", "edges")]} ({str(flips[("smc", "edges")]).split(", ")[1]})') in text
  assert (f'shell and membrane flip PID {short[("pid", "shell")]} and '
          f'{short[("pid", "elasticity")]}, SMC {short[("smc", "shell")]} and '
          f'{short[("smc", "elasticity")]}') in text
  stretch = ' '.join((ROOT / 'studies/net_stretch/README.md').read_text().split())
  assert (f'PID gains {short[("pid", "edges")]} (to capture / to failure, exact McNemar '
          f'{str(flips[("pid", "edges")]).split(", ")[1]}) and SMC loses '
          f'{short[("smc", "edges")]} ({str(flips[("smc", "edges")]).split(", ")[1]}); the '
          f'other nets flip within PID {short[("pid", "shell")]} and '
          f'{short[("pid", "elasticity")]}, SMC {short[("smc", "shell")]} and '
          f'{short[("smc", "elasticity")]}') in stretch
  older = {(row['controller'], row['net']): row for row in report.summary(report.distinct(
      results.read(ROOT / 'studies/tumbling/results/tumbling_paper')))}
  assert (f'on `edges` ({rows[("smc", "edges")]["capture_percent"]:.1f} % against '
          f'{older[("smc", "edges")]["capture_percent"]:.1f} %)') in stretch
  distinct = report.distinct(records)
  failed = [r for r in distinct if (r['params']['controller'], r['params']['net'], bool(
      r['metrics']['captured'])) == ('smc', 'edges', False)]
  metric = lambda name: sorted(r['metrics'][name] for r in failed)  # noqa: E731
  assert {r['metrics']['phase'] for r in failed} == {'capturing'}
  assert {r['steps'] * 0.01 for r in failed} == {600.0}  # To the limit, 10 ms steps.
  contact, kg, retries = metric('first_contact_s'), metric('total_propellant_kg'), metric('retries')
  def where(record) -> tuple:  # The episode: alpha 0 is one at any beta.
    p = record['params']
    alpha = float(p['alpha_deg'])
    return (p['controller'], p['net'], float(p['spin_deg_s']), alpha,
            None if alpha == 0.0 else float(p['beta_deg']))
  before = {where(r): r['metrics'] for r in
            results.read(ROOT / 'studies/tumbling/results/tumbling_paper')}
  were = sorted(before[where(r)]['time_to_capture_s'] for r in failed
                if before[where(r)]['captured'])
  assert (f'Its {len(failed)} failures all end capturing: the net reached the target (first '
          f'contact at {contact[0]:.0f}-{contact[-1]:.0f} s) and the capture condition was never '
          f'met by the 600 s limit, after {retries[0]}-{retries[-1]} retries, spending '
          f'{kg[0]:.1f}-{kg[-1]:.1f} kg; their edges stretch at most '
          f'{max(metric("peak_edge_strain_pct")):.1f} %. The older run captured {len(were)} of '
          f'those episodes, at {were[0]:.0f}-{were[-1]:.0f} s.') in stretch
  trace = (ROOT / 'studies/net_stretch/results/edges_tumbling_smc_failures.md').read_text()
  traced = [[c.strip() for c in line.split('|')[1:-1]] for line in trace.splitlines()
            if line.startswith('| ') and line.split('|')[2].strip() == 'edges']
  assert len(traced) == 4 and f'tumbling_paper, traced (4 of {len(failed)})' in trace
  column = lambda i: sorted(float(row[i].split(' / ')[0]) for row in traced)  # noqa: E731
  assert {row[15] for row in traced} == {'False'} and {row[14] for row in traced} == {
      'broadside'} and column(7) == [0.0] * 4  # Never within 8 m; every rerun fails again.
  assert (f'in contact in {100 * column(6)[0]:.0f}-{100 * column(6)[-1]:.0f} % of the steps, '
          f'the satellites press at {column(12)[0]:.1f}-{column(12)[-1]:.1f} N each, and they '
          f'are never within the capture test\'s 8 m of each other (spread '
          f'{column(9)[0]:.1f}-{column(9)[-1]:.1f} m), the net centred broadside') in stretch


def test_the_live_tumbling_improved_sentences_are_its_records():
  from debris_suite.evaluation import report, results  # pylint: disable=import-outside-toplevel
  live = 'studies/headline/results/tumbling_improved'
  older = 'studies/tumbling/results/tumbling_improved'
  _, text, rows = _live_tumbling(live)
  nets = ('edges', 'shell', 'elasticity')
  rate, kg = _per_net(rows, 'capture_percent', '.1f'), _per_net(rows, 'mean_propellant_kg', '.2f')
  assert (f'Each distinct episode once (1050): PID {rate["pid"]} %, SMC {rate["smc"]} %, at '
          f'PID {kg["pid"]} kg and SMC {kg["smc"]} kg per capture') in text
  flips = _cell_flips(live, older)
  assert all(value.p_value >= 0.05 for value in flips.values()) and 'no cell differs' in text
  short = {c: ', '.join(str(flips[(c, n)]).split(',')[0] for n in nets) for c in ('pid', 'smc')}
  assert f'the flips are PID {short["pid"]} and SMC {short["smc"]} (edges / shell' in text
  more, less, pairs, sign = _kg_sign_test(older, live, ('pid', 'edges'))
  old_kg = {(row['controller'], row['net']): row['mean_propellant_kg'] for row in
            report.summary(report.distinct(results.read(ROOT / older)))}[('pid', 'edges')]
  assert (f"PID's `edges` cell spends {rows[('pid', 'edges')]['mean_propellant_kg']:.2f} kg "
          f'per capture against the older {old_kg:.2f}, but pair by pair it spends more in '
          f'{more} and less in {less} of the {pairs} episodes both capture (sign test '
          f'{sign})') in text


def test_the_live_tumbling_paper_findings_none_holds():
  module = __import__('scripts').load(ROOT / 'studies/tumbling/controllers.py',
                                      'tumbling_controllers')
  read = module._outcomes  # pylint: disable=protected-access
  outcomes = read(ROOT / 'studies/headline/results/tumbling_paper')
  held = [row[3] for row in module.findings(outcomes)]
  assert held == [False] * 4
  assert 'none of the paper\'s findings F1-F4 holds' in ' '.join(
      (ROOT / 'studies/tumbling/README.md').read_text().split())
  assert '`../tumbling/controllers.md` (none holds)' in ' '.join(
      (ROOT / 'studies/headline/README.md').read_text().split())


def test_the_live_ten_metre_improved_sentences_are_its_records():
  live = 'studies/headline/results/static_sphere_10m_improved'
  _, text, rows = _live_static(live)
  assert all(row['captured'] == row['episodes'] == 200 for row in rows.values())
  kg = {c: ' / '.join(f'{rows[(c, n)]["mean_propellant_kg"]:.2f}'
                      for n in ('edges', 'shell', 'elasticity')) for c in ('pid', 'smc')}
  assert (f'Every cell captured 200 of 200 (100.0 % [98.1, 100.0]), at PID {kg["pid"]} kg and '
          f'SMC {kg["smc"]} kg per capture') in text
  flips = _cell_flips(live, 'studies/ten_metres/results/static_sphere_10m_improved')
  moved = {cell: value for cell, value in flips.items() if value.gained or value.lost}
  assert set(moved) == {('pid', 'elasticity')} and str(moved[('pid', 'elasticity')]) == (
      '1 / 0, p = 1')
  assert "no cell differs: the one flip is PID's membrane cell's, 1 / 0 (p = 1)" in text


def test_the_live_ten_metre_paper_sentences_are_its_records():
  from debris_suite.evaluation import stats  # pylint: disable=import-outside-toplevel
  live = 'studies/headline/results/static_sphere_10m_paper'
  older = 'studies/ten_metres/results/static_sphere_10m_all_cells'
  records, text, rows = _live_static(live)
  nets = ('edges', 'shell', 'elasticity')
  rate, kg = _per_net(rows, 'capture_percent', '.1f'), _per_net(rows, 'mean_propellant_kg', '.2f')
  captured = sum(bool(r['metrics']['captured']) for r in records)
  assert (f'PID {rate["pid"]} %, SMC {rate["smc"]} %, at PID {kg["pid"]} kg and SMC '
          f'{kg["smc"]} kg per capture; all six cells together '
          f'{stats.format_rate(captured, 1200)}') in text
  flips = _cell_flips(live, older)
  assert all(value.p_value >= 0.05 for value in flips.values())
  short = {c: ', '.join(str(flips[(c, n)]).split(',')[0] for n in nets) for c in ('pid', 'smc')}
  assert (f'no cell differs: the flips are PID {short["pid"]} and SMC {short["smc"]} (edges / '
          f'shell / membrane; the smallest p, SMC edges\', '
          f'{min(v.p_value for v in flips.values()):.2g})') in text
  assert min(flips, key=lambda cell: flips[cell].p_value) == ('smc', 'edges')
  assert ('spends more in {} and less in {} of the {} episodes both capture (sign test '
          '{})').format(*_kg_sign_test(older, live, ('smc', 'edges'))) in text
  assert 'shows no such shift ({} / {} of {}, {})'.format(
      *_kg_sign_test(older, live, ('pid', 'edges'))) in text
  base_run, other_run, both = _captured_pairs(older, live, ('smc', 'edges'))
  retries = {k: other_run[k]['metrics']['retries'] - base_run[k]['metrics']['retries']
             for k in both}
  kg = {k: other_run[k]['metrics']['total_propellant_kg'] -
        base_run[k]['metrics']['total_propellant_kg'] for k in both}
  more = [k for k in both if retries[k] > 0]
  same = [kg[k] for k in both if retries[k] == 0]
  up, down = sum(d > 0 for d in same), sum(d < 0 for d in same)
  fewer, extra = sum(retries[k] < 0 for k in both), sum(kg[k] for k in more) / len(more)
  sign = stats.format_p(stats.mcnemar_exact(up, down))
  assert (f'retries more often in {len(more)} of those pairs and less in {fewer}, spending '
          f'{extra:.2f} kg more on the {len(more)}; with the same retries it still spends more '
          f'in {up} and less in {down} of {len(same)} ({sign})') in text
  assert 'The README\'s 10 m table now reads only live records' in text
  readme = (ROOT / 'README.md').read_text()
  assert '`paper`, older records' not in readme and 'not yet live' not in readme
