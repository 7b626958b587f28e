description: Stable-Baselines3 TD3 on the continuous actions (steer, throttle/brake; env action=continuous).
# Deviations from protocol.yaml (the protocol and the shared budgets).
defaults:
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  env:
    action: continuous    # Box(-1, 1, (2,)): TD3 needs continuous actions
  algo:
    learning_rate: 3.0e-4
    buffer_size: 100000     # transitions, as the paper's replay capacity
    learning_starts: 5000
    batch_size: 256
    tau: 0.005
    gamma: 0.99
    train_freq: 1
    gradient_steps: 1
    policy_delay: 2
    action_noise_std: 0.1     # Gaussian exploration noise (cli.td3), fraction of the [-1, 1] range
    target_policy_noise: 0.2
    target_noise_clip: 0.5
budgets:
  cpu_camera:
    n_envs: 1          # one env: an off-policy learner steps once per env step
  cpu:                 # the privileged state vector on one CPU core
    steps: 60000       # about 20 min at a third of a core (the shared machine's share)
    val_episodes: 20
    algo:
      batch_size: 128
      policy_kwargs: {net_arch: [64, 64]}
  debug:
    algo: {buffer_size: 1000, learning_starts: 64, batch_size: 32}
