description: Stable-Baselines3 PPO on the source towns (policy chosen from the observation space).
defaults:
  steps: 500000        # environment steps (the paper's budget)
  eval_every: 10000    # environment steps between source-town validations
  val_episodes: 20     # closed-loop source-town validation episodes per validation
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  n_envs: 1
  env:
    observation: camera   # the paper's front RGB camera (CnnPolicy)
  algo:
    learning_rate: 3.0e-4
    n_steps: 2048
    batch_size: 64
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.2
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
    algo: {n_steps: 512, batch_size: 128, n_epochs: 5}
  cpu:                 # a CPU-sized run: about 10 minutes on 2 shared cores
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.views.observations)
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    n_envs: 4
    algo: {n_steps: 512, batch_size: 128, n_epochs: 5}
  debug:               # seconds: smoke tests
    torch_threads: 1
    env: {observation: state}   # privileged state vector (see town_gym.views.observations)
    steps: 256
    eval_every: 128
    val_episodes: 2
    algo: {n_steps: 64, batch_size: 32, n_epochs: 1}
