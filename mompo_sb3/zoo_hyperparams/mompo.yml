# MOMPO hyperparameters in the RL Baselines3 Zoo's format (python -m mompo_sb3.zoo train ...).
# Keys are MOMPO's keyword arguments; policy_kwargs is a Python expression (the Zoo evaluates it), the critic's
# support (v_min, v_max, n_atoms) among them.

Pendulum-v1:
  n_timesteps: 20000
  policy: 'MlpPolicy'
  learning_starts: 1000
  learning_rate: 0.0003
  train_freq: 1
  n_steps: 1
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=-1500.0, v_max=0.0)"

mompo/point_mass-origin-v0:
  n_timesteps: 60000
  policy: 'MlpPolicy'
  train_freq: 1
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=0.0, v_max=100.0)"
  # the paper's point_mass figure: both line teachers, a small task bound
  teachers: {x: point_mass-line-x, y: point_mass-line-y}
  teacher_epsilon: 0.1
  epsilon: 0.01

mompo/point_mass-line-x-v0:
  n_timesteps: 50000
  policy: 'MlpPolicy'
  train_freq: 1
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=0.0, v_max=100.0)"

mompo/point_mass-line-y-v0:
  n_timesteps: 50000
  policy: 'MlpPolicy'
  train_freq: 1
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=0.0, v_max=100.0)"

# The humanoid: the "small-budget" preset's levers (docs/humanoid.md), spelled out.
mompo/humanoid-stand-v0: &humanoid
  n_timesteps: 500000  # agent steps = 1M control steps with action_repeat 2
  policy: 'MlpPolicy'
  env_kwargs: {action_repeat: 2}
  learning_starts: 5000
  train_freq: 2
  bf16: true
  compile: update
  policy_kwargs: "dict(normalize_observations=True, atom_spacing='symlog', critic_encoder=dict(width=256, blocks=2, expansion=4), net_arch=dict(pi=[256, 256, 256], qf=[256]), n_atoms=101, v_min=0.0, v_max=200.0)"

mompo/humanoid-walk-v0:
  <<: *humanoid

mompo/humanoid-walk-upright-terminating-v0:
  <<: *humanoid
