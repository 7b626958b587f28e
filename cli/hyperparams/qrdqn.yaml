description: sb3-contrib QR-DQN on the 147 discrete actions.
defaults:
  steps: 500000
  eval_every: 10000
  val_episodes: 20
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  n_envs: 1
  env:
    observation: camera   # the paper's front RGB camera (CnnPolicy)
  algo:
    learning_rate: 1.0e-4
    buffer_size: 100000
    learning_starts: 5000
    batch_size: 32
    gamma: 0.99
    train_freq: 4
    gradient_steps: 1
    target_update_interval: 2000
    exploration_fraction: 0.2
    exploration_final_eps: 0.05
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
    algo: {buffer_size: 50000, learning_starts: 2000}
  debug:
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.views.observations)
    steps: 256
    eval_every: 128
    val_episodes: 2
    algo: {buffer_size: 1000, learning_starts: 64, target_update_interval: 100}
