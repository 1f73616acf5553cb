# The paper preset's SAC (Ma et al., Exp. 2, 3 and 4) in rl-zoo3's format: Stable-Baselines3's
# defaults with 10,000 uniform random steps before the first update, 40 x 50,000 steps.
# benchmarks/exp*.py use the same values in their `paper` preset (a test keeps them equal).
#   python -m rl_zoo3.train --algo sac --env bh-dyn-v0 --gym-packages bh_dyn_env \
#     --conf-file "$(python -c "from importlib.resources import files; print(files('bh_dyn_env') / 'hyperparams/sac.yml')")"
bh-dyn-v0:
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  learning_starts: 10000

humanoid-lipm-v0:
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  learning_starts: 10000

Humanoid-v4:
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  learning_starts: 10000
