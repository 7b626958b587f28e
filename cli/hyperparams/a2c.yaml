description: Stable-Baselines3 A2C on the source towns.
defaults:
  steps: 500000
  eval_every: 10000
  val_episodes: 20
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  n_envs: 4
  env:
    observation: camera   # the paper's front RGB camera (CnnPolicy)
  algo:
    learning_rate: 7.0e-4
    n_steps: 16
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.01
    vf_coef: 0.5
    max_grad_norm: 0.5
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
  debug:
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.views.observations)
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    algo: {n_steps: 8}
