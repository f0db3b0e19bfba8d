"""Contact conserves linear momentum when orbital forces and thrust are off."""

import pytest

from debris_suite.entities.net import MATERIALS
from debris_suite.checks import verification


@pytest.mark.parametrize('material', MATERIALS)
def test_net_thrown_at_envisat_conserves_momentum(material):
  drift, touched_steps, envisat_speed = verification.thrown_net(material)  # Contact from 2.6 s.
  assert touched_steps > 50
  assert envisat_speed > 1e-3  # Envisat was pushed.
  assert drift < 1e-9
