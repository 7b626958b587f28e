algo: ppo
seed: 2
budget: cpu_camera
steps: 2000000
eval_every: 20000
val_episodes: 20
n_envs: 4
device: auto
env_id: TownGym/SourceTowns-v0
env:
  map: carla
  state_units: scaled
  start_lateral_noise: 0.3
  start_longitudinal_noise: 2.0
  start_heading_noise: 0.1
  observation: camera
  camera:
    width: 64
    height: 64
  action_repeat: 4
algo_kwargs:
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 128
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
policy: CnnPolicy
display: PPO (SB3)
ac_input: other
keep_all_checkpoints: false
validation_seed: 10101
torch_threads: 1
reward_scale: 0.01
deterministic_validation: false
