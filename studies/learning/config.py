"""The learning study's task configuration, shared by training, evaluation and the policy.

Guidance off (the agent does the whole job), the shaped reward, the net 1 m from Envisat's
surface from a random direction (drawn from the seed), a 5 x 5 net, 120 s episodes and a
0.1 s control step (5 physics steps of 20 ms): small enough for PPO on 2 cores in minutes,
and long enough for the built-in controller to capture from this start (it takes 40-65 s;
the 20 s episodes of the first runs captured nothing, so their table told no policy from
another). The built-in controller is compared on the same starts with guidance on.
"""

GYM_ID = 'debris_suite/StaticCapture-v0'
PARAMS = dict(run_state_machine=False, reward='shaped', start_distance_m=1.0,
              time_limit_s=120.0, control_timestep_s=0.1, nodes=5, controller='pid')
BUILT_IN = dict(PARAMS, run_state_machine=True)  # The state machine and PID on the same starts.
EVAL_SEEDS = tuple(range(1000, 1040))  # 40 starts no training episode is seeded with.
TRAIN_SEED = 0
