"""The results store: one SQLite row per finished episode, committed as it finishes.

`results/<name>/episodes.sqlite` (the standard library's `sqlite3`, WAL journal, full sync)
holds three tables:

* `episodes`: one row per finished episode, `id` the primary key; `status` ('done' or
  'diverged'), `reason`, `task`, `seed`, `protocol`, `params` (every parameter, defaults
  filled in, as JSON: what `load` reruns it from), `settings` (JSON: the complete settings
  it ran with, `parameters.resolved_settings`: every scene, start, state-machine, tracker and
  capture field, resolved), `versions` (JSON: `provenance.versions()` of the process that
  ran it: debris_suite, commit, Python, MuJoCo, dm_control, numpy, platform), `metrics`
  (JSON), `steps`, `finished_unix_s` (wall clock at commit; NULL for imported records that
  had none), `run` (the `runs` row that wrote it) and `digest` (SHA-256 of the row's
  values, checked on every read);
* `runs`: one row per `evaluate` (or import) that wrote to the store: when, host, process,
  command line, the protocol's file, its text, its fingerprint and the writer's versions;
* `meta`: `schema_version`, the `versions` of the first run, and the protocol's
  `fingerprint` and `description` that every run into the folder must match.

A record is the whole truth about one episode: it reruns from its `params` alone, and its
`settings` say what those parameters meant when it ran (`tests/evaluation/
test_committed_results.py` checks both for every committed record).

Each episode is inserted and committed in its own transaction, so killing the process at any
moment loses at most the episodes in flight; SQLite's atomic commit and recovery replace
hand-written repair, and no code path here truncates, rewrites or deletes a record. A store
that fails SQLite's integrity check is refused, untouched, with a message.

One writer at a time: a writer holds an OS lock (`flock`) on `writer.lock` in the folder for
as long as it is open, and a second one fails at once naming the process that holds it.
Readers never block and see every committed episode.

Readable without the package: `sqlite3.connect(path)` or `pandas.read_sql('SELECT * FROM
episodes', connection)`. `read` (and so `report`) accepts a folder holding either the
database or an exported / older `episodes.jsonl`; `transfer.export` writes a flat JSONL or
CSV table and `transfer.import_jsonl` moves such a file into a database, keeping every
record.
"""

from __future__ import annotations

import datetime
import errno
import fcntl
import hashlib
import json
import os
import pathlib
import socket
import sqlite3
import sys
import time

from debris_suite.evaluation import files, provenance
from debris_suite.jsondata import jsonable  # noqa: F401  (re-exported: results.jsonable)

FILE_NAME = 'episodes.jsonl'  # An export, or the store of versions before SQLite.
DB_NAME = 'episodes.sqlite'
LOCK_NAME = 'writer.lock'
SCHEMA_VERSION = '2'
COLUMNS = ('id', 'status', 'reason', 'task', 'seed', 'protocol', 'params', 'settings',
           'versions', 'metrics', 'steps', 'finished_unix_s')
JSON_COLUMNS = ('params', 'settings', 'versions', 'metrics')
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
  run INTEGER PRIMARY KEY AUTOINCREMENT, started_unix_s REAL NOT NULL, host TEXT NOT NULL,
  pid INTEGER NOT NULL, command TEXT NOT NULL, protocol_file TEXT, protocol_text TEXT,
  fingerprint TEXT, source TEXT, versions TEXT);
CREATE TABLE IF NOT EXISTS episodes (
  id TEXT PRIMARY KEY NOT NULL, status TEXT NOT NULL CHECK (status IN ('done', 'diverged')),
  reason TEXT NOT NULL, task TEXT NOT NULL, seed INTEGER NOT NULL, protocol TEXT NOT NULL,
  params TEXT NOT NULL, settings TEXT NOT NULL, versions TEXT NOT NULL,
  metrics TEXT NOT NULL, steps INTEGER NOT NULL,
  finished_unix_s REAL, run INTEGER REFERENCES runs (run), digest TEXT NOT NULL);
"""


class ResultsError(ValueError):
  """A results folder cannot be read or written; the message names it and says why."""


class StoreLockedError(ResultsError):
  """Another process is writing to the results folder."""


class ProtocolChangedError(ResultsError):
  """The folder holds results of a protocol whose expanded episodes differ."""


def db_path(folder) -> pathlib.Path:
  return pathlib.Path(folder) / DB_NAME


SQLITE_HEADER = files.SQLITE_HEADER
# A store's own files: nothing is ever written over them but by the store itself.
STORE_FILES = (DB_NAME, DB_NAME + '-wal', DB_NAME + '-shm', DB_NAME + '-journal',
               DB_NAME + '.new', LOCK_NAME)


def _damaged(path, error) -> ResultsError:
  """The refusal of a damaged store, with what can be done about it.

  `.recover` is offered only for a file that is an SQLite database: an empty file or one
  that is not SQLite at all holds nothing it could recover.
  """
  try:
    with open(path, 'rb') as handle:
      head = handle.read(len(SQLITE_HEADER))
  except OSError:
    head = None
  if head == b'':
    return ResultsError(
        f'{path} is empty (0 bytes), not a results store: it holds no episodes; nothing was '
        f'changed. Remove it (or move it away) and run again, or use another `out`')
  if head is not None and head != SQLITE_HEADER:
    return ResultsError(
        f'{path} is not an SQLite database (it does not start with SQLite\'s header; a '
        f'results store always does); nothing was changed. Move it away and run again, or '
        f'use another `out`')
  return ResultsError(
      f'{path} is damaged ({error}); nothing was changed. Keep a copy, then recover what '
      f'SQLite can read with `sqlite3 {path} .recover` or rerun into a new folder')


def _connect_read(path: pathlib.Path) -> sqlite3.Connection:
  """A connection for reading that works beside a writer, after a kill, and read-only.

  Read-write where the folder allows it (after a kill SQLite must replay the last commits
  from the WAL before it can read them, which a read-only connection cannot); else read-only;
  else, in a folder nobody can write to (so nobody is writing), as an immutable file.
  """
  resolved = path.resolve()
  last = None
  for mode in ('rw', 'ro', None):
    uri = f'file:{resolved}?mode={mode}' if mode else f'file:{resolved}?immutable=1'
    try:
      connection = sqlite3.connect(uri, uri=True, timeout=30)
      connection.execute('SELECT count(*) FROM episodes').fetchone()
      return connection
    except sqlite3.OperationalError as error:
      if 'no such table' in str(error):
        raise
      last = error
    wal = path.with_name(path.name + '-wal')
    if mode == 'ro' and wal.exists() and wal.stat().st_size:
      raise ResultsError(f'{path}: its last commits are still in {wal.name} (a writer was '
                         f'killed) and this folder cannot be written to replay them; make it '
                         f'writable and read again')
  raise last


def _values(record) -> tuple:
  """A record's column values, params and metrics as JSON text."""
  return tuple(json.dumps(record[key]) if key in JSON_COLUMNS else record[key]
               for key in COLUMNS)


def _digest(values) -> str:
  """SHA-256 of a row's values: SQLite has no checksum of its own, so a damaged byte in a
  record would otherwise read back as a wrong number."""
  return hashlib.sha256(json.dumps(list(values)).encode()).hexdigest()


def _row_record(row, path='') -> dict:
  values, digest = tuple(row[:len(COLUMNS)]), row[len(COLUMNS)]
  try:
    if digest != _digest(values):
      raise ValueError('its checksum does not match')
    record = dict(zip(COLUMNS, values))
    for key in JSON_COLUMNS:
      record[key] = json.loads(record[key])
  except (ValueError, TypeError) as error:
    raise _damaged(path, f'episode {values[0]!r}: {error}') from None
  return record


_SELECT = f'SELECT {", ".join(COLUMNS)}, digest FROM episodes ORDER BY rowid'


def read_db(path) -> list:
  """Every record in an `episodes.sqlite`, in the order they were committed."""
  path = pathlib.Path(path)
  try:
    connection = _connect_read(path)
    try:
      schema = dict(connection.execute('SELECT key, value FROM meta')).get('schema_version')
      if schema != SCHEMA_VERSION:
        raise ResultsError(f'{path} has schema {schema}; this version reads schema '
                           f'{SCHEMA_VERSION} (records with their settings and versions)')
      rows = connection.execute(_SELECT).fetchall()
    finally:
      connection.close()
  except sqlite3.DatabaseError as error:
    raise _damaged(path, error) from None
  return [_row_record(row, path) for row in rows]


def read_jsonl(path, allow_torn_tail: bool = False) -> list:
  """The records of a JSONL file (an export, or an older store), every line checked.

  Blank lines are skipped. A line that is not a JSON record, or a repeated id, raises
  `ResultsError` naming the file and line: nothing is dropped silently.

  Args:
    path: The file.
    allow_torn_tail: Accept (and skip) a last line without its newline that does not
      parse: the mark of an older store's writer killed in the middle of a write.
  """
  path = pathlib.Path(path)
  try:
    data = path.read_bytes()
  except OSError as error:
    raise ResultsError(f'{path}: cannot read: {error.strerror or error}') from None
  lines = data.split(b'\n')
  records, seen = [], {}
  for number, line in enumerate(lines, 1):
    if not line.strip():
      continue
    try:
      record = json.loads(line.decode('utf-8'))
      if not isinstance(record, dict) or not isinstance(record.get('id'), str):
        raise ValueError('not a record with an id')
      missing = [key for key in ('status', 'task', 'params', 'metrics') if key not in record]
      if missing:
        raise ValueError(f'missing {", ".join(missing)}')
    except (ValueError, UnicodeDecodeError) as error:
      if allow_torn_tail and number == len(lines) and not data.endswith(b'\n'):
        break  # The cut-short last write of a killed writer.
      raise ResultsError(f'{path}:{number}: not a valid episode record ({error}); fix or '
                         f'remove that line, nothing was read') from None
    if record['id'] in seen:
      raise ResultsError(f'{path}:{number}: episode {record["id"]} already on line '
                         f'{seen[record["id"]]}; a results file holds each episode once')
    seen[record['id']] = number
    records.append(record)
  return records


def read(folder) -> list:
  """The records in a results folder: its database, else its `episodes.jsonl`.

  Raises:
    ResultsError: For a damaged database or an invalid line (named).
  """
  folder = pathlib.Path(folder)
  if db_path(folder).exists():
    return read_db(db_path(folder))
  if (folder / FILE_NAME).exists():
    return read_jsonl(folder / FILE_NAME)
  return []


def _holder(lock_path) -> str:
  try:
    text = pathlib.Path(lock_path).read_text().strip()
  except OSError:
    text = ''
  return text or 'another process'


def record_of(outcome) -> dict:
  """The record the store keeps of an episode's outcome (`runners.rows.EpisodeOutcome`:
  spec, status, metrics, physics steps, reason): every parameter with its default, the
  resolved settings, the versions and arithmetic that ran it."""
  from debris_suite.suite import parameters  # Imported here so readers stay light.
  spec = outcome.spec
  params = jsonable(parameters.full_params(spec.task, dict(spec.params)))
  if getattr(spec, 'agent', ''):  # A user's agent; absent for the built-in controllers.
    params['agent'] = spec.agent
  return dict(id=spec.id, status=outcome.status, reason=outcome.reason, task=spec.task,
              seed=spec.seed, protocol=spec.protocol, params=params,
              settings=parameters.resolved_settings(spec.task, dict(spec.params)),
              versions=provenance.versions(), metrics=outcome.metrics,
              steps=int(outcome.steps), finished_unix_s=time.time())


class ResultStore:
  """The single writer of a results folder's `episodes.sqlite`.

  Args:
    folder: The results folder (created if absent, with any missing parents). If opening
      fails, everything opening created (the store, its lock, the folders) is removed again,
      and `discard` does the same for a run that ends before its first episode.
    protocol: The `Protocol` being run, or None. Its fingerprint is stored with the first
      run; a later run whose fingerprint differs is refused (`ProtocolChangedError`, naming
      what changed). A store imported without a protocol takes the first protocol whose
      episodes include every stored one with the same parameters.
    source: Where the records come from, for the `runs` table (imports).

  An existing store is checked through a read-only connection (SQLite's integrity check,
  the schema, every record's checksum and the protocol's fingerprint) before anything is
  written to it, so a store that is refused is left byte for byte as it was.

  Raises:
    StoreLockedError: Another process is writing the folder.
    ProtocolChangedError: See `protocol`.
    ResultsError: The folder cannot be written, holds an older `episodes.jsonl` store (import
      it first), or its database is damaged.
  """

  def __init__(self, folder, protocol=None, source: str | None = None):
    self.folder = pathlib.Path(folder)
    self.path = db_path(self.folder)
    self._lock = self._connection = None
    self._owned = False  # Whether this process got the lock (only then may it remove files).
    self._opened = False  # Whether opening succeeded (checks passed, the run recorded).
    self.records, self.done_ids = [], set()
    # What this opening creates, so that `discard` can take exactly that away again.
    self._created_folders = []
    parent = self.folder
    while not parent.exists() and parent != parent.parent:
      self._created_folders.append(parent)
      parent = parent.parent
    self._created_lock = not (self.folder / LOCK_NAME).exists()
    self.created_db = not self.path.exists()
    self._previous_holder = None
    try:
      self._open(protocol, source)
    except BaseException:
      self._restore_holder()  # A refused store keeps even its lock file's line.
      self.discard()
      raise

  def _restore_holder(self) -> None:
    if self._lock is None or self._previous_holder is None:
      return
    try:
      self._lock.seek(0)
      self._lock.truncate()
      self._lock.write(self._previous_holder)
      self._lock.flush()
    except OSError:
      pass

  def discard(self) -> bool:
    """Closes the store and removes what opening it created, if it holds no episode.

    For a run that ends before its first episode (a failing agent, an interrupt) or a store
    that is refused: the folder is left as it was found (a lock file this opening created is
    removed too). A store that existed before, or that holds an episode, is only closed.
    Returns whether the store was removed.
    """
    owned = self._claim()
    remove_store = (owned and self.created_db and not self.records and
                    not (self._connection is not None and self.stored_ids()))
    self.close()
    if not owned:
      return False
    names = [DB_NAME + suffix for suffix in ('', '-wal', '-shm', '-journal', '.new',
                                             '.new-journal')] if remove_store else []
    if self._created_lock and (remove_store or not self._opened):
      names.append(LOCK_NAME)  # A store refused, or removed: its lock goes too.
    for name in names:
      try:
        (self.folder / name).unlink()
      except OSError:
        pass
    for folder in self._created_folders:  # Deepest first; only if nothing else is there.
      try:
        folder.rmdir()
      except OSError:
        break
    return remove_store

  def _claim(self) -> bool:
    """Whether this process holds the lock: an interrupt may land after the lock file was
    created and before it was taken, and then it is taken here if no other process holds
    it, so that what this opening created can be removed again."""
    if self._owned:
      return True
    if self._lock is None:
      if not (self._created_lock and (self.folder / LOCK_NAME).exists()):
        return False
      try:
        self._lock = open(self.folder / LOCK_NAME, 'a+', encoding='utf-8')
      except OSError:
        return False
    try:
      fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
      return False
    self._owned = True
    return True

  def _open(self, protocol, source) -> None:
    folder = self.folder
    try:
      folder.mkdir(parents=True, exist_ok=True)
      self._lock = open(folder / LOCK_NAME, 'a+', encoding='utf-8')
    except OSError as error:
      raise ResultsError(f'cannot write results to {folder}: '
                         f'{error.strerror or error}') from None
    try:
      fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as error:
      if error.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
        raise ResultsError(f'cannot lock {folder / LOCK_NAME}: {error}') from None
      holder = _holder(folder / LOCK_NAME)
      self._lock.close()
      self._lock = None
      raise StoreLockedError(f'{folder} is being written by {holder}; wait for it to '
                             f'finish or use another `out`') from None
    self._owned = True
    command = ' '.join(sys.argv)
    since = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M:%S UTC')
    try:
      self._lock.seek(0)
      self._previous_holder = self._lock.read()
      self._lock.seek(0)
      self._lock.truncate()
      self._lock.write(f'process {os.getpid()} on {socket.gethostname()} since {since} '
                       f'({command})\n')
      self._lock.flush()
    except OSError as error:
      raise ResultsError(f'cannot write results to {folder}: '
                         f'{error.strerror or error}') from None
    if not self.path.exists() and (folder / FILE_NAME).exists() and source is None:
      raise ResultsError(f'{folder} holds {FILE_NAME} (an export, or a store written before '
                         f'SQLite); import it first: debris-suite import {folder}')
    self.created_db = not self.path.exists()
    try:
      if self.created_db:
        _create(self.path)
      else:  # Every check before anything (even the journal mode) is written to it.
        self._check_read_only(protocol)
      self._connection = sqlite3.connect(self.path, timeout=5, isolation_level=None)
      connection = self._connection
      if self.created_db:
        self.records = self._checked_records(connection)
      connection.execute('PRAGMA journal_mode=WAL')
      connection.execute('PRAGMA synchronous=FULL')
      self._inode = os.stat(self.path).st_ino
      self.done_ids = {record['id'] for record in self.records}
      if protocol is not None:
        self._check_protocol(protocol)
        self._store_fingerprint(protocol)
      self.run = connection.execute(
          'INSERT INTO runs (started_unix_s, host, pid, command, protocol_file, protocol_text, '
          'fingerprint, source, versions) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)',
          (time.time(), socket.gethostname(), os.getpid(), command,
           getattr(protocol, 'path', None), _protocol_text(protocol),
           protocol.fingerprint() if protocol is not None else None, source,
           json.dumps(provenance.versions()))).lastrowid
      connection.execute("INSERT OR IGNORE INTO meta VALUES ('versions', ?)",
                         (json.dumps(provenance.versions()),))
    except sqlite3.DatabaseError as error:
      raise self._sqlite_error(error) from None
    self._opened = True

  def _checked_records(self, connection) -> list:
    """Every record, after SQLite's integrity check, the tables and the schema (raises)."""
    check = connection.execute('PRAGMA quick_check').fetchone()[0]
    if check != 'ok':  # Refused before anything is written to it.
      raise _damaged(self.path, check)
    tables = {row[0] for row in connection.execute(
        "SELECT name FROM sqlite_master WHERE type = 'table'")}
    if not {'meta', 'runs', 'episodes'} <= tables:  # Always there: see `_create`.
      raise _damaged(self.path, 'its tables are missing')
    schema = dict(connection.execute('SELECT key, value FROM meta')).get('schema_version')
    if schema != SCHEMA_VERSION:
      raise ResultsError(
          f'{self.path} has schema {schema}, this version writes schema {SCHEMA_VERSION} '
          f'(records that carry their settings and versions); nothing was changed. Read '
          f'it with the version that wrote it, or rerun into a new folder')
    return [_row_record(row, self.path) for row in connection.execute(_SELECT)]

  def _check_read_only(self, protocol) -> None:
    """Checks an existing store through a read-only connection, so that a refusal (damage,
    schema, another protocol) leaves its bytes as they were; sets `records`.

    A store whose last commits are still in its WAL (a writer was killed) may need a
    connection that can write to replay them; then the checks run on that one (the replay
    is SQLite's recovery of committed episodes, not a change of them).
    """
    uri = f'file:{self.path.resolve()}?mode=ro'
    try:
      connection = sqlite3.connect(uri, uri=True, timeout=5)
    except sqlite3.OperationalError:
      connection = None
    if connection is not None:
      try:
        try:
          self.records = self._checked_records(connection)
        except sqlite3.OperationalError as error:
          if 'readonly' not in str(error) and 'unable to open' not in str(error):
            raise
          connection.close()
          connection = None
        else:
          if protocol is not None:
            self._check_protocol(protocol, connection)
      finally:
        if connection is not None:
          connection.close()
    if connection is None:
      writer = sqlite3.connect(self.path, timeout=5, isolation_level=None)
      try:
        self.records = self._checked_records(writer)
        if protocol is not None:
          self._check_protocol(protocol, writer)
      finally:
        writer.close()

  def _sqlite_error(self, error) -> ResultsError:
    text = str(error)
    if 'full' in text or 'disk' in text and 'image' not in text:
      return ResultsError(f'cannot write {self.path}: {text} (no episode was lost; free space '
                          f'and run again to go on)')
    if 'readonly' in text or 'read-only' in text or 'unable to open' in text:
      return ResultsError(f'cannot write results to {self.folder}: {text}')
    if isinstance(error, sqlite3.OperationalError) and 'locked' in text:
      return StoreLockedError(f'{self.path} is locked by another process ({text})')
    return _damaged(self.path, text)

  def _check_protocol(self, protocol, connection=None) -> None:
    """Raises `ProtocolChangedError` unless `protocol` is the store's (reads only)."""
    from debris_suite.evaluation.protocol import changes  # Readers need not import it.
    connection = connection or self._connection
    meta = dict(connection.execute('SELECT key, value FROM meta'))
    fingerprint = protocol.fingerprint()
    description = protocol.description_for_fingerprint()
    stored = meta.get('fingerprint')
    if stored is None and self.records:
      expected = {planned.spec.id: planned for planned in protocol.expanded()}
      from debris_suite.evaluation import record_names
      for record in self.records:
        planned = expected.get(record['id'])
        if planned is None or jsonable(planned.params) != record_names.translated(record)[
            'params']:  # Today's names.
          raise ProtocolChangedError(
              f'{self.folder} holds episode {record["id"]}, which {protocol.path} '
              f'{"does not contain" if planned is None else "runs with other parameters"}; '
              f'nothing was changed. Use another `out` (or `new_folder=True`) for this protocol')
    elif stored is not None and stored != fingerprint:
      old = json.loads(meta.get('description', '{}'))
      lines = changes(old, description) or [
          'the expanded episodes differ (parameter defaults or ids changed in the package)']
      raise ProtocolChangedError(
          f'{self.folder} holds results of another version of protocol '
          f'{old.get("name", "?")} ({meta.get("protocol_file", "?")}); changed: '
          f'{"; ".join(lines)}; nothing was changed. Use another `out` (or `new_folder=True`) for '
          f'the changed protocol')

  def _store_fingerprint(self, protocol) -> None:
    """Stores the protocol's fingerprint with the first run that gives one."""
    connection = self._connection
    meta = dict(connection.execute('SELECT key, value FROM meta'))
    if meta.get('fingerprint') is not None:
      return
    with self._connection:
      connection.execute('BEGIN IMMEDIATE')
      for key, value in (('fingerprint', protocol.fingerprint()),
                         ('description', json.dumps(protocol.description_for_fingerprint(),
                                                    sort_keys=True)),
                         ('protocol_file', str(protocol.path))):
        connection.execute('INSERT OR REPLACE INTO meta VALUES (?, ?)', (key, value))

  def _check_still_there(self) -> None:
    try:
      same = os.stat(self.path).st_ino == self._inode
    except OSError:
      same = False
    if not same:  # Writing on would put every later episode in a file nobody can open.
      raise ResultsError(f'{self.path} was deleted or replaced while this run wrote to it; '
                         f'stopped. Run again to write the episodes it lacks')

  _INSERT = (f'INSERT INTO episodes ({", ".join(COLUMNS)}, run, digest) VALUES '
             f'({", ".join("?" * (len(COLUMNS) + 2))})')

  def insert(self, record: dict) -> dict:
    """Commits one record (a dict with `COLUMNS`) in its own transaction."""
    self._check_still_there()
    values = _values(record)
    try:
      self._connection.execute(self._INSERT, values + (self.run, _digest(values)))
    except sqlite3.IntegrityError:
      raise ResultsError(f'episode {record["id"]} is already in {self.path}') from None
    except sqlite3.DatabaseError as error:
      raise self._sqlite_error(error) from None
    self.records.append(record)
    self.done_ids.add(record['id'])
    return record

  def insert_all(self, records) -> None:
    """Commits many records in one transaction (all or none)."""
    self._check_still_there()
    try:
      self._connection.execute('BEGIN IMMEDIATE')
      for record in records:
        values = _values(record)
        self._connection.execute(self._INSERT, values + (self.run, _digest(values)))
      self._connection.execute('COMMIT')
    except sqlite3.DatabaseError as error:
      if self._connection.in_transaction:
        self._connection.execute('ROLLBACK')
      if isinstance(error, sqlite3.IntegrityError):
        raise ResultsError(f'{self.path}: an episode is already there ({error})') from None
      raise self._sqlite_error(error) from None
    for record in records:
      self.records.append(record)
      self.done_ids.add(record['id'])

  def stored_ids(self) -> set:
    """The ids committed to the database, read from it (what an interrupt leaves there, even
    one that came between a commit and its bookkeeping here)."""
    if self._connection is None:
      return set(self.done_ids)
    try:
      return {row[0] for row in self._connection.execute('SELECT id FROM episodes')}
    except sqlite3.Error:
      return set(self.done_ids)

  def append(self, outcome) -> dict:
    """Commits one finished episode (a `runners.batch.EpisodeOutcome`); returns its record."""
    return self.insert(record_of(outcome))

  def close(self) -> None:
    if self._connection is not None:
      try:  # Leave one self-contained file when idle (safe to copy; no -wal to forget).
        self._connection.execute('PRAGMA wal_checkpoint(TRUNCATE)')
        self._connection.execute('PRAGMA journal_mode=DELETE')
      except sqlite3.Error:
        pass  # A reader still has it open: the WAL stays, and SQLite reads it.
      try:
        self._connection.close()
      except sqlite3.Error:
        pass
      self._connection = None
    if self._lock is not None:
      self._lock.close()  # Releases the flock.
      self._lock = None

  def __enter__(self):
    return self

  def __exit__(self, *exc):
    self.close()


def _create(path: pathlib.Path) -> None:
  """Creates an empty store atomically: built beside `path`, synced, renamed into place.

  So a file at `path` always holds the schema, and one that does not is damage (an empty
  or cut-short file is refused, not taken for a new store).
  """
  partial = path.with_name(path.name + '.new')
  for stale in (partial, partial.with_name(partial.name + '-journal')):
    if stale.exists():
      stale.unlink()
  connection = sqlite3.connect(partial, isolation_level=None)
  try:
    connection.execute('PRAGMA journal_mode=DELETE')
    connection.executescript(_SCHEMA)
    connection.execute("INSERT INTO meta VALUES ('schema_version', ?)", (SCHEMA_VERSION,))
  finally:
    connection.close()
  with open(partial, 'rb') as handle:
    os.fsync(handle.fileno())
  os.replace(partial, path)
  directory = os.open(path.parent, os.O_RDONLY)
  try:
    os.fsync(directory)
  finally:
    os.close(directory)


def _protocol_text(protocol):
  if protocol is None:
    return None
  try:
    return pathlib.Path(protocol.path).read_text(encoding='utf-8')
  except (OSError, UnicodeDecodeError):
    return None


def no_results_message(folder) -> str:
  """Why a folder has no records to report or export, in words that fit what is there."""
  folder = pathlib.Path(folder)
  if not folder.exists():
    return f'no results in {folder}: no such folder'
  if not folder.is_dir():
    return f'no results in {folder}: not a folder'
  if db_path(folder).exists():
    return (f'no results in {folder}: {db_path(folder)} holds no episodes yet (a run that '
            f'stopped before its first episode finished); run evaluate into it first')
  if (folder / FILE_NAME).exists():
    return f'no results in {folder}: {folder / FILE_NAME} holds no episodes'
  return (f'no results in {folder} (expected {db_path(folder)} or {folder / FILE_NAME}); '
          f'give a results folder that evaluate wrote')


