# The resolved hyperparameters of every (algorithm, budget), recorded on main at 8b7431f before the
# protocol moved into cli/hyperparams/protocol.yaml: registry.resolve_hyperparams(name, preset) for
# every algorithm with a hyperparameter file, each budget in the order the files listed it then.
# tests/cli/test_protocol_file.py checks that the layered files still resolve to exactly these
# values; a deliberate change of a hyperparameter changes this file in the same commit.
a2c:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 4
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {learning_rate: 0.0007, n_steps: 16, gamma: 0.99, gae_lambda: 0.95, ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
  cpu_camera:
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 4
    env:
      observation: camera
      camera: {width: 64, height: 64}
      action_repeat: 4
    algo: {learning_rate: 0.0007, n_steps: 16, gamma: 0.99, gae_lambda: 0.95, ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
    torch_threads: 1
  cpu:
    steps: 100000
    eval_every: 10000
    val_episodes: 10
    reward_scale: 0.01
    n_envs: 4
    env: {observation: state}
    algo: {learning_rate: 0.0007, n_steps: 16, gamma: 0.99, gae_lambda: 0.95, ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    reward_scale: 0.01
    n_envs: 1
    env: {observation: state}
    algo: {learning_rate: 0.0007, n_steps: 8, gamma: 0.99, gae_lambda: 0.95, ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
    torch_threads: 1
dqn:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {learning_rate: 0.0001, buffer_size: 100000, learning_starts: 5000, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 2000, exploration_fraction: 0.2, exploration_final_eps: 0.05}
  cpu_camera:
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 4
    env:
      observation: camera
      camera: {width: 64, height: 64}
      action_repeat: 4
    algo: {learning_rate: 0.0001, buffer_size: 100000, learning_starts: 5000, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 2000, exploration_fraction: 0.2, exploration_final_eps: 0.05}
    torch_threads: 1
  cpu:
    steps: 100000
    eval_every: 10000
    val_episodes: 10
    reward_scale: 0.01
    n_envs: 1
    env: {observation: state}
    algo: {learning_rate: 0.0001, buffer_size: 50000, learning_starts: 2000, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 2000, exploration_fraction: 0.2, exploration_final_eps: 0.05}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    reward_scale: 0.01
    n_envs: 1
    env: {observation: state}
    algo: {learning_rate: 0.0001, buffer_size: 1000, learning_starts: 64, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 100, exploration_fraction: 0.2, exploration_final_eps: 0.05}
    torch_threads: 1
dreamer_aug:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4}
    torch_threads: 1
dreamer_dann:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4}
    torch_threads: 1
dreamer_std:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4}
    torch_threads: 1
full_aux:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
large_grl_sem_policy:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
policy_sem_noloss:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
ppo:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {learning_rate: 0.0003, n_steps: 2048, batch_size: 64, n_epochs: 10, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
  cpu_camera:
    steps: 2000000
    eval_every: 20000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 4
    env:
      observation: camera
      camera: {width: 64, height: 64}
      action_repeat: 4
    algo: {learning_rate: 0.0003, n_steps: 512, batch_size: 128, n_epochs: 5, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
    torch_threads: 1
  cpu:
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 4
    env: {observation: state}
    algo: {learning_rate: 0.0003, n_steps: 512, batch_size: 128, n_epochs: 5, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    reward_scale: 0.01
    n_envs: 1
    env: {observation: state}
    algo: {learning_rate: 0.0003, n_steps: 64, batch_size: 32, n_epochs: 1, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01, vf_coef: 0.5, max_grad_norm: 0.5}
    torch_threads: 1
qrdqn:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {learning_rate: 0.0001, buffer_size: 100000, learning_starts: 5000, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 2000, exploration_fraction: 0.2, exploration_final_eps: 0.05}
  cpu_camera:
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 4
    env:
      observation: camera
      camera: {width: 64, height: 64}
      action_repeat: 4
    algo: {learning_rate: 0.0001, buffer_size: 100000, learning_starts: 5000, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 2000, exploration_fraction: 0.2, exploration_final_eps: 0.05}
    torch_threads: 1
  cpu:
    steps: 100000
    eval_every: 10000
    val_episodes: 10
    reward_scale: 0.01
    n_envs: 1
    env: {observation: state}
    algo: {learning_rate: 0.0001, buffer_size: 50000, learning_starts: 2000, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 2000, exploration_fraction: 0.2, exploration_final_eps: 0.05}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    reward_scale: 0.01
    n_envs: 1
    env: {observation: state}
    algo: {learning_rate: 0.0001, buffer_size: 1000, learning_starts: 64, batch_size: 32, gamma: 0.99, train_freq: 4,
      gradient_steps: 1, target_update_interval: 100, exploration_fraction: 0.2, exploration_final_eps: 0.05}
    torch_threads: 1
recurrent_ppo:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {learning_rate: 0.0003, n_steps: 1024, batch_size: 128, n_epochs: 10, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01}
  cpu_camera:
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    reward_scale: 0.01
    n_envs: 4
    env:
      observation: camera
      camera: {width: 64, height: 64}
      action_repeat: 4
    algo: {learning_rate: 0.0003, n_steps: 1024, batch_size: 128, n_epochs: 10, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01}
    torch_threads: 1
  cpu:
    steps: 100000
    eval_every: 10000
    val_episodes: 10
    reward_scale: 0.01
    n_envs: 4
    env: {observation: state}
    algo: {learning_rate: 0.0003, n_steps: 256, batch_size: 128, n_epochs: 10, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    reward_scale: 0.01
    n_envs: 1
    env: {observation: state}
    algo: {learning_rate: 0.0003, n_steps: 64, batch_size: 32, n_epochs: 1, gamma: 0.99, gae_lambda: 0.95, clip_range: 0.2,
      ent_coef: 0.01}
    torch_threads: 1
sem_adv_aux:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
sem_adv_only:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
sem_rollout_aux:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
semsty_noloss:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
small_grl_sem_policy:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      camera: {supersample: 4}
    algo: {size: paper}
  cpu:
    steps: 6000
    eval_every: 1500
    val_episodes: 10
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, prefill: 500, train_ratio: 32, clip_pretrained: null}
    torch_threads: 1
  cpu_state:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env: {observation: state}
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  cpu_camera:
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64, supersample: 2}
      action_repeat: 4
    algo: {size: debug, train_ratio: 64, actor_lr: 0.0003, prefill: 5000, prefill_hold: 5, clip_pretrained: null, clip_pipeline: true}
    torch_threads: 1
  demo:
    steps: 1000
    eval_every: 500
    val_episodes: 4
    n_envs: 1
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo: {size: debug, deter: 128, hidden: 128, units: 128, stoch: 16, classes: 16, batch_size: 8, batch_length: 32,
      prefill: 200, train_ratio: 32, sem_dim: 128, ctx_dim: 128, aux_hidden: 128, adv_hidden: 128, clip_pretrained: null}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo: {size: debug, deter: 32, hidden: 32, units: 32, stoch: 4, classes: 4, mlp_layers: 1, head_layers: 1, cnn_depth: 4,
      batch_size: 2, batch_length: 8, prefill: 32, train_ratio: 4, sem_dim: 32, ctx_dim: 32, aux_hidden: 32, adv_hidden: 32,
      clip_pretrained: null}
    torch_threads: 1
# sac and td3: recorded when they joined, from their files as first written (presets then)
sac:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      action: continuous
      camera: {supersample: 4}
    reward_scale: 0.01
    algo: {learning_rate: 0.0003, buffer_size: 100000, learning_starts: 5000, batch_size: 256, tau: 0.005, gamma: 0.99,
      train_freq: 1, gradient_steps: 1, ent_coef: auto}
  cpu:
    steps: 60000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env: {observation: state, action: continuous}
    reward_scale: 0.01
    algo:
      learning_rate: 0.0003
      buffer_size: 100000
      learning_starts: 5000
      batch_size: 128
      tau: 0.005
      gamma: 0.99
      train_freq: 1
      gradient_steps: 1
      ent_coef: auto
      policy_kwargs:
        net_arch: [64, 64]
    torch_threads: 1
  cpu_camera:
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      action: continuous
      camera: {width: 64, height: 64}
      action_repeat: 4
    reward_scale: 0.01
    algo: {learning_rate: 0.0003, buffer_size: 100000, learning_starts: 5000, batch_size: 256, tau: 0.005, gamma: 0.99,
      train_freq: 1, gradient_steps: 1, ent_coef: auto}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env: {observation: state, action: continuous}
    reward_scale: 0.01
    algo: {learning_rate: 0.0003, buffer_size: 1000, learning_starts: 64, batch_size: 32, tau: 0.005, gamma: 0.99,
      train_freq: 1, gradient_steps: 1, ent_coef: auto}
    torch_threads: 1
td3:
  paper:
    steps: 500000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      action: continuous
      camera: {supersample: 4}
    reward_scale: 0.01
    algo: {learning_rate: 0.0003, buffer_size: 100000, learning_starts: 5000, batch_size: 256, tau: 0.005, gamma: 0.99,
      train_freq: 1, gradient_steps: 1, policy_delay: 2, action_noise_std: 0.1, target_policy_noise: 0.2, target_noise_clip: 0.5}
  cpu:
    steps: 60000
    eval_every: 10000
    val_episodes: 20
    n_envs: 1
    env: {observation: state, action: continuous}
    reward_scale: 0.01
    algo:
      learning_rate: 0.0003
      buffer_size: 100000
      learning_starts: 5000
      batch_size: 128
      tau: 0.005
      gamma: 0.99
      train_freq: 1
      gradient_steps: 1
      policy_delay: 2
      action_noise_std: 0.1
      target_policy_noise: 0.2
      target_noise_clip: 0.5
      policy_kwargs:
        net_arch: [64, 64]
    torch_threads: 1
  cpu_camera:
    steps: 300000
    eval_every: 20000
    val_episodes: 20
    n_envs: 1
    env:
      observation: camera
      action: continuous
      camera: {width: 64, height: 64}
      action_repeat: 4
    reward_scale: 0.01
    algo: {learning_rate: 0.0003, buffer_size: 100000, learning_starts: 5000, batch_size: 256, tau: 0.005, gamma: 0.99,
      train_freq: 1, gradient_steps: 1, policy_delay: 2, action_noise_std: 0.1, target_policy_noise: 0.2, target_noise_clip: 0.5}
    torch_threads: 1
  debug:
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env: {observation: state, action: continuous}
    reward_scale: 0.01
    algo: {learning_rate: 0.0003, buffer_size: 1000, learning_starts: 64, batch_size: 32, tau: 0.005, gamma: 0.99,
      train_freq: 1, gradient_steps: 1, policy_delay: 2, action_noise_std: 0.1, target_policy_noise: 0.2, target_noise_clip: 0.5}
    torch_threads: 1
