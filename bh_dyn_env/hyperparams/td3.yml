# The paper preset's TD3 (Ma et al., Exp. 1) in rl-zoo3's format: learning rate 1e-3, batch 256, a
# [400, 300] network, 10,000 uniform random steps first, and exploration noise as the paper's
# code adds it (SB3's NormalActionNoise, sigma 0.1); 40 x 50,000 steps. Exp. 1's "no noise" arm
# is `--hyperparams noise_std:0.0` (rl-zoo3 passes noise_type:None on to TD3, which refuses it):
# the noise is then exactly zero. benchmarks/exp1_td3_action_noise.py uses the same values
# in its `paper` preset (a test keeps them equal).
#   python -m rl_zoo3.train --algo td3 --env Humanoid-v4 --gym-packages bh_dyn_env \
#     --conf-file "$(python -c "from importlib.resources import files; print(files('bh_dyn_env') / 'hyperparams/td3.yml')")"
Humanoid-v4:
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  batch_size: 256
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[400, 300])"
  noise_type: 'normal'
  noise_std: 0.1

humanoid-lipm-v0:
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  batch_size: 256
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[400, 300])"
  noise_type: 'normal'
  noise_std: 0.1

bh-dyn-v0:
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  batch_size: 256
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[400, 300])"
  noise_type: 'normal'
  noise_std: 0.1
