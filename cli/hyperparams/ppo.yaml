description: Stable-Baselines3 PPO on the source towns (policy chosen from the observation space).
# Deviations from protocol.yaml (the protocol and the shared budgets).
defaults:
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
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
budgets:
  cpu_camera:          # about 1.5 h of one core: at action repeat 4, seed 2 passed 50 % at 1.1M steps
    steps: 2000000     # (10-35 % at 500K-840K; docs/dreamer.md, "The model-free reference")
    algo: {n_steps: 512, batch_size: 128, n_epochs: 5}
  cpu:                 # about 10 minutes on 2 shared cores
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    n_envs: 4
    algo: {n_steps: 512, batch_size: 128, n_epochs: 5}
  debug:
    algo: {n_steps: 64, batch_size: 32, n_epochs: 1}
