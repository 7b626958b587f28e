"""The registry: builtins, entry-point discovery, policy choice, every budget resolves."""

from importlib import metadata

import gymnasium as gym
import numpy as np
import pytest

from cli import protocol, registry

PAPER_VARIANTS = (
    "dreamer_std",
    "dreamer_aug",
    "dreamer_dann",
    "sem_adv_aux",
    "semsty_noloss",
    "sem_rollout_aux",
    "full_aux",
    "sem_adv_only",
    "policy_sem_noloss",
    "small_grl_sem_policy",
    "large_grl_sem_policy",
)


def test_builtins_and_variants_registered():
    algos = registry.available_algorithms()
    for name in ("ppo", "a2c", "dqn", "sac", "td3", "qrdqn", "recurrent_ppo", *PAPER_VARIANTS):
        assert name in algos, name
    assert algos["ppo"].load().__name__ == "PPO"
    assert algos["recurrent_ppo"].load().__name__ == "RecurrentPPO"
    assert {n: algos[n].ac_input for n in ("sem_adv_aux", "policy_sem_noloss", "ppo")} == {
        "sem_adv_aux": "f_t",
        "policy_sem_noloss": "s_t",
        "ppo": "other",
    }
    assert algos["sem_adv_aux"].display == "Sem+Adv-Aux (Ours)"
    for name in PAPER_VARIANTS:
        assert algos[name].source != "builtin"  # discovered through the entry-point group
        assert algos[name].family == "dreamer"  # all through the package's one entry point


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_continuous_baselines_train_on_continuous_actions(algo):
    cfg = protocol.make_run_config(algo, 2, "cpu")
    assert cfg.env["action"] == "continuous" and cfg.env["observation"] == "state"
    assert cfg.policy == "MlpPolicy" and cfg.display == f"{algo.upper()} (SB3)"
    cls = registry.get_algorithm(algo).load()
    with pytest.raises(protocol.ConfigError, match="does not fit"):
        protocol.make_run_config(algo, 2, "debug", sets=["algo.batch_size=big"])
    venv = protocol.make_training_env(cfg)
    try:
        assert venv.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        model = cls(cfg.policy, venv, seed=0, **{**cfg.algo_kwargs, "learning_starts": 8})
        model.learn(16)
    finally:
        venv.close()
    if algo == "td3":  # the YAML's action_noise_std became SB3's Gaussian exploration noise
        assert list(model.action_noise._sigma) == [0.1, 0.1]


def test_td3_checks_its_noise():
    from cli.td3 import TD3

    env = gym.make("TownGym/Town05-v0", observation="state", action="continuous")
    with pytest.raises(ValueError, match=r"action_noise_std must be a number in \[0, 1\], got -1"):
        TD3("MlpPolicy", env, action_noise_std=-1)
    assert TD3("MlpPolicy", env, action_noise_std=0.0).action_noise is None
    assert "action_noise_std" in registry.constructor_keys(TD3) and "tau" in registry.constructor_keys(TD3)


def test_third_party_entry_point_is_discovered(monkeypatch):
    real = metadata.entry_points

    def fake(**kw):
        eps = list(real(**kw))
        if kw.get("group") == registry.ENTRY_POINT_GROUP:
            eps.append(metadata.EntryPoint("my_a2c", "stable_baselines3:A2C", registry.ENTRY_POINT_GROUP))
            eps.append(metadata.EntryPoint("ppo", "sb3_contrib:QRDQN", registry.ENTRY_POINT_GROUP))
            eps.append(metadata.EntryPoint("broken", "no_such_module:Algo", registry.ENTRY_POINT_GROUP))
        return eps

    monkeypatch.setattr(registry.metadata, "entry_points", fake)
    assert registry.get_algorithm("my_a2c").load().__name__ == "A2C"
    assert registry.get_algorithm("ppo").load().__name__ == "PPO"  # a plugin cannot replace a builtin
    with pytest.raises(registry.RegistryError, match="no_such_module"):
        registry.get_algorithm("broken")


def test_policy_choice():
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO

    img = gym.spaces.Box(0, 255, (64, 64, 3), np.uint8)
    vec = gym.spaces.Box(-1, 1, (28,), np.float32)
    both = gym.spaces.Dict({"camera": img, "state": vec})
    assert [registry.choose_policy(PPO, s) for s in (img, vec, both)] == [
        "CnnPolicy",
        "MlpPolicy",
        "MultiInputPolicy",
    ]
    assert registry.choose_policy(RecurrentPPO, img) == "CnnLstmPolicy"


@pytest.mark.parametrize("algo", sorted(registry.algorithms()))  # an import error fails, not shrinks
def test_every_budget_resolves(algo):
    for budget in registry.budgets(algo):
        cfg = protocol.make_run_config(algo, 2, budget)
        assert cfg.steps >= cfg.eval_every >= 1 and cfg.env_id == "TownGym/SourceTowns-v0"
        assert protocol.RunConfig.from_dict(cfg.to_dict()) == cfg


def test_set_values_are_parsed():
    cfg = protocol.make_run_config(
        "ppo",
        2,
        "debug",
        sets=[
            "algo.learning_rate=1e-4",
            "algo.n_steps=32",
            "env.towns=[Town05]",
            "steps=64",
            "reward_scale=0.5",
        ],
    )
    assert cfg.algo_kwargs["learning_rate"] == 1e-4 and cfg.algo_kwargs["n_steps"] == 32
    assert cfg.env["towns"] == ["Town05"] and cfg.steps == 64 and cfg.reward_scale == 0.5


@pytest.mark.parametrize("algo", ["ppo", "sem_adv_aux"])
def test_paper_budget_renders_512_and_downsamples_to_128(algo):
    from cli import environment

    cfg = protocol.make_run_config(algo, 2, "paper")
    assert cfg.env["camera"] == {"supersample": 4}
    env = environment.make_env(cfg.env_id, cfg.env)
    try:
        cam = env.unwrapped.config.camera
        assert (cam.supersample, cam.width, cam.height) == (4, 128, 128)  # 4 x 4 rays per pixel: 512 x 512
        assert env.observation_space.shape == (128, 128, 3)
    finally:
        env.close()
    # one field of the camera can be set on its own, keeping the budget's others
    cfg = protocol.make_run_config(algo, 2, "paper", sets=["env.camera.width=64", "env.camera.height=64"])
    assert cfg.env["camera"] == {"supersample": 4, "width": 64, "height": 64}
    with pytest.raises(ValueError, match="unknown camera config key"):
        protocol.make_run_config(algo, 2, "paper", sets=["env.camera.supersampel=2"])
    with pytest.raises(protocol.ConfigError, match="env.<camera|ego>.<field>"):
        protocol.make_run_config(algo, 2, "paper", sets=["env.observation.x=1"])


def test_every_paper_budget_sets_the_papers_camera():
    names = [n for n in registry.algorithms() if registry.hyperparams_path(n) is not None]
    assert len(names) >= 16
    for name in names:
        env = registry.resolve_hyperparams(name, "paper")["env"]
        assert env.get("camera", {}).get("supersample") == 4, name


def test_one_file_serves_the_dreamer_variants_with_their_own_differences():
    from dreamer_plugin.variants import VARIANTS

    assert {n: registry.hyperparams_path(n).name for n in PAPER_VARIANTS} == dict.fromkeys(
        PAPER_VARIANTS, "dreamer.yaml"
    )
    assert {registry.algorithms()[n].family for n in PAPER_VARIANTS} == {"dreamer"}
    assert registry.hyperparams_path("ppo").name == "ppo.yaml"
    std, ours = (registry.resolve_hyperparams(n, "debug") for n in ("dreamer_std", "sem_adv_aux"))
    assert ours["algo"] == {**std["algo"], "sem_dim": 32, "ctx_dim": 32, "aux_hidden": 32, "adv_hidden": 32,
                            "clip_pretrained": None}
    assert {k: v for k, v in ours.items() if k != "algo"} == {k: v for k, v in std.items() if k != "algo"}
    budgets = ["paper", "cpu", "cpu_camera", "debug", "cpu_state", "demo"]  # the protocol's, then its own
    assert registry.budgets("sem_adv_aux") == registry.budgets("dreamer_std") == budgets
    for budget in ("cpu", "cpu_state", "cpu_camera"):  # no OpenCLIP weights can be downloaded on a CPU run
        assert registry.resolve_hyperparams("sem_adv_aux", budget)["algo"]["clip_pretrained"] is None
        assert "clip_pretrained" not in registry.resolve_hyperparams("dreamer_std", budget)["algo"]
    assert registry.resolve_hyperparams("sem_adv_aux", "cpu_state")["algo"]["clip_pipeline"] is True
    # the semantic overrides follow the row's sem_proj column, not a list of names
    for name, row in VARIANTS.items():
        algo = registry.resolve_hyperparams(name, "debug")["algo"]
        assert ("sem_dim" in algo) is row.sem_proj, name


class Plain:
    big = False


class Big:
    big = True


FAMILY = {"fam_plain": Plain, "fam_big": Big}


def family_function():
    return dict(FAMILY)


def _ep(name, value):
    return metadata.EntryPoint(name, value, registry.ENTRY_POINT_GROUP)


def test_a_family_entry_point_expands_to_its_members():
    here = __name__
    for value in (f"{here}:FAMILY", f"{here}:family_function"):
        specs = registry.expand_entry_point(_ep("fam", value))
        assert [(s.name, s.target, s.family) for s in specs] == [
            ("fam_plain", f"{here}:Plain", "fam"),
            ("fam_big", f"{here}:Big", "fam"),
        ]
        assert [s.load() for s in specs] == [Plain, Big]
    single = registry.expand_entry_point(_ep("my_a2c", "stable_baselines3:A2C"))  # a third party's class
    assert [(s.name, s.family) for s in single] == [("my_a2c", None)] and single[0].load().__name__ == "A2C"
    broken = registry.expand_entry_point(_ep("broken", "no_such_module:FAMILY"))
    assert [s.name for s in broken] == ["broken"]
    with pytest.raises(registry.RegistryError, match="no_such_module"):
        broken[0].load()
    not_classes = registry.expand_entry_point(_ep("odd", f"{here}:PAPER_VARIANTS"))
    with pytest.raises(registry.RegistryError, match="is a tuple, not a class"):
        not_classes[0].load()


def test_the_package_registers_the_variants_through_one_entry_point():
    import tomllib

    from dreamer_plugin.variants import VARIANTS

    pyproject = tomllib.loads((registry.HYPERPARAMS_DIR.parents[1] / "pyproject.toml").read_text())
    eps = pyproject["project"]["entry-points"][registry.ENTRY_POINT_GROUP]
    assert list(eps) == ["dreamer"]
    specs = registry.expand_entry_point(_ep("dreamer", eps["dreamer"]))
    assert [s.name for s in specs] == list(VARIANTS)
    assert [s.load().variant for s in specs] == list(VARIANTS)
    assert {registry.hyperparams_path(s.name, s).name for s in specs} == {"dreamer.yaml"}


def test_family_file_errors_name_the_file(tmp_path, monkeypatch):
    real = registry.metadata.entry_points

    def fake(**kw):
        eps = list(real(**kw))
        if kw.get("group") == registry.ENTRY_POINT_GROUP:
            eps.append(_ep("fam", f"{__name__}:FAMILY"))
        return eps

    monkeypatch.setattr(registry.metadata, "entry_points", fake)
    monkeypatch.setattr(registry, "HYPERPARAMS_DIR", tmp_path)
    (tmp_path / "protocol.yaml").write_text("defaults: {eval_every: 5}\nbudgets: {debug: {}}\n")
    (tmp_path / "fam.yaml").write_text(
        "defaults: {steps: 10}\nbudgets: {debug: {steps: 9}}\nwhen: {big: {debug: {algo: {units: 64}}}}\n"
    )
    plain = registry.resolve_hyperparams("fam_plain", "debug")
    assert plain == {"steps": 9, "eval_every": 5, "env": {}, "algo": {}}
    assert registry.resolve_hyperparams("fam_big", "debug")["algo"] == {"units": 64}
    (tmp_path / "fam.yaml").write_text("budgets: {debug: {}}\nwhen: {bigg: {debug: {}}}\n")
    with pytest.raises(registry.RegistryError, match=r"fam.yaml: when.bigg: fam_plain's class Plain has no "):
        registry.load_hyperparams("fam_plain")
    (tmp_path / "fam.yaml").write_text("budgets: {debug: {}}\nwhen: {big: {debgu: {}}}\n")
    with pytest.raises(registry.RegistryError, match=r"fam.yaml: when.big overrides unknown .*debgu"):
        registry.load_hyperparams("fam_big")
    with pytest.raises(registry.RegistryError, match=r"file c.yaml.*exist for: fam_big, fam_plain"):
        registry.load_hyperparams("c")
    (tmp_path / "fam_big.yaml").write_text("defaults: {steps: 3}\n")  # a member's own file wins
    assert registry.resolve_hyperparams("fam_big", "debug")["steps"] == 3
    (tmp_path / "fam_big.yaml").write_text("defaults: {}\nvariants: {}\n")
    with pytest.raises(registry.RegistryError, match=r"fam_big.yaml: unknown top-level keys \['variants'\]"):
        registry.load_hyperparams("fam_big")


def test_report_lists_the_variants_in_the_papers_results_order():
    # tab:town3_compact, row by row; then the baselines and the follower, then unknown names
    results = ["sem_adv_aux", "dreamer_aug", "dreamer_dann", "dreamer_std",
               "sem_rollout_aux", "sem_adv_only", "semsty_noloss", "full_aux",
               "policy_sem_noloss", "small_grl_sem_policy", "large_grl_sem_policy"]
    names = ["zz_gone", "follower", "a_gone", "dqn", "ppo", *PAPER_VARIANTS]
    assert registry.report_order(names) == [*results, "ppo", "dqn", "follower", "a_gone", "zz_gone"]
    assert [registry.get_algorithm(n).display for n in results[:2]] == ["Sem+Adv-Aux (Ours)", "Dreamer-Aug"]
