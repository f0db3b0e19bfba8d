"""debris_suite.portable: each function near the platform's libm, its float and array paths
equal to the bit, and the Jacobi eigensolver against LAPACK's; the episode path calls none of
numpy's CPU-dispatched functions (a static scan; tests/evaluation/test_arithmetic.py runs the
episodes under every kernel)."""

import ast
import math
import pathlib

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from debris_suite import portable

ROOT = pathlib.Path(__file__).parents[1] / 'debris_suite'


def _ulps(values, reference) -> float:
  values, reference = np.asarray(values), np.asarray(reference)
  spacing = np.spacing(np.abs(reference))
  return float(np.max(np.abs(values - reference) / np.where(spacing > 0, spacing, 5e-324)))


def _inputs(seed=0):
  rng = np.random.default_rng(seed)
  near_quadrants = np.arange(1, 3000) * (np.pi / 2) * (1 + rng.uniform(-1e-15, 1e-15, 2999))
  return {
      'sin': (portable.sin, math.sin, np.concatenate([
          rng.uniform(-10, 10, 20000), rng.uniform(-1e5, 1e5, 5000),
          rng.uniform(-1e-6, 1e-6, 1000), near_quadrants, [0.0, 1.0, -1.0, 1e6]]), 1.0),
      'cos': (portable.cos, math.cos, np.concatenate([
          rng.uniform(-10, 10, 20000), rng.uniform(-1e5, 1e5, 5000), near_quadrants]), 1.0),
      'tanh': (portable.tanh, math.tanh, np.concatenate([
          rng.uniform(-30, 30, 20000), rng.uniform(-1e-6, 1e-6, 2000),
          [0.0, -0.0, 1e-300, 22.0, -22.5, np.inf, -np.inf]]), 2.0),
      'expm1': (portable.expm1, math.expm1, np.concatenate([
          rng.uniform(-50, 50, 20000), rng.uniform(-1e-6, 1e-6, 2000),
          rng.uniform(700, 709.7, 200), [0.0, -0.0, -745.0, -np.inf]]), 1.0),
      'log': (portable.log, math.log, np.concatenate([
          rng.uniform(0, 1, 20000), np.exp(rng.uniform(-700, 700, 5000)),
          [1.0, 0.5, 2.0, 5e-324, 1e-310, math.sqrt(0.5)]]), 1.0),
      'arccos': (portable.arccos, math.acos, np.concatenate([
          rng.uniform(-1, 1, 20000), 1 - rng.uniform(0, 1e-8, 1000), [1.0, -1.0, 0.0]]), 2.0),
  }


@pytest.mark.parametrize('name', ['sin', 'cos', 'tanh', 'expm1', 'log', 'arccos'])
def test_each_function_is_within_its_ulps_of_libm_and_its_paths_agree_to_the_bit(name):
  function, reference, values, bound = _inputs()[name]
  expected = np.array([reference(v) for v in values])
  got = function(values)
  assert _ulps(got, expected) <= bound
  assert np.mean(got == expected) > 0.75  # Most are libm's own bits.
  # Few elements take Python floats, many numpy arrays: the same operations, the same bits.
  small = np.concatenate([function(values[i:i + 7]) for i in range(0, 7000, 7)])
  assert np.array_equal(small, got[:7000])


def test_arctan2_matches_libm_on_every_quadrant_and_special_value():
  rng = np.random.default_rng(1)
  y = rng.normal(size=20000) * np.exp(rng.uniform(-30, 30, 20000))
  x = rng.normal(size=20000) * np.exp(rng.uniform(-30, 30, 20000))
  got = portable.arctan2(y, x)
  assert _ulps(got, [math.atan2(a, b) for a, b in zip(y, x)]) <= 1.0
  assert np.array_equal(np.concatenate([portable.arctan2(y[i:i + 5], x[i:i + 5])
                                        for i in range(0, 5000, 5)]), got[:5000])
  special = [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (1.0, 0.0), (-1.0, -0.0),
             (0.0, -1.0), (-0.0, -1.0), (np.inf, np.inf), (np.inf, -np.inf), (-np.inf, 1.0),
             (1.0, np.inf), (1.0, -np.inf), (-1.0, -np.inf)]
  pairs = np.array(special)
  expected = [math.atan2(a, b) for a, b in special]
  for repeat in (1, 10):  # Both paths.
    got = portable.arctan2(np.tile(pairs[:, 0], repeat), np.tile(pairs[:, 1], repeat))
    assert np.array_equal(np.signbit(got[:len(special)]), np.signbit(expected))
    assert np.array_equal(got[:len(special)], expected)


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e5, 1e5, allow_nan=False), st.floats(-40, 40, allow_nan=False))
def test_floats_and_arrays_agree_on_any_value(angle, argument):
  for function, value in ((portable.sin, angle), (portable.cos, angle),
                          (portable.tanh, argument), (portable.expm1, argument),
                          (portable.arccos, math.tanh(argument))):
    one = function(np.array([value]))[0]
    many = function(np.full(portable.SCALAR_BELOW + 1, value))
    assert np.all(many == one) or (math.isnan(one) and np.all(np.isnan(many)))


def test_nan_and_inf_give_nan_and_a_huge_angle_is_refused_naming_the_bound():
  assert np.isnan(portable.sin(np.array([np.inf, np.nan]))).all()
  assert np.isnan(portable.cos(np.full(60, np.nan))).all()
  assert np.isnan(portable.tanh(np.array([np.nan]))).all()
  assert np.array_equal(portable.log(np.array([0.0, -1.0, np.nan, np.inf])),
                        [-np.inf, np.nan, np.nan, np.inf],
                        equal_nan=True)
  with pytest.raises(ValueError, match='portable sin and cos take'):
    portable.sin(np.array([1e7]))


def test_jacobi_matches_lapack_and_a_row_does_not_depend_on_the_batch():
  rng = np.random.default_rng(2)
  matrices = rng.normal(size=(400, 3, 3)) * np.exp(rng.uniform(-20, 20, (400, 1, 1)))
  matrices = matrices + np.swapaxes(matrices, 1, 2)
  matrices[:5] = np.diag([1.0, 2.0, 3.0])
  matrices[5:10] = 0.0
  matrices[10:15] = np.diag([2.0, 2.0, 5.0])  # A repeated eigenvalue.
  matrices[15] = [[1.0, 1e-30, 0.0], [1e-30, 1.0, 0.0], [0.0, 0.0, 1.0]]
  values, vectors = portable.symmetric_eigen_3x3(matrices)
  scale = np.abs(matrices).max(axis=(1, 2))[:, None] + 1e-300
  assert np.max(np.abs(np.sort(values, axis=1) - np.linalg.eigh(matrices)[0]) / scale) < 1e-14
  residual = np.einsum('bij,bjk->bik', matrices, vectors) - vectors * values[:, None, :]
  assert np.max(np.abs(residual) / scale[:, :, None]) < 1e-14
  assert np.max(np.abs(np.einsum('bji,bjk->bik', vectors, vectors) - np.eye(3))) < 1e-14
  # One row alone (floats) and in any batch (arrays) gives the same bits.
  for row in (0, 7, 12, 15, 100, 399):
    alone = portable.symmetric_eigen_3x3(matrices[row:row + 1])
    assert np.array_equal(alone[0][0], values[row]) and np.array_equal(alone[1][0], vectors[row])
  assert np.array_equal(portable.symmetric_eigen_3x3(matrices[::-1])[1][::-1], vectors)
  smallest = portable.smallest_eigenvector(matrices)
  lapack = np.linalg.eigh(matrices)[1][:, :, 0]
  distinct = np.diff(np.linalg.eigh(matrices)[0], axis=1)[:, 0] > 1e-6 * scale[:, 0]
  assert np.min(np.abs(np.sum(smallest * lapack, axis=1))[distinct]) > 1 - 1e-12


def test_matrix_vector_and_dot_are_the_products_in_index_order():
  rng = np.random.default_rng(3)
  m, v = rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3))
  expected = np.array([[(m[b, i, 0] * v[b, 0] + m[b, i, 1] * v[b, 1]) + m[b, i, 2] * v[b, 2]
                        for i in range(3)] for b in range(5)])
  assert np.array_equal(portable.matrix_vector(m, v), expected)
  assert portable.dot(v[0], v[1]) == (v[0, 0] * v[1, 0] + v[0, 1] * v[1, 1]) + v[0, 2] * v[1, 2]


# The episode path: what runs between reset and the last step in every CPU runner.
PATH = ('agents', 'physics', 'suite', 'world', 'entities', 'geometry.py', 'batch_state.py',
        'runners/batch.py', 'runners/rows.py', 'runners/episode.py', 'runners/spec.py')
# numpy calls whose last bit is the CPU's choice (a BLAS kernel, a dispatched loop).
MACHINE_DEPENDENT = {'sin', 'cos', 'tan', 'arcsin', 'arccos', 'arctan', 'arctan2', 'sinh',
                     'cosh', 'tanh', 'exp', 'exp2', 'expm1', 'log', 'log2', 'log10', 'log1p',
                     'power', 'float_power', 'cbrt', 'hypot', 'dot', 'vdot', 'matmul', 'inner',
                     'outer', 'einsum', 'tensordot', 'cross', 'linalg', 'cov', 'polyfit'}


def _path_files():
  for part in PATH:
    path = ROOT / part
    yield from ([path] if path.suffix == '.py' else sorted(path.rglob('*.py')))


def test_the_episode_path_calls_no_machine_dependent_numpy_function():
  found = []
  for path in _path_files():
    for node in ast.walk(ast.parse(path.read_text())):
      if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
        found.append(f'{path.relative_to(ROOT)}:{node.lineno}: @')
      if (isinstance(node, ast.Attribute) and node.attr in MACHINE_DEPENDENT
          and isinstance(node.value, ast.Name) and node.value.id in ('np', 'numpy')):
        found.append(f'{path.relative_to(ROOT)}:{node.lineno}: np.{node.attr}')
      if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
          and node.value.id == 'math' and node.attr in MACHINE_DEPENDENT - {'dot'}):
        found.append(f'{path.relative_to(ROOT)}:{node.lineno}: math.{node.attr} (libm)')
  assert not found, '\n'.join(found)


def test_the_scan_sees_a_call_it_must_refuse():
  tree = ast.parse('import numpy as np\nx = np.linalg.eigh(a) @ b\ny = np.tanh(x)\n')
  attributes = [n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)]
  matmuls = [n for n in ast.walk(tree) if isinstance(n, ast.BinOp)
             and isinstance(n.op, ast.MatMult)]
  assert {'linalg', 'tanh'} <= set(attributes) & MACHINE_DEPENDENT and matmuls
