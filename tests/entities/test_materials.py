"""The MuJoCo 3 -> MuJoCo 4 material map, checked by measuring a membrane strip."""

import mujoco
import numpy as np
import pytest

from debris_suite.entities.net import NetSettings
from debris_suite.entities import materials


def _stretch_strip(elasticity: dict, total_force_n: float = 0.04) -> tuple[float, float]:
  """Axial and lateral strain of a 1 m x 0.4 m strip, one end clamped, the other pulled."""
  rows, columns, length, width = 11, 5, 1.0, 0.4
  bodies, names = [], []
  for i, x in enumerate(np.linspace(0, length, rows)):
    for j, y in enumerate(np.linspace(0, width, columns)):
      names.append(f'n{i}_{j}')
      joints = '' if i == 0 else ''.join(
          f'<joint type="slide" axis="{a}"/>' for a in ('1 0 0', '0 1 0', '0 0 1'))
      inertial = '' if i == 0 else \
          '<inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>'
      bodies.append(f'<body name="{names[-1]}" pos="{x} {y} 0">{inertial}{joints}</body>')
  triangles = []
  for i in range(rows - 1):
    for j in range(columns - 1):
      a, b, c, d = i * columns + j, (i + 1) * columns + j, i * columns + j + 1, \
          (i + 1) * columns + j + 1
      triangles += [a, b, d, a, d, c]
  attributes = ' '.join(f'{k}="{v}"' for k, v in elasticity.items())
  xml = f"""<mujoco><option timestep="0.002" integrator="discrete" gravity="0 0 0"/>
  <worldbody>{''.join(bodies)}</worldbody><deformable>
  <flex name="strip" dim="2" radius="0.001" body="{' '.join(names)}"
   vertex="{' '.join(['0 0 0'] * len(names))}" element="{' '.join(map(str, triangles))}">
  <contact contype="0" conaffinity="0" selfcollide="none"/><elasticity {attributes}/></flex>
  </deformable></mujoco>"""
  model = mujoco.MjModel.from_xml_string(xml)
  data = mujoco.MjData(model)
  end = [model.body(f'n{rows - 1}_{j}').id for j in range(columns)]
  share = np.array([0.5] + [1.0] * (columns - 2) + [0.5])
  for _ in range(20000):
    data.xfrc_applied[end, 0] = total_force_n * share / share.sum()
    mujoco.mj_step(model, data)
    data.qvel *= 0.995  # Settle to the static stretch.
  axial = data.xpos[end, 0].mean() / length - 1
  lateral = np.ptp(data.xpos[end, 1]) / width - 1
  return axial, lateral


def test_mapped_membrane_has_the_mujoco3_plane_strain_stiffness():
  young, poisson, thickness = 1e4, 0.3, 0.01
  elastic = materials.native_elasticity(NetSettings(material='elasticity', young_pa=young,
                                                    poisson=poisson, thickness_m=thickness))
  assert elastic['elastic2d'] == 'stretch'
  axial, lateral = _stretch_strip(elastic)
  measured_modulus = 0.04 / (thickness * 0.4 * axial)
  # MuJoCo 3's membrane plugin (3-D Lame constants): uniaxial modulus E / (1 - nu^2).
  assert measured_modulus == pytest.approx(young / (1 - poisson**2), rel=0.03)
  # In-plane Poisson ratio nu / (1 - nu) (lateral contraction of the free edges).
  assert -lateral / axial == pytest.approx(poisson / (1 - poisson), rel=0.1)


def test_unmapped_constants_would_be_softer():
  """Copying the paper's numbers unchanged gives a measurably different (plane-stress) net."""
  axial, _ = _stretch_strip(dict(young=1e4, poisson=0.3, damping=0.01, thickness=0.01,
                                 elastic2d='stretch'))
  assert 0.04 / (0.01 * 0.4 * axial) == pytest.approx(1e4, rel=0.03)


def test_bending_map_keeps_plate_rigidity():
  young, poisson = 1e4, 0.3
  mapped = materials.bending_young_pa(young, poisson)
  assert mapped == pytest.approx(5250.0)
  # MuJoCo 3 shell plugin: E t^3 / (16 (1 + nu)); MuJoCo 4: E' t^3 / (12 (1 - nu^2)).
  assert young / (16 * (1 + poisson)) == pytest.approx(mapped / (12 * (1 - poisson**2)))
  elastic = materials.native_elasticity(NetSettings(material='shell'))
  assert elastic['elastic2d'] == 'bend' and elastic['young'] == pytest.approx(mapped)
  assert materials.native_elasticity(NetSettings(material='edges')) is None
