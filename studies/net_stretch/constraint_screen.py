"""How far the inextensible net (`edges`) stretches under the open-loop wrap, by the stiffness
of its edge constraints: MuJoCo's solref time constant and solimp, and the refsafe clamp.

Run: `python studies/net_stretch/constraint_screen.py` (about 15 s). The constraint
parameters are changed on the compiled model (they are not settings of the package yet).
"""
import sys, mujoco
from debris_suite.checks import open_loop, rig
from debris_suite.suite.scene import SceneSettings, PhysicsSettings
from debris_suite.entities.net import NetSettings
orig = rig.Rig.__init__
def make(timeconst, dmin, dmax, refsafe_off, iters=100):
  def init(self, settings):
    orig(self, settings)
    m = self.physics.model
    for i in range(m.neq):
      m.eq_solref[i] = [timeconst, 1.0]
      m.eq_solimp[i, :2] = [dmin, dmax]
    if refsafe_off:
      m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_REFSAFE)
  return init
for tc, dmin, dmax, off in [(0.02, 0.9, 0.95, False), (0.02, 0.99, 0.999, False), (0.02, 0.9, 0.95, True), (0.01, 0.99, 0.999, True), (0.005, 0.99, 0.999, True)]:
  rig.Rig.__init__ = make(tc, dmin, dmax, off)
  s = open_loop.run(SceneSettings(net=NetSettings(material='edges')), duration_s=30.0, pattern='wrap')
  print(f'timeconst {tc} solimp {dmin},{dmax} refsafe_off {off}: strain {s.max_edge_strain:.4f} wall {s.wall_s:.1f}s', flush=True)
