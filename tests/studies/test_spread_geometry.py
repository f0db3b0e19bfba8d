"""The taut-wrap bound of `studies/spread_rule/spread_geometry.py`: the 8 m rule against the
net's side."""

import importlib.util
import pathlib

import numpy as np
import pytest

STUDY = pathlib.Path(__file__).resolve().parents[2] / 'studies' / 'spread_rule'
_SPEC = importlib.util.spec_from_file_location('spread_geometry', STUDY / 'spread_geometry.py')
spread_geometry = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(spread_geometry)

HALF, END = spread_geometry.bus_box()


def test_bus_is_the_assets_box():
  assert (HALF, END) == (5.0, 2.6)
  assert spread_geometry.bus_box(0.05) == pytest.approx((5.05, 2.7))


def test_axial_position_follows_top_end_and_bottom():
  laid = np.array([0.0, 3.0, 5.0, 6.0, 7.6, 9.6, -9.6])
  np.testing.assert_allclose(spread_geometry.axial_position(laid, HALF, END),
                             [0.0, 3.0, 5.0, 5.0, 5.0, 3.0, -3.0])
  with pytest.raises(ValueError, match='bottom face'):
    spread_geometry.axial_position(17.7, HALF, END)


def test_a_centred_twelve_metre_net_cannot_meet_the_rule():
  # Turned 45 deg: opposite corners laid 6 sqrt(2) m each way, back under the bus.
  gap = spread_geometry.spread_bound(12.0, 45.0, 0.0, HALF, END)
  assert gap == pytest.approx(4 * HALF + 2 * END - 12.0 * np.sqrt(2.0))
  assert gap > spread_geometry.RULE_M
  yaws = np.arange(0.0, 90.5, 0.5)
  assert spread_geometry.spread_bound(12.0, yaws, 0.0, HALF, END).min() == \
      pytest.approx(gap)
  # Aligned with the bus, the corners stay on the end faces: the bus's length apart.
  assert spread_geometry.spread_bound(12.0, 0.0, 0.0, HALF, END) == pytest.approx(10.0)


def test_off_centre_or_larger_nets_can():
  offset = spread_geometry.smallest_offset(12.0, 45.0, HALF, END)
  assert 1.0 < offset < 1.2
  assert spread_geometry.spread_bound(12.0, 45.0, offset, HALF, END) <= 8.0
  assert spread_geometry.smallest_offset(14.0, 45.0, HALF, END) == 0.0
  # Corners that pass each other under the bus are as far apart as their crossing.
  assert spread_geometry.spread_bound(18.0, 45.0, 0.0, HALF, END) == \
      pytest.approx(abs(4 * HALF + 2 * END - 18.0 * np.sqrt(2.0)))


def test_table_has_a_row_per_side():
  rows = [line for line in spread_geometry.table([12, 14]).splitlines()
          if line.startswith('| 1')]
  assert [row.split(' | ')[0] for row in rows] == ['| 12', '| 14']
  assert '| 0% |' in rows[0] and '8.23' in rows[0]
  assert rows[0].endswith('| 4.11 | 49% |')  # Between neighbours: half of the pair's gap.


def test_between_neighbours_a_centred_net_turned_45_deg_meets_the_rule():
  # Each corner's neighbours lie across the bus axis from it: half the opposite pair's gap.
  pairwise = spread_geometry.spread_bound(12.0, 45.0, 0.0, HALF, END)
  adjacent = spread_geometry.spread_bound(12.0, 45.0, 0.0, HALF, END, 'adjacent')
  assert adjacent == pytest.approx(pairwise / 2) and adjacent < spread_geometry.RULE_M
  # Aligned, two neighbours lie on opposite end faces: still the bus's length apart.
  assert spread_geometry.spread_bound(12.0, 0.0, 0.0, HALF, END, 'adjacent') == \
      pytest.approx(10.0)
