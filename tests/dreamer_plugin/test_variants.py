"""The 11 paper variants: switches against the paper's tables; each trains, saves, loads, evaluates."""

import dataclasses
import pickle
from importlib import metadata
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.evaluation import evaluate_policy

from dreamer_plugin import variants
from dreamer_plugin.config import SIZES
from dreamer_plugin.variants import (
    VARIANT_CLASSES,
    VARIANTS,
    AuxDreamer,
    SemAdvAux,
    variant_class,
    variant_overrides,
)

# tab:variant_summary of the paper, transcribed row by row:
# variant: A/C input, Sem. proj., Ctx., Sem. roll., Base adv., Sem. adv., Ctx town, RGB aug.
PAPER_SWITCHES = """
dreamer_std           f_t No  No  No  No  No  No  No
dreamer_aug           f_t No  No  No  No  No  No  Yes
dreamer_dann          f_t No  No  No  Yes No  No  No
sem_adv_aux           f_t Yes Yes Yes No  Yes No  No
semsty_noloss         f_t Yes Yes No  No  No  No  No
sem_rollout_aux       f_t Yes Yes Yes No  No  No  No
full_aux              f_t Yes Yes Yes No  Yes Yes No
sem_adv_only          f_t Yes Yes No  No  Yes No  No
policy_sem_noloss     s_t Yes Yes No  No  No  No  No
small_grl_sem_policy  s_t Yes Yes Yes No  Yes Yes No
large_grl_sem_policy  s_t Yes Yes Yes No  Yes Yes No
"""

# tab:protocol and "Auxiliary branch implementation": lambda_sem 0.3 for the auxiliary rollout
# variants, 1.0 for the semantic-policy GRL variants, 0 otherwise; lambda_adv 1.0 when adversarial;
# gamma_max 1.0 (DANN, Sem+Adv-Aux, Sem-Adv-Aux, Full-Aux, Large-GRL), 0.1 (Small-GRL), 0 otherwise;
# context-side town loss 1.0 for Full-Aux and the semantic-policy GRL variants.
PAPER_WEIGHTS = {  # lambda_sem, lambda_adv, gamma_max, lambda_ctx_town
    "dreamer_std": (0.0, 0.0, 0.0, 0.0),
    "dreamer_aug": (0.0, 0.0, 0.0, 0.0),
    "dreamer_dann": (0.0, 1.0, 1.0, 0.0),
    "sem_adv_aux": (0.3, 1.0, 1.0, 0.0),
    "semsty_noloss": (0.0, 0.0, 0.0, 0.0),
    "sem_rollout_aux": (0.3, 0.0, 0.0, 0.0),
    "full_aux": (0.3, 1.0, 1.0, 1.0),
    "sem_adv_only": (0.0, 1.0, 1.0, 0.0),
    "policy_sem_noloss": (0.0, 0.0, 0.0, 0.0),
    "small_grl_sem_policy": (1.0, 1.0, 0.1, 1.0),
    "large_grl_sem_policy": (1.0, 1.0, 1.0, 1.0),
}

PAPER_NAMES = {
    "dreamer_std": "Dreamer-Std", "dreamer_aug": "Dreamer-Aug", "dreamer_dann": "Dreamer-DANN",
    "sem_adv_aux": "Sem+Adv-Aux (Ours)", "semsty_noloss": "SemSty-NoLoss",
    "sem_rollout_aux": "Sem-Rollout-Aux",
    "full_aux": "Full-Aux", "sem_adv_only": "Sem-Adv-Aux", "policy_sem_noloss": "Policy-Sem-NoLoss",
    "small_grl_sem_policy": "Small-GRL Semantic Policy", "large_grl_sem_policy": "Large-GRL Semantic Policy",
}


def _paper_rows():
    rows = {}
    for line in PAPER_SWITCHES.strip().splitlines():
        name, ac, *flags = line.split()
        proj, ctx, roll, base, sem, ctown, aug = (f == "Yes" for f in flags)
        l_sem, l_adv, g_max, l_ctx = PAPER_WEIGHTS[name]
        rows[name] = dict(ac_input=ac[0], sem_proj=proj, context=ctx, sem_rollout=roll,
                          adv_input="f" if base else "s" if sem else "none", ctx_town=ctown, augment=aug,
                          lambda_sem=l_sem, lambda_adv=l_adv, gamma_max=g_max, lambda_ctx_town=l_ctx)
    return rows


PAPER = _paper_rows()


def test_there_are_exactly_the_papers_11_variants():
    assert list(VARIANTS) == list(PAPER) == list(VARIANT_CLASSES)
    assert {n: v.paper_name for n, v in VARIANTS.items()} == PAPER_NAMES
    with pytest.raises(ValueError, match="sem_adv_aux"):
        variant_class("ours")


ENTRY_POINT_GROUP = "town_gym.algorithms"


def test_the_family_registers_through_one_entry_point():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    pyproject = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())
    entry_points = pyproject["project"]["entry-points"][ENTRY_POINT_GROUP]
    assert entry_points == {"dreamer": "dreamer_plugin.variants:VARIANT_CLASSES"}
    assert list(VARIANT_CLASSES) == list(VARIANTS)  # one class per row: adding a row adds an algorithm


def test_installed_entry_point_resolves_to_the_variant_classes():
    try:
        metadata.distribution("town-gym")
    except metadata.PackageNotFoundError:
        pytest.skip("town-gym is not installed (pip install -e .)")
    group = metadata.entry_points(group=ENTRY_POINT_GROUP)
    installed = {ep.name: ep for ep in group if ep.dist is not None and ep.dist.name == "town-gym"}
    assert sorted(installed) == ["dreamer"], "stale entry points: reinstall town-gym (pip install -e .)"
    assert installed["dreamer"].load() is VARIANT_CLASSES


def test_the_docstring_table_is_made_from_the_rows():
    table = variants.variant_table().splitlines()
    assert len(table) == 2 + len(VARIANTS) and table[2].startswith("| dreamer_std | Dreamer-Std | f_t | - |")
    ours = "| sem_adv_aux | Sem+Adv-Aux (Ours) | f_t | Y | Y | Y | - | Y | - | - | 0.3 | 1 | 1 | 0 |"
    assert table[5] == ours
    assert variants.__doc__.rstrip().endswith(table[-1])


def test_the_clip_batching_lives_in_the_auxiliary_package():
    from dreamer_plugin.auxiliary.agent import AuxDreamer as Home
    from dreamer_plugin.auxiliary.clip_batches import ClipTargetQueue

    assert AuxDreamer is Home and AuxDreamer.__module__ == "dreamer_plugin.auxiliary.agent"
    assert ClipTargetQueue.__module__ == "dreamer_plugin.auxiliary.clip_batches"
    source = Path(variants.__file__).read_text()
    assert "ThreadPoolExecutor" not in source and "class AuxDreamer" not in source


@pytest.mark.parametrize("name", list(PAPER))
def test_each_variant_class_is_made_from_its_row(name):
    spec, cls = VARIANTS[name], VARIANT_CLASSES[name]
    assert getattr(variants, spec.class_name) is cls and spec.class_name in variants.__all__
    assert (cls.__name__, cls.__module__, cls.variant) == (spec.class_name, "dreamer_plugin.variants", name)
    assert pickle.loads(pickle.dumps(cls)) is cls  # importable by name, as SB3-style load and Ray need
    assert (cls.display_name, cls.ac_input, cls.report_rank) == (PAPER_NAMES[name], f"{spec.ac_input}_t",
                                                                 spec.results_row)
    assert cls.sem_proj is spec.sem_proj  # picks dreamer.yaml's `when: sem_proj` overrides
    assert issubclass(cls, AuxDreamer) and spec.paper_name in cls.__doc__
    assert list(cls.sizes) == list(SIZES)
    for size, values in cls.sizes.items():
        assert values == {**SIZES[size], "return_bootstrap": "slow", **variant_overrides(name)}, size
    assert sorted(v.results_row for v in VARIANTS.values()) == list(range(len(VARIANTS)))


@pytest.mark.parametrize("name", list(PAPER))
def test_switches_match_the_papers_tables(name):
    assert variant_overrides(name) == PAPER[name]


class TownImageEnv(gym.Env):
    """A 32 x 32 camera-like env reporting town_gym's town infos (town sets the image brightness)."""

    def __init__(self, size=32):
        self.observation_space = spaces.Box(0, 255, (size, size, 3), np.uint8)
        self.action_space = spaces.Discrete(5)
        self.size = size

    def _obs(self):
        img = np.full((self.size, self.size, 3), 60 + 100 * self.k, np.uint8)
        img[:, (2 * self.t) % self.size] = 255
        return img

    def _info(self):
        return {"town": ("Town05", "Town06")[self.k], "domain_label": self.k}

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.k, self.t = int(self.np_random.integers(2)), 0
        self.length = int(self.np_random.integers(15, 35))
        return self._obs(), self._info()

    def step(self, action):
        self.t += 1
        return self._obs(), float(action == 1), self.t >= self.length, False, self._info()


# debug size (the learner's CPU size) with a small replay batch and few updates, so 11 variants fit CI
DEBUG = dict(size="debug", batch_size=4, batch_length=16, prefill=64, train_ratio=8, log_every=1,
             clip_pretrained=None, clip_batch_size=64)
STEPS = 256


@pytest.mark.parametrize("name", list(PAPER))
def test_resolved_config_of_each_class_is_its_row(name):
    model = VARIANT_CLASSES[name]("CnnPolicy", TownImageEnv(), seed=0, **DEBUG)
    cfg = dataclasses.asdict(model.cfg)
    assert {k: cfg[k] for k in PAPER[name]} == PAPER[name]
    assert model.cfg.deter == SIZES["debug"]["deter"] and model.cfg.sem_dim == 512
    assert model.cfg.horizons == (1, 2, 3, 4, 5)
    assert model.cfg.ctx_alpha == 0.9 and model.cfg.adv_hidden == 256 and model.cfg.aux_hidden == 512
    # overrides still apply on top of the row's switches
    changed = VARIANT_CLASSES[name]("CnnPolicy", TownImageEnv(), **{**DEBUG, "lambda_adv": 0.5})
    assert changed.cfg.lambda_adv == 0.5
    with pytest.raises(TypeError, match="lamda_sem"):
        VARIANT_CLASSES[name]("CnnPolicy", TownImageEnv(), lamda_sem=0.3)


@pytest.fixture(scope="module")
def clip(make_memo_clip):
    return make_memo_clip(batch_size=64)


def _train_save_load_evaluate(cls, env_fn, policy, tmp_path, clip, steps=STEPS, **kw):
    model = cls(policy, env_fn(), seed=2, **{**DEBUG, **kw})
    if model.auxiliaries is not None and model.auxiliaries.clip_key is not None:
        model.auxiliaries.set_embedder(clip)
    model.learn(steps)
    assert model.num_timesteps >= steps and model._n_updates > 0
    metrics = model.last_metrics
    assert np.isfinite(metrics["loss_model"])
    cfg = model.cfg
    if cfg.sem_rollout:
        assert np.isfinite(metrics["aux/sem"]) and "aux/loss_sem" in metrics
    if cfg.adversarial:
        assert 0.0 <= metrics["aux/adv_acc"] <= 1.0 and metrics["aux/gamma"] > 0.0
        assert "aux/probe_acc" in metrics
    if cfg.ctx_town:
        assert "aux/ctx_town_acc" in metrics
    path = tmp_path / cls.variant
    model.save(path)
    loaded = cls.load(path, env=env_fn())
    assert loaded.cfg == model.cfg and type(loaded) is cls
    obs = model.get_env().reset()
    start = np.ones(model.get_env().num_envs, bool)
    torch.manual_seed(0)
    a1, _ = model.predict(obs, episode_start=start, deterministic=True)
    torch.manual_seed(0)
    a2, _ = loaded.predict(obs, episode_start=start, deterministic=True)
    assert np.array_equal(a1, a2)
    mean, _ = evaluate_policy(loaded, loaded.get_env(), n_eval_episodes=2)
    assert np.isfinite(mean)


@pytest.mark.parametrize("name", list(PAPER))
def test_variant_trains_saves_loads_and_evaluates_on_camera_frames(name, tmp_path, clip):
    _train_save_load_evaluate(VARIANT_CLASSES[name], TownImageEnv, "CnnPolicy", tmp_path, clip)


def _source_towns():
    import town_gym  # noqa: F401  (registers the ids; an env regression fails the test)

    # short episodes keep the evaluation episodes of an untrained policy short
    env = gym.make("TownGym/SourceTowns-v0", observation="camera", max_episode_steps=100)
    env.reset(seed=0)
    return env


# On the real environment every OpenCLIP frame is new (about 6-18 frames/s on this 2-core CPU), so
# the default suite runs the paper's method (camera, OpenCLIP, town labels) and the semantic-policy
# input there; `pytest -m slow` runs all 11 (the camera-frame test above runs all 11 by default).
_ON_TOWNS_DEFAULT = ("sem_adv_aux", "policy_sem_noloss")


@pytest.mark.parametrize("name", [n if n in _ON_TOWNS_DEFAULT else pytest.param(n, marks=pytest.mark.slow)
                                  for n in PAPER])
def test_variant_trains_on_source_towns(name, tmp_path, clip):
    _train_save_load_evaluate(VARIANT_CLASSES[name], _source_towns, "CnnPolicy", tmp_path, clip)


def test_aux_dreamer_without_switches_is_the_plain_learner():
    model = AuxDreamer("CnnPolicy", TownImageEnv(), seed=0, **DEBUG)
    assert model.auxiliaries is None
    assert SemAdvAux.display_name == "Sem+Adv-Aux (Ours)"


def _weights(module, skip=()):
    return {k: v.detach().clone() for k, v in module.state_dict().items() if not k.startswith(skip)}


def _same(a, b):
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_initial_weights_do_not_depend_on_the_variant():
    """For one seed the world model, actor and critic start equal in all 11 variants; every
    auxiliary branch draws from its own stream, so it too starts equal wherever it exists."""
    models = {name: cls("CnnPolicy", TownImageEnv(), seed=3, **DEBUG) for name, cls in VARIANT_CLASSES.items()
              }
    ref = models["dreamer_std"].policy
    ref_wm = _weights(ref.wm, skip=("terms.",))
    assert any(k.startswith(("cnn.", "rssm.", "reward_head.", "cont_head.", "cnn_dec.")) for k in ref_wm)
    by_input = {}
    branches = {}
    for name, model in models.items():
        pol = model.policy
        assert _same(_weights(pol.wm, skip=("terms.",)), ref_wm), name
        # actor and critic: equal among the variants whose input has the same size (f_t or s_t)
        ac = _weights(pol.ac, skip=("retnorm.",))
        first = by_input.setdefault(model.cfg.ac_input, (name, ac))
        assert _same(ac, first[1]), (name, first[0])
        aux = model.auxiliaries
        for branch in ("p_sem", "m_ctx", "q_heads", "adversary", "ctx_town_head"):
            mod = None if aux is None else getattr(aux, branch)
            if mod is None:
                continue
            w = _weights(mod)
            first = branches.setdefault((branch, tuple((k, v.shape) for k, v in w.items())), (name, w))
            assert _same(w, first[1]), (branch, name, first[0])
    assert set(by_input) == {"f", "s"}
    assert {b for b, _ in branches} == {"p_sem", "m_ctx", "q_heads", "adversary", "ctx_town_head"}
    # a different seed gives different weights (the streams do follow the seed)
    other = VARIANT_CLASSES["sem_adv_aux"]("CnnPolicy", TownImageEnv(), seed=4, **DEBUG)
    assert not _same(_weights(other.policy.wm, skip=("terms.",)), ref_wm)
    assert not _same(_weights(other.auxiliaries.p_sem), _weights(models["sem_adv_aux"].auxiliaries.p_sem))


def test_semsty_noloss_trains_exactly_like_dreamer_std():
    """P_sem and M_ctx of semsty_noloss get no gradient and feed nothing (docs/auxiliaries.md):
    with the variant-independent initialisation its learner follows dreamer_std's bit for bit."""
    models = {}
    for name in ("dreamer_std", "semsty_noloss"):
        models[name] = VARIANT_CLASSES[name]("CnnPolicy", TownImageEnv(), seed=2, **DEBUG)
        models[name].learn(200)
    std, noloss = (models[n].policy.state_dict() for n in ("dreamer_std", "semsty_noloss"))
    noloss = {k: v for k, v in noloss.items() if not k.startswith("wm.terms.")}
    assert models["dreamer_std"]._n_updates > 10
    assert _same(std, noloss)
    assert models["semsty_noloss"].auxiliaries.p_sem is not None
