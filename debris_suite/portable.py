"""Elementwise functions with the same bits on every CPU: the episode path's transcendentals
and its one eigensolver, written in IEEE 754's exactly rounded operations.

numpy's `sin`, `cos`, `tanh`, `arctan2`, `arccos` and the like run loops picked by the CPU
(X86_V3 `tanh` differs from the baseline's in the last bit; on AVX-512 machines SVML's
`sin`, `arctan2`, `power` and others do too), and `np.linalg.eigh` calls LAPACK, whose
kernel OpenBLAS picks by CPU. A last bit grows into another episode, so the per-step path
calls these instead: each is a fixed sequence of add, subtract, multiply, divide, sqrt,
comparisons, `rint` and `ldexp`, which IEEE 754 rounds exactly (and numpy's SIMD loops for
them are exact too), so every machine gets the same bits.

Each function is written once over a small set of operations (`_Vector` on numpy arrays,
`_Scalar` on Python floats, which are IEEE doubles too): a batch of one, the composer task's,
runs on floats at a fraction of the cost of numpy's per-call overhead, with the same bits
(`tests/test_portable.py` holds the two to each other).

The polynomials are fdlibm's (Sun Microsystems, 1993; the same as FreeBSD's and musl's
libm): within about 1 ulp of the true value on their domains (`tests/test_portable.py`
holds each to the platform's libm). The Warp kernels (`runners/warp_kernels.py`) use the
same eigensolver, sweep for sweep.
"""

from __future__ import annotations

import math

import numpy as np

# The episode path's arithmetic, recorded in every record (`evaluation.provenance`): the
# name changes whenever a change here (or a new call on the path) changes any bit.
ARITHMETIC = 'portable-1'
# Up to this many elements run on Python floats (`_Scalar`), more on numpy arrays.
SCALAR_BELOW = 48


class _Vector:
  """The operations on numpy float64 arrays (every branch computed, then selected)."""

  where = staticmethod(np.where)
  rint = staticmethod(np.rint)
  floor = staticmethod(np.floor)
  sqrt = staticmethod(np.sqrt)
  abs = staticmethod(np.abs)
  signbit = staticmethod(np.signbit)
  isfinite = staticmethod(np.isfinite)
  isinf = staticmethod(np.isinf)

  @staticmethod
  def div(a, b):
    return a / b

  @staticmethod
  def clip(x, low, high):
    return np.minimum(np.maximum(x, low), high)

  @staticmethod
  def exponent(x):
    return np.frexp(x)[1]

  @staticmethod
  def ldexp(x, k):
    return np.ldexp(x, k.astype(np.int64))

  @staticmethod
  def count(conditions):
    return sum(c.astype(np.intp) for c in conditions)

  @staticmethod
  def take(table, index):
    return np.asarray(table)[index]

  @staticmethod
  def any(mask):
    return bool(np.any(mask))


class _Scalar:
  """The same operations on Python floats, with IEEE 754's results where Python would raise
  (x / 0, sqrt of a negative, ldexp past the largest double)."""

  @staticmethod
  def where(condition, a, b):
    return a if condition else b

  @staticmethod
  def rint(x):
    return float(round(x)) if math.isfinite(x) else x

  @staticmethod
  def floor(x):
    return float(math.floor(x)) if math.isfinite(x) else x

  @staticmethod
  def sqrt(x):
    return math.sqrt(x) if not x < 0.0 else math.nan

  abs = staticmethod(abs)
  isfinite = staticmethod(math.isfinite)
  isinf = staticmethod(math.isinf)

  @staticmethod
  def signbit(x):
    return math.copysign(1.0, x) < 0.0

  @staticmethod
  def div(a, b):
    try:
      return a / b
    except ZeroDivisionError:
      if a == 0.0 or a != a:
        return math.nan
      return math.copysign(math.inf, a) * math.copysign(1.0, b)

  @staticmethod
  def clip(x, low, high):
    return high if x > high else (low if x < low else x)

  @staticmethod
  def exponent(x):
    return math.frexp(x)[1]

  @staticmethod
  def ldexp(x, k):
    if not math.isfinite(k):
      return math.nan
    try:
      return math.ldexp(x, int(k))
    except OverflowError:
      return math.copysign(math.inf, x)

  @staticmethod
  def count(conditions):
    return sum(bool(c) for c in conditions)

  @staticmethod
  def take(table, index):
    return float(table[int(index)])

  @staticmethod
  def any(mask):
    return bool(mask)


def _elementwise(function, *arguments):
  """`function(ops, *elements)` over broadcast float64 arrays, on floats when they are few."""
  arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in arguments))
  shape = arrays[0].shape
  if 0 < arrays[0].size < SCALAR_BELOW:
    columns = [a.ravel().tolist() for a in arrays]
    values = [function(_Scalar, *elements) for elements in zip(*columns)]
    if isinstance(values[0] if values else None, tuple):
      return tuple(np.array(v, dtype=np.float64).reshape(shape) for v in zip(*values))
    return np.array(values, dtype=np.float64).reshape(shape)
  with np.errstate(all='ignore'):
    return function(_Vector, *arrays)


# --- sin and cos: fdlibm's medium reduction by pi/2 (up to three 33-bit parts of pi/2,
# as the cancellation needs) into r + y, and its kernels with the tail y.
_PIO2_1 = 1.57079632673412561417e+00  # The first 33 bits of pi/2,
_PIO2_1T = 6.07710050650619224932e-11  # pi/2 - _PIO2_1,
_PIO2_2 = 6.07710050630396597660e-11  # the next 33 bits,
_PIO2_2T = 2.02226624879595063154e-21  # pi/2 - (_PIO2_1 + _PIO2_2),
_PIO2_3 = 2.02226624871116645580e-21  # the next 33 bits,
_PIO2_3T = 8.47842766036889956997e-32  # and what is left.
_TWO_OVER_PI = 6.36619772367581382433e-01
# k * _PIO2_1 is exact while |k| < 2^20: the reduction holds below this |x|.
MAX_TRIG_ARGUMENT = 2.0**19 * math.pi
_SIN = (-1.66666666666666324348e-01, 8.33333333332248946124e-03,
        -1.98412698298579493134e-04, 2.75573137070700676789e-06,
        -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_COS = (4.16666666666666019037e-02, -1.38888888888741095749e-03,
        2.48015872894767294178e-05, -2.75573143513906633035e-07,
        2.08757232129817482790e-09, -1.13596475577881948265e-11)


def _horner(z, coefficients):
  """c0 + z (c1 + z (c2 + ...)), one multiply and one add at a time."""
  result = coefficients[-1]
  for c in coefficients[-2::-1]:
    result = c + z * result
  return result


def _sin_cos(ops, x):
  # x = r + y + k pi/2, |r + y| <= about pi/4, y the tail of r.
  k = ops.rint(x * _TWO_OVER_PI)
  exponent = ops.exponent(x)
  r = x - k * _PIO2_1
  w = k * _PIO2_1T
  y = r - w
  for part, tail, bits in ((_PIO2_2, _PIO2_2T, 16), (_PIO2_3, _PIO2_3T, 49)):
    # More of pi/2 where the last step cancelled more than `bits` bits of x.
    again = exponent - ops.exponent(y) > bits
    w_next = k * part
    r_next = r - w_next
    w_next = k * tail - ((r - r_next) - w_next)
    r, w = ops.where(again, r_next, r), ops.where(again, w_next, w)
    y = ops.where(again, r_next - w_next, y)
  tail = (r - y) - w
  quadrant = k - 4.0 * ops.floor(k * 0.25)
  z = y * y
  v = z * y
  s = y - ((z * (0.5 * tail - v * _horner(z, _SIN[1:])) - tail) - v * _SIN[0])
  hz = 0.5 * z
  w = 1.0 - hz
  c = w + (((1.0 - w) - hz) + (z * (z * _horner(z, _COS)) - y * tail))
  odd = (quadrant == 1.0) | (quadrant == 3.0)
  sine, cosine = ops.where(odd, c, s), ops.where(odd, s, c)
  sine = ops.where(quadrant >= 2.0, -sine, sine)
  cosine = ops.where((quadrant == 1.0) | (quadrant == 2.0), -cosine, cosine)
  return sine, cosine


def sin_cos(x) -> tuple:
  """(sin x, cos x) elementwise, |x| <= `MAX_TRIG_ARGUMENT` rad (NaN for inf and NaN).

  Raises:
    ValueError: a finite |x| past `MAX_TRIG_ARGUMENT`.
  """
  x = np.asarray(x, dtype=np.float64)
  large = np.isfinite(x) & (np.abs(x) > MAX_TRIG_ARGUMENT)
  if np.any(large):
    raise ValueError(f'portable sin and cos take |x| <= {MAX_TRIG_ARGUMENT:.6g} rad, got '
                     f'{float(np.max(np.abs(x[large]))):.6g}')
  return _elementwise(_sin_cos, x)


def sin(x):
  """sin x elementwise (`sin_cos`)."""
  return sin_cos(x)[0]


def cos(x):
  """cos x elementwise (`sin_cos`)."""
  return sin_cos(x)[1]


# --- arctan: fdlibm's reduction to |t| < 7/16 by five intervals and an 11-term polynomial.
_ATAN_HI = (0.0, 4.63647609000806093515e-01, 7.85398163397448278999e-01,
            9.82793723247329054082e-01, 1.57079632679489655800e+00)
_ATAN_LO = (0.0, 2.26987774529616870924e-17, 3.06161699786838301793e-17,
            1.39033110312309984516e-17, 6.12323399573676603587e-17)
_ATAN_EVEN = (3.33333333333329318027e-01, 1.42857142725034663711e-01,
              9.09088713343650656196e-02, 6.66107313738753120669e-02,
              4.97687799461593236017e-02, 1.62858201153657823623e-02)
_ATAN_ODD = (-1.99999999998764832476e-01, -1.11111104054623557880e-01,
             -7.69187620504482999495e-02, -5.83357013379057348645e-02,
             -3.65315727442169155270e-02)
_PI = 3.1415926535897931160e+00
_PI_LO = 1.2246467991473531772e-16


def _arctan2(ops, y, x):
  ay, ax = ops.abs(y), ops.abs(x)
  a = ops.where((ay == 0.0) & (ax == 0.0), 0.0,
                ops.where(ops.isinf(ay) & ops.isinf(ax), 1.0, ops.div(ay, ax)))
  interval = ops.count((a >= 7.0 / 16.0, a >= 11.0 / 16.0, a >= 19.0 / 16.0, a >= 39.0 / 16.0))
  t = ops.where(interval == 0, a, ops.where(
      interval == 1, ops.div(2.0 * a - 1.0, 2.0 + a), ops.where(
          interval == 2, ops.div(a - 1.0, a + 1.0), ops.where(
              interval == 3, ops.div(a - 1.5, 1.0 + 1.5 * a), ops.div(-1.0, a)))))
  z = t * t
  w = z * z
  series = z * _horner(w, _ATAN_EVEN) + w * _horner(w, _ATAN_ODD)
  angle = ops.take(_ATAN_HI, interval) - ((t * series - ops.take(_ATAN_LO, interval)) - t)
  # Reflected for x < 0 (and x = -0), but not on the y axis, where it is +-pi/2 either way.
  reflect = ops.signbit(x) & ~((ax == 0.0) & (ay != 0.0))
  angle = ops.where(reflect, _PI - (angle - _PI_LO), angle)
  return ops.where(ops.signbit(y), -angle, angle)


def arctan2(y, x):
  """The angle of (x, y), rad in [-pi, pi], elementwise (fdlibm's `atan2`)."""
  return _elementwise(_arctan2, y, x)


def _arccos(ops, x):
  return _arctan2(ops, ops.sqrt((1.0 - x) * (1.0 + x)), x)


def arccos(x):
  """arccos x for x in [-1, 1] (NaN outside), rad: the angle of (x, sqrt((1 - x)(1 + x)))."""
  return _elementwise(_arccos, x)


# --- expm1 and tanh: fdlibm's reduction by ln 2 and its rational kernel.
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00
_HALF_LN2 = 3.46573590279972643113e-01
_EXPM1_Q = (1.0, -3.33333333333331316428e-02, 1.58730158725481460165e-03,
            -7.93650757867487942473e-05, 4.00821782732936239552e-06,
            -2.01099218183624371326e-07)
_EXPM1_OVERFLOW = 7.09782712893383973096e+02
_EXPM1_MINUS_ONE = -56.0 * 6.93147180559945286227e-01  # Below it e^x - 1 rounds to -1.


def _expm1(ops, x):
  k = ops.where(ops.abs(x) > _HALF_LN2, ops.rint(ops.clip(x, -60.0, 1030.0) * _INV_LN2), 0.0)
  hi = x - k * _LN2_HI
  lo = k * _LN2_LO
  r = hi - lo
  c = (hi - r) - lo
  hfx = 0.5 * r
  hxs = r * hfx
  r1 = _horner(hxs, _EXPM1_Q)
  t = 3.0 - r1 * hfx
  e = hxs * ops.div(r1 - t, 6.0 - r * t)
  small = r - (r * e - hxs)  # k == 0
  e = (r * (e - c) - c) - hxs
  minus_one = 0.5 * (r - e) - 0.5  # k == -1
  one = ops.where(r < -0.25, -2.0 * (e - (r + 0.5)), 1.0 + 2.0 * (r - e))  # k == 1
  wide = ops.ldexp(1.0 - (e - r), k) - 1.0  # k <= -2 or k > 56
  middle = ops.ldexp((1.0 - ops.ldexp(1.0, -k)) - (e - r), k)  # 2 <= k < 20
  large = ops.ldexp((r - (e + ops.ldexp(1.0, -k))) + 1.0, k)  # 20 <= k <= 56
  result = ops.where(k == 0.0, small, ops.where(k == -1.0, minus_one, ops.where(
      k == 1.0, one, ops.where((k <= -2.0) | (k > 56.0), wide, ops.where(
          k < 20.0, middle, large)))))
  result = ops.where(x > _EXPM1_OVERFLOW, math.inf, result)
  return ops.where(x < _EXPM1_MINUS_ONE, -1.0, result)


def expm1(x):
  """e^x - 1 elementwise, accurate for small x (inf past 709.78, -1 below -38.8)."""
  return _elementwise(_expm1, x)


# --- log: fdlibm's (e_log.c): x = 2^k (1 + f) with sqrt(2)/2 <= 1 + f < sqrt(2), then
# log(1 + f) = f - s (f - R), s = f / (2 + f), R a polynomial in s^2.
_LOG = (6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01,
        2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01,
        1.479819860511658591e-01)
_SQRT_HALF = 7.07106781186547524401e-01


def _log(ops, x):
  finite = ops.isfinite(x) & (x > 0.0)
  safe = ops.where(finite, x, 1.0)
  k = ops.exponent(safe) * 1.0  # safe = m 2^k, 0.5 <= m < 1.
  m = ops.ldexp(safe, -k)
  low = m < _SQRT_HALF
  m = ops.where(low, m + m, m)
  k = ops.where(low, k - 1.0, k)
  f = m - 1.0  # Exact (Sterbenz).
  s = ops.div(f, 2.0 + f)
  z = s * s
  w = z * z
  t1 = w * (_LOG[1] + w * (_LOG[3] + w * _LOG[5]))
  t2 = z * (_LOG[0] + w * (_LOG[2] + w * (_LOG[4] + w * _LOG[6])))
  r = t2 + t1
  hfsq = 0.5 * f * f
  result = k * _LN2_HI - ((hfsq - (s * (hfsq + r) + k * _LN2_LO)) - f)
  result = ops.where(x == 0.0, -math.inf, result)
  result = ops.where(x == math.inf, math.inf, result)
  return ops.where((x < 0.0) | (x != x), math.nan, result)


def log(x):
  """The natural logarithm elementwise (fdlibm's; -inf at 0, nan below 0)."""
  return _elementwise(_log, x)


def _tanh(ops, x):
  a = ops.abs(x)
  below_one = a < 1.0
  e = _expm1(ops, ops.where(below_one, -2.0 * a, 2.0 * a))
  t = ops.where(below_one, ops.div(-e, e + 2.0), 1.0 - ops.div(2.0, e + 2.0))
  t = ops.where(a >= 22.0, 1.0, t)
  return ops.where(ops.signbit(x), -t, t)


def tanh(x):
  """tanh x elementwise (fdlibm's: through `expm1`, 1 past |x| = 22)."""
  return _elementwise(_tanh, x)


# --- The symmetric 3 x 3 eigenproblem: cyclic Jacobi in exactly rounded operations.
JACOBI_MAX_SWEEPS = 12
# A rotation whose off-diagonal element is below this share of its two diagonal elements is
# below their last bit: skipped.
JACOBI_NEGLIGIBLE = 2.0**-60
_PAIRS = ((0, 1), (0, 2), (1, 2))


def _rotate(ops, a, v, p, q) -> bool:
  """One Jacobi rotation zeroing a[p][q] (Numerical Recipes' form), in place on the lists
  `a` (symmetric, 3 x 3) and `v` (eigenvector columns); whether it turned anything."""
  r = 3 - p - q
  apq = a[p][q]
  # A rotation below the last bit of the diagonal changes nothing: it is skipped (t = 0
  # makes every update below an exact no-op), so a converged row stops changing.
  active = ops.abs(apq) > JACOBI_NEGLIGIBLE * (ops.abs(a[p][p]) + ops.abs(a[q][q]))
  theta = ops.div(a[q][q] - a[p][p], 2.0 * apq)
  t = ops.div(ops.where(theta >= 0.0, 1.0, -1.0),
              ops.abs(theta) + ops.sqrt(theta * theta + 1.0))
  t = ops.where(active & ops.isfinite(t), t, 0.0)
  c = ops.div(1.0, ops.sqrt(t * t + 1.0))
  s = t * c
  arp, arq = a[r][p], a[r][q]
  a[p][p], a[q][q] = a[p][p] - t * apq, a[q][q] + t * apq
  a[p][q] = a[q][p] = ops.where(active, 0.0, apq)
  a[r][p] = a[p][r] = c * arp - s * arq
  a[r][q] = a[q][r] = s * arp + c * arq
  for row in range(3):
    vp, vq = v[row][p], v[row][q]
    v[row][p], v[row][q] = c * vp - s * vq, s * vp + c * vq
  return ops.any(active)


def _jacobi(ops, a, one, zero) -> tuple:
  """Eigenvalues (3 items) and eigenvector rows (3 x 3 items) of `a` (3 x 3 items)."""
  v = [[one if i == j else zero for j in range(3)] for i in range(3)]
  for _ in range(JACOBI_MAX_SWEEPS):
    if not [_rotate(ops, a, v, p, q) for p, q in _PAIRS].count(True):
      break
  return [a[0][0], a[1][1], a[2][2]], v


def symmetric_eigen_3x3(matrices: np.ndarray) -> tuple:
  """Eigenvalues and eigenvectors of symmetric 3 x 3 matrices, (B, 3, 3).

  Cyclic Jacobi, at most `JACOBI_MAX_SWEEPS` sweeps; a row's result does not depend on the
  other rows (a converged row's rotations are exact no-ops). Unlike `np.linalg.eigh` the
  eigenvalues come unsorted, in the order the rotations leave them.

  Returns:
    values (B, 3) and vectors (B, 3, 3), the eigenvector of values[:, i] in vectors[:, :, i].
  """
  matrices = np.asarray(matrices, dtype=np.float64)
  count = matrices.shape[0]
  if count < 8:
    rows = [_jacobi(_Scalar, [list(map(float, row)) for row in matrix.tolist()], 1.0, 0.0)
            for matrix in matrices]
    return (np.array([values for values, _ in rows], dtype=np.float64).reshape(count, 3),
            np.array([v for _, v in rows], dtype=np.float64).reshape(count, 3, 3))
  a = [[matrices[:, i, j].copy() for j in range(3)] for i in range(3)]
  with np.errstate(all='ignore'):
    values, v = _jacobi(_Vector, a, np.ones(count), np.zeros(count))
  return np.stack(values, axis=-1), np.stack([np.stack(row, axis=-1) for row in v], axis=-2)


def smallest_eigenvector(matrices: np.ndarray) -> np.ndarray:
  """The eigenvector of the smallest eigenvalue of symmetric 3 x 3 matrices, (B, 3, 3) ->
  (B, 3) (the first of equal ones; its sign as the rotations leave it)."""
  values, vectors = symmetric_eigen_3x3(matrices)
  smallest = np.argmin(values, axis=-1)
  return np.take_along_axis(vectors, smallest[:, None, None], axis=-1)[..., 0]


def matrix_vector(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
  """m v over the last two axes of m (..., 3, 3) and the last of v (..., 3): products summed
  in index order, not in a BLAS kernel's CPU-dependent order."""
  m, v = np.asarray(matrices, dtype=np.float64), np.asarray(vectors, dtype=np.float64)
  return m[..., 0] * v[..., None, 0] + m[..., 1] * v[..., None, 1] + m[..., 2] * v[..., None, 2]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
  """a . b along the last axis, summed in index order."""
  products = np.asarray(a, dtype=np.float64) * np.asarray(b, dtype=np.float64)
  total = products[..., 0]
  for i in range(1, products.shape[-1]):
    total = total + products[..., i]
  return total
