"""The vector environment on the batch runner: `make_vec` with N worlds is bit for bit N
single environments (world i reset with seed + i, later resets unseeded), autoresetting in
the same step."""

import numpy as np
import pytest

gym = pytest.importorskip('gymnasium')

import debris_suite  # noqa: E402,F401  (registers the ids)


def _singles(gym_id, n, seed, params):
  envs = [gym.make(gym_id, **params) for _ in range(n)]
  first = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]
  return envs, {k: np.stack([o[k] for o in first]) for k in first[0]}


def _assert_same(vector_obs, single_obs):
  assert vector_obs.keys() == single_obs.keys()
  for name in vector_obs:
    np.testing.assert_array_equal(vector_obs[name], single_obs[name], err_msg=name)


@pytest.mark.parametrize('gym_id, n, params', [
    ('debris_suite/StaticCapture-v0', 8, dict(reward='shaped', time_limit_s=0.5)),
    ('debris_suite/TumblingCapture-v0', 16, dict(reward='shaped', run_state_machine=False,
                                                 spin_deg_s=2.0, time_limit_s=0.4)),
])
def test_vector_is_n_single_environments(gym_id, n, params):
  """40 steps under random thrust, so that every world ends (truncated) and autoresets."""
  seed = 11
  vector = gym.make_vec(gym_id, num_envs=n, vectorization_mode='vector_entry_point', **params)
  assert isinstance(vector.unwrapped, gym.vector.VectorEnv)
  assert vector.metadata['autoreset_mode'] == gym.vector.AutoresetMode.SAME_STEP
  singles, expected = _singles(gym_id, n, seed, params)
  observations, _ = vector.reset(seed=seed)
  _assert_same(observations, expected)
  vector.action_space.seed(3)
  ended_any = False
  for _ in range(40):
    actions = vector.action_space.sample()
    observations, rewards, terminated, truncated, infos = vector.step(actions)
    for i, env in enumerate(singles):
      obs, reward, term, trunc, info = env.step(actions[i])
      assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc)
      if term or trunc:
        ended_any = True
        assert infos['_final_obs'][i] and infos['final_info']['is_success'][i] == term
        _assert_same(infos['final_obs'][i], obs)
        obs, _ = env.reset()
      _assert_same({k: v[i] for k, v in observations.items()}, obs)
  assert ended_any


def test_a_capture_terminates_as_in_the_single_environment():
  """The PID agent's actions from start 17 replayed in a vector of one: the same rewards and
  the termination at the same step."""
  params = dict(net='shell', controller='pid', start=17, time_limit_s=60.0)
  single = gym.make('debris_suite/StaticCapture-v0', **params)
  import dm_env
  agent = debris_suite.make_agent(single.unwrapped.dm_env)
  observation, _ = single.reset(seed=0)
  timestep, actions, rewards = dm_env.restart(observation), [], []
  terminated = truncated = False
  while not (terminated or truncated):
    actions.append(np.asarray(agent(timestep)))
    observation, reward, terminated, truncated, _ = single.step(actions[-1])
    timestep = dm_env.transition(reward, observation)
    rewards.append(reward)
  assert terminated
  vector = gym.make_vec('debris_suite/StaticCapture-v0', num_envs=1,
                        vectorization_mode='vector_entry_point', **params)
  vector.reset(seed=0)
  for step, action in enumerate(actions):
    _, reward, term, trunc, infos = vector.step(action[None])
    assert reward[0] == rewards[step] and not trunc[0]
    assert term[0] == (step == len(actions) - 1)
  assert infos['final_info']['is_success'][0]


def test_flat_vector_observations_and_spaces():
  params = dict(time_limit_s=1.0)
  vector = gym.make_vec('debris_suite/StaticCapture-v0', num_envs=3, flatten=True,
                        vectorization_mode='vector_entry_point', **params)
  single = gym.make('debris_suite/StaticCapture-v0', flatten=True, **params)
  assert vector.single_observation_space == single.observation_space
  assert vector.single_action_space == single.action_space
  observations, _ = vector.reset(seed=[5, 6, 7])
  assert observations.shape == (3, 380) and observations.dtype == np.float64
  np.testing.assert_array_equal(observations[1], single.reset(seed=6)[0])
  assert vector.observation_space.contains(observations)


def test_bad_arguments_name_themselves():
  with pytest.raises(ValueError, match='num_envs'):
    gym.make_vec('debris_suite/StaticCapture-v0', num_envs=0,
                 vectorization_mode='vector_entry_point')
  with pytest.raises(ValueError, match='render'):
    gym.make_vec('debris_suite/StaticCapture-v0', num_envs=2, render_mode='rgb_array',
                 vectorization_mode='vector_entry_point')
  with pytest.raises(ValueError, match='net'):
    gym.make_vec('debris_suite/StaticCapture-v0', num_envs=2, net='wool',
                 vectorization_mode='vector_entry_point')
