"""Where `studies/failure_anatomy/trace_failures.py` places the net's centre on Envisat's bus."""

import importlib.util
import pathlib

import numpy as np
import pytest

STUDY = pathlib.Path(__file__).resolve().parents[2] / 'studies' / 'failure_anatomy'
_SPEC = importlib.util.spec_from_file_location('trace_failures', STUDY / 'trace_failures.py')
trace_failures = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(trace_failures)


def _observation(centre, quaternion):
  nodes = np.asarray(centre, dtype=float) + np.array([[1.0, 0, 0], [-1.0, 0, 0]])
  return {'node_positions': nodes + [10.0, 20.0, 30.0],
          'target_position': np.array([10.0, 20.0, 30.0]),
          'target_orientation': np.asarray(quaternion, dtype=float)}


def test_net_centre_in_the_body_frame():
  identity = [1.0, 0.0, 0.0, 0.0]
  assert trace_failures._net_centre_on_bus(_observation([2.0, 0.0, 3.0], identity)) == \
      pytest.approx((2.0, 'broadside'))
  assert trace_failures._net_centre_on_bus(_observation([6.0, 0.0, 1.0], identity))[1] == 'end'
  # Envisat turned 90 deg about z: world +y is body +x, so a net at world y = 4 sits at x = 4.
  turned = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
  along, over = trace_failures._net_centre_on_bus(_observation([0.0, 4.0, 3.0], turned))
  assert along == pytest.approx(4.0) and over == 'broadside'


def test_labels_order_and_filters_for_either_task():
  static = {'start': 12, 'net': 'shell'}
  tumbling = {'spin_deg_s': 1.5, 'alpha_deg': 0.0, 'beta_deg': 45.0, 'net': 'shell'}
  assert trace_failures.label(static) == '12'
  assert trace_failures.label(tumbling) == '1.5/0/45'
  assert trace_failures.order({'params': tumbling}) == (0, 1.5, 0.0, 45.0)
  assert trace_failures.matches(tumbling, {'alpha_deg': '0', 'net': 'shell'})
  assert not trace_failures.matches(tumbling, {'alpha_deg': '15'})
  assert not trace_failures.matches(static, {'alpha_deg': '0'})
