"""The learning README's configuration figures are the configuration the committed run used
(`config.py`, `train_ppo.py`, `results/evaluation.json`, the protocol and its report), so a
README that drifts from them fails here (issue 36). The results table itself is generated
and checked by `test_learning.py`."""

import json
import pathlib
import re
import tomllib

from debris_suite.suite import composer_task, parameters

ROOT = pathlib.Path(__file__).parents[2]
STUDY = ROOT / 'studies' / 'learning'
README = ' '.join((STUDY / 'README.md').read_text().split())
RESULT = json.loads((STUDY / 'results' / 'evaluation.json').read_text())
TRAIN = (STUDY / 'train_ppo.py').read_text()
CONFIG = (STUDY / 'config.py').read_text()


def _config():
  namespace = {}
  exec(compile(CONFIG, str(STUDY / 'config.py'), 'exec'), namespace)  # pylint: disable=exec-used
  return namespace


def test_the_task_configuration():
  config, run = _config(), RESULT['config']
  params = config['PARAMS']
  assert not params['run_state_machine'] and run['run_state_machine'] is False
  assert params['reward'] == run['reward'] == 'shaped'
  assert ("(0.01 per control step while the net touches Envisat, minus 0.001 per metre"
          in README)
  assert (composer_task.SHAPED_CONTACT_REWARD, composer_task.SHAPED_DISTANCE_PER_M) == (
      0.01, 0.001)
  assert params['start_distance_m'] == run['start_distance_m'] == 1.0
  assert 'the net 1 m from Envisat\'s surface' in README
  assert params['nodes'] == run['nodes'] == 5 and 'a 5 x 5 net' in README
  assert params['time_limit_s'] == run['time_limit_s'] == 120.0 and '120 s episodes' in README
  physics = parameters.full_params('static_capture', {})['physics_timestep_s']
  steps = round(params['control_timestep_s'] / physics)
  assert params['control_timestep_s'] == run['control_timestep_s'] == 0.1
  assert f'a 0.1 s control step ({steps} physics steps)' in README


def test_the_ppo_configuration():
  assert "net_arch=[64, 64]" in TRAIN and "'MlpPolicy'" in TRAIN and 'VecNormalize(' in TRAIN
  n_steps = re.search(r'n_steps=(\d+)', TRAIN)[1]
  assert RESULT['envs'] == 16
  assert f"(`MlpPolicy` 64 x 64, `n_steps={n_steps}` x {RESULT['envs']} worlds" in README
  config = _config()
  seeds = config['EVAL_SEEDS']
  assert config['TRAIN_SEED'] == 0
  assert (f"Training seeds {config['TRAIN_SEED']}..{config['TRAIN_SEED'] + RESULT['envs'] - 1} "
          in README)
  assert f'evaluation on seeds {seeds[0]}..{seeds[-1]}, one episode each' in README
  assert {row['episodes'] for row in RESULT['rows']} == {len(seeds)}
  assert f"--minutes {int(RESULT['train_minutes'])} --readme" in README


def test_the_protocol_runs_ten_lattice_starts():
  protocol = tomllib.loads((STUDY / 'protocols' / 'ppo.toml').read_text())
  starts = protocol['grid']['start']
  summary = (STUDY / 'results' / 'ppo_protocol_summary.md').read_text()
  assert summary.startswith(f'ppo: {len(starts)} episodes')
  assert f'over {len(starts)} lattice starts' in README
