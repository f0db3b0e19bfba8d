"""The paper's capture criteria and episode metrics, vectorised over a leading batch axis.

Capture (paper, "Experimental protocol"): contact between the net and the debris, the four
satellites within 8 m of each other, and the net's barycentre velocity within 0.1 m/s of the
debris's, all held for 200 consecutive physics steps (`CaptureCriteria.hold_s`: 4 s at the paper's
20 ms step).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from debris_suite import geometry, validation


BARYCENTRES = ('system', 'net')
# What the net's barycentre velocity is compared with (`CaptureCriteria.reference`).
REFERENCES = ('centre_of_mass', 'material_point')


@dataclasses.dataclass(frozen=True)
class CaptureCriteria:
  """Thresholds of the capture test.

  Attributes:
    max_satellite_spread_m: Largest allowed spread of the satellites, m, measured by `spread`.
    max_relative_speed_m_s: Largest allowed |v_net - v_debris|, m/s.
    hold_s: How long the conditions must hold, s, counted in whole consecutive physics
      steps (round(hold_s / physics step), `limits.whole_steps`: 200 at the paper's 20 ms
      step, 800 at 5 ms).
    barycentre: Whose barycentre velocity is compared with the debris's: 'system' (the net's
      nodes with the satellites they carry, mass-weighted: 1400 of its 1410 kg are the
      satellites) or 'net' (the net's nodes alone, each of equal mass). The paper says "the
      barycenter velocities of the net and Envisat".
    spread: How the paper's "the four satellites within 8 m of each other" is measured:
      'pairwise' (every pair, the diagonals included) or 'adjacent' (each satellite and its
      neighbours along the net's edge, the sides of the corner quadrilateral). The state
      machine's envelop rule (`fsm.envelop_spread_m`) measures the spread the same way.
    contact_distance_m: None: contact is MuJoCo's (a node's sphere touching the target).
      A distance (m): the net also counts as in contact while a node's centre lies within it
      of the target's surface. A net resting on the target, pressed by no thrust, touches it
      only intermittently in MuJoCo (its nodes bounce by millimetres from one 20 ms step to
      the next), so the 200 consecutive steps of contact are never met although the net
      envelops the target.
    reference: The target velocity the net's barycentre velocity is compared with: the
      target's centre of mass ('centre_of_mass', the default; the paper: "the barycenter
      velocities of the net and Envisat") or the target's material point at the net's
      barycentre ('material_point': v_com + omega x (x_net - x_com)), which a net held on a
      spinning target moves with (`studies/tumbling/READINGS.md`, R7). Alike for a target
      at rest.
  """

  max_satellite_spread_m: float = 8.0
  max_relative_speed_m_s: float = 0.1
  hold_s: float = 4.0
  barycentre: str = 'system'
  spread: str = 'pairwise'
  contact_distance_m: float | None = None
  reference: str = 'centre_of_mass'

  def __post_init__(self):
    validation.require_positive('capture.max_satellite_spread_m', self.max_satellite_spread_m)
    validation.require_positive('capture.max_relative_speed_m_s', self.max_relative_speed_m_s)
    validation.require_positive('capture.hold_s', self.hold_s)
    validation.require_choice('capture.barycentre', self.barycentre, BARYCENTRES)
    validation.require_choice('capture.spread', self.spread, geometry.SPREAD_MEASURES)
    validation.require_positive_or_none('capture.contact_distance_m', self.contact_distance_m)
    validation.require_choice('capture.reference', self.reference, REFERENCES)


def barycentre_velocity(barycentre: str, velocities_m_s: np.ndarray,
                        masses_kg: np.ndarray) -> np.ndarray:
  """The net's barycentre velocity, (B, 3) m/s, as `CaptureCriteria.barycentre` reads it.

  Args:
    barycentre: 'system' (the nodes with their satellites, mass-weighted) or 'net' (the
      nodes alone, each of equal mass).
    velocities_m_s: (B, 1 + P, 3) m/s, row 0 the target, then the net's P nodes.
    masses_kg: (B, 1 + P) kg, in the same order.
  """
  return barycentre_of(barycentre, velocities_m_s, masses_kg)


def barycentre_of(barycentre: str, values: np.ndarray, masses_kg: np.ndarray) -> np.ndarray:
  """The net's barycentre of per-point `values` (positions or velocities), (B, 3).

  Args:
    barycentre: As `barycentre_velocity`.
    values: (B, 1 + P, 3), row 0 the target, then the net's P nodes.
    masses_kg: (B, 1 + P) kg, in the same order.
  """
  if barycentre == 'system':
    return (masses_kg[:, 1:, None] * values[:, 1:]).sum(axis=1) / \
        masses_kg[:, 1:].sum(axis=1, keepdims=True)
  return values[:, 1:].mean(axis=1)


def material_point_velocity(centre_velocity_m_s: np.ndarray, angular_velocity_rad_s: np.ndarray,
                            centre_m: np.ndarray, point_m: np.ndarray) -> np.ndarray:
  """The velocity of a rigid body's material point at `point_m`, (B, 3) m/s:
  v_com + omega x (point - com), every vector in the world frame."""
  return centre_velocity_m_s + geometry.cross(angular_velocity_rad_s, point_m - centre_m)


class Conditions(NamedTuple):
  """The capture test's three conditions in one step, each with what it measures, (B,).

  Attributes:
    touching: The net touches the target (contact, or within `contact_distance_m`).
    spread_m: The satellites' spread, m, as `CaptureCriteria.spread` measures it.
    relative_speed_m_s: |v_net - v_debris|, m/s (the barycentre `CaptureCriteria` names).
    close: spread_m <= max_satellite_spread_m.
    slow: relative_speed_m_s <= max_relative_speed_m_s.
  """

  touching: np.ndarray
  spread_m: np.ndarray
  relative_speed_m_s: np.ndarray
  close: np.ndarray
  slow: np.ndarray

  @property
  def met(self) -> np.ndarray:
    """All three hold, (B,) bool."""
    return self.touching & self.close & self.slow


def conditions(criteria: CaptureCriteria, touching: np.ndarray, corners_m: np.ndarray,
               net_velocity_m_s: np.ndarray, debris_velocity_m_s: np.ndarray) -> Conditions:
  """The three capture conditions this step, each with its measure.

  Args:
    criteria: The thresholds.
    touching: The net touches the target, (B,) bool.
    corners_m: (B, 4, 3) m, in order around the net.
    net_velocity_m_s: The net's barycentre velocity (`barycentre_velocity`), (B, 3) m/s.
    debris_velocity_m_s: (B, 3) m/s.
  """
  spread_m = geometry.spread(corners_m, criteria.spread)
  speed = geometry.norm(net_velocity_m_s - debris_velocity_m_s)
  return Conditions(np.asarray(touching, dtype=bool), spread_m, speed,
                    spread_m <= criteria.max_satellite_spread_m,
                    speed <= criteria.max_relative_speed_m_s)


def update_hold(hold_steps: np.ndarray, met: np.ndarray) -> np.ndarray:
  """The consecutive-steps counter: +1 while the conditions hold, back to 0 otherwise."""
  return np.where(met, hold_steps + 1, 0)


def effective_area(corners_m: np.ndarray, net_centre_m: np.ndarray,
                   target_m: np.ndarray) -> np.ndarray:
  """Area of the corners projected on the plane normal to the net centre -> target vector.

  Args:
    corners_m: (..., 4, 3) m, in order around the net.
    net_centre_m: (..., 3) m.
    target_m: (..., 3) m.

  Returns:
    (...,) m^2.
  """
  return geometry.projected_area(corners_m, geometry.unit(target_m - net_centre_m))
