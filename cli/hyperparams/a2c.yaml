description: Stable-Baselines3 A2C on the source towns.
# Deviations from protocol.yaml (the protocol and the shared budgets).
defaults:
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  n_envs: 4
  algo:
    learning_rate: 7.0e-4
    n_steps: 16
    gamma: 0.99
    gae_lambda: 0.95
    ent_coef: 0.01
    vf_coef: 0.5
    max_grad_norm: 0.5
budgets:
  debug:
    algo: {n_steps: 8}
