"""geometry's fast forms do numpy's arithmetic: the same bits as the general functions."""

import numpy as np
import pytest

from debris_suite import geometry
from debris_suite.agents import fsm


def _vectors(rng, shape):
  values = rng.normal(size=shape) * rng.choice([1e-3, 1.0, 1e3], size=shape[:-1] + (1,))
  flat = values.reshape(-1, 3)
  flat[0] = 0.0  # A zero vector.
  flat[-1, 1:] = -0.0
  return values


@pytest.mark.parametrize('shape', [(1, 3), (7, 3), (1, 4, 3), (33, 4, 3)])
def test_cross_and_norm_are_numpys_to_the_bit(shape):
  rng = np.random.default_rng(len(shape) * 100 + shape[0])
  a, b = _vectors(rng, shape), _vectors(rng, shape)
  assert geometry.cross(a, b).tobytes() == np.cross(a, b).tobytes()
  assert geometry.norm(a).tobytes() == np.linalg.norm(a, axis=-1).tobytes()
  assert (geometry.norm(a, keepdims=True).tobytes() ==
          np.linalg.norm(a, axis=-1, keepdims=True).tobytes())
  strided = a[..., ::-1]  # A view that is not contiguous.
  assert geometry.norm(strided).tobytes() == np.linalg.norm(strided, axis=-1).tobytes()


@pytest.mark.parametrize('batch', [1, 2, 9])
def test_projected_area_and_plane_normal_keep_their_formulas(batch):
  rng = np.random.default_rng(batch)
  corners = _vectors(rng, (batch, 4, 3)) + 5.0
  direction = geometry.unit(_vectors(rng, (batch, 3)))
  rolled = np.cross(corners, np.roll(corners, -1, axis=-2)).sum(axis=-2)
  old_area = 0.5 * np.abs(np.sum(rolled * direction, axis=-1))
  assert geometry.projected_area(corners, direction).tobytes() == old_area.tobytes()
  centroid = corners.mean(axis=-2)
  normal = fsm.plane_normal(corners)
  assert normal.tobytes() == fsm.plane_normal(corners, centroid).tobytes()
  np.testing.assert_allclose(np.linalg.norm(normal, axis=-1), 1.0)
  _, _, vt = np.linalg.svd(corners - centroid[:, None])  # The smallest principal axis.
  np.testing.assert_allclose(np.abs(np.sum(normal * vt[:, -1], axis=-1)), 1.0, atol=1e-9)


def test_spread_is_over_every_pair_or_between_neighbours_along_the_loop():
  # A 3 x 4 m rectangle in order around the loop, and a batch of two with a stretched side.
  rectangle = np.array([[0, 0, 0], [3, 0, 0], [3, 4, 0], [0, 4, 0]], dtype=float)
  stretched = rectangle.copy()
  stretched[1, 0] = 6.0  # Sides 6, 4.47, 3, 4; diagonals 7.21 and 4.47.
  points = np.stack([rectangle, stretched])
  np.testing.assert_allclose(geometry.spread(points, 'pairwise'), [5.0, np.hypot(6, 4)])
  np.testing.assert_allclose(geometry.spread(points, 'adjacent'), [4.0, 6.0])
  np.testing.assert_array_equal(geometry.spread(points), geometry.max_pairwise_distance(points))
  # The order matters for 'adjacent' only: visiting the corners crosswise takes diagonals.
  crosswise = rectangle[[0, 2, 1, 3]]
  assert geometry.spread(crosswise, 'adjacent') == pytest.approx(5.0)
  assert geometry.spread(crosswise, 'pairwise') == pytest.approx(5.0)
  with pytest.raises(ValueError, match="measure must be one of 'pairwise', 'adjacent'"):
    geometry.spread(points, 'diagonal')
