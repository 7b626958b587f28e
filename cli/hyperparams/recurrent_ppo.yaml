description: sb3-contrib RecurrentPPO (LSTM policy chosen from the observation space).
defaults:
  steps: 500000
  eval_every: 10000
  val_episodes: 20
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  n_envs: 1
  env: {}
  algo:
    learning_rate: 3.0e-4
    n_steps: 1024
    batch_size: 128
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.01
presets:
  paper: {}
  cpu:
    torch_threads: 1
    steps: 100000
    val_episodes: 10
    n_envs: 4
    algo: {n_steps: 256}
  debug:
    torch_threads: 1
    steps: 256
    eval_every: 128
    val_episodes: 2
    algo: {n_steps: 64, batch_size: 32, n_epochs: 1}
