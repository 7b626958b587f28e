description: "the 11 dreamer_plugin variants of the paper (the family entry point 'dreamer'); switches and loss weights are each variant's own, fixed in dreamer_plugin.variants.VARIANTS"
# Deviations from protocol.yaml (the protocol and the shared budgets). `algo.size` picks a
# dreamer_plugin size (debug, small, medium, large, paper); any other `algo.<key>` overrides a field
# of the agent's config (DreamerConfig / AuxConfig).
defaults:
  algo:
    size: paper      # deter 4096, hidden 1024, stoch 32 x 32
budgets:
  cpu:                 # CPU-sized run on the camera (about half an hour on 2 shared cores)
    steps: 6000
    eval_every: 1500
    env:
      observation: camera
      camera: {width: 64, height: 64}
    algo:
      size: debug
      prefill: 500
      train_ratio: 32
  cpu_state:           # the driving learning check (docs/dreamer.md): privileged state vector, debug model
    torch_threads: 1
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    env: {observation: state}
    algo:
      size: debug
      train_ratio: 64    # one 16 x 32 update per 8 env steps: about 12K updates, 1.5-2 h of one core
      actor_lr: 3.0e-4   # 10x the recipe's: at 3e-5 the actor stayed uniform over 2,900 updates (docs/dreamer.md)
  cpu_camera:          # the pixel driving check (docs/dreamer.md, "Camera driving check"): the camera alone
    steps: 100000
    eval_every: 5000
    val_episodes: 12
    n_envs: 1
    env:
      camera: {supersample: 2}   # rendered at 128 x 128, averaged down to 64 x 64
    algo:
      size: debug        # 2.1M parameters at 64 x 64: 0.97 CPU s per 16 x 32 update on one idle core
      train_ratio: 64    # one 16 x 32 update per 8 env steps: about 11,900 updates, 3.2 h of one core
      actor_lr: 3.0e-4   # as cpu_state: at the recipe's 3e-5 the actor stays uniform over a CPU run
      prefill: 5000      # random steps before learning (default 1,024): more varied data before the actor commits
      prefill_hold: 5    # each prefill action held for 5 decisions (1 s): uniform per-step actions crawl
                         # at 1.0 km/h, held ones move the car (docs/dreamer.md, "Camera driving check")
  demo:                # the README's main job: a few minutes on a CPU (OpenCLIP targets dominate)
    torch_threads: 1
    steps: 1000
    eval_every: 500
    val_episodes: 4
    env:
      camera: {width: 64, height: 64}
    algo:
      size: debug
      deter: 128
      hidden: 128
      units: 128
      stoch: 16
      classes: 16
      batch_size: 8
      batch_length: 32
      prefill: 200
      train_ratio: 32
  debug:               # seconds: smoke tests, on a 32 x 32 camera (the CNN path)
    env:
      observation: camera
      camera: {width: 32, height: 32}
    algo:
      size: debug
      deter: 32
      hidden: 32
      units: 32
      stoch: 4
      classes: 4
      mlp_layers: 1
      head_layers: 1
      cnn_depth: 4
      batch_size: 2
      batch_length: 8
      prefill: 32
      train_ratio: 4
# Overrides for the variants whose class has the attribute true (made from their row of
# dreamer_plugin.variants.VARIANTS), deep-merged after the budgets above.
when:
  sem_proj:          # the variants with the semantic branch size it, and run OpenCLIP without pretrained weights on a CPU
    cpu:
      algo:
        clip_pretrained: null   # randomly initialised OpenCLIP ViT-B-32: no weights can be downloaded here
    cpu_state:         # with --set env.observation=dict --set algo.encoder_keys=state --set algo.decoder_keys=state
      algo:            # the world model is on the state vector; the camera frames feed only OpenCLIP
        clip_pretrained: null
        clip_pipeline: true   # OpenCLIP in a second thread: on 2 cores it overlaps the learner (docs/auxiliaries.md)
    cpu_camera:
      algo:
        clip_pretrained: null   # randomly initialised OpenCLIP ViT-B-32 (set clip_weights for the real one)
        clip_pipeline: true
    demo:
      algo:
        sem_dim: 128
        ctx_dim: 128
        aux_hidden: 128
        adv_hidden: 128
        clip_pretrained: null   # randomly initialised OpenCLIP ViT-B-32 (set clip_weights for the real one)
    debug:
      algo:
        sem_dim: 32
        ctx_dim: 32
        aux_hidden: 32
        adv_hidden: 32
        clip_pretrained: null
