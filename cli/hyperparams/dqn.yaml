description: Stable-Baselines3 DQN on the 147 discrete actions.
# Deviations from protocol.yaml (the protocol and the shared budgets).
defaults:
  reward_scale: 0.01   # training reward seen by the learner (validation/eval use the env's)
  algo:
    learning_rate: 1.0e-4
    buffer_size: 100000     # transitions, as the paper's replay capacity
    learning_starts: 5000
    batch_size: 32
    gamma: 0.99
    train_freq: 4
    gradient_steps: 1
    target_update_interval: 2000
    exploration_fraction: 0.2
    exploration_final_eps: 0.05
budgets:
  cpu:
    algo: {buffer_size: 50000, learning_starts: 2000}
  debug:
    algo: {buffer_size: 1000, learning_starts: 64, target_update_interval: 100}
