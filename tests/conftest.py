"""Shared helpers for the tests: small scenes and a stepping loop (`checks.rig.Rig`)."""

import pytest

from debris_suite.checks.rig import Rig
from debris_suite.entities.net import NetSettings


@pytest.fixture
def make_rig():
  return Rig


def small_net(material='edges', nodes=3, **kwargs):
  return NetSettings(rows=nodes, columns=nodes, material=material, **kwargs)
