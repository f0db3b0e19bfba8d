"""How far the `edges` net stretches through real captures, under the default edge constraint
under the stiffest stable one at the paper's 20 ms step (`constraint_screen.py`), and under a
stiff one at a 5 ms physics step.

Each episode is the paper's static capture (`static_capture`, guidance `paper`, 5 m, 600 s
limit) in the composer environment, stepped by `run_episode` with an observer that reads the
largest edge strain (`physics.health.max_edge_strain`: length / rest length - 1) after every
control step. The sample is unbiased: every 10th start of static_sphere (0, 10, ..., 190)
under PID and SMC, 40 episodes per setting. Per episode: the largest strain before the first
contact, from the first contact to the capture (the episode ends when the capture's hold
has confirmed it, or at the time limit), and overall, and the outcome.

Run (each setting a resumable JSONL under results/, then the table):

  python studies/net_stretch/capture_strain.py run default
  python studies/net_stretch/capture_strain.py run stiff_20ms
  python studies/net_stretch/capture_strain.py run stiff_5ms
  python studies/net_stretch/capture_strain.py run stiff_2p5ms   # the step halved again
  python studies/net_stretch/capture_strain.py run default_5ms   # the default constraint at 5 ms
  python studies/net_stretch/capture_strain.py report

`report` writes `results/capture_strain.md` from the JSONL files (never typed).
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
import time

import numpy as np

import debris_suite
from debris_suite.physics import health
from debris_suite.runners.episode import Observer, run_episode

HERE = pathlib.Path(__file__).parent
RESULTS = HERE / 'results'
STARTS = tuple(range(0, 200, 10))
CONTROLLERS = ('pid', 'smc')
FIXED = {'net': 'edges', 'guidance': 'paper', 'time_limit_s': 600.0, 'start_distance_m': 5.0}
# The settings compared: the default edge constraint; the stiffest screened at the paper's
# 20 ms step (`constraint_screen.py`, results/constraint_screen.md: stable through the wrap);
# and the one that holds a capture within 0.1 %, the same constraint class at a 5 ms physics
# step (4 per control step; protocols/edges_stiff_5ms.toml runs its rates).
_STIFF = {'physics.disable_flags': ['refsafe'], 'net.edge_impedance_min': 0.999,
          'net.edge_impedance_max': 0.9999}
# MuJoCo's constraint defaults, the `edges` net's before it had its own (a stiff constraint at
# 10 ms, `suite.scene.MATERIAL_DEFAULTS`): every setting below spells out its step and
# constraint, so that it runs what it ran. (refsafe off changes no edge row under the discrete
# integrator; it is kept as the settings ran.)
_MUJOCO = {'physics_timestep_s': 0.02, 'net.edge_timeconst_s': 0.02,
           'net.edge_impedance_min': 0.9, 'net.edge_impedance_max': 0.95}
SETTINGS = {
    'default': dict(_MUJOCO),
    'stiff_20ms': {**_STIFF, 'net.edge_timeconst_s': 0.0005, 'physics_timestep_s': 0.02},
    # Run with the capture hold of 200 physics steps it had then (1 s at 5 ms), as the
    # edges_stiff_5ms protocol it is checked against.
    'stiff_5ms': {**_STIFF, 'net.edge_timeconst_s': 0.001, 'physics_timestep_s': 0.005,
                  'capture.hold_s': 1.0},
    # What the step does and what the constraint does, apart (the paper's 4 s hold): the
    # stiff constraint of stiff_5ms at half its step, and the default constraint at 5 ms.
    'stiff_2p5ms': {**_STIFF, 'net.edge_timeconst_s': 0.001, 'physics_timestep_s': 0.0025},
    'default_5ms': {**_MUJOCO, 'physics_timestep_s': 0.005},
}
THRESHOLDS = (0.001, 0.01)  # Strains whose share of steps the table reports: 0.1 %, 1 %.


class StrainObserver(Observer):
  """The largest edge strain after the reset and after every control step, with its time."""

  def __init__(self):
    self.times_s, self.strains = [], []

  def _read(self, env):
    physics = env.physics
    self.times_s.append(float(physics.data.time))
    self.strains.append(health.max_edge_strain(physics.model.ptr, physics.data.ptr))

  def begin(self, env, timestep):
    self._read(env)

  def step(self, env, timestep, steps):
    self._read(env)


def _largest(strains: np.ndarray, mask: np.ndarray):
  return float(strains[mask].max()) if mask.any() else None


def episode(setting: str, controller: str, start: int) -> dict:
  """One observed episode's strain figures and outcome (a JSON-ready dict)."""
  params = {**FIXED, **SETTINGS[setting], 'controller': controller, 'start': start}
  env = debris_suite.load('static_capture', seed=0, **params)
  observer = StrainObserver()
  wall = time.perf_counter()
  try:
    result = run_episode(env, debris_suite.make_agent(env), observers=[observer])
    metrics, status = result.metrics, 'done'
  except health.SimulationDivergedError as error:
    metrics, status = env.task.metrics(), f'diverged: {error}'
  times, strains = np.array(observer.times_s), np.array(observer.strains)
  contact = metrics.get('first_contact_s')
  capture = metrics.get('time_to_capture_s')
  contact = math.inf if contact is None else contact
  return {
      'setting': setting, 'controller': controller, 'start': start, 'status': status,
      'captured': bool(metrics.get('captured')), 'first_contact_s': metrics.get('first_contact_s'),
      'time_to_capture_s': capture, 'effective_area_m2': metrics.get('effective_area_m2'),
      'total_propellant_kg': metrics.get('total_propellant_kg'),
      'steps': len(strains) - 1, 'simulated_s': float(times[-1]),
      'wall_s': time.perf_counter() - wall,
      'strain_before_contact': _largest(strains, times < contact),
      'strain_contact_to_capture': _largest(strains, times >= contact),
      'strain_overall': float(strains.max()),
      **{f'share_above_{t:g}': float(np.mean(strains > t)) for t in THRESHOLDS},
  }


def _path(setting: str) -> pathlib.Path:
  return RESULTS / f'capture_strain_{setting}.jsonl'


def _read(setting: str) -> list:
  path = _path(setting)
  return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def run(setting: str) -> None:
  """Runs the setting's 40 episodes into its JSONL, skipping those already there."""
  done = {(row['controller'], row['start']) for row in _read(setting)}
  RESULTS.mkdir(exist_ok=True)
  for start in STARTS:  # Starts outer: a run stopped early leaves an unbiased subsample.
    for controller in CONTROLLERS:
      if (controller, start) in done:
        continue
      row = episode(setting, controller, start)
      with _path(setting).open('a') as out:
        out.write(json.dumps(row) + '\n')
      print(f"{setting} {controller} {start}: captured {row['captured']} "
            f"strain {100 * row['strain_overall']:.3f} % ({row['wall_s']:.0f} s)", flush=True)


BASE = HERE.parent / 'paper_fidelity' / 'results' / 'static_sphere_paper' / 'episodes.jsonl'
# The runs each setting's episodes are checked against, metric by metric: the committed base
# (the default must give it bit for bit) and this study's protocol run of the 5 ms setting.
RECORDS = {'default': BASE, 'stiff_5ms': RESULTS / 'edges_stiff_5ms' / 'episodes.jsonl'}
SAME = ('captured', 'first_contact_s', 'time_to_capture_s', 'effective_area_m2',
        'total_propellant_kg')


def _agreement(setting: str, rows: list) -> str | None:
  """'k of n' episodes whose metrics equal the stored run's (`RECORDS`), or None."""
  path = RECORDS.get(setting)
  if path is None or not path.exists():
    return None
  stored = {}
  for line in path.read_text().splitlines():
    record = json.loads(line)
    if record['params']['net'] == 'edges' and record.get('metrics'):
      stored[(record['params']['controller'], record['params']['start'])] = record['metrics']
  paired = [row for row in rows if (row['controller'], row['start']) in stored]
  same = sum(all(row[key] == stored[(row['controller'], row['start'])][key] for key in SAME)
             for row in paired)
  return f'{same} of {len(paired)} episodes identical to `{path.relative_to(HERE.parent.parent)}`'


def _pct(value) -> str:
  return '-' if value is None else f'{100 * value:.3f}'


def _stat(rows: list, key: str) -> str:
  values = np.array([row[key] for row in rows if row[key] is not None])
  if not len(values):
    return '-'
  return f'{100 * np.median(values):.3f} / {100 * values.max():.3f}'


def step_share(cell: list, threshold: float) -> float:
  """The share of the cell's control steps, all its episodes' pooled, whose largest edge
  strain exceeds `threshold` (each episode's share weighted by its readings: steps + 1)."""
  readings = [row['steps'] + 1 for row in cell]
  return float(sum(row[f'share_above_{threshold:g}'] * n for row, n in zip(cell, readings)) /
               sum(readings))


def report() -> str:
  """Writes results/capture_strain.md from the JSONL files; returns its text."""
  text = report_text()
  (RESULTS / 'capture_strain.md').write_text(text)
  return text


def report_text() -> str:
  """results/capture_strain.md's text, from the JSONL files."""
  lines = ['# Edge strain through captures (generated by capture_strain.py)', '',
           'The `edges` net, static capture under `paper`, every 10th start (0, 10, ..., 190), '
           'in the composer environment; strain = largest edge length / rest length - 1, read '
           'after every 20 ms control step. Settings:', '']
  for name, overrides in SETTINGS.items():
    lines.append(f'- `{name}`: {json.dumps(overrides) if overrides else "the defaults"}')
  lines += ['', '## Per cell: median / largest over the episodes, in %', '',
            '| setting | controller | episodes | captured | before contact | contact to capture '
            '| overall | steps > 0.1 % | steps > 1 % | wall s |',
            '|---|---|---|---|---|---|---|---|---|---|']
  tables = {setting: _read(setting) for setting in SETTINGS}
  for setting, rows in tables.items():
    for controller in CONTROLLERS:
      cell = [row for row in rows if row['controller'] == controller]
      if not cell:
        continue
      captured = sum(row['captured'] for row in cell)
      diverged = sum(row['status'] != 'done' for row in cell)
      shares = [f'{100 * step_share(cell, t):.1f} %' for t in THRESHOLDS]
      lines.append(
          f"| {setting} | {controller} | {len(cell)} | {captured}"
          f"{f' ({diverged} diverged)' if diverged else ''} | "
          f"{_stat(cell, 'strain_before_contact')} | {_stat(cell, 'strain_contact_to_capture')} | "
          f"{_stat(cell, 'strain_overall')} | {shares[0]} | {shares[1]} | "
          f"{sum(row['wall_s'] for row in cell):.0f} |")
  lines += ['', 'Metrics (' + ', '.join(SAME) + ') against a stored run of the same episodes:',
            '']
  for setting, rows in tables.items():
    agreement = _agreement(setting, rows)
    if agreement:
      lines.append(f'- `{setting}`: {agreement}')
  lines += ['', 'Steps > x: the share of control steps, all the cell\'s episodes\' steps '
            'pooled (each step weighted equally), whose largest edge strain exceeds x.', '',
            '## Per episode (strain in %)', '',
            '| setting | controller | start | captured | first contact s | capture s | '
            'effective area m^2 | before contact | contact to capture | overall |',
            '|---|---|---|---|---|---|---|---|---|---|']
  for setting, rows in tables.items():
    for row in sorted(rows, key=lambda r: (r['controller'], r['start'])):
      capture = row['time_to_capture_s']
      contact = row['first_contact_s']
      area = row['effective_area_m2']
      lines.append(
          f"| {setting} | {row['controller']} | {row['start']} | {row['captured']} | "
          f"{'-' if contact is None else f'{contact:.2f}'} | "
          f"{'-' if capture is None else f'{capture:.2f}'} | "
          f"{'-' if area is None else f'{area:.1f}'} | {_pct(row['strain_before_contact'])} | "
          f"{_pct(row['strain_contact_to_capture'])} | {_pct(row['strain_overall'])} |")
  return '\n'.join(lines) + '\n'


def main(argv: list) -> None:
  if argv[:1] == ['run'] and len(argv) == 2 and argv[1] in SETTINGS:
    run(argv[1])
  elif argv == ['report']:
    print(report())
  else:
    raise SystemExit(f'usage: capture_strain.py run {{{"|".join(SETTINGS)}}} | report')


if __name__ == '__main__':
  main(sys.argv[1:])
