"""Stable-Baselines3 PPO on the capture task through the Gymnasium vector environment.

Run from the repository root (extra `rl`): `python studies/learning/train_ppo.py
[--minutes 10] [--envs 16]`. Trains PPO on `config.PARAMS` (16 worlds in one
`mujoco.batch`, `debris_suite.gym.sb3.Sb3VecEnv`, observations and rewards normalised by
`VecNormalize`) for a wall-clock budget, then evaluates on the 40 starts `config.EVAL_SEEDS`,
one episode each: uniformly random actions, the trained policy (deterministic), the same
network untrained (its initial weights, same normalisation) and the built-in controller
(guidance on, PID). Writes
`results/`: `ppo_policy.zip` and `vecnormalize.pkl` (what `trained_policy.py` loads),
`learning_curve.csv` / `.png`, `evaluation.json` / `evaluation.md`, and the README's
Gymnasium block (`--readme`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import time

import gymnasium as gym
import numpy as np

import config  # noqa: E402  (this study's: the script's folder is on the path)
from report import MARK, readme_block, table  # noqa: E402  (this study's)
import debris_suite  # noqa: E402,F401  (registers the ids)
from debris_suite.evaluation import stats  # noqa: E402
from debris_suite.gym.sb3 import Sb3VecEnv  # noqa: E402

RESULTS = pathlib.Path(__file__).resolve().parent / 'results'
README = pathlib.Path(__file__).resolve().parents[2] / 'README.md'


def vector_env(envs: int, params=None, seed=None):
  return gym.make_vec(config.GYM_ID, num_envs=envs, vectorization_mode='vector_entry_point',
                      flatten=True, **(params or config.PARAMS), **(
                          {} if seed is None else {'seed': seed}))


def train(minutes: float, envs: int):
  """PPO for `minutes` of wall clock; returns (model, untrained model, VecNormalize, curve)."""
  from stable_baselines3 import PPO  # pylint: disable=import-outside-toplevel
  from stable_baselines3.common.callbacks import BaseCallback  # noqa: E501 pylint: disable=import-outside-toplevel
  from stable_baselines3.common.vec_env import VecNormalize  # noqa: E501 pylint: disable=import-outside-toplevel

  class Budget(BaseCallback):
    def __init__(self, seconds):
      super().__init__()
      self.deadline = time.perf_counter() + seconds

    def _on_step(self):
      return time.perf_counter() < self.deadline

  raw = Sb3VecEnv(vector_env(envs))
  env = VecNormalize(raw, gamma=0.99)
  kwargs = dict(n_steps=128, batch_size=256, n_epochs=10, learning_rate=3e-4, gamma=0.99,
                gae_lambda=0.95, seed=config.TRAIN_SEED, device='cpu', verbose=0,
                policy_kwargs=dict(net_arch=[64, 64]))
  model = PPO('MlpPolicy', env, **kwargs)
  model.save(RESULTS / 'ppo_untrained.zip')
  start = time.perf_counter()
  model.learn(total_timesteps=10**9, callback=Budget(60.0 * minutes))
  wall = time.perf_counter() - start
  model.save(RESULTS / 'ppo_policy.zip')
  env.save(str(RESULTS / 'vecnormalize.pkl'))
  untrained = PPO.load(RESULTS / 'ppo_untrained.zip', device='cpu')
  os.remove(RESULTS / 'ppo_untrained.zip')
  return model, untrained, env, raw.episodes, wall


def run_policy(act, seeds) -> tuple:
  """One episode per seed on the vector env under `act` (flat observations -> [-1, 1]
  actions); (returns, captured) per seed."""
  env = vector_env(len(seeds), seed=None)
  observations, _ = env.reset(seed=list(seeds))
  limit = float(env.single_action_space.high[0])
  returns, captured = np.zeros(len(seeds)), np.zeros(len(seeds), bool)
  running = np.ones(len(seeds), bool)
  while running.any():
    observations, rewards, terminated, truncated, _ = env.step(
        np.clip(act(observations), -1.0, 1.0) * limit)
    returns += np.where(running, rewards, 0.0)
    captured |= running & terminated
    running &= ~(terminated | truncated)
  return returns, captured


def run_built_in(seeds) -> tuple:
  """The state machine and PID (`debris_suite.make_agent`) on the same starts, one single
  environment per seed, the same reward."""
  import dm_env  # pylint: disable=import-outside-toplevel
  returns, captured = [], []
  for seed in seeds:
    env = gym.make(config.GYM_ID, **config.BUILT_IN)
    agent = debris_suite.make_agent(env.unwrapped.dm_env)
    observation, _ = env.reset(seed=seed)
    timestep, total, done, term = dm_env.restart(observation), 0.0, False, False
    while not done:
      observation, reward, term, trunc, _ = env.step(agent(timestep))
      timestep, total, done = dm_env.transition(reward, observation), total + reward, term or trunc
    returns.append(total)
    captured.append(term)
    env.close()
  return np.array(returns), np.array(captured)


def summary(name, returns, captured) -> dict:
  """Mean return with its 95 % normal interval, capture rate with its Wilson interval."""
  half = 1.96 * float(np.std(returns, ddof=1)) / math.sqrt(len(returns))
  low, high = stats.wilson_interval(int(captured.sum()), len(captured))
  return {'policy': name, 'episodes': len(returns), 'return_mean': float(np.mean(returns)),
          'return_low': float(np.mean(returns)) - half,
          'return_high': float(np.mean(returns)) + half,
          'captures': int(captured.sum()), 'capture_low': low, 'capture_high': high}


def plot(curve, path):
  import matplotlib  # pylint: disable=import-outside-toplevel
  matplotlib.use('Agg')
  import matplotlib.pyplot as plt  # pylint: disable=import-outside-toplevel
  steps = np.array([c[0] for c in curve])
  returns = np.array([c[1] for c in curve])
  window = max(1, len(returns) // 20)
  smooth = np.convolve(returns, np.ones(window) / window, mode='valid')
  fig, axis = plt.subplots(figsize=(6, 3.5))
  axis.plot(steps, returns, '.', alpha=0.25, label='episode return')
  axis.plot(steps[window - 1:], smooth, '-', label=f'mean of {window}')
  axis.set_xlabel('transitions (control steps of all worlds)')
  axis.set_ylabel('return (shaped reward)')
  axis.set_title('PPO, guidance off, net 1 m from Envisat')
  axis.legend()
  fig.tight_layout()
  fig.savefig(path, dpi=100)


def evaluate(model, untrained, normalize) -> list:
  normalize.training = False

  def acting(policy):
    return lambda obs: policy.predict(normalize.normalize_obs(obs), deterministic=True)[0]
  random = np.random.default_rng(config.TRAIN_SEED)
  uniform = lambda obs: random.uniform(-1.0, 1.0, (len(obs), 12))  # noqa: E731
  return [summary('random (uniform actions)', *run_policy(uniform, config.EVAL_SEEDS)),
          summary('PPO, trained', *run_policy(acting(model), config.EVAL_SEEDS)),
          summary('PPO, untrained (initial weights)',
                  *run_policy(acting(untrained), config.EVAL_SEEDS)),
          summary('built-in (state machine + PID, guidance on)',
                  *run_built_in(config.EVAL_SEEDS))]


def main():
  parser = argparse.ArgumentParser(description=__doc__)
  parser.add_argument('--minutes', type=float, default=10.0, help='training wall clock')
  parser.add_argument('--envs', type=int, default=16)
  parser.add_argument('--readme', action='store_true', help="rewrite the README's block")
  args = parser.parse_args()
  RESULTS.mkdir(exist_ok=True)
  model, untrained, normalize, curve, wall = train(args.minutes, args.envs)
  with open(RESULTS / 'learning_curve.csv', 'w') as out:
    out.write('transitions,return,captured\n')
    out.writelines(f'{t},{r:.6f},{int(c)}\n' for t, r, c in curve)
  plot(curve, RESULTS / 'learning_curve.png')
  result = {'config': config.PARAMS, 'envs': args.envs, 'train_minutes': wall / 60.0,
            'transitions': int(curve[-1][0]) if curve else 0, 'episodes': len(curve),
            'machine': f'{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}',
            'rows': evaluate(model, untrained, normalize)}
  (RESULTS / 'evaluation.json').write_text(json.dumps(result, indent=1) + '\n')
  (RESULTS / 'evaluation.md').write_text('\n'.join(
      ['# PPO against the untrained network and the built-in controller', '',
       readme_block(result).split('\n', 1)[1].rsplit('\n', 1)[0], '']))
  print('\n'.join(table(result)))
  if args.readme:
    text = README.read_text()
    head, _, rest = text.partition(MARK)
    _, _, tail = rest.partition(MARK)
    README.write_text(head + readme_block(result) + tail)


if __name__ == '__main__':
  main()
