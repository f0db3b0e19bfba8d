"""The tumbling screens' table is what the committed screens give, and the readings file
quotes only verdicts that table contains."""

import pathlib
import re

import scripts

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'tumbling'


def _screens():
  return scripts.load(STUDY / 'screens.py')


def test_screens_md_is_generated_from_the_committed_screens():
  text = _screens().text()
  assert (STUDY / 'screens.md').read_text() == text + '\n'
  assert 'not run yet' not in text


def test_every_verdict_the_readings_quote_is_in_the_table():
  table = (STUDY / 'screens.md').read_text()
  findings = (STUDY / 'READINGS.md').read_text().split('## What the screens measured')[1]
  quoted = re.findall(r'`(\d+ / \d+, p = [0-9.e-]+)`', findings)
  assert len(quoted) >= 8
  for flips in quoted:  # The flips to capture / to failure and their exact McNemar p.
    assert f'| {flips} |' in table, flips


def _counts(name: str) -> dict:
  """Controller -> (base captured, screen captured, distinct episodes, flips) on the screen's
  episodes, each distinct episode once (`compare.load`)."""
  from debris_suite.evaluation import compare  # pylint: disable=import-outside-toplevel
  base, other = compare.load(STUDY / 'results/tumbling_paper'), compare.load(
      STUDY / 'results' / name)
  out = {}
  for controller in ('pid', 'smc'):
    keys = [k for k in other if k in base and k[0] == controller]
    out[controller] = (sum(bool(base[k]['metrics']['captured']) for k in keys),
                       sum(bool(other[k]['metrics']['captured']) for k in keys), len(keys),
                       compare.paired(keys, base, other).flips)
  return out


def test_the_readings_counts_are_the_screens_records():
  text = ' '.join((STUDY / 'READINGS.md').read_text().split())
  band, r2, r3 = (_counts(f'tumbling_screen_{n}') for n in ('replicate', 'r2', 'r3'))
  pid, smc = band['pid'], band['smc']
  assert (f'PID {pid[0]}/{pid[2]} and {pid[1]}/{pid[2]}, flips `{pid[3].gained} / '
          f'{pid[3].lost}, p = 1`; SMC {smc[0]}/{smc[2]} and {smc[1]}/{smc[2]}') in text
  assert (f'a band of {pid[3].gained + pid[3].lost} and {smc[3].gained + smc[3].lost} '
          'flips') in text
  assert f'SMC {r2["smc"][0]}/21 to {r2["smc"][1]}/21 (`0 / 1, p = 1`)' in text
  assert (f'PID {r3["pid"][0]}/21 to {r3["pid"][1]}/21 (`1 / 0, p = 1`), SMC '
          f'{r3["smc"][0]}/21 to {r3["smc"][1]}/21 (`0 / 2, p = 0.5`)') in text
  band_b, r3_b = _counts('tumbling_screen_replicate_b'), _counts('tumbling_screen_r3_b')
  assert (f'PID {r3_b["pid"][0]}/18 to {r3_b["pid"][1]}/18' in text and
          f'SMC {r3_b["smc"][0]}/18 to {r3_b["smc"][1]}/18' in text)
  n = r3['pid'][2] + r3_b['pid'][2]
  under = {c: r3[c][1] + r3_b[c][1] for c in ('pid', 'smc')}
  base = {c: r3[c][0] + r3_b[c][0] for c in ('pid', 'smc')}
  assert (f'({n} distinct episodes per controller): under R3 PID {under["pid"]}/{n} and SMC '
          f'{under["smc"]}/{n}; the base PID {base["pid"]}/{n}, SMC {base["smc"]}/{n}') in text
  flips = {c: (r3[c][3].gained + r3_b[c][3].gained, r3[c][3].lost + r3_b[c][3].lost)
           for c in ('pid', 'smc')}
  bands = {c: sum(b[c][3].gained + b[c][3].lost for b in (band, band_b)) for c in ('pid', 'smc')}
  assert (f'R3 flips {flips["pid"][0]} / {flips["pid"][1]} PID and {flips["smc"][0]} / '
          f'{flips["smc"][1]} SMC outcomes against pooled replicate bands of {bands["pid"]} and '
          f'{bands["smc"]}') in text
  assert f'under R3 PID is above SMC by {under["pid"] - under["smc"]} episodes' in text


def test_r2s_propellant_is_the_records():
  from debris_suite.evaluation import compare  # pylint: disable=import-outside-toplevel
  base, r2 = (compare.load(STUDY / 'results' / n) for n in ('tumbling_paper', 'tumbling_screen_r2'))
  keys = [k for k in r2 if k in base and k[0] == 'smc']
  def per_capture(run):
    spent = [run[k]['metrics']['total_propellant_kg'] for k in keys
             if run[k]['metrics']['captured']]
    return sum(spent) / len(spent)
  text = ' '.join((STUDY / 'READINGS.md').read_text().split())
  ratio = per_capture(r2) / per_capture(base)
  assert (f'at {ratio:.1f} times the propellant ({per_capture(r2):.2f} against '
          f'{per_capture(base):.2f} kg per capture') in text
