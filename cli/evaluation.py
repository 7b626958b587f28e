"""Closed-loop episodes, per-episode records and per-seed aggregates (the paper's evaluation protocol).

Held-out evaluation: the selected checkpoint drives ``episodes`` (60) episodes per held-out town;
each episode's route is drawn uniformly from the town's six routes by a generator seeded with the
fixed :data:`EVAL_SEED` and the town, so every run (every algorithm, every training seed) faces the
same episode list. The episodes of one route differ, as the paper's do ("60 sampled evaluation
episodes"): each episode's ``env_seed`` draws the start-pose perturbation of the run's environment
(``cli.protocol.START_NOISE`` by default), and the actor samples its action from the policy, as
DreamerV3 does when it acts, with torch's (and numpy's) global generators seeded from the same
``env_seed`` at the start of the episode. The same list therefore gives the same 60 episodes, bit
for bit, on the same machine and device; ``deterministic=True`` (``town-gym eval
--deterministic``) takes the policy's mode instead. Metrics of one seed and town:

- success [%]: episodes that reached the goal / episodes;
- distance [km]: total distance driven over the seed's episodes;
- collisions/km and lane invasions/100 m: total events / total distance (not a mean of ratios);
- off-center [m], heading error [rad], mean speed [km/h]: mean over episodes of each episode's
  mean (the paper's "episode-averaged ..., averaged over evaluation episodes").
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from cli import environment, registry
from cli.rundir import RunDir, atomic_write_csv, atomic_write_json, read_run_file
from cli.runtime import set_torch_threads

#: Seed of the generator that draws the held-out evaluation episode lists (route and env seed).
EVAL_SEED = 20260
#: Episodes per held-out town and seed in the paper.
EVAL_EPISODES = 60

EPISODE_FIELDS = [
    "algo",
    "seed",
    "checkpoint_step",
    "town",
    "episode",
    "route",
    "env_seed",
    "success",
    "termination",
    "distance_m",
    "collisions",
    "lane_invasions",
    "off_center_m",
    "heading_error_rad",
    "mean_speed_kmh",
    "steps",
    "return",
    "start_x",
    "start_y",
    "start_heading",
]
#: Start-pose settings of the environment, recorded with every evaluation (``eval/meta.json``).
START_NOISE_KEYS = ("start_lateral_noise", "start_longitudinal_noise", "start_heading_noise")


@dataclass(frozen=True)
class EpisodeSpec:
    """One closed-loop episode: town, route and the ``reset`` seed."""

    town: str
    route: str
    env_seed: int


class Actor(Protocol):
    """Something that drives an episode: ``reset(seed)`` at the start, ``act(obs, env)`` every step."""

    def reset(self, seed: int | None = None) -> None: ...  # noqa: D102

    def act(self, obs: Any, env: gym.Env) -> int: ...  # noqa: D102


class ModelActor:
    """Drives with a trained model's ``predict``, carrying recurrent state.

    Args:
        model: anything with SB3's ``predict(obs, state, episode_start, deterministic)``.
        deterministic: take the policy's mode, or (default) sample the action from the policy.
            When sampling, :meth:`reset` seeds torch's global generator (CPU and CUDA: SB3's
            distributions and the Dreamer agent draw from it), numpy's global generator and the
            model's action space (SB3's DQN explores through those two) with the episode's seed,
            so an episode reproduces bit for bit; :func:`run_episode` restores the caller's
            generator states afterwards, so validation inside training leaves training's random
            stream alone.
    """

    def __init__(self, model: Any, deterministic: bool = False):
        self.model = model
        self.deterministic = deterministic
        self._state = None
        self._start = np.ones((1,), dtype=bool)

    def reset(self, seed: int | None = None) -> None:  # noqa: D102
        self._state = None
        self._start = np.ones((1,), dtype=bool)
        if not self.deterministic and seed is not None:
            import torch

            torch.manual_seed(seed)
            np.random.seed(seed % 2**32)
            space = getattr(self.model, "action_space", None)
            if space is not None:
                space.seed(seed)

    def act(self, obs: Any, env: gym.Env) -> int | np.ndarray:
        """The model's action for ``obs``: an index, or for a ``Box`` action space its array."""
        action, self._state = self.model.predict(
            obs, state=self._state, episode_start=self._start, deterministic=self.deterministic
        )
        self._start = np.zeros((1,), dtype=bool)
        space = env.action_space
        if isinstance(space, gym.spaces.Box):
            return np.asarray(action, dtype=space.dtype).reshape(space.shape)
        return int(np.asarray(action).reshape(-1)[0])


def held_out_episodes(
    town: str, episodes: int = EVAL_EPISODES, eval_seed: int = EVAL_SEED
) -> list[EpisodeSpec]:
    """The fixed held-out evaluation episode list of ``town``: routes drawn uniformly.

    Raises:
        click-free ValueError: for a town that is not held out.
    """
    _check_held_out(town, "held-out evaluation uses")
    rng = np.random.default_rng([eval_seed, int(town.removeprefix("Town"))])
    routes = environment.routes(town)
    idx = rng.integers(0, len(routes), size=episodes)
    seeds = rng.integers(0, 2**31 - 1, size=episodes)
    return [EpisodeSpec(town, routes[i], int(s)) for i, s in zip(idx, seeds, strict=True)]


@contextlib.contextmanager
def _global_rng_kept(actor: Actor) -> Iterator[None]:
    """Restore torch's and numpy's global generators after an episode of a sampling model actor."""
    if not isinstance(actor, ModelActor) or actor.deterministic:
        yield
        return
    import torch

    device = getattr(actor.model, "device", None)
    cuda = [device] if isinstance(device, torch.device) and device.type == "cuda" else []
    np_state = np.random.get_state()
    try:
        with torch.random.fork_rng(devices=cuda):
            yield
    finally:
        np.random.set_state(np_state)


def run_episode(env: gym.Env, actor: Actor, spec: EpisodeSpec) -> dict[str, Any]:
    """Drive one episode to its end and return its record (metrics from ``info["episode_metrics"]``).

    ``env.reset(seed=spec.env_seed)`` draws the start pose; ``actor.reset(spec.env_seed)`` seeds a
    sampling actor's policy. The record holds the start pose that was drawn.
    """
    with _global_rng_kept(actor):
        obs, info = env.reset(seed=spec.env_seed, options={"town": spec.town, "route": spec.route})
        ego = env.unwrapped.ego
        start = (float(ego.x), float(ego.y), float(ego.yaw))
        actor.reset(spec.env_seed)
        ret, steps = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(actor.act(obs, env))
            ret += float(reward)
            steps += 1
            if terminated or truncated:
                break
    return {
        **environment.episode_metrics(info),
        "route": spec.route,
        "town": spec.town,
        "env_seed": spec.env_seed,
        "steps": steps,
        "return": ret,
        "start_x": start[0],
        "start_y": start[1],
        "start_heading": start[2],
    }


#: Environment settings a shift may not change: the held-out towns and their routes come from the
#: episode lists (``--towns``), never from the run's env.
NOT_SHIFTABLE = ("towns", "route")


def shift_label(shift: Mapping[str, Any]) -> str:
    """The shift as text, ``"weather=fog"`` (keys sorted, joined by commas; "" for no shift).

    Values are written as YAML flow would read them back (``true``, ``0.5``, ``fog``); characters
    outside letters, digits and ``._=,+-`` become ``_`` so the label is a portable folder name.
    """
    parts = []
    for key in sorted(shift):
        v = shift[key]
        text = v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))
        parts.append(f"{key}={text}")
    return "".join(c if c.isalnum() or c in "._=,+-" else "_" for c in ",".join(parts))


def eval_folder(run_dir: Path, shift: Mapping[str, Any] | None = None) -> Path:
    """Where an evaluation's files go: ``eval/``, or ``eval/shift_<label>/`` under a shift."""
    rd = RunDir(Path(run_dir))
    return rd.shift_dir(shift_label(shift)) if shift else rd.eval_dir


def shifted_env(cfg: Mapping[str, Any], shift: Mapping[str, Any]) -> dict[str, Any]:
    """The run's environment settings with a shift applied, checked before any episode runs.

    Args:
        cfg: the run's configuration (``config.yaml``).
        shift: ``{"<env key>": value}`` (``"camera.width"`` for a nested key), values parsed.

    Raises:
        ConfigError: a key that is unknown or may not shift (towns, route), or a value of the
            wrong type for the environment's config (``cli.checks.check_config_values``).
    """
    from cli.checks import ConfigError, check_config_values

    env = dict(cfg["env"])
    for name, value in shift.items():
        if name.partition(".")[0] in NOT_SHIFTABLE:
            raise ConfigError(
                f"--set env.{name}: an evaluation's towns and routes come from its episode lists; "
                "pick held-out towns with --towns"
            )
        environment.set_env_key(env, name, value)
    # only the shifted settings: the run's own ones were checked when it was configured (and a
    # training town pool given as one name, `env.towns: Town05`, is valid but not a tuple)
    moved = {name.partition(".")[0] for name in shift}
    where = "the --set items of `town-gym eval`"
    check_config_values(environment.env_config_class(), {k: env[k] for k in moved}, "env", where)
    return env


def describe_space(space: gym.Space) -> str:
    """A one-line sketch of an observation space: ``{camera: 64x64x3 uint8, command: 5 float32}``."""
    if isinstance(space, gym.spaces.Dict):
        return "{" + ", ".join(f"{k}: {describe_space(s)}" for k, s in space.spaces.items()) + "}"
    shape = getattr(space, "shape", None)
    if shape is None:
        return type(space).__name__
    return f"{'x'.join(str(n) for n in shape) or 'scalar'} {getattr(space, 'dtype', '')}".strip()


def agent_view(space: gym.Space) -> gym.Space:
    """``space`` as SB3 hands it to a model: channel-last images turned channel-first.

    SB3 (and ``dreamer_plugin``, which wraps envs the same way) puts every channel-last image
    env, or image key of a Dict, behind ``VecTransposeImage``, so a saved model's space is the
    env's with those images transposed.
    """
    from stable_baselines3.common.preprocessing import is_image_space, is_image_space_channels_first
    from stable_baselines3.common.vec_env import VecTransposeImage

    if isinstance(space, gym.spaces.Dict):
        return gym.spaces.Dict({k: agent_view(s) for k, s in space.spaces.items()})
    if is_image_space(space) and not is_image_space_channels_first(space):
        return VecTransposeImage.transpose_space(space)
    return space


def check_observation_space(
    trained: gym.Space, env_space: gym.Space, shift: Mapping[str, Any] | None = None
) -> None:
    """Reject an evaluation env whose observations the checkpoint cannot read.

    A held-out shift changes the world (weather, traffic, start noise), not what the agent reads:
    a shift of ``observation``, ``route_commands`` or the camera size (and, for the ``state``
    vector, of traffic or pedestrians, which add its road-user entries) would hand the policy
    observations of another shape (a ``Dict`` with a ``command`` key where it learnt from an
    image alone, or the reverse), which SB3 and the learner fail on deep in ``predict``.

    Args:
        trained: the loaded model's ``observation_space``.
        env_space: the evaluation env's ``observation_space``.
        shift: the evaluation's ``{"<env key>": value}`` shift (named in the message).

    Raises:
        ConfigError: the spaces differ (beyond SB3's image transpose).
    """
    from cli.checks import ConfigError

    if trained == env_space or trained == agent_view(env_space):
        return
    cause = f"shift {shift_label(shift)}" if shift else "the run's env settings"
    raise ConfigError(
        f"{cause}: the evaluation env observes {describe_space(env_space)}, but the checkpoint was "
        f"trained on {describe_space(trained)}; a shift must keep the observation space (observation, "
        "route_commands and the camera size change it; traffic and pedestrians add road users to the "
        "state vector)"
    )


def env_start_noise(env: gym.Env) -> dict[str, float]:
    """The start-pose noise settings of an environment (m, m, rad), as its config holds them."""
    cfg = env.unwrapped.config
    return {k: float(getattr(cfg, k, 0.0)) for k in START_NOISE_KEYS}


def recorded_setting(run_dir: Path, folder: Path | None = None) -> str | None:
    """The setting sentence of a run's last evaluation, None when not recorded.

    Args:
        run_dir: the run directory.
        folder: the evaluation's folder (default ``eval/``; ``eval/shift_<label>/`` for a shift).

    Raises:
        RunFileError: the record (``meta.json``) is unreadable.
    """
    return setting_of(RunDir(Path(run_dir)).read_eval_meta(folder, missing_ok=True))


def setting_of(meta: Mapping[str, Any] | None) -> str | None:
    """The setting sentence of an evaluation's record (``meta.json``); None when it does not hold one."""
    if meta is None or "start_noise" not in meta or "deterministic" not in meta:
        return None
    line = settings_line(bool(meta["deterministic"]), meta["start_noise"], meta.get("episodes_per_town"),
                         follower=meta.get("actions") == FOLLOWER_ACTIONS)
    shift = meta.get("shift") or {}
    moved = f"; shifted env {shift_label(shift)}" if isinstance(shift, dict) and shift else ""
    return f"{line}; evaluation seed {meta.get('eval_seed', '?')}{moved}"


FOLLOWER_ACTIONS = "privileged follower"
"""``meta.json``'s ``actions`` for the route follower's evaluations (it has no policy to sample)."""


def settings_line(
    deterministic: bool, start_noise: dict[str, float], episodes: int | None = None, follower: bool = False
) -> str:
    """One sentence naming the evaluation setting (for logs and the report).

    ``follower``: the run is the privileged route follower, whose actions are its controller's
    (deterministic), not a policy's.
    """
    if follower:
        acts = "the privileged route follower's actions (deterministic, no policy)"
    else:
        acts = "policy mode (deterministic)" if deterministic else "actions sampled from the policy (seeded)"
    lat, lon, head = (float(start_noise.get(k, math.nan)) for k in START_NOISE_KEYS)
    noise = (
        "fixed start poses (no start noise)"
        if lat == lon == head == 0.0
        else f"start noise +-{lat:g} m lateral, +-{lon:g} m longitudinal, +-{head:g} rad heading"
    )
    eps = "" if episodes is None else f"; {episodes} episodes per town"
    return f"{acts}; {noise}{eps}"


def run_episodes(
    env: gym.Env, actor: Actor, specs: Sequence[EpisodeSpec], on_episode: Callable[[int], None] | None = None
) -> list[dict[str, Any]]:
    """Run ``specs`` in order; ``on_episode(i)`` is called after each (for progress bars)."""
    out = []
    for i, spec in enumerate(specs):
        out.append(run_episode(env, actor, spec))
        if on_episode is not None:
            on_episode(i)
    return out


def _rate(events: float, distance: float) -> float:
    if distance > 0:
        return events / distance
    return 0.0 if events == 0 else math.inf


def aggregate(records: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Per-seed aggregate of episode records (event rates are totals over total distance)."""
    recs = list(records)
    if not recs:
        raise ValueError("aggregate needs at least one episode record")
    n = len(recs)
    succ = sum(int(bool(r["success"])) for r in recs)
    dist_m = float(sum(float(r["distance_m"]) for r in recs))
    col = int(sum(int(r["collisions"]) for r in recs))
    inv = int(sum(int(r["lane_invasions"]) for r in recs))
    return {
        "episodes": n,
        "successes": succ,
        "success_pct": 100.0 * succ / n,
        "distance_km": dist_m / 1000.0,
        "collisions": col,
        "collisions_per_km": _rate(col, dist_m / 1000.0),
        "lane_invasions": inv,
        "lane_invasions_per_100m": _rate(inv, dist_m / 100.0),
        "off_center_m": float(np.mean([float(r["off_center_m"]) for r in recs])),
        "heading_error_rad": float(np.mean([float(r["heading_error_rad"]) for r in recs])),
        "mean_speed_kmh": float(np.mean([float(r["mean_speed_kmh"]) for r in recs])),
        "mean_return": float(np.mean([float(r["return"]) for r in recs])),
    }


def eval_towns(towns: Sequence[str] | None) -> list[str]:
    """The towns to evaluate (default: every held-out town).

    Raises:
        ValueError: an unknown town or a source town.
    """
    towns = list(towns) if towns else list(environment.held_out_towns())
    for t in towns:
        _check_held_out(t, "`eval` reports held-out towns only")
    return towns


def _check_held_out(town: str, why: str) -> None:
    """Raise ValueError unless ``town`` is held out; the message lists the held-out towns (the choices)."""
    held_out = ", ".join(environment.held_out_towns())
    if town not in environment.all_towns():
        raise ValueError(f"unknown town {town!r}; {why}: {held_out}")
    if town not in environment.held_out_towns():
        raise ValueError(f"{town} is a source town; {why}: {held_out}")


def make_eval_env(cfg: Mapping[str, Any], shift: Mapping[str, Any] | None = None) -> gym.Env:
    """A single environment over the held-out towns with the run's environment settings.

    ``shift`` (``{"<env key>": value}``) changes some of them (:func:`shifted_env`).
    """
    env = shifted_env(cfg, shift) if shift else cfg["env"]
    return environment.make_env(environment.HELD_OUT_ENV_ID, env)


def load_selected_actor(
    rd: RunDir, cfg: Mapping[str, Any], device: str = "auto", deterministic: bool = False
):
    """The actor of a run's selected checkpoint (or the privileged follower) and its step.

    ``deterministic`` takes the policy's mode; by default the actor samples (seeded per episode).
    A ``.safetensors`` checkpoint is a weights-only file (a zoo agent's, ``cli.zoo.load_weights``).
    """
    if cfg["algo"] == registry.FOLLOWER:
        return environment.FollowerActor(), 0
    path, step = rd.selected_checkpoint()
    if not path.is_file():
        raise FileNotFoundError(
            f"selected checkpoint {path} is missing; retrain with `town-gym train --resume`"
        )
    set_torch_threads(int(cfg.get("torch_threads", 0)))
    if path.suffix == ".safetensors":  # weights only: a zoo agent's copy (cli/zoo), sha256-checked
        from cli import zoo

        model = zoo.load_weights(path, zoo.recorded_sha256(rd), device)
        return ModelActor(model, deterministic=deterministic), step
    cls = registry.get_algorithm(cfg["algo"]).load()
    model = read_run_file(
        path,
        lambda p: cls.load(str(p), device=device),
        "selected checkpoint",
        "retrain with `town-gym train --overwrite` (or restore the file)",
    )
    return ModelActor(model, deterministic=deterministic), step


def evaluate_run(
    run_dir: Path,
    towns: Sequence[str] | None = None,
    episodes: int = EVAL_EPISODES,
    eval_seed: int = EVAL_SEED,
    device: str = "auto",
    progress: Callable[[str, int, int], None] | None = None,
    deterministic: bool = False,
    shift: Mapping[str, Any] | None = None,
) -> dict[str, dict[str, Any]]:
    """Evaluate a run's selected checkpoint on held-out towns; write ``eval/`` files.

    Under a ``shift`` the files go to ``eval/shift_<label>/`` (:func:`eval_folder`), so the clean
    evaluation in ``eval/`` is never overwritten, and the run's status is left alone.

    Args:
        run_dir: a run directory whose training finished (``selection.json`` present).
        towns: held-out towns (default: all of them).
        episodes: episodes per town.
        eval_seed: seed of the episode-list generator (keep the default to compare with others).
        device: torch device for loading the model.
        progress: ``progress(town, done, total)`` callback.
        deterministic: act with the policy's mode instead of sampling (seeded per episode).
        shift: environment settings changed for this evaluation only, ``{"<env key>": value}``
            (``town-gym eval --set env.<key>=value``): a held-out shift such as a weather or a
            traffic density the run was not trained in.

    Returns:
        The per-town aggregates that were written to ``aggregates.json``.
    """
    rd = RunDir(Path(run_dir))
    cfg = rd.read_config()
    towns = eval_towns(towns)
    shift = dict(shift or {})
    env = make_eval_env(cfg, shift)  # a bad shift fails here, before the model loads
    try:
        actor, step = load_selected_actor(rd, cfg, device=device, deterministic=deterministic)
        model = getattr(actor, "model", None)
        if model is not None:  # the follower reads the env, not an observation
            check_observation_space(model.observation_space, env.observation_space, shift)
    except BaseException:
        env.close()
        raise
    start_noise = env_start_noise(env)
    follower = cfg["algo"] == registry.FOLLOWER
    t0 = time.time()
    rows: list[dict[str, Any]] = []
    aggregates: dict[str, dict[str, Any]] = {}
    try:
        for town in towns:
            specs = held_out_episodes(town, episodes, eval_seed)
            recs = run_episodes(
                env,
                actor,
                specs,
                None if progress is None else (lambda i, t=town: progress(t, i + 1, episodes)),
            )
            for i, r in enumerate(recs):
                rows.append(
                    {**r, "algo": cfg["algo"], "seed": cfg["seed"], "checkpoint_step": step, "episode": i}
                )
            aggregates[town] = aggregate(recs)
    finally:
        env.close()
    folder = eval_folder(rd.root, shift)
    atomic_write_csv(folder / rd.episodes_csv.name, rows, EPISODE_FIELDS)
    meta = {
        "eval_seed": eval_seed,
        "episodes_per_town": episodes,
        "checkpoint_step": step,
        "deterministic": deterministic,
        "device": str(getattr(getattr(actor, "model", None), "device", "cpu")),
        "actions": FOLLOWER_ACTIONS if follower else "deterministic" if deterministic else "sampled",
        "policy_seed": "episode env_seed" if not (deterministic or follower) else None,
        "start_noise": start_noise,
        "setting": settings_line(deterministic, start_noise, episodes, follower=follower),
        "shift": shift,
        "trained_with": {k: _env_value(cfg["env"], k) for k in shift},
        "wall_s": time.time() - t0,
    }
    atomic_write_json(folder / rd.eval_meta.name, meta)
    atomic_write_json(folder / rd.aggregates_json.name, aggregates)
    if not shift:  # a shifted evaluation is extra: the lifecycle (and `sweep`) follow the clean one
        rd.set_status("evaluated", **meta)
    return aggregates


def _env_value(env: Mapping[str, Any], name: str) -> Any:
    """The run's value of ``<name>`` or ``<config>.<field>`` (None: the environment's default)."""
    head, _, field_name = name.partition(".")
    value = env.get(head)
    if field_name:
        return value.get(field_name) if isinstance(value, Mapping) else None
    return value
