"""Faults: the results store's edges. No command writes over a store (export, compare,
a refused evaluate), a damaged or empty store is named for what it is, a run that fails
before its first episode leaves the folder as it found it, and a resumed run says what was
already done. No simulation: the bench's stand-in runner."""

import pathlib
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from debris_suite import cli
from debris_suite.evaluation import files, protocol, report, results, sweep, transfer
from debris_suite.runners import batch


def _store(faults, tmp_path, name='r'):
  path = faults.write_protocol(tmp_path)
  out = tmp_path / name
  faults.evaluate_fake(path, out)
  return path, out


@pytest.mark.parametrize('name', results.STORE_FILES)
@pytest.mark.parametrize('force', [[], ['--force']])
def test_export_never_writes_over_a_store_s_own_files(faults, tmp_path, fails, name, force):
  _, out = _store(faults, tmp_path)
  before = faults.store_state(out)
  line = fails(['export', out, '--out', out / name, *force])
  assert f"{name} is a results store's own file" in line and 'not even with --force' in line
  assert faults.store_state(out) == before
  assert len(results.read(out)) == 40


def test_export_over_an_existing_file_needs_force_and_leaves_no_temporary(faults, tmp_path,
                                                                          fails, capsys):
  _, out = _store(faults, tmp_path)
  target = tmp_path / 'e.jsonl'
  target.write_text('mine\n')
  line = fails(['export', out, '--out', target])
  assert 'exists; nothing was written. Give --force to replace it' in line
  assert target.read_text() == 'mine\n'
  assert cli.main(['export', str(out), '--out', str(target), '--force']) == 0
  assert len(results.read_jsonl(target)) == 40
  assert sorted(p.name for p in tmp_path.iterdir() if 'partial' in p.name) == []
  capsys.readouterr()


def test_export_refuses_another_database_and_the_file_it_reads(faults, tmp_path, fails):
  _, out = _store(faults, tmp_path)
  other = tmp_path / 'other.db'
  shutil.copy(results.db_path(out), other)
  data = other.read_bytes()
  assert 'is an SQLite database' in fails(['export', out, '--out', other, '--force'])
  assert other.read_bytes() == data
  exported = tmp_path / 'jsonl_folder'
  exported.mkdir()
  transfer.export(out, exported / results.FILE_NAME)
  data = (exported / results.FILE_NAME).read_bytes()
  # The default --out of a folder holding only episodes.jsonl is that file itself.
  assert 'is the file being read' in fails(['export', exported, '--force'])
  assert (exported / results.FILE_NAME).read_bytes() == data


def test_an_interrupted_write_leaves_neither_file_nor_temporary(tmp_path):
  def write(handle):
    handle.write('half')
    raise KeyboardInterrupt
  with pytest.raises(KeyboardInterrupt):
    files.write_file(tmp_path / 'x.jsonl', write)
  assert list(tmp_path.iterdir()) == []


def test_compare_out_is_refused_before_the_work(faults, tmp_path, fails):
  _, out = _store(faults, tmp_path)
  target = tmp_path / 'table.md'
  target.write_text('mine\n')
  assert 'exists; nothing was written' in fails(['compare', out, '--base', out, '--out', target])
  assert target.read_text() == 'mine\n'
  line = fails(['compare', out, '--base', out, '--out', results.db_path(out), '--force'])
  assert "store's own file" in line


@pytest.mark.parametrize('content, said', [
    (b'', 'is empty (0 bytes), not a results store'),
    (b'just some text, not a database\n' * 40, 'is not an SQLite database'),
])
def test_an_empty_or_foreign_store_is_not_sent_to_recover(faults, tmp_path, fails, content, said):
  path = faults.write_protocol(tmp_path)
  out = tmp_path / 'r'
  out.mkdir()
  results.db_path(out).write_bytes(content)
  for argv in (['evaluate', path, '--out', out], ['report', out],
               ['export', out, '--out', tmp_path / 'e.jsonl']):
    line = fails(argv)
    assert said in line and '.recover' not in line, line
    assert results.db_path(out).read_bytes() == content
  assert sorted(p.name for p in out.iterdir()) == [results.DB_NAME]  # No lock file left.


def test_a_damaged_sqlite_store_is_still_offered_recover(faults, tmp_path):
  _, out = _store(faults, tmp_path)
  path = results.db_path(out)
  data = bytearray(path.read_bytes())
  data[len(data) // 2:len(data) // 2 + 64] = b'\xff' * 64
  path.write_bytes(bytes(data))
  with pytest.raises(results.ResultsError, match=r'is damaged .*\.recover'):
    results.read(out)


def test_a_refused_rerun_leaves_every_byte_of_a_clean_store(faults, tmp_path, fails):
  _, out = _store(faults, tmp_path)
  (tmp_path / 'changed').mkdir()
  changed = faults.write_protocol(tmp_path / 'changed', time_limit_s=2.0)
  before = faults.folder_state(out)
  line = fails(['evaluate', changed, '--out', out])
  assert r'[fixed].time_limit_s: 1.0 -> 2.0' in line and 'nothing was changed' in line
  assert faults.folder_state(out) == before  # The database, and the lock file's line too.


def test_a_refused_rerun_leaves_a_killed_writer_s_store(faults, tmp_path, fails):
  path = faults.write_protocol(tmp_path)
  out = tmp_path / 'killed'
  child = faults.spawn(path, out, 0.02)
  deadline = time.time() + 60
  count = faults._count  # pylint: disable=protected-access
  while count(out) < 5 and child.poll() is None and time.time() < deadline:
    time.sleep(0.01)
  child.send_signal(signal.SIGKILL)
  child.wait()
  assert (out / (results.DB_NAME + '-wal')).exists()  # Its last commits are in the WAL.
  (tmp_path / 'changed').mkdir()
  changed = faults.write_protocol(tmp_path / 'changed', time_limit_s=2.0)
  before = faults.store_state(out)
  assert 'another version of protocol' in fails(['evaluate', changed, '--out', out])
  assert faults.store_state(out) == before  # Database, WAL and lock file as they were.
  assert faults.check_final(path, out)['lost'] == 0


def test_report_on_a_store_without_episodes_says_so(tmp_path, fails):
  with results.ResultStore(tmp_path / 'r'):
    pass
  line = fails(['report', tmp_path / 'r'])
  assert 'holds no episodes yet' in line and 'expected' not in line


def test_a_read_only_results_folder_is_reported(faults, tmp_path):
  try:
    prefix = faults._without_root_override()  # pylint: disable=protected-access
  except RuntimeError as error:
    pytest.skip(str(error))
  _, out = _store(faults, tmp_path)
  paths = [out, *out.iterdir()]
  before = faults.folder_state(out)
  for path in paths:
    path.chmod(0o555 if path.is_dir() else 0o444)
  try:
    done = subprocess.run([*prefix, sys.executable, '-m', 'debris_suite', 'report', str(out)],
                          capture_output=True, text=True, timeout=120)
    elsewhere = subprocess.run([*prefix, sys.executable, '-m', 'debris_suite', 'report',
                                str(out), '--out', str(tmp_path / 'figures')],
                               capture_output=True, text=True, timeout=120)
  finally:
    for path in paths:
      path.chmod(0o755 if path.is_dir() else 0o644)
  assert done.returncode == 0, done.stderr
  assert done.stdout.startswith('faults: 40 episodes')
  assert 'cannot be written to (read-only)' in done.stderr and '--out DIR' in done.stderr
  assert faults.folder_state(out) == before
  assert elsewhere.returncode == 0, elsewhere.stderr
  assert sorted(p.name for p in (tmp_path / 'figures').iterdir()) == ['sphere.png', 'summary.md']


def test_a_resumed_run_says_how_many_were_already_done(faults, tmp_path, capsys, monkeypatch):
  path = faults.write_protocol(tmp_path, episodes=6)
  loaded = protocol.load(path)
  out = tmp_path / 'r'
  monkeypatch.setattr(batch, 'run', faults.fake_run(0.0))
  with results.ResultStore(out, protocol=loaded) as store:
    for outcome in faults.fake_run(0.0)(loaded.episodes()[:4]):
      store.append(outcome)
  sweep.evaluate(loaded, out, nthread=1)
  err = capsys.readouterr().err
  assert 'faults: 4 of 6 episodes already in' in err and 'running the other 2' in err


def _failing(specs, **_):
  raise RuntimeError('the runner failed before its first episode')
  yield  # pylint: disable=unreachable


@pytest.mark.parametrize('state', ['absent', 'absent parents', 'empty', 'holding a file'])
def test_a_run_that_fails_before_its_first_episode_leaves_the_folder_as_found(
    faults, tmp_path, monkeypatch, state):
  loaded = protocol.load(faults.write_protocol(tmp_path, episodes=3))
  out = tmp_path / 'a' / 'b' / 'r' if state == 'absent parents' else tmp_path / 'r'
  if state in ('empty', 'holding a file'):
    out.mkdir()
  if state == 'holding a file':
    (out / 'notes.txt').write_text('mine\n')
  before = faults.folder_state(tmp_path)
  monkeypatch.setattr(batch, 'run', _failing)
  with pytest.raises(RuntimeError, match='before its first episode'):
    sweep.evaluate(loaded, out, nthread=1, progress=False)
  assert faults.folder_state(tmp_path) == before


def test_a_failure_after_episodes_keeps_them(faults, tmp_path, monkeypatch):
  loaded = protocol.load(faults.write_protocol(tmp_path, episodes=5))

  def two_then_fail(specs, **_):
    yield from list(faults.fake_run(0.0)(specs))[:2]
    raise RuntimeError('failed after two')
  monkeypatch.setattr(batch, 'run', two_then_fail)
  with pytest.raises(RuntimeError):
    sweep.evaluate(loaded, tmp_path / 'r', nthread=1, progress=False)
  assert len(results.read(tmp_path / 'r')) == 2
  with sqlite3.connect(results.db_path(tmp_path / 'r')) as connection:
    assert connection.execute('PRAGMA integrity_check').fetchone()[0] == 'ok'


def test_an_interrupt_is_counted_and_an_empty_store_removed(faults, tmp_path, monkeypatch):
  loaded = protocol.load(faults.write_protocol(tmp_path, episodes=5))

  def interrupted_after(n):
    def run(specs, **_):
      yield from list(faults.fake_run(0.0)(specs))[:n]
      raise sweep.Terminated()
    return run
  monkeypatch.setattr(batch, 'run', interrupted_after(3))
  with pytest.raises(sweep.Interrupted) as stop:
    sweep.evaluate(loaded, tmp_path / 'r', nthread=1, progress=False)
  assert (stop.value.signal_name, stop.value.kept, stop.value.total, stop.value.new,
          stop.value.removed) == ('SIGTERM', 3, 5, 3, False)
  assert isinstance(stop.value, KeyboardInterrupt)  # What callers of the library catch.
  monkeypatch.setattr(batch, 'run', interrupted_after(0))
  with pytest.raises(sweep.Interrupted) as stop:
    sweep.evaluate(loaded, tmp_path / 'new', nthread=1, progress=False)
  assert stop.value.kept == 0 and stop.value.removed and not (tmp_path / 'new').exists()


@pytest.mark.parametrize('where', ['taking the lock', 'writing the lock line',
                                   'creating the database'])
def test_an_interrupt_while_the_store_opens_leaves_the_folder_as_found(
    faults, tmp_path, monkeypatch, where):
  """The signal bench under load once landed after the lock file was made and before the
  lock was taken: the folder stayed behind while the command said it wrote nothing."""
  loaded = protocol.load(faults.write_protocol(tmp_path, episodes=3))
  before = faults.folder_state(tmp_path)
  target = {'taking the lock': (results.fcntl, 'flock'),
            'writing the lock line': (results.socket, 'gethostname'),
            'creating the database': (results, '_create')}[where]
  real, calls = getattr(*target), []

  def interrupted_once(*args, **kwargs):
    calls.append(args)
    if len(calls) == 1:
      raise KeyboardInterrupt
    return real(*args, **kwargs)
  monkeypatch.setattr(*target, interrupted_once)
  with pytest.raises(KeyboardInterrupt):
    sweep.evaluate(loaded, tmp_path / 'a' / 'r', nthread=1, progress=False)
  assert calls and faults.folder_state(tmp_path) == before
  monkeypatch.setattr(*target, real)
  monkeypatch.setattr(batch, 'run', faults.fake_run(0.0))
  sweep.evaluate(loaded, tmp_path / 'a' / 'r', nthread=1, progress=False)  # Not locked out.
  assert len(results.read(tmp_path / 'a' / 'r')) == 3


@pytest.mark.slow
def test_the_bench_s_refused_commands(faults, tmp_path):
  row = faults.refusals(tmp_path)
  assert row['lost'] == 0 and row['ended'].startswith('15 of 15 refused'), row
  assert '(0 of 3 mention it)' in row['notes']


def test_the_report_counts_once_an_episode_stored_twice_by_an_older_agent_run(faults):
  from debris_suite.suite import parameters
  records = []
  for controller in ('pid', 'smc'):  # What evaluate --agent stored before it collapsed axes.
    params = dict(parameters.full_params('static_capture', dict(start=0, controller=controller)),
                  agent='m:f')
    records.append(dict(id=f'p/static_capture/controller={controller},start=0/agent=m:f/seed=0',
                        status='done', reason='', task='static_capture', seed=0, protocol='p',
                        params=params, settings=parameters.resolved_settings(
                            'static_capture', dict(start=0, controller=controller)),
                        versions={}, metrics=dict(faults.METRICS), steps=1,
                        finished_unix_s=0.0))
  assert len(report.distinct(records)) == 1
  text = report.summary_text(records)
  assert 'Each distinct episode counted once (1 copies left out' in text
  assert 'each distinct episode once: 1 copies left out' in text
  assert '| m:f | 1 |' in text



@pytest.mark.slow
def test_the_bench_s_runs_that_fail_before_their_first_episode(faults, tmp_path):
  row = faults.early_failures(tmp_path)
  tries = row['tries']
  assert row['ended'].startswith(f'{tries} of {tries} left the folder as found'), row
  assert f'{tries} of {tries} said why in one line' in row['ended'], row


def test_the_readme_quotes_the_committed_fault_table():
  root = pathlib.Path(__file__).resolve().parents[2]
  table = (root / 'benchmarks' / 'results' / 'faults.md').read_text()
  readme = (root / 'README.md').read_text().split('## Reliability\n')[1].split('\n## ')[0]
  readme = ' '.join(readme.split())
  total = re.search(r'0 records lost, 0 duplicated over (\d+) tries', table).group(1)
  assert f'{total} tries in its last run' in readme
  tries = {row.split(' | ')[0].lstrip('| '): int(row.split(' | ')[1])
           for row in table.splitlines() if row.startswith('| ') and ' | ' in row[2:]
           and row.split(' | ')[1].isdigit()}
  for start, said in (('SIGKILL', 'at {} random moments'), ('SIGINT', 'SIGTERM {} times'),
                      ('refused commands', 'tries {} commands'),
                      ('a run that fails', '{} runs that fail before')):
    count = next(n for fault, n in tries.items() if fault.startswith(start))
    assert said.format(count) in readme, (start, count)
  assert all(row.split(' | ')[2:4] == ['0', '0'] for row in table.splitlines()
             if row.startswith('| ') and row.split(' | ')[1].isdigit())
  modules = sorted(p.stem for p in pathlib.Path(__file__).parent.glob('test_*.py'))
  assert len(modules) == 10 and 'one module per category' in readme
  assert 'environment variables' in readme


# A record the store could never have written, one field at a time (issue 38): each is
# refused naming the field, and the folder is left byte for byte as it was (no store, no lock).
_BAD_RECORDS = {
    'metrics null': (('metrics',), None, 'metrics must be dict'),
    'captured a string': (('metrics', 'captured'), 'yes', 'metrics.captured must be true'),
    'a NaN metric': (('metrics', 'peak_thrust_n'), float('nan'), 'metrics.peak_thrust_n'),
    'an infinite vector': (('metrics', 'start_position_m'), [0.0, float('inf'), 1.0],
                           'metrics.start_position_m'),
    'a short vector': (('metrics', 'propellant_used_kg'), [0.1, 0.2],
                       'metrics.propellant_used_kg'),
    'a bogus status': (('status',), 'bogus', 'status must be one of done, diverged'),
    'a bogus phase': (('metrics', 'phase'), 'flying', 'metrics.phase must be one of'),
    'negative retries': (('metrics', 'retries'), -1, 'metrics.retries'),
    'a missing metric': (('metrics', 'retries'), KeyError, 'metrics lack retries'),
    'an unknown metric': (('metrics', 'bogus_m'), 1.0, 'unknown metric bogus_m'),
    'steps a string': (('steps',), '10', 'steps must be int'),
    'seed negative': (('seed',), -3, 'seed must be >= 0'),
}


@pytest.mark.parametrize('case', sorted(_BAD_RECORDS))
def test_import_refuses_a_record_the_store_could_not_have_written(case, faults, tmp_path,
                                                                  fails):
  import json
  path, value, said = _BAD_RECORDS[case]
  _, store = _store(faults, tmp_path)
  exported = tmp_path / 'export.jsonl'
  cli.main(['export', str(store), '--out', str(exported)])
  records = [json.loads(line) for line in exported.read_text().splitlines() if line.strip()]
  target = records[len(records) // 2]
  for key in path[:-1]:
    target = target[key]
  if value is KeyError:
    del target[path[-1]]
  else:
    target[path[-1]] = value
  exported.write_text(''.join(json.dumps(r) + '\n' for r in records))
  out = tmp_path / 'imported'
  out.mkdir()
  control = tmp_path / 'control'
  control.mkdir()
  good = tmp_path / 'good.jsonl'
  cli.main(['export', str(store), '--out', str(good)])
  assert cli.main(['import', str(control), '--from', str(good)]) == 0  # Unchanged: imported.
  line = fails(['import', out, '--from', exported])
  assert said in line and 'nothing was imported' in line, line
  assert sorted(p.name for p in out.iterdir()) == []
