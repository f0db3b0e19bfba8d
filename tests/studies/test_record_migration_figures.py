"""The record-migration study's figures: the verification counts from `verification.jsonl`
(one line per rerun episode; `verify.py` reruns, so its lines are read here, not remade) and
`verification.md`'s table of them, and the version-change reading from the committed records
(issue 36). The README first said "all 44 committed folders": 44 were committed when
`verify.py` ran; there are more now."""

import collections
import json
import pathlib

from debris_suite.evaluation import compare

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'record_migration'
README = ' '.join((STUDY / 'README.md').read_text().split())


def _verified() -> dict:
  """Folder (as `verification.md` names it) -> {episode id: identical}, each episode once."""
  folders = collections.defaultdict(dict)
  for line in (STUDY / 'verification.jsonl').read_text().splitlines():
    row = json.loads(line)
    folder = row['file'].removeprefix('bench/results/').removesuffix('/episodes.jsonl')
    folders[folder][row['id']] = folders[folder].get(row['id'], True) and row['identical']
  return folders


def test_the_verification_counts():
  folders = _verified()
  episodes = sum(len(ids) for ids in folders.values())
  identical = sum(sum(ids.values()) for ids in folders.values())
  assert (episodes, identical, len(folders)) == (151, 151, 44)
  assert (f'`verification.md`: {identical} of {episodes} distinct sampled episodes, from all '
          f'{len(folders)} folders committed at the time, rerun bit for bit' in README)
  text = (STUDY / 'verification.md').read_text()
  assert f'**{identical} of {episodes} distinct episodes rerun bit for bit.**' in text
  table = {}
  for line in text.splitlines():
    cells = [c.strip() for c in line.strip('|').split('|')]
    if len(cells) == 3 and cells[1].isdigit():
      table[cells[0]] = (int(cells[1]), int(cells[2]))
  assert table == {name: (len(ids), sum(ids.values())) for name, ids in folders.items()}
  for screen in ('paper_v1', 'paper_release'):
    assert len(folders[f'paper_screens/{screen}']) == 3
  assert 'the 3 sampled episodes of each rerun bit for bit under today\'s code' in README


def test_the_version_change_reading():
  paper = ROOT / 'studies' / 'paper_fidelity' / 'results'
  other = compare.load(STUDY / 'results' / 'static_sphere_sample_mujoco_4_1_0')
  base, replicate = compare.load(paper / 'static_sphere_paper'), compare.load(
      paper / 'static_sphere_paper_r1')
  flips, band = {}, {}
  for controller in ('pid', 'smc'):
    result = compare.paired([k for k in other if k[0] == controller], base, other, replicate)
    flips[controller] = result.flips.gained + result.flips.lost
    band[controller] = result.replicate.gained + result.replicate.lost
  text = ' '.join((STUDY / 'versions.md').read_text().split())
  assert (f'{sum(flips.values())} outcomes flip ({flips["pid"]} for PID, {flips["smc"]} for '
          f'SMC)' in text)
  assert all(flips[c] < band[c] for c in flips)
  assert (f'fewer outcomes flip than between the 4.0.1 run and its own 1 um replicate '
          f'({band["pid"]} and {band["smc"]})' in text)
