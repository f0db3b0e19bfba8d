"""Small vector geometry shared by the controller and the capture metrics.

Both runners call these on arrays over a batch axis, the composer task with a batch of one,
where numpy's general wrappers (`np.cross`, `np.linalg.norm`, `np.roll`, fancy indexing) cost
more than their arithmetic; `cross` and `norm` here do the same floating-point operations in
the same order (so the same bits) with fewer calls, and `take` copies what an index would.
"""

from __future__ import annotations

import numpy as np

from debris_suite import validation

_CROSS_FIRST = np.array([1, 2, 0])  # a x b = a[1 2 0] * b[2 0 1] - a[2 0 1] * b[1 2 0].
_CROSS_SECOND = np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
  """a x b along the last axis, (..., 3): `np.cross`'s products and differences."""
  return (a.take(_CROSS_FIRST, axis=-1) * b.take(_CROSS_SECOND, axis=-1) -
          a.take(_CROSS_SECOND, axis=-1) * b.take(_CROSS_FIRST, axis=-1))


def norm(vectors: np.ndarray, keepdims: bool = False) -> np.ndarray:
  """Euclidean norm along the last axis: `np.linalg.norm(vectors, axis=-1)`'s arithmetic."""
  return np.sqrt(np.add.reduce(vectors * vectors, axis=-1, keepdims=keepdims))


def unit(vectors: np.ndarray) -> np.ndarray:
  """Vectors scaled to unit length along the last axis (zero vectors stay zero)."""
  length = norm(vectors, keepdims=True)
  return vectors / np.where(length > 0, length, 1.0)


def _following(points_m: np.ndarray) -> np.ndarray:
  """Each of K points in order around a loop replaced by the next one (np.roll(-1) on K)."""
  count = points_m.shape[-2]
  return points_m.take(np.arange(1, count + 1) % count, axis=-2)


def projected_area(corners_m: np.ndarray, direction: np.ndarray) -> np.ndarray:
  """Area of a polygon projected on the plane normal to a unit `direction`.

  Args:
    corners_m: (..., K, 3) m, in order around the polygon.
    direction: (..., 3) unit vectors.

  Returns:
    (...,) m^2 (the vector-area formula, 1/2 |sum p_i x p_i+1 . d|).
  """
  vector_area = np.add.reduce(cross(corners_m, _following(corners_m)), axis=-2)
  return 0.5 * np.abs(np.add.reduce(vector_area * direction, axis=-1))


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
  return norm(outside).min(axis=-1)


def max_pairwise_distance(points_m: np.ndarray) -> np.ndarray:
  """Largest distance between any two of K points, (..., K, 3) -> (...,) m: each pair once
  (|p_i - p_j| and |p_j - p_i| have the same bits; a point's own distance is 0)."""
  count = points_m.shape[-2]
  if count < 2:
    return np.zeros(points_m.shape[:-2])
  first, second = np.triu_indices(count, 1)
  difference = points_m.take(first, axis=-2) - points_m.take(second, axis=-2)
  return norm(difference).max(axis=-1)


def max_side_length(points_m: np.ndarray) -> np.ndarray:
  """Longest side of the closed polygon through K points in order, (..., K, 3) -> (...,) m."""
  return norm(points_m - _following(points_m)).max(axis=-1)


SPREAD_MEASURES = ('pairwise', 'adjacent')


def spread(points_m: np.ndarray, measure: str = 'pairwise') -> np.ndarray:
  """How far apart K points in order around a loop lie, (..., K, 3) -> (...,) m.

  Args:
    points_m: (..., K, 3) m, in order around the loop (a net's corners).
    measure: 'pairwise': the largest distance between any two (the diagonals included);
      'adjacent': the longest side, between neighbours along the loop.
  """
  validation.require_choice('measure', measure, SPREAD_MEASURES)
  return max_side_length(points_m) if measure == 'adjacent' else max_pairwise_distance(points_m)


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
  """The Hamilton products a b of quaternions (w, x, y, z), (..., 4) each."""
  aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
  bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
  return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                   aw * bx + ax * bw + ay * bz - az * by,
                   aw * by - ax * bz + ay * bw + az * bx,
                   aw * bz + ax * by - ay * bx + az * bw], -1)


def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
  """(w, -x, -y, -z): the inverse of a unit quaternion."""
  q = np.asarray(q, dtype=float)
  return np.concatenate([q[..., :1], -q[..., 1:]], -1)


def small_rotation(vectors: np.ndarray) -> np.ndarray:
  """The unit quaternions (1, v / 2) / |(1, v / 2)| of rotation vectors v, (..., 3) rad: the
  rotation by about |v| about v, exact to second order, in exactly rounded operations."""
  half = 0.5 * np.asarray(vectors, dtype=float)
  quaternion = np.concatenate([np.ones(half.shape[:-1] + (1,)), half], -1)
  return quaternion / norm(quaternion, keepdims=True)


def rotation_vector_of(q: np.ndarray) -> np.ndarray:
  """2 (x, y, z) of the quaternion w >= 0 of a small rotation (the inverse of
  `small_rotation` to first order), (..., 4) -> (..., 3) rad."""
  q = np.asarray(q, dtype=float)
  sign = np.where(q[..., :1] < 0.0, -1.0, 1.0)
  return 2.0 * sign * q[..., 1:]
