"""Numerical-stability sweep: which settings keep the capture simulation stable.

Run: `python benchmarks/stability.py [--quick]`. Each cell (one material, settings moved one at a
time off the paper's defaults) flies the net from 5 m above Envisat onto it with the 'wrap'
pattern for 20 s, then coasts 10 s with no thrust, and is classified stable or unstable by
`debris_suite.checks.stability.run_cell` (non-finite state or fatal MuJoCo warning, edge
stretch, net-Envisat penetration, kinetic energy growing while coasting). A 2-D map crosses
time step and Young's modulus for the elastic materials.

Writes `benchmarks/results/stability.md` (margins of the defaults and the tables),
`benchmarks/results/stability.png` (one panel per material, and the maps) and
`benchmarks/results/stability.jsonl` (one row per cell). `--quick` runs a small subset and writes
`stability_quick.*` instead. The whole sweep takes a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform
import time

import _output
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from debris_suite.checks import stability  # noqa: E402
from debris_suite.entities.net import MATERIALS  # noqa: E402
from debris_suite.suite.scene import material_scene  # noqa: E402

# The paper's defaults of the swept settings (scene defaults; impact speed: the net at rest).
DEFAULTS = {'young_pa': 1e4, 'damping': 1e-2, 'timestep_s': 0.02, 'net_mass_kg': 10.0,
            'thrust_n': 20.0, 'impact_speed_m_s': 0.0, 'nodes_per_side': 10}


def defaults(material: str) -> dict:
  """The swept settings' defaults for `material`: its own physics step (`edges`: 10 ms)."""
  return dict(DEFAULTS, timestep_s=material_scene(material).physics.timestep_s)
SWEEPS = {
    'young_pa': (1e3, 1e4, 1e5, 1e6, 1e7),
    'damping': (0.0, 1e-3, 1e-2, 1e-1, 1.0),
    'timestep_s': (0.005, 0.01, 0.02, 0.04, 0.08),
    'net_mass_kg': (1.0, 10.0, 100.0, 1000.0),
    'thrust_n': (0.0, 5.0, 20.0, 80.0, 320.0),
    'impact_speed_m_s': (0.0, 0.5, 1.0, 2.0),
    'nodes_per_side': (5, 10, 20),
}
MAP_TIMESTEPS_S = (0.005, 0.01, 0.02, 0.04, 0.08)
MAP_YOUNG_PA = (1e3, 1e4, 1e5, 1e6, 1e7)
MAP_MATERIALS = ('shell', 'elasticity')

QUICK_SWEEPS = {'young_pa': (1e4, 1e7), 'timestep_s': (0.02, 0.08), 'thrust_n': (20.0, 320.0)}
QUICK_MAP = ((0.02, 0.08), (1e4, 1e7))

LABELS = {'young_pa': "Young's modulus Pa", 'damping': 'damping s', 'timestep_s': 'time step s',
          'net_mass_kg': 'net mass kg', 'thrust_n': 'thrust N',
          'impact_speed_m_s': 'impact speed m/s', 'nodes_per_side': 'nodes per side'}
SHORT_REASONS = {stability.DIVERGED: 'NaN', stability.MUJOCO_ERROR: 'err',
                 stability.EXCESSIVE_STRETCH: 'str', stability.PENETRATION: 'pen',
                 stability.ENERGY_GROWTH: 'E+'}


def applies(material: str, parameter: str) -> bool:
  return not (material == 'edges' and parameter in stability.ELASTIC_ONLY)


class Runner:
  """Runs cells once each: a setting equal to its default is the default cell."""

  def __init__(self):
    self._cache = {}

  def __call__(self, material: str, parameters: dict) -> stability.CellResult:
    moved = {k: v for k, v in parameters.items() if v != defaults(material)[k]}
    key = (material, tuple(sorted(moved.items())))
    if key not in self._cache:
      result = stability.run_cell(material, moved)
      self._cache[key] = result
      print(f'  {material:10s} {_describe(moved):34s} {result.status:8s} '
            f'{result.reason or "":17s} {result.wall_s:6.1f} s wall', flush=True)
    return self._cache[key]

  @property
  def wall_s(self) -> float:
    return sum(result.wall_s for result in self._cache.values())

  def __len__(self):
    return len(self._cache)


def _describe(parameters: dict) -> str:
  return ', '.join(f'{k}={_format(v)}' for k, v in parameters.items()) or 'defaults'


def _format(value) -> str:
  return f'{value:g}' if isinstance(value, float) else str(value)


def _number(value, digits=3) -> str:
  return '-' if value is None else f'{value:.{digits}g}'


def run_sweeps(sweeps: dict, map_axes: tuple, runner: Runner) -> tuple[list, list]:
  """(1-D rows, map rows): dicts of (material, parameter, value, result)."""
  line_rows, map_rows = [], []
  for material in MATERIALS:
    for parameter, values in sweeps.items():
      if not applies(material, parameter):
        continue
      for value in values:
        line_rows.append(dict(material=material, parameter=parameter, value=value,
                              result=runner(material, {parameter: value})))
  timesteps, youngs = map_axes
  for material in MAP_MATERIALS:
    for timestep in timesteps:
      for young in youngs:
        map_rows.append(dict(material=material, timestep_s=timestep, young_pa=young,
                             result=runner(material, {'timestep_s': timestep,
                                                      'young_pa': young})))
  return line_rows, map_rows


def margin(rows: list, material: str, parameter: str) -> tuple:
  """(largest stable value reached upwards from the default without a failure, first unstable
  value above it or None, whether the largest value tried was reached)."""
  values = sorted((row['value'], row['result'].stable) for row in rows
                  if row['material'] == material and row['parameter'] == parameter)
  if not values:
    return None, None, False
  largest, first_bad = None, None
  for value, stable in values:
    if value < defaults(material)[parameter]:
      continue
    if not stable:
      first_bad = value
      break
    largest = value
  return largest, first_bad, first_bad is None and largest == values[-1][0]


def margins_table(line_rows: list, map_rows: list) -> list:
  lines = ['| material | default time step s | largest stable time step s | first unstable time step s | '
           "largest stable Young's modulus Pa (default 1e4) | first unstable Young's modulus Pa | "
           'largest stable time step over the map, per E |', '|---|---|---|---|---|---|---|']
  for material in MATERIALS:
    cells = [_format(defaults(material)['timestep_s'])]
    for parameter in ('timestep_s', 'young_pa'):
      if not applies(material, parameter):
        cells += ['n/a (no elasticity)', '-']
        continue
      largest, first_bad, top = margin(line_rows, material, parameter)
      cells += [('-' if largest is None else _format(largest)) + (' (largest tried)' if top else ''),
                '-' if first_bad is None else _format(first_bad)]
    per_young = []
    for young in sorted({row['young_pa'] for row in map_rows if row['material'] == material}):
      column = sorted((row['timestep_s'], row['result'].stable) for row in map_rows
                      if row['material'] == material and row['young_pa'] == young)
      largest = None
      for timestep, stable in column:  # Upwards from the smallest step, to the first failure.
        if not stable:
          break
        largest = timestep
      per_young.append(f'E {young:g}: ' + ('none' if largest is None else f'{largest:g}'))
    cells.append('; '.join(per_young) or '-')
    lines.append(f'| {material} | ' + ' | '.join(cells) + ' |')
  return lines


def line_table(line_rows: list) -> list:
  lines = ['| material | parameter | value | node / satellite mass | status | reason | '
           'trouble at s | max strain | max penetration m | coast energy ratio | '
           'first contact s | wall s |', '|---|---|---|---|---|---|---|---|---|---|---|---|']
  for row in line_rows:
    r = row['result']
    lines.append(
        f'| {row["material"]} | {row["parameter"]} | {_format(row["value"])} | '
        f'{r.node_to_satellite_mass_ratio:.2g} | {r.status} | {r.reason or ""} | '
        f'{_number(r.trouble_s, 4)} | {r.max_strain:.3f} | {r.max_penetration_m:.3f} | '
        f'{_number(r.coast_energy_ratio)} | {_number(r.first_contact_s, 4)} | '
        f'{r.wall_s:.1f} |')
  return lines


def map_table(map_rows: list, material: str) -> list:
  rows = [row for row in map_rows if row['material'] == material]
  youngs = sorted({row['young_pa'] for row in rows})
  timesteps = sorted({row['timestep_s'] for row in rows})
  lines = [f'**{material}** (rows: time step s; columns: Young\'s modulus Pa)', '',
           '| dt \\ E | ' + ' | '.join(f'{y:g}' for y in youngs) + ' |',
           '|---' * (len(youngs) + 1) + '|']
  for timestep in timesteps:
    cells = []
    for young in youngs:
      r = next(row['result'] for row in rows
               if row['timestep_s'] == timestep and row['young_pa'] == young)
      cells.append('stable' if r.stable else
                   f'**{r.reason}** at {r.trouble_s:.2f} s')
    lines.append(f'| {timestep:g} | ' + ' | '.join(cells) + ' |')
  return lines


def unstable_list(line_rows: list, map_rows: list) -> list:
  seen, lines, tally = set(), [], {}
  for row in line_rows + map_rows:
    r = row['result']
    key = (r.material, tuple(sorted(r.parameters.items())))
    if r.stable or key in seen:
      continue
    seen.add(key)
    tally[r.reason] = tally.get(r.reason, 0) + 1
    lines.append(f'- {r.material}, {_describe(r.parameters)}: {r.reason} at '
                 f'{r.trouble_s:.2f} s ({r.detail[:160]})')
  if not lines:
    return ['None.']
  counts = ', '.join(f'{reason} {tally.get(reason, 0)}' for reason in stability.REASONS)
  return [f'{len(lines)} distinct unstable cells; by reason: {counts}.', ''] + lines


def _status_grid(results):
  """Colour codes: 0 stable, 1 unstable, 2 not applicable."""
  return np.array([[2 if r is None else (0 if r.stable else 1) for r in row]
                   for row in results])


COLOURS = ListedColormap(['#4caf50', '#e53935', '#d0d0d0'])


def _panel(axis, results, row_labels, column_labels, cell_text, title):
  axis.imshow(_status_grid(results), cmap=COLOURS, vmin=0, vmax=2, aspect='auto')
  for i, row in enumerate(cell_text):
    for j, text in enumerate(row):
      if text:
        axis.text(j, i, text, ha='center', va='center', fontsize=7)
  axis.set_yticks(range(len(row_labels)), row_labels, fontsize=8)
  if column_labels is None:
    axis.set_xticks([])
  else:
    axis.set_xticks(range(len(column_labels)), column_labels, fontsize=8)
  axis.set_xticks(np.arange(-0.5, len(results[0])), minor=True)
  axis.set_yticks(np.arange(-0.5, len(results)), minor=True)
  axis.grid(which='minor', color='white', linewidth=2)
  axis.tick_params(which='minor', length=0)
  axis.set_title(title, fontsize=10)


def figure(line_rows: list, map_rows: list, path: pathlib.Path) -> None:
  """The stability figure: green, red or grey cells, as PNG.

  Args:
    line_rows: One-setting rows (material, parameter, value, result): a panel per material.
    map_rows: Time step x Young's modulus rows (material, timestep_s, young_pa, result): a
      panel per `MAP_MATERIALS`, beside the legend.
    path: Where the PNG goes.
  """
  parameters = [p for p in SWEEPS if any(row['parameter'] == p for row in line_rows)]
  width = max((len(_line_cells(line_rows, 'shell', p)) for p in parameters), default=1)
  fig, axes = plt.subplots(2, 3, figsize=(16, 9.5))
  for axis, material in zip(axes[0], MATERIALS):
    results, text = _line_grid(line_rows, material, parameters, width)
    _panel(axis, results, [LABELS[p] for p in parameters], None, text,
           f'{material}: one setting at a time (value in cell)')
  for axis, material in zip(axes[1], MAP_MATERIALS):
    _map_panel(axis, [row for row in map_rows if row['material'] == material], material)
  _legend(axes[1][2])
  fig.suptitle('Numerical stability of the capture scene (defaults: dt 20 ms, edges 10 ms, '
               'E 10 kPa, damping 1e-2 s, 20 N, 10 kg net of 10 x 10)')
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  plt.close(fig)


def _line_cells(line_rows: list, material: str, parameter: str) -> list:
  return [row for row in line_rows if row['material'] == material
          and row['parameter'] == parameter]


def _line_grid(line_rows: list, material: str, parameters: list, width: int) -> tuple:
  """(results, cell text) of a material's one-setting panel: a row per parameter, padded to
  `width` cells (None; 'n/a' where the parameter does not apply)."""
  results, text = [], []
  for parameter in parameters:
    rows = _line_cells(line_rows, material, parameter)
    padding = width - len(rows)
    results.append([row['result'] for row in rows] + [None] * padding)
    text.append([_line_text(row) for row in rows] + ['n/a' if not rows else ''] * padding)
  return results, text


def _line_text(row: dict) -> str:
  """A one-setting cell's value, and the short reason below it when unstable."""
  result = row['result']
  return _format(row['value']) + ('' if result.stable else '\n' + SHORT_REASONS[result.reason])


def _map_panel(axis, rows: list, material: str) -> None:
  """A material's time step x Young's modulus panel (rows: that material's map rows)."""
  youngs = sorted({row['young_pa'] for row in rows})
  timesteps = sorted({row['timestep_s'] for row in rows})
  results = [[next(row['result'] for row in rows if row['timestep_s'] == t
                   and row['young_pa'] == y) for y in youngs] for t in timesteps]
  text = [['' if r.stable else SHORT_REASONS[r.reason] for r in row] for row in results]
  _panel(axis, results, [f'{t * 1000:g} ms' for t in timesteps],
         [f'{y:.0e}' for y in youngs], text, f"{material}: time step x Young's modulus (Pa)")


def _legend(axis) -> None:
  axis.axis('off')
  axis.text(0.0, 0.95, 'green: stable    red: unstable    grey: not applicable\n\n'
            'NaN: non-finite state or fatal MuJoCo warning\nerr: MuJoCo error\n'
            'str: edge stretch > 100 %\npen: net-Envisat penetration > 2 node radii\n'
            'E+: kinetic energy grew > 1.5 x while coasting\n\n'
            'scenario: 20 s wrap onto Envisat, 10 s coast', va='top', fontsize=10,
            transform=axis.transAxes)


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('--quick', action='store_true', help='a small subset (about a minute)')
  parser.add_argument('--name', default=None,
                      help='results base name in benchmarks/results (default: stability, or '
                      'stability_quick with --quick)')
  args = parser.parse_args()
  name = args.name or ('stability_quick' if args.quick else 'stability')
  sweeps, map_axes = (QUICK_SWEEPS, QUICK_MAP) if args.quick else \
      (SWEEPS, (MAP_TIMESTEPS_S, MAP_YOUNG_PA))
  runner = Runner()
  start = time.perf_counter()
  line_rows, map_rows = run_sweeps(sweeps, map_axes, runner)
  elapsed = time.perf_counter() - start
  results = _output.RESULTS
  results.mkdir(parents=True, exist_ok=True)
  with open(results / f'{name}.jsonl', 'w') as out:
    for row in line_rows:
      out.write(json.dumps(dict(sweep='one setting', parameter=row['parameter'],
                                value=row['value'], **row['result'].to_dict())) + '\n')
    for row in map_rows:
      out.write(json.dumps(dict(sweep='time step x Young', parameter='timestep_s, young_pa',
                                value=[row['timestep_s'], row['young_pa']],
                                **row['result'].to_dict())) + '\n')
  figure(line_rows, map_rows, results / f'{name}.png')
  limits, phases = stability.StabilityLimits(), stability.Phases()
  lines = [f'# Numerical stability ({platform.processor() or platform.machine()}, '
           f'{platform.python_version()}, mujoco {mujoco.__version__})', '',
           f'`python benchmarks/stability.py{" --quick" if args.quick else ""}`: {len(runner)} '
           f'distinct cells in {elapsed:.0f} s wall ({runner.wall_s:.0f} s in cells). '
           f'Scenario: net 5 m above Envisat, moving towards it at the impact speed; '
           f"{phases.wrap_s:g} s of the 'wrap' pattern at the thrust limit, then "
           f'{phases.coast_s:g} s coasting. Unstable: non-finite state or fatal MuJoCo warning '
           f'(diverged), MuJoCo error, edge strain > {limits.max_strain:g} (excessive stretch), '
           f'net-Envisat penetration > {limits.penetration_radii:g} node radii (penetration), '
           f'or coast kinetic energy (barycentric) > {limits.energy_growth_factor:g} x its '
           f'largest value in the first {limits.settle_s:g} s of the coast + '
           f'{limits.energy_floor_j:g} J (energy growth). Defaults: discrete integrator, '
           'Newton, dt 20 ms (`edges`: 10 ms and its stiff edge constraint, '
           '`suite.scene.MATERIAL_DEFAULTS`), E 10 kPa, damping 1e-2 s, 10 kg net of 10 x 10 '
           'nodes, 350 kg satellites at 20 N, net at rest.', '', '## Margins of the defaults', '']
  lines += margins_table(line_rows, map_rows)
  lines += ['', '## Unstable cells', ''] + unstable_list(line_rows, map_rows)
  lines += ['', '## One setting at a time', '',
            'Coast energy ratio: largest kinetic energy after the settle window over the '
            'largest in it (barycentric frame). A cell that coasts from rest (thrust 0) holds '
            f'about 1e-5 J, under the {limits.energy_floor_j:g} J floor, so its ratio means '
            'nothing. "-": the cell stopped before the coast.', ''] + line_table(line_rows)
  lines += ['', "## Time step x Young's modulus", '']
  for material in MAP_MATERIALS:
    lines += map_table(map_rows, material) + ['']
  lines += [f'Figure: `benchmarks/results/{name}.png`; one row per cell: '
            f'`benchmarks/results/{name}.jsonl`.']
  _output.publish(lines, results / f'{name}.md')


if __name__ == '__main__':
  main()
