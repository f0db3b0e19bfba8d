"""Fault injection for the results store and the command line: what was tried, what was lost.

Run: `python benchmarks/faults.py` (writes `benchmarks/results/faults.md`; `--kills N` and
`--damage N` set the number of tries). `tests/evaluation/test_faults.py` and the catalogue in
`tests/faults/` run the same faults with fewer tries and require 0 records lost or
duplicated and a clear message for each.

The faults are injected into `debris-suite evaluate`'s own code path (`sweep.evaluate` and
the SQLite store) run in a child process, with the batch runner replaced by one that yields a
made-up outcome every `--sleep` seconds, so that a fault can land at any moment of a run
without minutes of simulation. (`tests/evaluation/test_sweep.py` kills a real simulating
`evaluate` too.) After each fault the run is repeated without it and the folder checked: every
episode of the protocol there exactly once, and every record committed before the fault
unchanged.

The last three rows are what a user does at the command line (`--cli`: `debris-suite` itself,
with the same stand-in runner): Ctrl-C or SIGTERM at a random moment; commands that must be
refused without changing a byte of the store (export over its own files, a changed protocol,
a 0-byte store); and runs that fail before their first episode, which must leave the folder as
they found it.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import pathlib
import random
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

from debris_suite.evaluation import protocol as protocol_lib
from debris_suite.evaluation import results, sweep, transfer
from debris_suite.runners import batch

ROOT = pathlib.Path(__file__).resolve().parents[1]  # The child runs here (the package installed).

EPISODES = 40
METRICS = dict(captured=True, time_to_capture_s=28.3, first_contact_s=15.3,
               effective_area_m2=137.2, retries=0, peak_thrust_n=20.0,
               propellant_used_kg=[0.24, 0.22, 0.19, 0.21], total_propellant_kg=0.86,
               start_position_m=[0.0, 0.0, 7.6], phase='capturing')


def write_protocol(folder, episodes: int = EPISODES, time_limit_s: float = 1.0):
  """A protocol of `episodes` static episodes (start 0..; x 3 nets x 2 controllers past 200)."""
  path = pathlib.Path(folder) / 'faults.toml'
  configs = 1 if episodes <= 200 else 6
  grid = (f'start = {{ range = [0, {episodes}] }}\n' if configs == 1 else
          f'net = ["edges", "shell", "elasticity"]\ncontroller = ["pid", "smc"]\n'
          f'start = {{ range = [0, {episodes // configs}] }}\n')
  fixed = 'net = "edges"\ncontroller = "pid"\n' if configs == 1 else ''
  path.write_text(f'name = "faults"\ntask = "static_capture"\n[fixed]\n'
                  f'time_limit_s = {time_limit_s}\n{fixed}[grid]\n{grid}')
  return path


# How long a held run waits for its release file at the most, s.
HOLD_LIMIT_S = 300.0


def fake_run(sleep_s: float, hold=None):
  """A stand-in for `batch.run`: one made-up outcome per spec, every `sleep_s` seconds.

  With `hold` (a path): when first called (the store open), it writes `hold`.ready; after
  the first outcome it waits until `hold` exists, so a test orders two processes by files,
  not by how fast a loaded machine starts them.
  """
  def run(specs, **_):
    if hold is not None:
      pathlib.Path(f'{hold}.ready').touch()
    for index, spec in enumerate(specs):
      if hold is not None and index == 1:
        deadline = time.monotonic() + HOLD_LIMIT_S
        while not pathlib.Path(hold).exists() and time.monotonic() < deadline:
          time.sleep(0.01)
      if sleep_s:
        time.sleep(sleep_s)
      yield batch.EpisodeOutcome(spec, 'done', dict(METRICS, time_to_capture_s=float(
          dict(spec.params).get('start', 0))), 50)
  return run


def evaluate_fake(protocol_path, out, sleep_s: float = 0.0, hold=None) -> list:
  """`sweep.evaluate` with the stand-in runner (`fake_run`), in this process."""
  real = batch.run
  batch.run = fake_run(sleep_s, hold)
  try:
    return sweep.evaluate(protocol_lib.load(protocol_path), out, nthread=1, progress=False)
  finally:
    batch.run = real


def _child(argv) -> int:
  """`python benchmarks/faults.py --child PROTOCOL OUT SLEEP [HOLD]`: one run, CLI-style
  errors (HOLD: `fake_run`'s)."""
  path, out, sleep_s = argv[0], argv[1], float(argv[2])
  try:
    evaluate_fake(path, out, sleep_s, argv[3] if len(argv) > 3 else None)
  except ValueError as error:
    print(f'debris-suite: error: {" ".join(str(error).split())}', file=sys.stderr)
    return 2
  except OSError as error:
    print(f'debris-suite: error: {error}', file=sys.stderr)
    return 2
  return 0


def interruptible(preexec_fn=None):
  """A child's `preexec_fn` that gives it Ctrl-C back, then runs `preexec_fn`.

  A shell starts background jobs with SIGINT ignored, and Python then never installs its
  KeyboardInterrupt handler: a bench or test run in the background would see children that
  cannot be interrupted. Resetting SIGINT to its default before the exec makes the child's
  Python install the handler, however its parent was started.
  """
  def reset():
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if preexec_fn is not None:
      preexec_fn()
  return reset


def spawn(protocol_path, out, sleep_s: float, preexec_fn=None, prefix=(), hold=None):
  command = [*prefix, sys.executable, str(pathlib.Path(__file__).resolve()), '--child',
             str(protocol_path), str(out), str(sleep_s), *([str(hold)] if hold else [])]
  return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          preexec_fn=interruptible(preexec_fn), cwd=ROOT)


def _ids(protocol_path) -> set:
  return {spec.id for spec in protocol_lib.load(protocol_path).episodes()}


def _count(out) -> int:
  try:
    return len(results.read(out))
  except results.ResultsError:
    return -1


def check_final(protocol_path, out, before=()) -> dict:
  """Runs the protocol again without the fault; counts lost, duplicated and changed records."""
  records = evaluate_fake(protocol_path, out)
  ids = [r['id'] for r in records]
  expected = _ids(protocol_path)
  on_disk = {r['id']: r for r in results.read(out)}
  changed = sum(on_disk.get(r['id']) != r for r in before)
  return dict(final=len(ids), lost=len(expected - set(ids)) + changed,
              duplicated=len(ids) - len(set(ids)))


def _row(fault, tries, lost=0, duplicated=0, ended='', notes=''):
  return dict(fault=fault, tries=tries, lost=lost, duplicated=duplicated, ended=ended,
              notes=notes)


def sigkill(tmp, points: int = 20, rng=None) -> dict:
  """SIGKILL of a run at `points` random moments (from start-up to the last commit)."""
  rng = rng or random.Random(0)
  protocol_path = write_protocol(tmp)
  lost = duplicated = 0
  landed = []
  for k in range(points):
    # Kills come in pairs on one folder: the second hits a run resumed after the first.
    out = pathlib.Path(tmp) / f'kill{k // 2}'
    before = results.read(out) if results.db_path(out).exists() else []
    child = spawn(protocol_path, out, 0.015)
    if k % 5 == 4:  # During start-up: imports, lock, opening the store.
      time.sleep(rng.uniform(0.0, 0.7))
    else:  # While it commits: the store is open once its lock file names the process.
      while child.poll() is None and not (out / results.LOCK_NAME).exists():
        time.sleep(0.005)
      time.sleep(rng.uniform(0.0, 0.8))
    child.send_signal(signal.SIGKILL)
    child.wait()
    committed = results.read(out) if results.db_path(out).exists() else []
    landed.append(len(committed))
    lost += sum(r not in committed for r in before)  # Nothing committed may go.
    if k % 2 or k == points - 1:
      final = check_final(protocol_path, out, committed)
      lost += final['lost']
      duplicated += final['duplicated']
  notes = (f'kills landed after {min(landed)}-{max(landed)} of {EPISODES} commits '
           f'({sum(0 < n < EPISODES for n in landed)} mid-run); each run resumed to '
           f'{EPISODES}')
  return _row('SIGKILL of evaluate at a random moment', points, lost, duplicated,
              'resumed; committed records unchanged', notes)


def two_writers(tmp, tries: int = 2) -> dict:
  """A second run started on a folder while a first one writes it.

  The first holds after its first episode until the second has ended (`fake_run`'s hold),
  so the order does not depend on how fast a loaded machine starts either process.
  """
  protocol_path = write_protocol(tmp)
  lost = duplicated = 0
  message = ''
  refused = 0
  for k in range(tries):
    out = pathlib.Path(tmp) / f'two{k}'
    release = pathlib.Path(tmp) / f'release{k}'
    first = spawn(protocol_path, out, 0.05, hold=release)
    while not pathlib.Path(f'{release}.ready').exists() and first.poll() is None:
      time.sleep(0.01)  # The first has the store open.
    second = spawn(protocol_path, out, 0.05)
    second_code = second.wait()
    release.touch()
    codes = (first.wait(), second_code)
    _, err = second.communicate()
    if codes == (0, 2) and 'being written by process' in err:
      refused += 1
      message = err.strip().splitlines()[-1]
    final = check_final(protocol_path, out)
    lost += final['lost']
    duplicated += final['duplicated']
  return _row('two evaluate runs on one folder', tries, lost, duplicated,
              f'second refused at once in {refused} of {tries}: `{_short(message)}`')


def reader_while_writing(tmp, episodes: int = 300) -> dict:
  """Reads, and attempts to open a second writer, while a run appends."""
  protocol_path = write_protocol(tmp, episodes=episodes)
  out = pathlib.Path(tmp) / 'reader'
  child = spawn(protocol_path, out, 0.0)
  reads = refused = bad = 0
  seen = {}
  while child.poll() is None:
    if not results.db_path(out).exists():
      time.sleep(0.01)
      continue
    try:
      records = results.read(out)
    except results.ResultsError:
      bad += 1
      continue
    reads += 1
    ids = [r['id'] for r in records]
    bad += len(ids) != len(set(ids)) or len(ids) < len(seen)
    bad += sum(seen.get(r['id'], r) != r for r in records)
    seen.update({r['id']: r for r in records})
    try:
      with results.ResultStore(out):
        bad += _count(out) != episodes  # Gets in only once the run has finished.
    except results.StoreLockedError:
      refused += 1
  final = check_final(protocol_path, out, list(seen.values()))
  return _row('a reader (and a would-be writer) while a run appends', reads,
              final['lost'] + bad, final['duplicated'],
              f'{reads} reads all consistent; second writer refused {refused} times',
              f'{episodes} episodes appended')


def folder_deleted(tmp) -> dict:
  """The results folder removed while a run writes to it."""
  protocol_path = write_protocol(tmp)
  out = pathlib.Path(tmp) / 'deleted'
  child = spawn(protocol_path, out, 0.02)
  while _count(out) < 5 and child.poll() is None:
    time.sleep(0.02)
  shutil.rmtree(out)
  code = child.wait()
  message = child.communicate()[1].strip().splitlines()[-1:] or ['']
  final = check_final(protocol_path, out)
  return _row('results folder deleted mid-run', 1, final['lost'], final['duplicated'],
              f'exit {code}: `{_short(message[0])}`; rerun wrote all {final["final"]}')


def disk_full(tmp, limit_bytes: int = 96 * 1024) -> dict:
  """The file-size limit (RLIMIT_FSIZE) reached mid-run, as on a full disk."""
  protocol_path = write_protocol(tmp)
  out = pathlib.Path(tmp) / 'full'

  def limit():
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

  child = spawn(protocol_path, out, 0.0, preexec_fn=limit)
  code = child.wait()
  message = child.communicate()[1].strip().splitlines()[-1:] or ['']
  before = results.read(out)
  final = check_final(protocol_path, out, before)
  return _row(f'disk full (RLIMIT_FSIZE {limit_bytes // 1024} KiB)', 1, final['lost'],
              final['duplicated'],
              f'exit {code} after {len(before)} commits: `{_short(message[0])}`; rerun '
              f'wrote the other {EPISODES - len(before)}')


def read_only(tmp) -> dict:
  """A results folder nobody may write: evaluate refuses, read and report's reader work."""
  protocol_path = write_protocol(tmp)
  out = pathlib.Path(tmp) / 'readonly'
  evaluate_fake(protocol_path, out)
  before = results.read(out)
  data = results.db_path(out).read_bytes()
  paths = [out, *out.iterdir()]
  for path in paths:
    path.chmod(0o555 if path.is_dir() else 0o444)
  prefix = _without_root_override()
  try:
    child = spawn(protocol_path, out, 0.0, prefix=prefix)
    code = child.wait()
    message = child.communicate()[1].strip().splitlines()[-1:] or ['']
    reader = subprocess.run([*prefix, sys.executable, '-c',
                             'import sys; from debris_suite.evaluation import results; '
                             'print(len(results.read(sys.argv[1])))', str(out)],
                            capture_output=True, text=True, cwd=ROOT)
  finally:
    for path in paths:
      path.chmod(0o755 if path.is_dir() else 0o644)
  unchanged = results.db_path(out).read_bytes() == data
  final = check_final(protocol_path, out, before)
  return _row('read-only results folder', 1, final['lost'] + (not unchanged),
              final['duplicated'],
              f'evaluate exit {code}: `{_short(message[0])}`; a reader read '
              f'{reader.stdout.strip() or reader.stderr.strip()[-80:]} of {len(before)}')


def _without_root_override():
  """A command prefix that makes root obey file modes (setpriv), or () for other users."""
  if os.geteuid() != 0:
    return ()
  if shutil.which('setpriv') is None:
    raise RuntimeError('running as root without setpriv: cannot make a folder read-only')
  return ('setpriv', '--bounding-set=-dac_override,-dac_read_search,-fowner')


def damaged_database(tmp, tries: int = 40, rng=None) -> dict:
  """Garbage bytes written at, or the file cut at, a random offset of a finished store."""
  rng = rng or random.Random(1)
  protocol_path = write_protocol(tmp)
  clean = pathlib.Path(tmp) / 'clean'
  evaluate_fake(protocol_path, clean)
  good = results.read(clean)
  data = results.db_path(clean).read_bytes()
  intact = refused = wrong = crashed = rewritten = 0
  message = ''
  for k in range(tries):
    out = pathlib.Path(tmp) / f'damaged{k}'
    out.mkdir()
    offset = rng.randrange(len(data))
    if k % 2:
      damaged = data[:offset]
    else:
      junk = bytes(rng.randrange(256) for _ in range(rng.choice((1, 16, 256))))
      damaged = data[:offset] + junk + data[offset + len(junk):]
    results.db_path(out).write_bytes(damaged)
    try:
      try:
        records = results.read(out)
      finally:
        rewritten += results.db_path(out).read_bytes() != damaged  # Readers never write.
      if records == good:
        intact += 1
      else:
        wrong += 1
    except results.ResultsError as error:
      refused += 1
      message = str(error)
      try:  # A writer must refuse too, and leave the file as it found it.
        with results.ResultStore(out):
          pass
        wrong += 1
      except results.ResultsError:
        rewritten += results.db_path(out).read_bytes() != damaged
    except Exception:  # pylint: disable=broad-except  (counted: must be none)
      crashed += 1
  return _row('garbage or truncation at a random offset of episodes.sqlite', tries,
              wrong + crashed + rewritten, 0,
              f'{refused} refused as damaged (file left as found), {intact} read back all '
              f'{len(good)} intact, {wrong} read back wrong, {crashed} crashed: '
              f'`{_short(message, 110)}`',
              'a refused store is left byte for byte as found, its records in it; what the '
              'damaged bytes held is gone (the store keeps no second copy: keep exports or '
              'backups). A damaged record is caught by its checksum, never returned')


def damaged_jsonl(tmp, tries: int = 40, rng=None) -> dict:
  """A blank line, a garbage line, garbage bytes, or a cut, anywhere in an exported JSONL."""
  rng = rng or random.Random(2)
  protocol_path = write_protocol(tmp)
  clean = pathlib.Path(tmp) / 'jsonl_clean'
  evaluate_fake(protocol_path, clean)
  good = results.read(clean)
  export = pathlib.Path(tmp) / 'export.jsonl'
  transfer.export(clean, export)
  data = export.read_bytes()
  lines = data.split(b'\n')
  intact = refused = silent = crashed = at_boundary = 0
  message = ''
  for k in range(tries):
    kind = k % 4
    if kind == 0:
      at = rng.randrange(len(lines))
      damaged = b'\n'.join(lines[:at] + [b''] + lines[at:])
    elif kind == 1:
      at = rng.randrange(len(lines))
      damaged = b'\n'.join(lines[:at] + [b'#garbage{'] + lines[at:])
    elif kind == 2:
      offset = rng.randrange(len(data) - 1)
      damaged = data[:offset] + b'\x00\xff{' + data[offset + 3:]
    else:
      offset = rng.randrange(1, len(data) - 1)
      at_boundary += data[offset - 1:offset] == b'\n'
      damaged = data[:offset]
    path = pathlib.Path(tmp) / f'damaged{k}.jsonl'
    path.write_bytes(damaged)
    try:
      records = results.read_jsonl(path)
      if [r['id'] for r in records] == [r['id'] for r in good]:
        intact += 1
      else:
        silent += 1
    except results.ResultsError as error:
      refused += 1
      message = str(error)
    except Exception:  # pylint: disable=broad-except
      crashed += 1
  return _row('blank line, garbage line, garbage bytes or a cut anywhere in an exported '
              'episodes.jsonl', tries, silent + crashed, 0,
              f'{refused} refused naming the line, {intact} read all {len(good)} (blank '
              f'lines): `{_short(message, 110)}`',
              f'{at_boundary} cut(s) fell exactly on a line end, which leaves a shorter valid '
              f'JSONL (a format without a count cannot tell): the store of record is the '
              f'database' if at_boundary else 'nothing is read from a file with a bad line')


# --- The command line's own faults: what a user does (issue 24) ----------------------------

FAULTY_AGENTS = '''"""Agents that fail, for benchmarks/faults.py."""
import numpy as np


def raises(env):
  raise RuntimeError('this factory fails')


def five_numbers(env):
  return lambda timestep: np.zeros(5)


def policy_raises(env):
  def act(timestep):
    raise ZeroDivisionError('division by zero')
  return act
'''


def _cli_child(argv) -> int:
  """`python benchmarks/faults.py --cli SLEEP ARG...`: `debris-suite ARG...` with the stand-in
  runner (one made-up outcome every SLEEP s; -1: the runner fails before its first)."""
  sleep_s = float(argv[0])
  if sleep_s < 0:
    def failing(specs, **_):
      raise RuntimeError('the runner failed before its first episode')
      yield  # pylint: disable=unreachable
    batch.run = failing
  else:
    batch.run = fake_run(sleep_s)
  from debris_suite import cli
  return cli.entry_point(argv[1:])


def spawn_cli(argv, sleep_s: float = 0.0, env=None, cwd=None):
  """`debris-suite ARGV` in a child process with the stand-in runner (`_cli_child`)."""
  command = [sys.executable, str(pathlib.Path(__file__).resolve()), '--cli', str(sleep_s),
             *map(str, argv)]
  return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          cwd=cwd or ROOT, env=env, preexec_fn=interruptible())


def one_line(err: str) -> str:
  """The last line of a command's stderr (a progress bar's carriage returns dropped)."""
  lines = [line.rsplit('\r', 1)[-1] for line in err.strip().splitlines()]
  return lines[-1] if lines else ''


def folder_state(folder) -> dict:
  """Every file under `folder` (a folder included) with its bytes' digest."""
  folder = pathlib.Path(folder)
  if not folder.exists():
    return {}
  out = {'.': 'folder'}
  for path in sorted(folder.rglob('*')):
    out[str(path.relative_to(folder))] = ('folder' if path.is_dir() else
                                          hashlib.sha256(path.read_bytes()).hexdigest())
  return out


def store_state(folder) -> dict:
  """The store's own files and their bytes: the database, its WAL and its lock file (SQLite's
  shared-memory index, `-shm`, is a cache it rebuilds, and not compared)."""
  return {name: digest for name, digest in folder_state(folder).items()
          if not name.endswith('-shm')}


def signals(tmp, tries: int = 6, rng=None) -> dict:
  """SIGINT (Ctrl-C) or SIGTERM of `debris-suite evaluate` at a random moment of a run."""
  rng = rng or random.Random(3)
  tmp = pathlib.Path(tmp).resolve()  # The children run in the repository root.
  protocol_path = write_protocol(tmp)
  lost = duplicated = 0
  right = before_first = after_run = finished = 0
  message, wrong = '', []
  for k in range(tries):
    sig, code = (signal.SIGINT, 130) if k % 2 == 0 else (signal.SIGTERM, 143)
    out = pathlib.Path(tmp) / f'signal{k}'
    child = spawn_cli(['evaluate', protocol_path, '--out', out], 0.03)
    while child.poll() is None and not (out / results.LOCK_NAME).exists():
      time.sleep(0.005)
    # The first lands before any episode, the second after the run (while the report is
    # written), the others anywhere in the run.
    time.sleep(0.0 if k == 0 else 2.0 if k == 1 else rng.uniform(0.05, 1.1))
    child.send_signal(sig)
    _, err = child.communicate()
    line = one_line(err)
    committed = results.read(out) if results.db_path(out).exists() else []
    if (child.returncode == code and 'Traceback' not in err and
        (f'{len(committed)} of {EPISODES} episodes are kept in {out}' in line or
         (not committed and ('before any episode finished' in line or
                             'before the run began' in line) and not out.exists()) or
         (f'after the run: all {EPISODES} episodes are in' in line))):
      right += 1
      message = line
    elif child.returncode == 0:
      finished += 1  # The run and its report were done before the signal came.
    else:
      wrong.append(f'exit {child.returncode}: {line}')
    before_first += not committed
    after_run += 'after the run' in line
    final = check_final(protocol_path, out, committed)
    lost += final['lost']
    duplicated += final['duplicated']
  return _row('SIGINT or SIGTERM of evaluate at a random moment', tries, lost, duplicated,
              f'{right} of {tries} ended in one line with exit 130 / 143 and the number of '
              f'episodes kept: `{_short(message, 140)}`',
              f'{before_first} landed before the first episode (nothing left behind), '
              f'{after_run} after the run (while the report was written); each run resumed to '
              f'{EPISODES}' + (f'; {finished} came after the command had finished' if finished
                               else '') +
              ''.join(f'; NOT RIGHT: `{_short(w, 150)}`' for w in wrong))


def refusals(tmp) -> dict:
  """Commands that must be refused and leave the store's bytes as they were."""
  tmp = pathlib.Path(tmp).resolve()  # The children run in the repository root.
  protocol_path = write_protocol(tmp)
  clean = pathlib.Path(tmp) / 'store'
  evaluate_fake(protocol_path, clean)
  killed = pathlib.Path(tmp) / 'killed'
  child = spawn(protocol_path, killed, 0.02)
  while _count(killed) < 5 and child.poll() is None:
    time.sleep(0.01)
  child.send_signal(signal.SIGKILL)
  child.wait()
  empty = pathlib.Path(tmp) / 'empty'
  empty.mkdir()
  results.db_path(empty).write_bytes(b'')
  (pathlib.Path(tmp) / 'changed').mkdir()
  changed = write_protocol(pathlib.Path(tmp) / 'changed', time_limit_s=2.0)
  existing = pathlib.Path(tmp) / 'existing.jsonl'
  existing.write_text('kept\n')
  other_db = pathlib.Path(tmp) / 'other.db'
  other_db.write_bytes(results.db_path(clean).read_bytes())
  cases = [(['export', clean, '--out', clean / name] + force, clean)
           for name in (results.DB_NAME, results.DB_NAME + '-wal', results.DB_NAME + '-shm',
                        results.LOCK_NAME) for force in ([], ['--force'])]
  cases += [(['export', clean, '--out', existing], existing),
            (['export', clean, '--out', other_db, '--force'], other_db),
            (['evaluate', changed, '--out', clean], clean),
            (['evaluate', changed, '--out', killed], killed),
            (['evaluate', protocol_path, '--out', empty], empty),
            (['report', empty], empty),
            (['export', empty, '--out', pathlib.Path(tmp) / 'e.jsonl'], empty)]
  refused = unchanged = 0
  messages = []
  for argv, watched in cases:
    before = store_state(watched) if watched.is_dir() else watched.read_bytes()
    child = spawn_cli(argv)
    _, err = child.communicate()
    refused += (child.returncode == 2 and 'Traceback' not in err and
                len(err.strip().splitlines()) == 1)
    unchanged += before == (store_state(watched) if watched.is_dir() else watched.read_bytes())
    messages.append(one_line(err))
  recover = sum('.recover' in m for m in messages[-3:])
  return _row('refused commands: export over a store\'s own files (with and without --force), '
              'over an existing file or another database; evaluate of a changed protocol '
              '(clean store and killed writer); a 0-byte store', len(cases),
              len(cases) - unchanged, 0,
              f'{refused} of {len(cases)} refused in one line with exit 2, {unchanged} left the '
              f'store (or file) byte for byte as it was: `{_short(messages[0], 120)}`',
              f'the 0-byte store is called empty, never sent to `.recover` ({recover} of 3 '
              f'mention it); the changed protocol: `{_short(messages[10], 150)}`')


def ray_http_server():
  """A local HTTP server (the fake Ray head) and its port; the caller terminates it."""
  with socket.socket() as probe:
    probe.bind(('127.0.0.1', 0))
    port = probe.getsockname()[1]
  server = subprocess.Popen([sys.executable, '-m', 'http.server', str(port), '--bind',
                             '127.0.0.1'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
  deadline = time.time() + 20
  while time.time() < deadline:
    try:
      socket.create_connection(('127.0.0.1', port), timeout=1).close()
      break
    except OSError:
      time.sleep(0.05)
  return server, port


def early_failures(tmp) -> dict:
  """Runs that fail before their first episode: the folder is left as it was found."""
  tmp = pathlib.Path(tmp).resolve()  # The children run in the repository root.
  protocol_path = write_protocol(tmp, episodes=2)
  (tmp / 'faulty_agents.py').write_text(FAULTY_AGENTS)
  (tmp / 'bad.obj').write_text('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n')
  for name, extra in (('mesh.toml', f'"debris.mesh_path" = "{tmp / "bad.obj"}"\n'),
                      ('direction.toml', 'start_direction = [1e308, 1e308, 1e308]\n')):
    (tmp / name).write_text(protocol_path.read_text().replace('[grid]', extra + '[grid]'))
  env = dict(os.environ, PYTHONPATH=str(tmp) + os.pathsep + os.environ.get('PYTHONPATH', ''))
  try:
    import ray  # noqa: F401  (the cluster extra)
    server, port = ray_http_server()
  except ImportError:
    server = port = None
  cases = [('a factory that raises', ['--agent', 'faulty_agents:raises'], protocol_path, 0.0),
           ('a factory of the wrong signature', ['--agent', 'os:getcwd'], protocol_path, 0.0),
           ('a policy returning 5 numbers', ['--agent', 'faulty_agents:five_numbers'],
            protocol_path, 0.0),
           ('a policy that raises', ['--agent', 'faulty_agents:policy_raises'], protocol_path,
            0.0),
           ('a mesh MuJoCo cannot read', [], tmp / 'mesh.toml', 0.0),
           ('start_direction 1e308', [], tmp / 'direction.toml', 0.0),
           ('a runner that fails at once', [], protocol_path, -1)]
  if port is not None:
    cases.append(('a Ray address that is an HTTP server',
                  ['--backend', 'ray', '--address', f'127.0.0.1:{port}'], protocol_path, 0.0))
  tries = clean = one = 0
  slowest = ray_s = 0.0
  try:
    for k, (what, options, path, sleep_s) in enumerate(cases):
      for state in ('absent', 'empty', 'other file') if k in (0, 4) else ('absent',):
        out = tmp / f'early{k}_{state.replace(" ", "_")}' / 'results'
        if state != 'absent':
          out.mkdir(parents=True)
          if state == 'other file':
            (out / 'notes.txt').write_text('mine\n')
        before = folder_state(out.parent)
        start = time.perf_counter()
        child = spawn_cli(['evaluate', path, '--out', out, *options], sleep_s, env=env)
        _, err = child.communicate(timeout=120)
        slowest = max(slowest, time.perf_counter() - start)
        if '--backend' in options:
          ray_s = time.perf_counter() - start
        tries += 1
        clean += folder_state(out.parent) == before
        one += (child.returncode in (1, 2, 4) and 'Traceback' not in err and
                one_line(err).startswith('debris-suite: error:'))
  finally:
    if server is not None:
      server.terminate()
      server.wait()
  return _row('a run that fails before its first episode (a failing agent factory or policy, '
              'one of the wrong signature, an unreadable mesh, start_direction 1e308, a failing '
              'runner, a Ray address that is an HTTP server)', tries, tries - clean, 0,
              f'{clean} of {tries} left the folder as found (absent, empty or holding another '
              f'file), {one} of {tries} said why in one line; slowest {slowest:.1f} s',
              f'the Ray address (an HTTP server, which accepts TCP) was refused in '
              f'{ray_s:.1f} s, the command included; every network wait is bounded (27 s at '
              f'most)' if port is not None else
              'Ray not installed: the Ray address case was not run')


def _real_cli(argv):
  """`debris-suite ARGV` in a child process, simulating for real."""
  return subprocess.run([sys.executable, '-m', 'debris_suite', *map(str, argv)], cwd=ROOT,
                        capture_output=True, text=True, check=False)


def runner_failures(tmp) -> dict:
  """The same failing episodes through every CPU runner `evaluate` has (the batch runner, a
  dm_env agent in the composer runner, a batched policy): each run must store them as
  `diverged` with the same steps and MuJoCo's cause, and exit 0 (one bad episode does not
  end a run)."""
  tmp = pathlib.Path(tmp).resolve()
  runs = [('batch', []), ('composer, dm_env agent',
                          ['--agent', 'debris_suite.agents.examples:make_pd_agent']),
          ('batched policy', ['--agent', 'debris_suite.agents.examples:PdPolicy'])]
  kinds = {'first step (membrane, young_pa 1e20)': ('elasticity', 1e20),
           'start (shell, young_pa 1e28)': ('shell', 1e28)}
  tries = agreeing = 0
  seen = []
  for kind, (net, young) in kinds.items():
    path = tmp / f'{net}.toml'
    path.write_text(f'name = "fail_{net}"\ntask = "static_capture"\n[grid]\nstart = [0, 1]\n'
                    f'[fixed]\nnet = "{net}"\nnodes = 4\nyoung_pa = {young:g}\n'
                    'time_limit_s = 1.0\n')
    stored = {}
    for name, extra in runs:
      out = tmp / f'{net}_{len(stored)}'
      done = _real_cli(['evaluate', path, '--out', out, *extra])
      records = list(results.read(out)) if done.returncode == 0 else []
      stored[name] = sorted((r['params'].get('start'), r['status'], r['steps'],
                             'mjWARN_INERTIA' in r.get('reason', '')) for r in records)
      tries += 1
    first = next(iter(stored.values()))
    agreeing += sum(value == first and len(value) == 2 and
                    all(status == 'diverged' and named for _, status, _, named in value)
                    for value in stored.values())
    seen.append(f'{kind}: {first}')
  return _row('the same failing episodes (MuJoCo warns mjWARN_INERTIA) through the batch '
              'runner, a dm_env agent and a batched policy', tries, 0, 0,
              f'{agreeing} of {tries} runs stored both as diverged, after the steps and with '
              f'the cause the others stored, exit 0', '; '.join(seen))


def input_bounds(tmp) -> dict:
  """Protocols whose values cannot mean a net capture: refused by `evaluate` in one line
  before anything is built or written."""
  tmp = pathlib.Path(tmp).resolve()
  cases = ['"net.side_length_m" = 1e300', '"physics.iterations" = 1000000000000',
           '"envisat.mass_kg" = 1e-12', '"debris.scale" = 1e-6',
           '"net.node_radius_m" = 5.0\nnodes = 4', 'nodes = 6\n"net.rows" = 3',
           'control_timestep_s = 100000.0\ntime_limit_s = 1.0', 'spin_deg_s = 1e9']
  refused, messages = 0, []
  for k, fixed in enumerate(cases):
    task, grid = (('tumbling_capture', 'alpha_deg = [0.0]') if 'spin' in fixed
                  else ('static_capture', 'start = [0]'))
    path = tmp / f'bound{k}.toml'
    path.write_text(f'name = "bound{k}"\ntask = "{task}"\n[grid]\n{grid}\n'
                    f'[fixed]\n{fixed}\n')
    out = tmp / f'bound{k}'
    done = _real_cli(['evaluate', path, '--out', out])
    err = done.stderr.strip()
    key = fixed.split('=')[0].strip().strip('"')
    refused += (done.returncode == 2 and 'Traceback' not in err and key in err and
                len(err.splitlines()) == 1 and not out.exists())
    messages.append(one_line(err))
  return _row('protocols with values that cannot mean a capture (a 1e300 m net, 1e12 solver '
              'iterations, a 1e-12 kg Envisat, debris.scale without a mesh, nodes that '
              'overlap, nodes with net.rows, a control step past the time limit, 1e9 deg/s)',
              len(cases), 0, 0,
              f'{refused} of {len(cases)} refused in one line naming the key, exit 2, nothing '
              f'written: '
              f'`{_short(messages[1], 120)}`', '')


def _short(text, width: int = 150) -> str:
  text = ' '.join(str(text).split()).replace('|', '/')
  return text if len(text) <= width else text[:width - 3] + '...'


def run_all(tmp, kills: int = 20, damage: int = 40) -> list:
  tmp = pathlib.Path(tmp)
  faults = [lambda d: sigkill(d, kills), two_writers, reader_while_writing, folder_deleted,
            disk_full, read_only, lambda d: damaged_database(d, damage),
            lambda d: damaged_jsonl(d, damage), signals, refusals, early_failures,
            runner_failures, input_bounds]
  rows = []
  for k, fault in enumerate(faults):
    folder = tmp / f'fault{k}'
    folder.mkdir()
    start = time.perf_counter()
    row = fault(folder)
    row['wall_s'] = time.perf_counter() - start
    for key in ('ended', 'notes'):  # Stable across runs.
      row[key] = row[key].replace(str(folder.resolve()), 'TMP').replace(str(folder), 'TMP')
    rows.append(row)
  return rows


def markdown(rows, command: str) -> str:
  lines = ['# Fault injection: the results store and the command line', '',
           f'Regenerate: `{command}` (tests: `python -m pytest -q tests/evaluation/'
           f'test_faults.py tests/faults`). A "record lost" is an episode of the protocol '
           f'missing after the run is repeated without the fault, or a record committed '
           f'before the fault that changed; for the damage rows, a wrong record returned or a '
           f'damaged file written to; for the refused commands, a store (or file) changed; '
           f'for the runs that fail before their first episode, anything left behind.', '',
           '| fault | tries | records lost | duplicated | how it ended | wall s |',
           '|---|---|---|---|---|---|']
  for row in rows:
    lines.append(f'| {row["fault"]} | {row["tries"]} | {row["lost"]} | {row["duplicated"]} | '
                 f'{row["ended"]} | {row["wall_s"]:.1f} |')
  lines += ['', 'Notes:']
  lines += [f'- {row["fault"]}: {row["notes"]}' for row in rows if row['notes']]
  lines += ['', f'In all: {sum(r["lost"] for r in rows)} records lost, '
            f'{sum(r["duplicated"] for r in rows)} duplicated over '
            f'{sum(r["tries"] for r in rows)} tries.', '']
  return '\n'.join(lines)


def main() -> int:
  if len(sys.argv) > 1 and sys.argv[1] == '--child':
    return _child(sys.argv[2:])
  if len(sys.argv) > 1 and sys.argv[1] == '--cli':
    return _cli_child(sys.argv[2:])
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('--kills', type=int, default=20)
  parser.add_argument('--damage', type=int, default=40)
  parser.add_argument('--out', default=str(ROOT / 'benchmarks' / 'results' / 'faults.md'))
  args = parser.parse_args()
  with tempfile.TemporaryDirectory() as tmp:
    rows = run_all(tmp, args.kills, args.damage)
  text = markdown(rows, 'python benchmarks/faults.py' + (
      f' --kills {args.kills}' if args.kills != 20 else '') + (
      f' --damage {args.damage}' if args.damage != 40 else ''))
  pathlib.Path(args.out).write_text(text)
  print(text)
  return 0 if all(r['lost'] == r['duplicated'] == 0 for r in rows) else 1


if __name__ == '__main__':
  sys.exit(main())
