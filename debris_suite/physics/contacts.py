"""Queries on MuJoCo's contact list."""

from __future__ import annotations

import mujoco
import numpy as np


def _flex_body_mask(model, data, flex_id, body_id) -> np.ndarray:
  """Which of the first `ncon` contacts join the flex and one body's geoms, (ncon,) bool."""
  ncon = int(data.ncon)
  contact = data.contact
  geom = contact.geom[:ncon]
  flex = contact.flex[:ncon]
  geom_body = np.where(geom >= 0, model.geom_bodyid[np.maximum(geom, 0)], -1)
  return ((flex[:, 0] == flex_id) & (geom_body[:, 1] == body_id)) | \
      ((flex[:, 1] == flex_id) & (geom_body[:, 0] == body_id))


def flex_body_contacts(model: mujoco.MjModel, data: mujoco.MjData, flex_id: int,
                       body_id: int) -> int:
  """Number of active contacts between a flex and the geoms of one body."""
  if int(data.ncon) == 0:
    return 0
  return int(np.count_nonzero(_flex_body_mask(model, data, flex_id, body_id)))


def flex_body_penetration_m(model: mujoco.MjModel, data: mujoco.MjData, flex_id: int,
                            body_id: int) -> float:
  """Deepest penetration among the contacts of a flex with one body's geoms, m (0: none)."""
  if int(data.ncon) == 0:
    return 0.0
  touching = _flex_body_mask(model, data, flex_id, body_id)
  if not touching.any():
    return 0.0
  return max(0.0, -float(data.contact.dist[:int(data.ncon)][touching].min()))
