description: Stable-Baselines3 SAC on the continuous actions (steer, throttle/brake; env action=continuous).
defaults:
  steps: 500000
  eval_every: 10000
  val_episodes: 20
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  n_envs: 1
  env:
    observation: camera   # the paper's front RGB camera (CnnPolicy)
    action: continuous    # Box(-1, 1, (2,)): SAC needs continuous actions
  algo:
    learning_rate: 3.0e-4
    buffer_size: 100000     # transitions, as the paper's replay capacity
    learning_starts: 5000
    batch_size: 256
    tau: 0.005
    gamma: 0.99
    train_freq: 1
    gradient_steps: 1
    ent_coef: auto
presets:
  paper:               # the paper's camera: rendered at 512 x 512, averaged down to 128 x 128
    env: {camera: {supersample: 4}}
  cpu_camera:          # the camera at 64 x 64 on a CPU budget
    torch_threads: 1
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    env:
      camera: {width: 64, height: 64}
  cpu:                 # the privileged state vector on one CPU core (about 7 ms per step)
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.observations)
    steps: 60000       # about 20 min at a third of a core (the shared machine's share)
    eval_every: 10000
    val_episodes: 20
    algo:
      batch_size: 128
      learning_starts: 5000
      policy_kwargs: {net_arch: [64, 64]}   # 2.8x SB3's [256, 256] per update here
  debug:               # seconds: smoke tests
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.observations)
    steps: 256
    eval_every: 128
    val_episodes: 2
    algo: {buffer_size: 1000, learning_starts: 64, batch_size: 32}
