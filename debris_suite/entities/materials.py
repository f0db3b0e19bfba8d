"""Mapping of the paper's MuJoCo 3 plugin constants onto MuJoCo 4's native flex elasticity.

The paper set Young's modulus 10 kPa, Poisson 0.3 and damping 1e-2 on MuJoCo 3's elasticity
plugins. MuJoCo 4 computes flex elasticity natively and changed the scale of its constants, so
the same numbers copied over give a different material. We map them so that the MuJoCo 4 net
has the stiffness the paper's net had:

* Bending (``shell``, ``elastic2d="bend"``): MuJoCo 3's shell plugin used a bending modulus
  E t^3 / (16 (1 + nu)); MuJoCo 4 uses the plate rigidity E t^3 / (12 (1 - nu^2)). Equal
  rigidity needs E' = 3/4 (1 - nu) E (the migration formula of MuJoCo 4.0.0's changelog):
  10 kPa -> 5.25 kPa at nu = 0.3.
* Stretching (``elasticity``, ``elastic2d="stretch"``): MuJoCo 3's membrane plugin used the
  3-D Lame constants on the 2-D membrane, i.e. plane strain, whose in-plane uniaxial modulus is
  E / (1 - nu^2) and in-plane Poisson ratio nu / (1 - nu). MuJoCo 4's membrane is plane stress
  (a strip pulled in MuJoCo 4.0.1 stretches as E t W strain; `tests/physics/test_materials.py`
  measures it), so the map is the plane-strain to plane-stress one:
  E' = E / (1 - nu^2), nu' = nu / (1 - nu): 10 kPa, 0.3 -> 10.99 kPa, 0.4286.
* Damping: both versions use stiffness-proportional (Rayleigh) damping with the coefficient in
  seconds (MuJoCo 3: force from strain rate times damping; MuJoCo 4: the metric
  M + (h^2 + h damping) K of the discrete integrator), so 1e-2 s is kept. The MuJoCo 3 shell
  plugin ignored damping; we apply it to bending too, which only adds dissipation.

Thickness is not given in the paper; `DEFAULT_THICKNESS_M` is our choice (documented in the
README) and scales both stiffnesses (stretch by t, bending by t^3).
"""

from __future__ import annotations

DEFAULT_THICKNESS_M = 1.0e-2


def bending_young_pa(young_pa: float, poisson: float) -> float:
  """MuJoCo 4 Young's modulus giving MuJoCo 3 shell-plugin bending rigidity, Pa."""
  return 0.75 * (1.0 - poisson) * young_pa


def membrane_constants(young_pa: float, poisson: float) -> tuple[float, float]:
  """MuJoCo 4 (Young's modulus Pa, Poisson) giving MuJoCo 3 membrane-plugin stretching."""
  return young_pa / (1.0 - poisson**2), poisson / (1.0 - poisson)


def native_elasticity(settings) -> dict | None:
  """Attributes of the flex `<elasticity>` element for a net's material, or None.

  Args:
    settings: A `debris_suite.entities.net.NetSettings`.

  Returns:
    Keyword arguments for the MJCF `elasticity` element, or None for inextensible edges.
  """
  if settings.material == 'edges':
    return None
  if settings.material == 'shell':
    young, poisson, mode = bending_young_pa(settings.young_pa, settings.poisson), \
        settings.poisson, 'bend'
  else:
    (young, poisson), mode = membrane_constants(settings.young_pa, settings.poisson), 'stretch'
  return dict(young=young, poisson=poisson, damping=settings.damping,
              thickness=settings.thickness_m, elastic2d=mode)
