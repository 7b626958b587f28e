description: "The paper's training protocol and the run budgets every algorithm shares."
# Merged under every algorithm's file (cli/registry.py): the resolved hyperparameters of a run are
# these defaults, the algorithm's defaults, then for each budget named on the command line (left to
# right) this file's budget and the algorithm's own budget of that name. An algorithm's file holds
# only its deviations from this one, and may add budgets of its own (dreamer.yaml: cpu_state, demo).
defaults:
  steps: 500000        # environment steps (the paper's budget)
  eval_every: 10000    # environment steps between source-town validations
  val_episodes: 20     # closed-loop source-town validation episodes per validation
  n_envs: 1            # parallel training environments
  env:
    observation: camera   # the paper's front RGB camera, 128 x 128
budgets:
  paper:               # the paper's camera: rendered at 512 x 512, averaged down to 128 x 128
    env: {camera: {supersample: 4}}
  cpu:                 # a CPU-sized run on the privileged state vector (see town_gym.views.observations)
    torch_threads: 1
    steps: 100000
    val_episodes: 10
    env: {observation: state}
  cpu_camera:          # the camera at 64 x 64 on a CPU budget
    torch_threads: 1
    steps: 300000
    eval_every: 20000
    n_envs: 4
    env:
      camera: {width: 64, height: 64}
      # each decision held for 4 control steps (5 Hz; steps count decisions). At the paper's 20 Hz
      # a frame moves too little for a CPU-sized learner: PPO CnnPolicy stayed at 0 % over 821,248
      # steps (46 min), with repeat 4 it reached up to 45 % in the same 46 min (1M steps) and 75 % by
      # 1.74M (seed 2, CARLA's towns); dreamer_std's world model ignored the actions over 115,000
      # steps, with repeat 4 it tells them apart by 20,000 (docs/dreamer.md, "Camera driving check")
      action_repeat: 4
  debug:               # seconds: smoke tests, on the privileged state vector
    torch_threads: 1
    steps: 256
    eval_every: 128
    val_episodes: 2
    n_envs: 1
    env: {observation: state}
