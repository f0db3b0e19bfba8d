"""`studies/propellant_phases/propellant_phases.py` puts each step down to the state
machine's phase."""

import importlib.util
import pathlib
import types

import numpy as np

STUDY = pathlib.Path(__file__).resolve().parents[2] / 'studies' / 'propellant_phases'
_SPEC = importlib.util.spec_from_file_location('propellant_phases', STUDY / 'propellant_phases.py')
propellant_phases = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(propellant_phases)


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
