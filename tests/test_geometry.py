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
def test_projected_area_and_alignment_keep_their_formulas(batch):
  rng = np.random.default_rng(batch)
  corners = _vectors(rng, (batch, 4, 3)) + 5.0
  direction = geometry.unit(_vectors(rng, (batch, 3)))
  rolled = np.cross(corners, np.roll(corners, -1, axis=-2)).sum(axis=-2)
  old_area = 0.5 * np.abs(np.sum(rolled * direction, axis=-1))
  assert geometry.projected_area(corners, direction).tobytes() == old_area.tobytes()
  target = _vectors(rng, (batch, 3))
  theta, normal, towards = fsm.alignment(corners, target)
  centroid = corners.mean(axis=-2)
  assert (fsm.alignment(corners, target, centroid)[0].tobytes() == theta.tobytes())
  assert fsm.plane_normal(corners).tobytes() == fsm.plane_normal(corners, centroid).tobytes()
  assert np.all(np.abs(np.sum(normal * towards, -1) - np.cos(theta)) < 1e-12)
