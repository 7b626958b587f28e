description: sb3-contrib RecurrentPPO (LSTM policy chosen from the observation space).
# Deviations from protocol.yaml (the protocol and the shared budgets).
defaults:
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  algo:
    learning_rate: 3.0e-4
    n_steps: 1024
    batch_size: 128
    n_epochs: 10
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.01
budgets:
  cpu:
    n_envs: 4
    algo: {n_steps: 256}
  debug:
    algo: {n_steps: 64, batch_size: 32, n_epochs: 1}
