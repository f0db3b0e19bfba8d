"""Small vector geometry shared by the controller and the capture metrics."""

from __future__ import annotations

import numpy as np


def unit(vectors: np.ndarray) -> np.ndarray:
  """Vectors scaled to unit length along the last axis (zero vectors stay zero)."""
  norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
  return vectors / np.where(norm > 0, norm, 1.0)


def projected_area(corners_m: np.ndarray, direction: np.ndarray) -> np.ndarray:
  """Area of a polygon projected on the plane normal to a unit `direction`.

  Args:
    corners_m: (..., K, 3) m, in order around the polygon.
    direction: (..., 3) unit vectors.

  Returns:
    (...,) m^2 (the vector-area formula, 1/2 |sum p_i x p_i+1 . d|).
  """
  cross = np.cross(corners_m, np.roll(corners_m, -1, axis=-2)).sum(axis=-2)
  return 0.5 * np.abs(np.sum(cross * direction, axis=-1))


def quaternion_to_matrix(quaternion: np.ndarray) -> np.ndarray:
  """Rotation matrices of unit quaternions (w, x, y, z), (..., 4) -> (..., 3, 3)."""
  w, x, y, z = np.moveaxis(np.asarray(quaternion, dtype=float), -1, 0)
  return np.stack([
      np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
      np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
      np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
  ], -2)


def distance_to_boxes(points_m: np.ndarray, centres_m: np.ndarray, half_sizes_m: np.ndarray,
                      rotations: np.ndarray) -> np.ndarray:
  """Distance from each point to the nearest of a set of oriented boxes (0 inside one).

  Args:
    points_m: (..., P, 3) m, in the boxes' frame.
    centres_m: (G, 3) box centres, m.
    half_sizes_m: (G, 3) half extents along the boxes' own axes, m.
    rotations: (G, 3, 3) box axes (columns) in that frame.

  Returns:
    (..., P) m.
  """
  relative = points_m[..., None, :] - centres_m  # (..., P, G, 3)
  local = (relative[..., :, None] * rotations).sum(axis=-2)  # R^T (p - c).
  outside = np.maximum(np.abs(local) - half_sizes_m, 0.0)
  return np.linalg.norm(outside, axis=-1).min(axis=-1)


def max_pairwise_distance(points_m: np.ndarray) -> np.ndarray:
  """Largest distance between any two of K points, (..., K, 3) -> (...,) m."""
  difference = points_m[..., :, None, :] - points_m[..., None, :, :]
  return np.linalg.norm(difference, axis=-1).max(axis=(-1, -2))
