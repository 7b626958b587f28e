description: sb3-contrib RecurrentPPO (LSTM policy chosen from the observation space).
defaults:
  steps: 500000
  eval_every: 10000
  val_episodes: 20
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  n_envs: 1
  env:
    observation: camera   # the paper's front RGB camera (CnnPolicy)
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
  paper:               # the paper's camera: rendered at 512 x 512, averaged down to 128 x 128
    env: {camera: {supersample: 4}}
  cpu_camera:          # the camera at 64 x 64 on a CPU budget
    torch_threads: 1
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    n_envs: 4
    env:
      camera: {width: 64, height: 64}
  cpu:
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.views.observations)
    steps: 100000
    val_episodes: 10
    n_envs: 4
    algo: {n_steps: 256}
  debug:
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.views.observations)
    steps: 256
    eval_every: 128
    val_episodes: 2
    algo: {n_steps: 64, batch_size: 32, n_epochs: 1}
