"""The README's headline results, generated from the committed canonical results.

Run: `python studies/headline.py` -> `studies/headline.md`; the README carries the same text
between its `headline` markers, and `tests/test_readme.py` fails when they differ. Every
rate has its 95 % Wilson interval; the tumbling rates count each distinct episode once. It
also writes `studies/headline/provenance.md`: every committed results folder, how many of
its records could stand behind the live headline (`refusal`), and which the headline reads.
"""

from __future__ import annotations

import collections
import functools
import pathlib
import re
import subprocess

from debris_suite.evaluation import provenance, report, results, stats

ROOT = pathlib.Path(__file__).parent
OUT = ROOT / 'headline.md'
PROVENANCE = ROOT / 'headline' / 'provenance.md'
LIVE = ROOT / 'headline' / 'results'  # The live runs (`headline/README.md`), as they land.
# Live, at one clean commit each (`live_records` refuses any other record).
STATIC = {
    'paper': LIVE / 'static_sphere_paper',
    'paper, 1 um replicate': LIVE / 'static_sphere_paper_r1',
    'improved': LIVE / 'static_sphere_improved',
    'robust': ROOT / 'robustness/results/static_sphere_robust',
    'improved, realistic': ROOT / 'robustness/results/static_sphere_realistic_improved',
    'robust, realistic': ROOT / 'robustness/results/static_sphere_realistic_robust',
}
TUMBLING = {'paper': LIVE / 'tumbling_paper', 'improved': LIVE / 'tumbling_improved',
            'improved, realistic': ROOT / 'robustness/results/tumbling_grid_realistic_improved',
            'robust, realistic': ROOT / 'robustness/results/tumbling_grid_realistic_robust'}
TEN_METRES = {'paper': LIVE / 'static_sphere_10m_paper',
              'improved': LIVE / 'static_sphere_10m_improved'}
# Until a live run lands, its column reads the older, mostly reconstructed folder, and says
# so; none is read once the live one is in.
OLDER = {
    LIVE / 'tumbling_paper': ROOT / 'tumbling/results/tumbling_paper',
    LIVE / 'tumbling_improved': ROOT / 'tumbling/results/tumbling_improved',
    LIVE / 'static_sphere_10m_paper': ROOT / 'ten_metres/results/static_sphere_10m_all_cells',
    LIVE / 'static_sphere_10m_improved': ROOT / 'ten_metres/results/static_sphere_10m_improved',
}


@functools.lru_cache(maxsize=None)
def commit_time_s(commit: str) -> float | None:
  """When `commit` was made (git's committer time, s since the epoch), or None if unknown."""
  try:
    done = subprocess.run(['git', '-C', str(ROOT), 'show', '-s', '--format=%ct', commit],
                          capture_output=True, text=True, timeout=30, check=False)
  except OSError:
    return None
  return float(done.stdout.strip()) if done.returncode == 0 and done.stdout.strip() else None


def refusal(record, commit_time=commit_time_s) -> str | None:
  """Why a record may not stand behind the live headline (issue 36), or None: it must have
  been run live at a clean commit that existed before the episode finished, on the pinned
  versions, with its arithmetic recorded and its settings stored.

  Args:
    record: A results record.
    commit_time: `commit -> its time s, or None` (git's, by default).
  """
  versions = record.get('versions') or {}
  if versions.get('reconstructed'):
    return 'its versions were reconstructed after the run'
  if not record.get('settings'):
    return 'it does not carry its settings'
  for key in ('commit', 'python', 'numpy', 'platform', 'arithmetic'):
    if not versions.get(key):
      return f'its versions name no {key}'
  if versions.get('dirty') is not False:
    return 'it ran from a dirty tree' if versions.get('dirty') else 'its tree state is unknown'
  made = commit_time(versions['commit'])
  finished = record.get('finished_unix_s')
  if made is None:
    return f'its commit {versions["commit"][:7]} is not in this repository'
  if finished is None or made > finished:
    return f'its commit {versions["commit"][:7]} is dated after the episode finished'
  return None


def live_records(folder, commit_time=commit_time_s) -> list:
  """A live folder's records, refused whole (ValueError naming the first) if any may not
  stand behind the headline (`refusal`), or if they name more than one commit."""
  records = results.read(folder)
  for record in records:
    why = refusal(record, commit_time)
    if why:
      raise ValueError(f'{folder}: episode {record["id"]}: {why}')
  commits = {record['versions']['commit'] for record in records}
  if len(commits) > 1:
    raise ValueError(f'{folder}: its records name {len(commits)} commits, not one')
  return records


def _rows(folder) -> dict:
  return {(row['controller'], row['net']): row for row in report.summary(live_records(folder))}


def _cell(row) -> str:
  rate = stats.format_rate(row['captured'], row['episodes'])
  fuel = row['mean_propellant_kg']
  return f'{rate}, {fuel:.2f} kg' if fuel is not None else rate


def static_table() -> str:
  """The paper's static table beside our readings: capture % [95 %], kg per capture."""
  runs = {name: _rows(folder) for name, folder in STATIC.items() if _landed(folder)}
  lines = ['| controller | net | paper % | ' + ' | '.join(f'`{name}`' for name in runs) + ' |',
           '|---|---|---|' + '---|' * len(runs)]
  for key in sorted(report.PAPER_CAPTURE_PERCENT,
                    key=lambda k: (k[0], report.MATERIAL_ORDER.index(k[1]))):
    lines.append(f'| {key[0].upper()} | {key[1]} | {report.PAPER_CAPTURE_PERCENT[key]:.1f} | ' +
                 ' | '.join(_cell(rows[key]) for rows in runs.values()) + ' |')
  return '\n'.join(lines)


def _landed(folder) -> bool:
  return (pathlib.Path(folder) / results.FILE_NAME).exists()


def _column(name: str, folder) -> tuple:
  """(header, records): the live folder's records once it has landed (`live_records`),
  before that its older folder's, the header saying so; (None, None) if neither is in."""
  if _landed(folder):
    return f'`{name}`', live_records(folder)
  older = OLDER.get(folder)
  if older is not None and _landed(older):
    return f'`{name}`, older records', results.read(older)
  return None, None


def _runs_table(runs: dict, distinct: bool = False) -> str:
  """Per cell, one column per run: captured % [95 %], kg per capture (episodes in the header).

  Args:
    runs: Column name -> live results folder (`_column`); columns with no records are left
      out.
    distinct: Count each distinct episode once (the tumbling grid's alpha-0 copies).
  """
  read = dict(_column(name, folder) for name, folder in runs.items())
  read.pop(None, None)
  rows = {name: {(row['controller'], row['net']): row
                 for row in report.summary(report.distinct(records) if distinct else records)}
          for name, records in read.items()}
  first = next(iter(rows.values()))
  lines = ['| controller | net | ' + ' | '.join(
               f'{name} ({next(iter(cells.values()))["episodes"]} per cell)'
               for name, cells in rows.items()) + ' |',
           '|---|---|' + '---|' * len(rows)]
  for key in first:
    lines.append(f'| {key[0].upper()} | {key[1]} | ' +
                 ' | '.join(_cell(cells[key]) if key in cells else '-' for cells in rows.values()) +
                 ' |')
  return '\n'.join(lines)


def tumbling_table() -> str:
  """The tumbling grid under each reading, each distinct episode once."""
  return _runs_table(TUMBLING, distinct=True)


def ten_metre_table() -> str:
  """The 10 m starts under each reading."""
  return _runs_table(TEN_METRES)


def _live_note(runs: dict) -> str:
  """What the header says of a table's columns: live, or which still read older records."""
  older = [f'`{name}`' for name, folder in runs.items() if folder in OLDER and not _landed(folder)]
  if not older:
    return 'every record run live, each column at one clean commit, `studies/headline/`'
  return (f'{" and ".join(older)} not yet live: older records, most of them reconstructed, '
          "until the headline's live runs land")


def versions_line() -> str:
  records = [r for folder in STATIC.values() if _landed(folder) for r in results.read(folder)]
  for runs in (TUMBLING, TEN_METRES):
    for name, folder in runs.items():
      records += _column(name, folder)[1] or []
  labels = sorted({provenance.label(r['versions']) for r in records})
  plain = sorted({label.split(', commit')[0] for label in labels})
  return f'Made on {"; ".join(plain)} (`constraints.txt` pins them).'


def _shortfall() -> str:
  """How far `paper`'s cells fall from the paper's, in both draws (points)."""
  gaps = {controller: [] for controller in ('pid', 'smc')}
  for name in ('paper', 'paper, 1 um replicate'):
    for (controller, net), row in _rows(STATIC[name]).items():
      ours = 100.0 * row['captured'] / row['episodes']
      gaps[controller].append(ours - report.PAPER_CAPTURE_PERCENT[(controller, net)])
  pid, smc = (sorted(gaps[c]) for c in ('pid', 'smc'))
  return (f'Under `paper`, in both draws, the PID cells lie {pid[0]:+.1f} to {pid[-1]:+.1f} '
          f'points from the paper\'s and the SMC cells {-smc[-1]:.1f} to {-smc[0]:.1f} '
          'points under it.')


def text() -> str:
  return '\n'.join([
      '**Static sphere, 5 m** (200 starts x 3 nets x 2 controllers; `paper`: our faithful '
      'reading, the default; `improved`: ours, beyond the paper; `improved, realistic`: '
      '`improved` at the realistic uncertainty preset; `robust`: `improved` with gentler gains '
      'for it, `studies/robustness/`; every record '
      'run live, each column at one clean commit, `studies/headline/`):', '', static_table(), '',
      _shortfall(), '',
      '**Tumbling** (spin 0-3 deg/s x alpha 0-90 deg x 4 beta; each distinct episode once; '
      'the paper\'s four tumbling findings hold with the net 5 m neither from Envisat\'s '
      'surface (ours) nor from its centre of mass, `studies/tumbling/READINGS.md`; '
      + ''.join(f'`{name}`: `{name.split(",")[0]}` at the realistic preset; '
                for name in ('improved, realistic', 'robust, realistic')
                if _landed(TUMBLING[name])) +
      f'{_live_note(TUMBLING)}):', '',
      tumbling_table(), '',
      '**10 m start** (the 200 starts at 10 m x 3 nets x 2 controllers; '
      'the paper: "the success rate drops to 93.5 %", no cell named; 5 m against 10 m per '
      f'cell: `studies/ten_metres/distance.md`, its `live` sections for these runs; '
      f'{_live_note(TEN_METRES)}):', '',
      ten_metre_table(), '', versions_line()])


def read_by_headline() -> set:
  """The folders the headline's tables read now: each live one in, else its older one."""
  read = set()
  for runs in (STATIC, TUMBLING, TEN_METRES):
    for folder in runs.values():
      if _landed(folder):
        read.add(folder)
      elif folder in OLDER and _landed(OLDER[folder]):
        read.add(OLDER[folder])
  return read


def provenance_text(commit_time=commit_time_s) -> str:
  """Every committed results folder under `studies/*/results/`: its records, how many could
  stand behind the live headline (`refusal`), why the others cannot, the commits they name,
  and whether the headline reads the folder now."""
  folders = sorted({path.parent for path in ROOT.glob('*/results/**/' + results.FILE_NAME)})
  read = read_by_headline()
  totals, rows = collections.Counter(), []
  for folder in folders:
    records = results.read(folder)
    reasons = collections.Counter(
        re.sub(r'commit [0-9a-f]{7} ', 'commit ', refusal(r, commit_time) or 'live')
        for r in records)
    dirty = sum((r.get('versions') or {}).get('dirty') is True for r in records)
    totals.update(reasons)
    totals['records'] += len(records)
    totals['dirty'] += dirty
    commits = sorted({str((r.get('versions') or {}).get('commit') or '-')[:7] for r in records})
    refused = '; '.join(f'{why}: {n}' for why, n in sorted(reasons.items()) if why != 'live')
    rows.append(f'| `{folder.relative_to(ROOT)}` | {len(records)} | {reasons["live"]} | '
                f'{refused or "-"} | {dirty} | {", ".join(commits)} | '
                f'{"yes" if folder in read else "no"} |')
  return '\n'.join([
      '# Where every committed record stands', '',
      'Generated by `python studies/headline.py` from the committed records. A record can '
      'stand behind the live headline only if it was run live at a clean commit dated before '
      'the episode finished, on recorded versions and arithmetic, with its settings stored '
      '(`refusal` in `studies/headline.py`). The headline reads only folders whose every '
      'record passes, at one commit; the others are each study\'s own history.', '',
      f'{totals["records"]} records in {len(folders)} folders: {totals["live"]} live and clean; '
      + '; '.join(f'{why}: {n}' for why, n in sorted(totals.items())
                  if why not in ('live', 'records', 'dirty'))
      + f'. {totals["dirty"]} say they ran from a dirty tree.', '',
      '| folder | records | live, clean | refused, and why (the first reason) | from a dirty '
      'tree | commits named | read by the headline |', '|---' * 7 + '|', *rows])


def main() -> None:
  OUT.write_text(text() + '\n')
  PROVENANCE.write_text(provenance_text() + '\n')
  print(text())


if __name__ == '__main__':
  main()
