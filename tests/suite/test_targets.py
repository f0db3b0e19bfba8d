"""Any debris as the target: a mesh with its mass properties, from `load`, protocols and
`build_scene`, on both runners."""

import numpy as np
import pytest

import debris_suite
from debris_suite.entities.debris import Debris, Envisat
from debris_suite.evaluation import protocol
from debris_suite.runners import batch
from debris_suite.runners.episode import run_episode
from debris_suite.suite.scene import SceneSettings, build_scene


def _box_mesh(path, half_sizes):
  """An OBJ box centred on its origin, (3,) half sizes in m."""
  corners = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
  faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
  path.write_text(''.join('v ' + ' '.join(str(c * h) for c, h in zip(corner, half_sizes)) +
                          '\n' for corner in corners) +
                  ''.join('f ' + ' '.join(map(str, f)) + '\n' for f in faces))
  return str(path)


@pytest.fixture
def box_target(tmp_path):
  return {'debris.mesh_path': _box_mesh(tmp_path / 'box.obj', (1.5, 1.0, 0.75)),
          'debris.mass_kg': 800.0, 'debris.principal_inertia_kg_m2': [250.0, 400.0, 500.0]}


def test_a_mesh_target_from_load_starts_off_its_surface_and_matches_on_both_runners(
    box_target):
  params = dict(box_target, controller='pid', start_direction=[0.0, 0.0, 1.0],
                time_limit_s=1.0, nodes=3)
  env = debris_suite.load('static_capture', seed=0, **params)
  assert isinstance(env.task.scene.target, Debris)
  assert env.physics.bind(env.task.scene.target.body).mass == pytest.approx(800.0)
  result = run_episode(env, debris_suite.make_agent(env))
  # 5 m from the box's top face (z = 0.75 m), not from the mesh's centre or Envisat's size.
  np.testing.assert_allclose(result.metrics['start_position_m'], [0.0, 0.0, 5.75])
  (outcome,) = batch.run([batch.EpisodeSpec.make('static_capture', **params)], nsim=1,
                         nthread=1)
  assert outcome.status == 'done' and outcome.metrics == result.metrics


def test_envisat_by_default_and_any_target_entity_in_build_scene(tmp_path):
  assert isinstance(build_scene(SceneSettings()).target, Envisat)
  cube = Debris(_box_mesh(tmp_path / 'cube.obj', (1.0, 1.0, 1.0)), mass_kg=500.0,
                principal_inertia_kg_m2=(300.0, 300.0, 300.0))
  scene = build_scene(SceneSettings(), target=cube)
  physics = scene.compile()
  assert scene.target is cube and physics.bind(cube.body).mass == pytest.approx(500.0)
  centres, half_sizes, _ = scene.target_boxes(physics)
  np.testing.assert_allclose(half_sizes, [[1.0, 1.0, 1.0]], atol=1e-9)
  np.testing.assert_allclose(centres, [[0.0, 0.0, 0.0]], atol=1e-9)


def test_a_protocol_with_a_mesh_target(tmp_path, box_target):
  path = tmp_path / 'box.toml'
  path.write_text('name = "box"\ntask = "static_capture"\n[fixed]\n' +
                  ''.join(f'"{key}" = {value!r}\n'.replace("'", '"')
                          for key, value in box_target.items()) +
                  '[grid]\nstart = [0, 1]\n')
  specs = protocol.load(path).episodes()
  assert len(specs) == 2
  scene, _ = specs[0].settings()
  assert scene.debris.mass_kg == 800.0 and scene.debris.mesh_path.endswith('box.obj')


def test_bad_target_settings_are_named(tmp_path):
  with pytest.raises(ValueError, match='debris.mesh_path'):
    debris_suite.load('static_capture', **{'debris.mesh_path': str(tmp_path / 'none.obj')})
  with pytest.raises(ValueError, match='debris.mass_kg'):
    debris_suite.load('static_capture', **{'debris.mass_kg': -1.0})
