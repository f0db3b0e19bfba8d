"""`Rig`: a compiled scene with its step path, for open-loop checks, benches and tests.

Build, compile and wire the dynamics in one place, and read the point masses the same way
everywhere (the debris is row 0, the net's nodes and satellites the rest).
"""

from __future__ import annotations

import numpy as np

from debris_suite.physics.dynamics import SpacecraftDynamics
from debris_suite.suite.scene import SceneSettings, build_scene


class Rig:
  """A compiled scene with its `SpacecraftDynamics`, and readers of its point masses.

  Attributes:
    settings: The scene's settings.
    scene: The built `Scene`.
    physics: Its compiled `mjcf.Physics`.
    dynamics: The step path on it (`SpacecraftDynamics`).
    index: Where each point mass lives (`PointMassIndex`).
  """

  def __init__(self, settings: SceneSettings):
    self.settings = settings
    self.scene = build_scene(settings)
    self.physics = self.scene.compile()
    self.dynamics = SpacecraftDynamics(self.scene, self.physics)
    self.index = self.dynamics.index

  @property
  def target_body_id(self) -> int:
    """Body id of the capture target."""
    return int(self.physics.bind(self.scene.target.body).element_id)

  def masses(self) -> np.ndarray:
    """(P,) kg."""
    return self.index.masses(self.physics.model.body_mass)

  def positions(self) -> np.ndarray:
    """(P, 3) m."""
    return self.index.positions(self.physics.data.qpos)

  def velocities(self) -> np.ndarray:
    """(P, 3) m/s."""
    return self.index.velocities(self.physics.data.qvel)

  def corners(self) -> np.ndarray:
    """The satellites' corner nodes, (4, 3) m."""
    return self.positions()[self.dynamics.corner_rows]

  def net_barycentre(self):
    """Mass-weighted position (3,) m and velocity (3,) m/s of everything but the debris."""
    m = self.masses()[1:, None]
    return ((m * self.positions()[1:]).sum(0) / m.sum(),
            (m * self.velocities()[1:]).sum(0) / m.sum())

  def momentum(self) -> np.ndarray:
    """Total linear momentum, (3,) kg m/s."""
    return (self.masses()[:, None] * self.velocities()).sum(0)

  def step(self, command_n=None) -> None:
    """One physics step under a thrust command (4, 3) N (default: coast)."""
    self.dynamics.step(self.physics, np.zeros((4, 3)) if command_n is None else command_n)
