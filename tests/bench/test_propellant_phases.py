"""`bench/propellant_phases.py` puts each step down to the state machine's phase."""

import pathlib
import sys
import types

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parents[2] / 'bench'))
import propellant_phases  # noqa: E402  (bench script)


def _task(phase, enveloped):
  machine = types.SimpleNamespace(phase=np.array([phase]), enveloped=np.array([enveloped]))
  return types.SimpleNamespace(logic=types.SimpleNamespace(machine=machine))


def test_capturing_splits_into_closing_and_held():
  assert propellant_phases._phase(_task(0, False)) == 'orienting'
  assert propellant_phases._phase(_task(1, False)) == 'approaching'
  assert propellant_phases._phase(_task(2, False)) == 'capturing, closing'
  assert propellant_phases._phase(_task(2, True)) == 'capturing, held'


def test_one_episode_accounts_for_all_its_propellant():
  run = propellant_phases.episode(0, 'edges', 'pid', {'guidance': 'paper', 'time_limit_s': 10.0})
  assert sum(run['steps'].values()) == 500
  assert abs(sum(run['spent'].values()) - run['total']) < 1e-9
  assert run['spent']['approaching'] > 0  # From above the net turns little and approaches.
