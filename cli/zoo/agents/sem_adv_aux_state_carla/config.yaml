algo: sem_adv_aux
seed: 0
budget: cpu_state
steps: 55000
eval_every: 5000
val_episodes: 12
n_envs: 1
device: auto
env_id: TownGym/SourceTowns-v0
env:
  map: carla
  state_units: scaled
  start_lateral_noise: 0.3
  start_longitudinal_noise: 2.0
  start_heading_noise: 0.1
  observation: dict
algo_kwargs:
  size: debug
  train_ratio: 64
  actor_lr: 0.0003
  clip_pretrained: null
  clip_pipeline: true
  encoder_keys: state
  decoder_keys: state
policy: MultiInputPolicy
display: Sem+Adv-Aux (Ours)
ac_input: f_t
keep_all_checkpoints: false
validation_seed: 10101
torch_threads: 1
reward_scale: 1.0
deterministic_validation: false
