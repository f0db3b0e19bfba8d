"""Envisat's geometry: the asset's boxes, and the array moved by `envisat.array_offset_m`."""

import numpy as np
import pytest

import debris_suite
from debris_suite.entities import debris


def _geom_centres(env):
  model = env.physics.model
  return {model.geom(i).name.split('/')[-1]: model.geom_pos[i].copy()
          for i in range(model.ngeom) if model.geom(i).name.startswith('envisat')}


def test_the_array_offset_moves_the_array_and_its_boom_only():
  plain = _geom_centres(debris_suite.load('static_capture', seed=0, start=3))
  raised_env = debris_suite.load('static_capture', seed=0, start=3,
                                 **{'envisat.array_offset_m': 1.3})
  raised = _geom_centres(raised_env)
  assert set(plain) == set(raised) >= set(debris.ARRAY_PARTS) | {'bus', 'asar_antenna'}
  for part, centre in plain.items():
    shift = [0.0, 0.0, 1.3] if part in debris.ARRAY_PARTS else [0.0, 0.0, 0.0]
    np.testing.assert_allclose(raised[part] - centre, shift, atol=1e-12)
  # The capture rules' boxes (the off-target test) follow the geometry.
  centres, _, _ = raised_env.task.scene.target_boxes(raised_env.physics)
  assert any(np.allclose(c, [-14.0, 0.0, 1.3]) for c in centres)
  # Mass and inertia are the quoted ones, whatever the placement.
  body = raised_env.physics.bind(raised_env.task.scene.envisat.body)
  assert float(body.mass) == pytest.approx(7821.0)


@pytest.mark.parametrize('value', [float('nan'), 'high', None])
def test_a_bad_array_offset_is_named(value):
  with pytest.raises(ValueError, match='envisat.array_offset_m'):
    debris_suite.load('static_capture', **{'envisat.array_offset_m': value})
