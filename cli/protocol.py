"""The paper's training protocol: source-town training, periodic validation, checkpoint selection.

Every ``eval_every`` environment steps (10K in the paper) the current model is saved and driven on
``val_episodes`` (20) fixed closed-loop validation episodes drawn from the *source* towns' route
pools (towns alternate Town05/Town06, routes uniform, by a generator seeded with
:data:`VALIDATION_SEED`). The selected checkpoint has the highest validation success; ties go to
the lower collision rate (collision events per km over the validation episodes), then to the
earlier checkpoint. Every validation is one row of ``selection.csv``.

Every episode of the protocol (training, validation, held-out evaluation) starts from a seeded
perturbation of its route's start pose (:data:`START_NOISE`, written into the run's ``env``
settings, so ``config.yaml`` records it and ``--set env.start_lateral_noise=0`` etc. turns it
off), and validation samples the policy's actions (seeded per episode, like the held-out
evaluation; ``--set deterministic_validation=true`` takes the mode instead). Without both, the
simulator has no noise and every episode of a route would be the same episode.

Held-out towns never enter training or selection: the training and validation environments are
built only on source towns, every reset is checked by :class:`SourceTownsOnly`, and a held-out
town in a validation list raises :class:`~cli.environment.HeldOutTownError`.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from cli import environment, registry, resume
from cli.checks import ConfigError, check_algo_kwargs, check_device, check_sb3_image_size, check_seed
from cli.evaluation import EpisodeSpec, ModelActor, aggregate, run_episodes
from cli.rundir import (
    ENV_DEFAULTS_BEFORE,
    RunDir,
    RunFileError,
    atomic_write_csv,
    atomic_write_json,
    atomic_write_yaml,
    read_run_file,
)
from cli.runtime import set_torch_threads

#: Seed of the generator that draws the source-town validation episodes.
VALIDATION_SEED = 10101

#: The protocol's start-pose perturbation (uniform half-widths; ``town_gym.config.EnvConfig``):
#: lateral 0.3 m, longitudinal 2.0 m along the route's first lane, heading 0.1 rad (5.7 deg).
#: Chosen so that the car always starts wholly inside its 3.5 m lane: the worst case puts a
#: corner of the 4.72 x 2.09 m box 0.3 + 1.045 cos(0.1) + 2.36 sin(0.1) = 1.58 m from the lane
#: centre, short of the 1.75 m marking, so no start straddles a marking (no lane invasion or
#: wrong lane at reset) and the heading stays far inside the route validator's 15 deg; 2 m is
#: 0.4 s of driving at the reward's 5 m/s target. Small enough to keep each route the same task,
#: large enough that a deterministic policy meets a different episode every time.
START_NOISE: Mapping[str, float] = MappingProxyType(
    {"start_lateral_noise": 0.3, "start_longitudinal_noise": 2.0, "start_heading_noise": 0.1}
)

SELECTION_FIELDS = [
    "step",
    "episodes",
    "successes",
    "success_pct",
    "collisions",
    "distance_km",
    "collisions_per_km",
    "lane_invasions_per_100m",
    "mean_speed_kmh",
    "mean_return",
    "terminations",
    "best",
    "wall_s",
]
SELECTION_RULE = (
    "highest mean source-validation success; ties broken by lower collisions/km, then the earlier checkpoint"
)


# --------------------------------------------------------------------------------------------
# configuration


@dataclass(frozen=True)
class RunConfig:
    """Resolved configuration of one training run (saved as ``config.yaml``).

    Attributes:
        algo: registry name.
        seed: training seed (the paper uses 2, 3, 4, 5, 6).
        budget: the run budget(s) of the algorithm's hyperparameters, comma-separated and merged
            left to right (``cpu_camera``, ``cpu,debug``; :func:`cli.registry.resolve_hyperparams`).
            A ``config.yaml`` written before budgets were named so records it as ``preset``.
        steps: training budget in environment steps.
        eval_every: environment steps between validations.
        val_episodes: validation episodes per validation.
        n_envs: parallel training environments (DummyVecEnv).
        device: torch device ("auto" picks CUDA when present).
        env_id: the training environment (always the source-town pool).
        env: keyword arguments of every environment of this run.
        algo_kwargs: keyword arguments of the algorithm's constructor.
        policy: policy name passed to the constructor.
        display: report label.
        ac_input: actor-critic input ("f_t", "s_t", "other") for the report's grouping.
        keep_all_checkpoints: keep every validation checkpoint (default: only the best and latest).
        validation_seed: seed of the validation episode list.
        torch_threads: CPU threads for torch in this run's processes (0: torch's default), set
            by the CLI before it builds or loads a model (the algorithms never set it). On a
            shared CPU, 1 avoids thread contention that makes small networks many times slower.
        reward_scale: factor on the reward the learner sees during training (SB3 baselines use
            0.01: the paper's reward reaches hundreds per step, which swamps their value
            losses), passed to the training envs as ``EnvConfig.reward_scale``
            (:func:`training_env_kwargs`); the training logs' returns are in those units.
            Validation, selection and evaluation use envs built from ``env`` alone: the paper's
            units unless ``env.reward_scale`` is set too.
        deterministic_validation: validate with the policy's mode instead of sampled actions
            (default False: sampled and seeded per episode, like ``town-gym eval``).
    """

    algo: str
    seed: int
    budget: str
    steps: int
    eval_every: int
    val_episodes: int
    n_envs: int
    device: str
    env_id: str
    env: Mapping[str, Any] = field(default_factory=dict)
    algo_kwargs: Mapping[str, Any] = field(default_factory=dict)
    policy: str = "MlpPolicy"
    display: str = ""
    ac_input: str = "other"
    keep_all_checkpoints: bool = False
    validation_seed: int = VALIDATION_SEED
    torch_threads: int = 0
    reward_scale: float = 1.0
    deterministic_validation: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Plain-data view (for YAML)."""
        d = asdict(self)
        d["env"], d["algo_kwargs"] = dict(self.env), dict(self.algo_kwargs)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunConfig:
        """Rebuild from :meth:`to_dict` output, rejecting unknown keys.

        A config of a run made before budgets were named records its budget as ``preset``; it
        reads as the same run.
        """
        if "preset" in d:
            if "budget" in d:
                raise ConfigError("config has both 'budget' and its old name 'preset'; keep 'budget' only")
            d = {("budget" if k == "preset" else k): v for k, v in d.items()}
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ConfigError(f"unknown config keys {sorted(unknown)}; valid: {', '.join(sorted(names))}")
        return cls(**d)


def parse_value(text: str) -> Any:
    """Parse a ``--set`` value: int, float, bool, null, list/dict (YAML flow), else the string."""
    import yaml

    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(v, str):
        try:
            return float(text)
        except ValueError:
            return v
    return v


def make_run_config(
    algo: str,
    seed: int,
    budget: str | Sequence[str] = "paper",
    steps: int | None = None,
    eval_every: int | None = None,
    val_episodes: int | None = None,
    device: str = "auto",
    sets: Sequence[str] = (),
) -> RunConfig:
    """Resolve a run's configuration: the YAMLs' defaults, the budgets, explicit options, then ``--set``.

    ``budget`` names one budget or several (``"cpu,debug"`` or ``["cpu", "debug"]``), merged left
    to right (:func:`cli.registry.resolve_hyperparams`).

    ``--set`` keys: ``algo.<constructor kwarg>``, ``env.<environment kwarg>`` (a nested
    ``env.camera.<field>`` or ``env.ego.<field>`` sets one field of that sub-config), or a
    protocol key (``steps``, ``eval_every``, ``val_episodes``, ``n_envs``,
    ``keep_all_checkpoints``, ``deterministic_validation``). The environment starts from
    :data:`START_NOISE`, under the YAML's ``env`` and ``--set``.

    Raises:
        registry.RegistryError: unknown algorithm or budget.
        ConfigError: malformed or unknown ``--set`` key, or a held-out town in the environment.
    """
    check_seed(seed)
    check_device(device)
    spec = registry.get_algorithm(algo)
    cls = spec.load()
    budgets = registry.parse_budgets(budget)
    hp = registry.resolve_hyperparams(algo, budgets)
    algo_kwargs = dict(hp.get("algo") or {})
    env_kwargs = {**START_NOISE, **dict(hp.get("env") or {})}
    proto = {k: hp[k] for k in registry.PROTOCOL_KEYS if k in hp}
    proto.setdefault("keep_all_checkpoints", False)
    proto.setdefault("torch_threads", 0)
    proto.setdefault("reward_scale", 1.0)
    proto.setdefault("deterministic_validation", False)
    # Valid --set algo keys: the constructor's and the YAML's (the YAML's are not checked against it here).
    valid_algo = sorted(set(registry.constructor_keys(cls)) | set(algo_kwargs))
    _apply_sets(sets, algo_kwargs, valid_algo, env_kwargs, proto)
    for k, v in (("steps", steps), ("eval_every", eval_every), ("val_episodes", val_episodes)):
        if v is not None:
            proto[k] = v
    record_changed_defaults(env_kwargs)
    environment.check_training_env_kwargs(env_kwargs)
    _check_protocol_keys(proto)
    check_algo_kwargs(cls, algo_kwargs, f"{algo} (budget {','.join(budgets)!r} with --set)")
    env_probe = environment.make_env(environment.SOURCE_ENV_ID, env_kwargs, training=True)
    try:
        policy = registry.choose_policy(cls, env_probe.observation_space)
        if spec.source == "builtin":  # SB3's own networks (a plugin builds its encoders itself)
            check_sb3_image_size(env_probe.observation_space, policy, algo_kwargs)
    finally:
        env_probe.close()
    return RunConfig(
        algo=algo,
        seed=int(seed),
        budget=",".join(budgets),
        steps=int(proto["steps"]),
        eval_every=int(proto["eval_every"]),
        val_episodes=int(proto["val_episodes"]),
        n_envs=int(proto["n_envs"]),
        device=device,
        env_id=environment.SOURCE_ENV_ID,
        env=env_kwargs,
        algo_kwargs=algo_kwargs,
        policy=policy,
        display=spec.display,
        ac_input=spec.ac_input,
        keep_all_checkpoints=proto["keep_all_checkpoints"],
        torch_threads=int(proto["torch_threads"]),
        reward_scale=_positive_float("reward_scale", proto["reward_scale"]),
        deterministic_validation=_flag("deterministic_validation", proto["deterministic_validation"]),
    )


@dataclass(frozen=True)
class SetItem:
    """One parsed ``--set KEY=VALUE`` item.

    Attributes:
        key: the key, stripped (``env.camera.width``).
        section: the part before the first dot (``algo``, ``env``, ...); None for an undotted key.
        name: the part after the first dot (``camera.width``); the whole key when undotted.
        value: the value, parsed by :func:`parse_value`.
    """

    key: str
    section: str | None
    name: str
    value: Any


def parse_set(item: str) -> SetItem | None:
    """Parse one ``--set`` item; None when it has no ``=`` or no key (the caller says what it takes)."""
    key, sep, raw = item.partition("=")
    key = key.strip()
    if not sep or not key:
        return None
    section, dot, name = key.partition(".")
    return SetItem(key, section if dot else None, name if dot else key, parse_value(raw))


def _apply_sets(
    sets: Sequence[str],
    algo_kwargs: dict[str, Any],
    valid_algo: Sequence[str],
    env_kwargs: dict[str, Any],
    proto: dict[str, Any],
) -> None:
    """Apply a run's ``--set`` items to its algorithm, environment and protocol settings in place."""
    for item in sets:
        s = parse_set(item)
        if s is None:
            raise ConfigError(f"--set expects key=value, got {item!r}")
        if s.section == "algo":
            if s.name not in valid_algo:
                raise ConfigError(
                    f"unknown --set key {s.key!r}; valid algo keys: "
                    + ", ".join("algo." + k for k in valid_algo)
                )
            algo_kwargs[s.name] = s.value
        elif s.section == "env":
            environment.set_env_key(env_kwargs, s.name, s.value)
        elif s.section is None and s.key in proto or s.key in registry.PROTOCOL_KEYS:
            proto[s.key] = s.value
        else:
            valid = [
                *registry.PROTOCOL_KEYS,
                "keep_all_checkpoints",
                "deterministic_validation",
                "algo.<key>",
                "env.<key>",
            ]
            raise ConfigError(f"unknown --set key {s.key!r}; valid: {', '.join(valid)}")


def _check_protocol_keys(proto: Mapping[str, Any]) -> None:
    """Reject protocol settings of the wrong type: counts must be integers, flags booleans."""
    for k in ("steps", "eval_every", "val_episodes", "n_envs", "torch_threads"):
        low = 0 if k == "torch_threads" else 1
        if not isinstance(proto.get(k), (int, float)) or int(proto[k]) < low or int(proto[k]) != proto[k]:
            raise ConfigError(f"{k} must be an integer >= {low}, got {proto.get(k)!r}")
    if not isinstance(proto["keep_all_checkpoints"], bool):
        raise ConfigError(
            f"keep_all_checkpoints must be true or false, got {proto['keep_all_checkpoints']!r}"
        )


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return value


def _positive_float(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ConfigError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def record_changed_defaults(env_kwargs: dict[str, Any]) -> None:
    """Write every key of :data:`~cli.rundir.ENV_DEFAULTS_BEFORE` into a new run's ``env`` settings.

    A key not set by the YAML or ``--set`` gets the environment's current default, so the run's
    ``config.yaml`` says which value it ran with (``env.map: carla``) and reads the same after
    the default changes again.
    """
    for k in ENV_DEFAULTS_BEFORE:
        env_kwargs.setdefault(k, environment.env_default(k))


def apply_env_sets(env_kwargs: dict[str, Any], sets: Sequence[str], who: str) -> dict[str, Any]:
    """Apply ``--set env.<key>=value`` items to ``env_kwargs`` in place (any other key is an error).

    Args:
        env_kwargs: environment settings to change.
        sets: the ``KEY=VALUE`` items.
        who: the command or actor that takes only env keys, for the message.

    Returns:
        The items applied, ``{"<key>": value}`` in the order given (``"camera.width"`` for a
        nested key).

    Raises:
        ConfigError: an item that is not ``env.<key>=value`` or names an unknown key.
    """
    applied: dict[str, Any] = {}
    for item in sets:
        s = parse_set(item)
        if s is None or s.section != "env":
            raise ConfigError(
                f"{who} takes only env.<key> --set keys, got {item!r}; valid: "
                + ", ".join("env." + k for k in environment.env_config_keys())
            )
        environment.set_env_key(env_kwargs, s.name, s.value)
        applied[s.name] = s.value
    return applied


def follower_config(seed: int = 0, sets: Sequence[str] = ()) -> RunConfig:
    """Configuration of a run directory for the privileged route follower (no training).

    Only ``env.<environment kwarg>`` ``--set`` keys apply (the follower has no hyperparameters);
    the evaluation then runs with those environment settings.

    Raises:
        ConfigError: a ``--set`` key other than ``env.<key>``, or an invalid environment setting.
    """
    check_seed(seed)
    env_kwargs: dict[str, Any] = dict(START_NOISE)
    apply_env_sets(env_kwargs, sets, "the follower")
    record_changed_defaults(env_kwargs)
    environment.check_training_env_kwargs(env_kwargs)
    # invalid values fail here, before any file
    environment.make_env(environment.SOURCE_ENV_ID, env_kwargs).close()
    return RunConfig(
        algo=registry.FOLLOWER,
        seed=int(seed),
        budget="none",
        steps=0,
        eval_every=1,
        val_episodes=1,
        n_envs=1,
        device="cpu",
        env_id=environment.SOURCE_ENV_ID,
        env=env_kwargs,
        algo_kwargs={},
        policy="privileged",
        display=registry.DISPLAY_NAMES[registry.FOLLOWER],
        ac_input="other",
    )


# --------------------------------------------------------------------------------------------
# validation and selection


def validation_episodes(n: int, seed: int = VALIDATION_SEED) -> list[EpisodeSpec]:
    """The fixed source-town validation list: towns alternate, routes uniform per town."""
    rng = np.random.default_rng(seed)
    srcs = environment.source_towns()
    out = []
    for i in range(n):
        town = srcs[i % len(srcs)]
        rts = environment.routes(town)
        out.append(EpisodeSpec(town, rts[int(rng.integers(len(rts)))], int(rng.integers(0, 2**31 - 1))))
    check_source_only(out)
    return out


def check_source_only(specs: Sequence[EpisodeSpec]) -> None:
    """Raise :class:`~cli.environment.HeldOutTownError` if any episode is in a held-out town."""
    for s in specs:
        environment.assert_source_town(s.town, "validation")


def termination_counts(records: Iterable[Mapping[str, Any]]) -> str:
    """How the episodes ended, most frequent first: ``"goal 7, off_road 3, timeout 2"``.

    The validation row's ``terminations`` column: a run whose success stays at 0 % says here whether
    its car leaves the road, stops (``low_speed``) or runs out of time.
    """
    counts = Counter(str(r["termination"]) for r in records)
    return ", ".join(f"{mode} {n}" for mode, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def is_better(candidate: Mapping[str, float], best: Mapping[str, float] | None) -> bool:
    """The selection rule: higher success, then lower collisions/km (equal: keep the earlier)."""
    if best is None:
        return True
    if candidate["success_pct"] != best["success_pct"]:
        return candidate["success_pct"] > best["success_pct"]
    return candidate["collisions_per_km"] < best["collisions_per_km"]


class SourceTownsOnly(gym.Wrapper):
    """Refuses any episode in a held-out town (the enforcement point of the protocol)."""

    def reset(self, **kwargs):  # noqa: D102
        opts = kwargs.get("options") or {}
        if "town" in opts:
            environment.assert_source_town(opts["town"], "training/selection")
        obs, info = self.env.reset(**kwargs)
        environment.assert_source_town(environment.current_town(info), "training/selection")
        return obs, info


class ValidationCallback(BaseCallback):
    """SB3 callback: every ``eval_every`` steps save a checkpoint, validate it and update the selection.

    Validation runs at the first rollout boundary at or after each multiple of ``eval_every``
    (SB3 calls ``on_rollout_start`` after the update of the previous rollout; DreamerV3 once per
    env step), so a checkpoint holds the weights after every update its steps paid for, and a
    resume continues exactly there (:mod:`cli.resume`). For PPO with ``n_steps * n_envs`` not
    dividing ``eval_every`` the step is the next multiple of the rollout length.

    Args:
        run_dir: the run directory.
        cfg: the run configuration.
        rows: selection rows of earlier validations (resume), oldest first.
        echo: prints one line per validation.
    """

    def __init__(
        self,
        run_dir: RunDir,
        cfg: RunConfig,
        rows: list[dict[str, Any]] | None = None,
        echo: Callable[[str], None] | None = None,
    ):
        super().__init__(verbose=0)
        self.rd, self.cfg, self.echo = run_dir, cfg, echo
        self.rows = list(rows or [])
        self.specs = validation_episodes(cfg.val_episodes, cfg.validation_seed)
        self.val_env: gym.Env | None = None
        # wall_s counts from the run's start: a resumed process goes on from its checkpoint's row
        self.t0 = time.time() - (float(self.rows[-1]["wall_s"]) if self.rows else 0.0)
        done = [int(r["step"]) for r in self.rows]
        self.last_step = max(done) if done else 0
        self.next_eval = (self.last_step // cfg.eval_every + 1) * cfg.eval_every

    def _on_training_start(self) -> None:
        self.val_env = make_validation_env(self.cfg)

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self.next_eval:
            self.validate(self.num_timesteps)
            self.next_eval = (self.num_timesteps // self.cfg.eval_every + 1) * self.cfg.eval_every

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self.num_timesteps > self.last_step:
            self.validate(self.num_timesteps)
        if self.val_env is not None:
            self.val_env.close()

    def best_row(self) -> dict[str, Any] | None:
        """The currently selected validation row (among the rows whose checkpoint still exists)."""
        best = None
        for r in self.rows:
            if not self.rd.checkpoint(int(r["step"])).is_file():
                continue
            cand = {
                "success_pct": float(r["success_pct"]),
                "collisions_per_km": float(r["collisions_per_km"]),
            }
            if best is None or is_better(
                cand,
                {
                    "success_pct": float(best["success_pct"]),
                    "collisions_per_km": float(best["collisions_per_km"]),
                },
            ):
                best = r
        return best

    def validate(self, step: int) -> dict[str, Any]:
        """Save the checkpoint of ``step``, run the validation episodes, log and select."""
        assert self.val_env is not None
        resume.save_checkpoint(self.rd, step, self.model)
        self.rd.discard_replaced()  # the run an --overwrite replaced: the new one has its first checkpoint
        actor = ModelActor(self.model, deterministic=self.cfg.deterministic_validation)
        recs = run_episodes(self.val_env, actor, self.specs)
        agg = aggregate(recs)
        row = {
            "step": step,
            **{k: agg[k] for k in SELECTION_FIELDS if k in agg},
            "terminations": termination_counts(recs),
            "wall_s": time.time() - self.t0,
        }
        self.rows.append(row)
        best = self.best_row()
        for r in self.rows:
            r["best"] = int(r is best)
        atomic_write_csv(self.rd.selection_csv, self.rows, SELECTION_FIELDS)
        write_selection(self.rd, best, final=False)
        self._prune(best)
        self.last_step = step
        for k in ("success_pct", "collisions_per_km", "mean_return", "mean_speed_kmh"):
            self.logger.record(f"val/{k}", float(agg[k]))
        self.logger.record("val/best_step", int(best["step"]))
        self.logger.dump(step)
        if self.echo:
            self.echo(
                f"[val] step {step}: success {agg['success_pct']:.1f}% "
                f"({agg['successes']}/{agg['episodes']}), collisions/km {agg['collisions_per_km']:.2f}, "
                f"return {agg['mean_return']:.1f}; ended by {row['terminations']}; best step {best['step']}"
            )
        return row

    def _prune(self, best: Mapping[str, Any]) -> None:
        """Remove every checkpoint but the selected and the latest, and the replay chunks none lists."""
        if self.cfg.keep_all_checkpoints:
            return
        keep = {int(best["step"]), int(self.rows[-1]["step"])}
        for s in self.rd.checkpoint_steps():
            if s not in keep:
                self.rd.remove_checkpoint(s)
        resume.prune_replay(self.rd)


def write_selection(rd: RunDir, best: Mapping[str, Any], final: bool) -> None:
    """Write ``selection.json`` for the selected row."""
    atomic_write_json(
        rd.selection_json,
        {
            "selected_step": int(best["step"]),
            "checkpoint": str(rd.checkpoint(int(best["step"])).relative_to(rd.root)),
            "success_pct": float(best["success_pct"]),
            "collisions_per_km": float(best["collisions_per_km"]),
            "rule": SELECTION_RULE,
            "final": final,
        },
    )


# --------------------------------------------------------------------------------------------
# environments


def make_validation_env(cfg: RunConfig | Mapping[str, Any]) -> gym.Env:
    """A single source-town environment for validation episodes."""
    env_kwargs = cfg.env if isinstance(cfg, RunConfig) else cfg["env"]
    return SourceTownsOnly(environment.make_env(environment.SOURCE_ENV_ID, env_kwargs))


def training_env_kwargs(cfg: RunConfig) -> dict[str, Any]:
    """The training envs' keyword arguments: the run's env with the protocol's ``reward_scale`` on top.

    The env scales its reward itself (``EnvConfig.reward_scale``); validation and evaluation envs
    are built from ``cfg.env`` alone, so they return the paper's units.
    """
    env = dict(cfg.env)
    scale = float(env.get("reward_scale", 1.0)) * cfg.reward_scale
    if scale != 1.0:
        env["reward_scale"] = scale
    return env


def make_training_env(cfg: RunConfig):
    """The vectorised source-town training environment (DummyVecEnv, each env checked by SourceTownsOnly)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def factory(i: int):
        def _make():
            env = SourceTownsOnly(environment.make_env(cfg.env_id, training_env_kwargs(cfg), training=True))
            env = Monitor(env)  # the training logs' episode returns are the learner's (scaled) ones
            env = resume.EpisodeLog(env)  # outermost: it sees every reset and action
            env.reset(seed=cfg.seed * 1000 + i)
            return env

        return _make

    environment.assert_source_env(cfg.env_id)
    venv = DummyVecEnv([factory(i) for i in range(cfg.n_envs)])
    venv.seed(cfg.seed * 1000)
    return venv


# --------------------------------------------------------------------------------------------
# training


def prepare_run_dir(root: Path, cfg: RunConfig, overwrite: bool = False) -> RunDir:
    """Create the run directory and write its resolved config.

    With ``overwrite`` the run already there is moved aside (:meth:`RunDir.set_aside`): the first
    checkpoint of the new run deletes it (:class:`ValidationCallback`), a failure before that puts
    it back (:meth:`RunDir.restore_replaced`, called by ``town-gym train``).

    Raises:
        FileExistsError: when ``root`` already holds a run and ``overwrite`` is false.
        ValueError: ``overwrite`` and ``root`` is not a run directory or holds other runs.
    """
    rd = RunDir(Path(root))
    if rd.config.exists() and not overwrite:
        raise FileExistsError(
            f"{root} already holds a run; use --resume to continue it or pick another --out"
        )
    if overwrite:
        rd.set_aside()
    rd.root.mkdir(parents=True, exist_ok=True)
    atomic_write_yaml(rd.config, cfg.to_dict())
    rd.set_status("configured")
    return rd


def read_config(rd: RunDir) -> RunConfig:
    """The run's ``config.yaml`` as a :class:`RunConfig`, its protocol keys and device checked.

    Raises:
        RunFileError: the file is unreadable, or a key is unknown or of the wrong type (the
            message names the file and the key, ``steps must be an integer >= 1, got 'lots'``).
    """

    def parse(_: Path) -> RunConfig:
        cfg = RunConfig.from_dict(rd.read_config())
        _check_protocol_keys(asdict(cfg))
        _flag("deterministic_validation", cfg.deterministic_validation)
        _positive_float("reward_scale", cfg.reward_scale)
        check_device(cfg.device, "device")
        return cfg

    return read_run_file(
        rd.config, parse, "run config", "restore it or start afresh with `town-gym train --overwrite`"
    )


def reselect(rd: RunDir, echo: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Select again among the validated checkpoints that still exist (the selected one was deleted).

    Writes ``selection.json`` (final) and sets the run back to ``trained``: an evaluation of the
    lost checkpoint no longer stands for the run.

    Returns:
        The new ``selection.json`` content.

    Raises:
        RunFileError: no validated checkpoint is left.
    """
    lost = rd.selected_checkpoint()[0]
    have = set(rd.checkpoint_steps())
    best = None
    for r in rd.read_selection_rows():
        if int(r["step"]) in have:
            cand = {k: float(r[k]) for k in ("success_pct", "collisions_per_km")}
            if best is None or is_better(cand, {k: float(best[k]) for k in cand}):
                best = r
    if best is None:
        raise RunFileError(
            f"{rd.selection_json}: the selected checkpoint {lost} is missing and no validated checkpoint "
            "is left; retrain with `town-gym train --overwrite`"
        )
    write_selection(rd, best, final=True)
    rd.set_status("trained", steps=int(rd.read_config()["steps"]), reselected=True)
    if echo:
        echo(
            f"{lost} is missing: selected step {best['step']} among the remaining checkpoints "
            f"({', '.join(f'step_{s}' for s in sorted(have))}); evaluate it with `town-gym eval {rd.root}`"
        )
    return json.loads(rd.selection_json.read_text())


def train(rd: RunDir, progress_bar: bool = True, echo: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Train (or resume) the run in ``rd`` to its budget and finalise the selection.

    Resuming loads the latest complete ``step_<N>.zip`` and the ``selection.csv`` rows up to N,
    then trains the remaining ``steps - N`` environment steps. A process killed while validating N
    leaves the checkpoint without its row; the resumed run validates N again before it trains on.

    Returns:
        The ``selection.json`` content.
    """
    from stable_baselines3.common.logger import configure

    cfg = read_config(rd)
    if cfg.algo == registry.FOLLOWER:
        raise ConfigError("the route follower needs no training; use `town-gym eval --follower`")
    cls = registry.get_algorithm(cfg.algo).load()
    set_torch_threads(cfg.torch_threads)
    resume.remove_leftovers(rd)  # a killed run's temporaries and half-written checkpoints
    steps_done = rd.checkpoint_steps()
    rows: list[dict[str, Any]] = []
    log_dir = rd.logs
    venv = make_training_env(cfg)
    try:
        if steps_done and rd.selection_csv.is_file():
            start = steps_done[-1]
            rows = [r for r in rd.read_selection_rows() if int(r["step"]) <= start]
            model = resume.load_checkpoint(rd, start, cls, venv, cfg.device, echo)
            log_dir = rd.resume_logs(start)
            if echo:
                echo(f"resuming {rd.root} from step {start}")
        else:
            start = 0
            model = cls(cfg.policy, venv, seed=cfg.seed, device=cfg.device, **dict(cfg.algo_kwargs))
    except BaseException:
        venv.close()
        raise
    model.set_logger(configure(str(log_dir), ["csv", "tensorboard"]))
    rd.set_status("training", from_step=start, device=str(model.device))
    cb = ValidationCallback(rd, cfg, rows=rows, echo=echo)
    remaining = cfg.steps - start
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=cb,
                progress_bar=progress_bar,
                reset_num_timesteps=start == 0,
            )
        elif cb.last_step < start:  # killed while validating the final checkpoint: validate it now
            cb.init_callback(model)
            cb.on_training_start(locals(), globals())
            cb.on_training_end()
    finally:
        venv.close()
    best = cb.best_row()
    if best is None:
        raise RuntimeError(f"{rd.root}: training produced no validation; check eval_every ({cfg.eval_every})")
    write_selection(rd, best, final=True)
    rd.set_status("trained", steps=int(model.num_timesteps), device=str(model.device))
    return json.loads(rd.selection_json.read_text())
