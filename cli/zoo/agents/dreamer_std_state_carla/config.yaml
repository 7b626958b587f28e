algo: dreamer_std
seed: 0
budget: cpu_state
steps: 100000
eval_every: 5000
val_episodes: 12
n_envs: 1
device: auto
env_id: TownGym/SourceTowns-v0
env:
  start_lateral_noise: 0.3
  start_longitudinal_noise: 2.0
  start_heading_noise: 0.1
  observation: state
  map: carla
  state_units: scaled
algo_kwargs:
  size: debug
  train_ratio: 64
  actor_lr: 0.0003
policy: MlpPolicy
display: Dreamer-Std
ac_input: f_t
keep_all_checkpoints: false
validation_seed: 10101
torch_threads: 1
reward_scale: 1.0
deterministic_validation: false
