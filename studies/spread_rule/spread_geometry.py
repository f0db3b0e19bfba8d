"""The 8 m rule against the net's side: how close can the corners come round Envisat's bus?

Run: `python studies/spread_rule/spread_geometry.py [--sides 12 13 14 16 18]` -> prints the
table and writes `studies/spread_rule/spread_geometry.md`.

The paper's capture test asks for "the four satellites within 8 m of each other" and does
not give the net's side (ours: 12 m). A net that lands broadside on the bus (its centre on
one of the long faces) wraps it. If it wraps without shearing in its own plane, each corner
keeps its place along the bus axis as the net is laid over the top face, down an end face
and back under the bottom (the distance along the net from the net's centre is kept along
that path). Two opposite corners then end at least `x(d + u) - x(d - u)` apart along the
bus axis, where `u` is how far along the axis a corner lies in the net (half the diagonal
for a net turned 45 deg to the bus, half the side for one aligned with it), `d` the net
centre's offset from the bus's middle, and `x` maps the length laid along that path to a
position on the axis. For a net laid taut along that path this bounds the satellites' spread
from below (the corners also spread across the axis, and a corner that has wrapped under the
bus only moves out if the net is looser); a net that bunches or shears can do better.

The bus is `assets/envisat/envisat.json`'s `bus` box, bare: the net's node radius (5 cm) and
the ASAR antenna under the bus only lengthen the path, so the bound holds with them too.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

from debris_suite.evaluation import report
from debris_suite import geometry
from debris_suite.entities import debris

OUT = pathlib.Path(__file__).resolve().parent / 'spread_geometry.md'
RULE_M = 8.0


def bus_box(grown_by_m: float = 0.0) -> tuple[float, float]:
  """(half length along the bus axis, height of an end face), m, of the bus grown by this."""
  length, _, height = debris.envisat_geometry()['parts']['bus']['size_m']
  return length / 2 + grown_by_m, height + 2 * grown_by_m


def axial_position(laid_m, half_length_m: float, end_height_m: float):
  """Position along the bus axis of a point laid this far (m, signed) from the bus's middle.

  Along the top face, then down an end face (staying at the end), then back under the bottom.
  """
  laid = np.asarray(laid_m, dtype=float)
  span = np.abs(laid)
  position = np.where(span <= half_length_m, span,
                      np.where(span <= half_length_m + end_height_m, half_length_m,
                               2 * half_length_m + end_height_m - span))
  if np.any(span > 3 * half_length_m + end_height_m):
    raise ValueError('the net reaches past the bottom face; this model covers top, end, bottom')
  return np.sign(laid) * position


def spread_bound(side_m: float, yaw_deg, offset_m, half_length_m: float,
                 end_height_m: float, measure: str = 'pairwise'):
  """The taut-wrap bound on the satellites' spread, m: the corners' gaps along the bus axis.

  Args:
    side_m: The net's side when stretched, m.
    yaw_deg: The net's turn about the bus face's normal, 0 = edges along the bus axis, deg.
    offset_m: The net centre's offset from the bus's middle along its axis, m.
    half_length_m, end_height_m: From `bus_box`.
    measure: As the capture test measures the spread (`geometry.SPREAD_MEASURES`):
      'pairwise', the largest gap of any two corners (that of one of the two opposite
      pairs), or 'adjacent', the largest of neighbours along the net's edge.
  """
  yaw = np.asarray(yaw_deg, dtype=float)[..., None]
  angles = np.deg2rad(yaw + 45.0 + 90.0 * np.arange(4))  # The corners, in order round the net.
  along = side_m / np.sqrt(2.0) * np.cos(angles)  # Each corner's place along the bus axis.
  axial = axial_position(np.asarray(offset_m, dtype=float)[..., None] + along, half_length_m,
                         end_height_m)
  points = np.stack([axial, np.zeros_like(axial), np.zeros_like(axial)], axis=-1)
  return geometry.spread(points, measure)


def smallest_offset(side_m: float, yaw_deg: float, half_length_m: float,
                    end_height_m: float, rule_m: float = RULE_M) -> float:
  """The smallest |offset| (m, to 1 cm) at which the bound is within the rule; inf if none."""
  for offset in np.arange(0.0, half_length_m, 0.01):
    # 1e-9 m: the rule met exactly (aligned nets) must not hang on the last bit of cos().
    if spread_bound(side_m, yaw_deg, offset, half_length_m, end_height_m) <= rule_m + 1e-9:
      return float(offset)
  return float('inf')


def table(sides) -> str:
  half_length, end_height = bus_box()
  lines = [f'Bus {2 * half_length:g} m long, end faces {end_height:g} m high. Rule: the '
           f'satellites within {RULE_M:g} m of each other. The bound on the spread of a net '
           'laid taut over the bus broadside without shearing in its plane; "turns that pass": '
           'the share of the net\'s turns about the face normal (0-90 deg, every 0.5 deg) at '
           'which a centred net\'s bound is within the rule (`python '
           'studies/spread_rule/spread_geometry.py`). '
           'The spread over every pair (`capture.spread = "pairwise"`, `paper`), and in the last '
           'two columns between neighbours along the net\'s edge (`"adjacent"`).',
           '',
           '| net side m | centred: least spread bound m (best turn) | centred, turned 45 deg '
           '| centred, aligned | turns that pass, centred | off-centre needed at 45 deg m '
           '| off-centre needed, aligned m | neighbours: centred, turned 45 deg m '
           '| neighbours: turns that pass, centred |', '|---|---|---|---|---|---|---|---|---|']
  yaws = np.arange(0.0, 90.5, 0.5)
  for side in sides:
    centred = spread_bound(side, yaws, 0.0, half_length, end_height)
    neighbours = spread_bound(side, yaws, 0.0, half_length, end_height, 'adjacent')
    cells = [f'{side:g}', f'{centred.min():.2f} ({yaws[centred.argmin()]:g} deg)',
             f'{spread_bound(side, 45.0, 0.0, half_length, end_height):.2f}',
             f'{spread_bound(side, 0.0, 0.0, half_length, end_height):.2f}',
             f'{np.mean(centred <= RULE_M):.0%}']
    for yaw in (45.0, 0.0):
      offset = smallest_offset(side, yaw, half_length, end_height)
      cells.append('none' if np.isinf(offset) else f'{offset:.2f}')
    cells += [f'{spread_bound(side, 45.0, 0.0, half_length, end_height, "adjacent"):.2f}',
              f'{np.mean(neighbours <= RULE_M):.0%}']
    lines.append('| ' + ' | '.join(cells) + ' |')
  return '\n'.join(lines)


def main():
  parser = argparse.ArgumentParser(description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument('--sides', type=float, nargs='+', default=[12, 12.5, 13, 14, 16, 18])
  parser.add_argument('--out', default=str(OUT))
  args = parser.parse_args()
  if any(side <= 0 for side in args.sides):
    parser.error('--sides must be positive')
  text = '\n'.join(['# The 8 m rule against the net\'s side', '', table(args.sides)]) + '\n'
  report.publish(text, args.out)


if __name__ == '__main__':
  main()
