"""The paper's tables from run directories alone: seed-level statistics, Markdown, CSV and PNG.

Statistics follow the paper's "Evaluation Protocol and Metrics": every metric is first computed per
training seed over that seed's evaluation episodes of a town (event rates as totals over distance),
then summarised across seeds as mean and sample standard deviation (ddof=1). Success gets a 95%
Student-t interval ``mean +- t_{0.975, n-1} s / sqrt(n)``; seed-paired differences against a
baseline get the same interval on the paired differences and a two-sided paired t-test
(``scipy.stats.ttest_rel``). The seed is the independent unit, never the episode.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from cli.rundir import RunFileError, atomic_save, atomic_write_csv, atomic_write_text, find_run_dirs

#: (key in eval/aggregates.json, column title) in the paper's column order.
METRICS: tuple[tuple[str, str], ...] = (
    ("success_pct", "Success [%]"),
    ("distance_km", "Distance [km / {episodes} eps]"),
    ("collisions_per_km", "Coll./km"),
    ("lane_invasions_per_100m", "Lane inv./100m"),
    ("off_center_m", "Off-center [m]"),
    ("heading_error_rad", "Heading err. [rad]"),
    ("mean_speed_kmh", "Mean speed [km/h]"),
)
_DECIMALS = {
    "success_pct": 1,
    "distance_km": 2,
    "collisions_per_km": 2,
    "lane_invasions_per_100m": 2,
    "off_center_m": 3,
    "heading_error_rad": 4,
    "mean_speed_kmh": 2,
}


# --------------------------------------------------------------------------------------------
# statistics


@dataclass(frozen=True)
class Interval:
    """Seed-level summary of one metric.

    Attributes:
        n: number of seeds.
        mean: mean across seeds.
        std: sample standard deviation across seeds (ddof=1; nan for one seed).
        low: lower end of the Student-t interval (nan for one seed).
        high: upper end of the Student-t interval (nan for one seed).
        confidence: confidence level of the interval.
    """

    n: int
    mean: float
    std: float
    low: float
    high: float
    confidence: float = 0.95


def t_interval(values: Sequence[float], confidence: float = 0.95) -> Interval:
    """Student-t interval ``mean +- t_{(1+c)/2, n-1} s / sqrt(n)`` across seeds.

    Args:
        values: one value per seed.
        confidence: two-sided confidence level.

    Returns:
        The :class:`Interval`; with zero spread the interval collapses onto the mean, and with a
        single seed the spread and interval are nan.
    """
    x = np.asarray(values, dtype=float)
    n = int(x.size)
    if n == 0:
        raise ValueError("t_interval needs at least one seed value")
    mean = float(x.mean())
    if n == 1:
        return Interval(1, mean, math.nan, math.nan, math.nan, confidence)
    std = float(x.std(ddof=1))
    if std == 0.0:
        return Interval(n, mean, 0.0, mean, mean, confidence)
    low, high = stats.t.interval(confidence, n - 1, loc=mean, scale=std / math.sqrt(n))
    return Interval(n, mean, std, float(low), float(high), confidence)


@dataclass(frozen=True)
class PairedDifference:
    """Seed-paired comparison ``method - baseline`` (percentage points for success).

    Attributes:
        n: number of paired seeds.
        mean: mean paired difference.
        low: lower end of the Student-t interval on the differences.
        high: upper end of the interval.
        t: paired t statistic, with ``df = n - 1`` degrees of freedom.
        df: degrees of freedom.
        p: two-sided p-value.
        seeds: the paired seeds.
    """

    n: int
    mean: float
    low: float
    high: float
    t: float
    df: int
    p: float
    seeds: tuple[int, ...] = field(default=())


def paired_difference(
    method: Sequence[float], baseline: Sequence[float], confidence: float = 0.95, seeds: Sequence[int] = ()
) -> PairedDifference:
    """Two-sided paired t-test and t-interval of ``method - baseline`` over matched seeds.

    Args:
        method: one value per seed.
        baseline: the baseline's values for the same seeds, in the same order.
        confidence: two-sided confidence level of the interval.
        seeds: the seeds, kept in the result for the record.

    Returns:
        The :class:`PairedDifference`. When all differences are equal the interval collapses onto
        the mean, ``t`` is +-inf (nan when the differences are all zero) and ``p`` is 0 (1).
    """
    a = np.asarray(method, dtype=float)
    b = np.asarray(baseline, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.size} vs {b.size}")
    n = int(a.size)
    if n < 2:
        raise ValueError("a paired t-test needs at least two matched seeds")
    d = a - b
    mean = float(d.mean())
    if float(d.std(ddof=1)) == 0.0:
        t = math.nan if mean == 0.0 else math.copysign(math.inf, mean)
        return PairedDifference(n, mean, mean, mean, t, n - 1, 1.0 if mean == 0.0 else 0.0, tuple(seeds))
    res = stats.ttest_rel(a, b)
    ci = res.confidence_interval(confidence)
    return PairedDifference(
        n,
        mean,
        float(ci.low),
        float(ci.high),
        float(res.statistic),
        int(res.df),
        float(res.pvalue),
        tuple(seeds),
    )


# --------------------------------------------------------------------------------------------
# loading runs


@dataclass(frozen=True)
class EvaluatedRun:
    """One evaluated training seed, as read back from its run directory."""

    run_dir: Path
    algo: str
    display: str
    ac_input: str
    seed: int
    aggregates: dict[str, dict[str, Any]]
    episodes: tuple[dict[str, str], ...]
    validation: tuple[dict[str, str], ...] = ()
    #: the held-out shift of this evaluation (``"weather=fog"``), "" for the clean one in ``eval/``
    shift: str = ""
    #: the evaluation's folder (``eval/`` or ``eval/shift_<label>/``)
    eval_dir: Path | None = None
    #: the evaluation's record (its ``meta.json``), None when it has none (evaluated before it was kept)
    meta: Mapping[str, Any] | None = None


def _evaluations(rd) -> list[tuple[str, Path]]:
    """A run's complete evaluations: ``("", eval/)`` and ``(label, eval/shift_<label>/)``, clean first."""
    folders = [("", rd.eval_dir), *rd.shift_dirs().items()] if rd.eval_dir.is_dir() else []
    return [
        (label, folder)
        for label, folder in folders
        if (folder / rd.aggregates_json.name).is_file() and (folder / rd.episodes_csv.name).is_file()
    ]


def run_label(cfg: dict[str, Any]) -> str:
    """A run's label in the report: its algorithm's display name and the observation it trained on.

    ``"PPO (SB3) [state]"`` beside ``"Dreamer-Std [camera]"``: the privileged state vector must not
    read as a camera agent. The follower (which reads the env, not an observation) keeps its name.
    """
    from cli.registry import FOLLOWER, acting_observation

    display = str(cfg.get("display") or cfg["algo"])
    if cfg["algo"] == FOLLOWER:
        return display
    env = cfg.get("env") or {}
    obs = env.get("observation", "camera")  # town_gym.config.EnvConfig's default
    # a state-only world model on the dict observation is a state agent (its camera: OpenCLIP targets)
    obs, _ = acting_observation(obs, cfg.get("algo_kwargs") or {})
    return f"{display} [{obs}]"


def load_runs(
    runs_dir: Path, only: Sequence[Path] | None = None
) -> tuple[list[EvaluatedRun], list[str], list[str]]:
    """Every evaluation of every run below ``runs_dir``, a note for each run that was skipped, and warnings.

    ``only``: report just these run directories (below ``runs_dir``), e.g. the demo's agent and
    follower beside whatever an earlier demo left in the same folder.

    A run gives one :class:`EvaluatedRun` per evaluation: the clean one in ``eval/`` and one per
    held-out shift in ``eval/shift_<label>/`` (``town-gym eval --set env.<key>=...``). A run
    whose files cannot be read is skipped with a warning; the others are still reported.

    Raises:
        FileNotFoundError: when ``runs_dir`` does not exist or holds no evaluated run.
    """
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise FileNotFoundError(f"runs directory {runs_dir} does not exist")
    runs, skipped, warnings_ = [], [], []
    keep = None if only is None else {Path(p).resolve() for p in only}
    for rd in find_run_dirs(runs_dir):
        if keep is not None and Path(rd.root).resolve() not in keep:
            continue
        evaluations = _evaluations(rd)
        if not evaluations:
            skipped.append(f"{rd.root}: not evaluated (run `town-gym eval {rd.root}`)")
            continue
        try:
            cfg = rd.read_config()
            found = [
                EvaluatedRun(
                    run_dir=rd.root,
                    algo=str(cfg["algo"]),
                    display=run_label(cfg),
                    ac_input=cfg.get("ac_input", "other"),
                    seed=int(cfg["seed"]),
                    aggregates=rd.read_aggregates(None if not label else folder),
                    episodes=tuple(rd.read_episodes(None if not label else folder)),
                    shift=label,
                    eval_dir=folder,
                    meta=rd.read_eval_meta(folder, missing_ok=True),
                )
                for label, folder in evaluations
            ]
        except (RunFileError, ValueError, TypeError) as e:
            skipped.append(f"{rd.root}: unreadable, not reported ({e})")
            warnings_.append(f"skipped run {rd.root}: {e}")
            continue
        if rd.selection_csv.is_file():
            try:
                validation = tuple(rd.read_selection_rows())
                found = [dataclasses.replace(run, validation=validation) for run in found]
            except RunFileError as e:
                warnings_.append(f"no validation curve for {rd.root}: {e}")
        runs += found
    if not runs:
        raise FileNotFoundError(
            f"no evaluated run below {runs_dir}: train with `town-gym train`, then `town-gym eval RUN_DIR`"
            + (f" ({len(warnings_)} unreadable run(s); the first: {warnings_[0]})" if warnings_ else "")
        )
    return runs, skipped, warnings_


# --------------------------------------------------------------------------------------------
# report


def evaluation_settings(runs: Sequence[EvaluatedRun]) -> list[str]:
    """Markdown lines stating the evaluation setting that produced the runs' numbers.

    Read from each run's ``eval/meta.json`` (written by ``town-gym eval``): sampled or
    deterministic actions, the start-pose noise, episodes per town and the evaluation seed. When
    the runs differ, every setting is listed with its runs and a warning says that their numbers
    do not compare.
    """
    from cli.evaluation import setting_of

    groups: dict[str, list[str]] = defaultdict(list)
    for r in runs:
        text = setting_of(r.meta) or (
            "not recorded (eval/meta.json missing or older than this record; re-run `town-gym eval`)"
        )
        groups[text].append(f"{r.algo} seed {r.seed}")
    if len(groups) == 1:
        return [f"Evaluation setting: {next(iter(groups))}.", ""]
    out = ["**Evaluation settings differ between runs; their numbers are not comparable:**", ""]
    out += [f"- {text}: {', '.join(names)}" for text, names in groups.items()]
    return [*out, ""]


@dataclass(frozen=True)
class ReportFiles:
    """Where the report's files were written."""

    markdown: Path
    csv: tuple[Path, ...]
    png: tuple[Path, ...]
    warnings: tuple[str, ...] = ()


def _fmt(x: float, nd: int) -> str:
    return "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def _clip_pct(x: float) -> float:
    """Clip a percentage to [0, 100], keeping nan (no interval) as nan."""
    return x if math.isnan(x) else min(100.0, max(0.0, x))


def _fmt_p(p: float) -> str:
    if math.isnan(p):
        return "nan"
    return "<0.001" if p < 0.001 else f"{p:.3f}"


def _algo_order(runs: list[EvaluatedRun]) -> list[str]:
    from cli.registry import report_order

    return report_order(r.algo for r in runs)


def markdown_table(headers: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """The Markdown lines of a table: header, separator and one line per row of cells (``""``: empty)."""

    def line(cells: Sequence[str]) -> str:
        return "|" + "".join(f" {c} |" if c else " |" for c in cells)

    return [line(headers), "|" + "---|" * len(headers), *(line(cells) for cells in rows)]


@dataclass(frozen=True)
class _Grouped:
    """The evaluated runs grouped by algorithm, in the report's order."""

    runs: list[EvaluatedRun]
    algos: list[str]
    by_algo: dict[str, list[EvaluatedRun]]
    display: dict[str, str]
    ac_input: dict[str, str]
    towns: list[str]


def _group(runs: list[EvaluatedRun], runs_dir: Path, baselines: Sequence[str]) -> _Grouped:
    """Group ``runs`` by algorithm (seeds sorted); reject unknown baselines and repeated seeds."""
    algos = _algo_order(runs)
    for b in baselines:
        if b not in algos:
            raise KeyError(
                f"baseline {b!r} has no evaluated run below {runs_dir}; evaluated: {', '.join(algos)}"
            )
    by_algo: dict[str, list[EvaluatedRun]] = defaultdict(list)
    for r in runs:
        by_algo[r.algo].append(r)
    for a in by_algo:
        by_algo[a].sort(key=lambda r: r.seed)
        seeds = [r.seed for r in by_algo[a]]
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"algorithm {a} has two evaluated runs with the same seed: {seeds}")
    return _Grouped(
        runs=runs,
        algos=algos,
        by_algo=by_algo,
        display={a: " / ".join(dict.fromkeys(r.display for r in by_algo[a])) for a in algos},
        ac_input={a: by_algo[a][0].ac_input for a in algos},
        towns=sorted({t for r in runs for t in r.aggregates}),
    )


@dataclass
class _Tables:
    """The report's tables as data: CSV rows plus what the Markdown and the charts read."""

    eps_labels: dict[str, str] = field(default_factory=dict)  # town -> episodes per town ("60" or "20/60")
    town_warnings: dict[str, str] = field(default_factory=dict)  # town -> mixed --episodes warning
    summary: dict[str, dict[str, dict[str, Interval]]] = field(default_factory=lambda: defaultdict(dict))
    table: list[dict[str, Any]] = field(default_factory=list)
    seeds: list[dict[str, Any]] = field(default_factory=list)
    success_ci: list[dict[str, Any]] = field(default_factory=list)
    #: (town, algo, baseline, shared seeds, difference or None when under two seeds are shared)
    paired: list[tuple[str, str, str, list[int], PairedDifference | None]] = field(default_factory=list)
    routes: list[str] = field(default_factory=list)
    per_route: list[dict[str, Any]] = field(default_factory=list)
    failure: dict[tuple[str, str], dict[str, int]] = field(default_factory=dict)
    modes: list[str] = field(default_factory=list)


def _metric_tables(g: _Grouped, t: _Tables) -> None:
    """Per town and algorithm: every metric's seed-level interval (``table``) and the seed rows."""
    for town in g.towns:
        eps_counts = sorted({int(r.aggregates[town]["episodes"]) for r in g.runs if town in r.aggregates})
        t.eps_labels[town] = "/".join(str(e) for e in eps_counts)
        if len(eps_counts) > 1:
            t.town_warnings[town] = (
                f"{town}: runs were evaluated with different --episodes ({t.eps_labels[town]}); their "
                "metrics are not comparable: re-evaluate them with the same --episodes"
            )
        for a in g.algos:
            rs = [r for r in g.by_algo[a] if town in r.aggregates]
            if not rs:
                continue
            row = {
                "town": town,
                "algo": a,
                "method": g.display[a],
                "n_seeds": len(rs),
                "seeds": " ".join(str(r.seed) for r in rs),
            }
            t.summary[town][a] = {}
            for key, _ in METRICS:
                iv = t_interval([float(r.aggregates[town][key]) for r in rs])
                t.summary[town][a][key] = iv
                row[f"{key}_mean"], row[f"{key}_std"] = iv.mean, iv.std
            t.table.append(row)
            t.seeds += [{"town": town, "algo": a, "seed": r.seed, **r.aggregates[town]} for r in rs]


def _success_ci_table(g: _Grouped, t: _Tables) -> None:
    """Success intervals per town and algorithm, unclipped and clipped to [0, 100]."""
    for a in g.algos:
        for town in g.towns:
            iv = t.summary[town].get(a, {}).get("success_pct")
            if iv is None:
                continue
            t.success_ci.append(
                {
                    "town": town,
                    "algo": a,
                    "method": g.display[a],
                    "n_seeds": iv.n,
                    "mean": iv.mean,
                    "std": iv.std,
                    "ci_low": iv.low,
                    "ci_high": iv.high,
                    "ci_low_clipped": _clip_pct(iv.low),
                    "ci_high_clipped": _clip_pct(iv.high),
                }
            )


def _paired_table(g: _Grouped, t: _Tables, baselines: Sequence[str]) -> None:
    """Seed-paired success differences of every other algorithm against each baseline."""
    for town in g.towns:
        for b in baselines:
            base = {r.seed: r for r in g.by_algo[b] if town in r.aggregates}
            for a in g.algos:
                if a == b:
                    continue
                mine = {r.seed: r for r in g.by_algo[a] if town in r.aggregates}
                seeds = sorted(set(mine) & set(base))
                pdiff = None
                if len(seeds) >= 2:
                    pdiff = paired_difference(
                        [float(mine[s].aggregates[town]["success_pct"]) for s in seeds],
                        [float(base[s].aggregates[town]["success_pct"]) for s in seeds],
                        seeds=seeds,
                    )
                t.paired.append((town, a, b, seeds, pdiff))


def _paired_rows(t: _Tables) -> list[dict[str, Any]]:
    """The CSV rows of the paired differences that have a test (two or more shared seeds)."""
    return [
        {
            "town": town,
            "algo": a,
            "baseline": b,
            "n": pdiff.n,
            "seeds": " ".join(map(str, seeds)),
            "mean_diff_pp": pdiff.mean,
            "ci_low": pdiff.low,
            "ci_high": pdiff.high,
            "t": pdiff.t,
            "df": pdiff.df,
            "p": pdiff.p,
        }
        for town, a, b, seeds, pdiff in t.paired
        if pdiff is not None
    ]


def _route_tables(g: _Grouped, t: _Tables) -> None:
    """Per-route success and failure-mode counts, pooled across seeds."""
    t.routes = sorted({e["route"] for r in g.runs for e in r.episodes})
    for town in g.towns:
        for a in g.algos:
            eps = [e for r in g.by_algo[a] for e in r.episodes if e["town"] == town]
            if not eps:
                continue
            for route in t.routes:
                re_ = [e for e in eps if e["route"] == route]
                k = sum(int(e["success"]) for e in re_)
                t.per_route.append(
                    {
                        "town": town,
                        "algo": a,
                        "route": route,
                        "episodes": len(re_),
                        "successes": k,
                        "success_pct": 100.0 * k / len(re_) if re_ else math.nan,
                    }
                )
            counts: dict[str, int] = defaultdict(int)
            for e in eps:
                if not int(e["success"]):
                    counts[e["termination"]] += 1
            t.failure[(town, a)] = dict(counts)
    t.modes = sorted({m for c in t.failure.values() for m in c})


def _failure_rows(t: _Tables) -> list[dict[str, Any]]:
    """The CSV rows of the failure modes: one per (town, algorithm, mode)."""
    rows = []
    for (town, a), counts in t.failure.items():
        failed = sum(counts.values())
        for mode, c in sorted(counts.items()):
            rows.append(
                {
                    "town": town,
                    "algo": a,
                    "failed_episodes": failed,
                    "mode": mode,
                    "count": c,
                    "share_pct": 100.0 * c / failed,
                }
            )
    return rows


#: Each CSV file of the report: its name, its columns and its rows taken from the tables.
_CSV_FILES: tuple[tuple[str, tuple[str, ...], Callable[[_Tables], list[dict[str, Any]]]], ...] = (
    (
        "table.csv",
        (
            "town",
            "algo",
            "method",
            "n_seeds",
            "seeds",
            *(f"{k}_{s}" for k, _ in METRICS for s in ("mean", "std")),
        ),
        lambda t: t.table,
    ),
    (
        "seeds.csv",
        (
            "town",
            "algo",
            "seed",
            "episodes",
            "successes",
            "collisions",
            "lane_invasions",
            *(k for k, _ in METRICS),
        ),
        lambda t: t.seeds,
    ),
    (
        "success_ci.csv",
        (
            "town",
            "algo",
            "method",
            "n_seeds",
            "mean",
            "std",
            "ci_low",
            "ci_high",
            "ci_low_clipped",
            "ci_high_clipped",
        ),
        lambda t: t.success_ci,
    ),
    (
        "paired.csv",
        ("town", "algo", "baseline", "n", "seeds", "mean_diff_pp", "ci_low", "ci_high", "t", "df", "p"),
        _paired_rows,
    ),
    (
        "per_route.csv",
        ("town", "algo", "route", "episodes", "successes", "success_pct"),
        lambda t: [row for row in t.per_route if row["episodes"]],  # a route no episode drew has no rate
    ),
    ("failure_modes.csv", ("town", "algo", "failed_episodes", "mode", "count", "share_pct"), _failure_rows),
)


def _md_metric_tables(g: _Grouped, t: _Tables, heading: str = "## {town}") -> list[str]:
    """One Markdown table per town (under ``heading``): every metric as mean +- std across seeds."""
    md = []
    for town in g.towns:
        if town in t.town_warnings:
            md += [f"> Warning: {t.town_warnings[town]}", ""]
        headers = ["Method", "Seeds"] + [title.format(episodes=t.eps_labels[town]) for _, title in METRICS]
        rows = []
        for row in t.table:
            if row["town"] != town:
                continue
            cells = [row["method"], str(row["n_seeds"])]
            for key, _ in METRICS:
                mean, std, nd = row[f"{key}_mean"], row[f"{key}_std"], _DECIMALS[key]
                cells.append(_fmt(mean, nd) if math.isnan(std) else f"{_fmt(mean, nd)} +- {_fmt(std, nd)}")
            rows.append(cells)
        md += [heading.format(town=town), "", *markdown_table(headers, rows), ""]
    return md


def _md_success_ci(g: _Grouped, t: _Tables) -> list[str]:
    """The success intervals, one row per algorithm and one column per town."""
    ci = {(row["town"], row["algo"]): row for row in t.success_ci}
    rows = []
    for a in g.algos:
        cells = [g.display[a]]
        for town in g.towns:
            row = ci.get((town, a))
            if row is None:
                cells.append("-")
                continue
            lo, hi = row["ci_low_clipped"], row["ci_high_clipped"]
            interval = "no interval" if math.isnan(lo) else f"[{_fmt(lo, 1)}, {_fmt(hi, 1)}]"
            cells.append(f"{_fmt(row['mean'], 1)} {interval} (n={row['n_seeds']})")
        rows.append(cells)
    return [
        "## Success, 95% Student-t interval across seeds",
        "",
        *markdown_table(["Method", *g.towns], rows),
        "",
        "Intervals are clipped to [0, 100] for display (the CSV keeps the unclipped ends); one seed gives",
        "no interval.",
        "",
    ]


def _md_paired(g: _Grouped, t: _Tables) -> list[str]:
    """The seed-paired differences; a pair with under two shared seeds says so in its row."""
    rows = []
    for town, a, b, seeds, pdiff in t.paired:
        if pdiff is None:
            rows.append(
                [town, g.display[a], g.display[b], str(len(seeds)), "needs >= 2 shared seeds", "", "", ""]
            )
            continue
        rows.append(
            [
                town,
                g.display[a],
                g.display[b],
                str(pdiff.n),
                _fmt(pdiff.mean, 1),
                f"[{_fmt(pdiff.low, 1)}, {_fmt(pdiff.high, 1)}]",
                _fmt(pdiff.t, 1),
                _fmt_p(pdiff.p),
            ]
        )
    headers = ["Town", "Method", "Baseline", "n", "mean diff [pp]", "95% CI [pp]", "t(n-1)", "p"]
    return [
        "## Seed-paired success differences (method - baseline, percentage points)",
        "",
        *markdown_table(headers, rows),
        "",
    ]


def _md_routes_and_failures(g: _Grouped, t: _Tables) -> list[str]:
    """Per-route success and the failure-mode composition, pooled across seeds."""
    route_rows, failure_rows = [], []
    for (town, a), c in t.failure.items():  # the (town, algorithm) pairs with episodes, in table order
        by_route = {row["route"]: row for row in t.per_route if row["town"] == town and row["algo"] == a}
        route_rows.append(
            [g.display[a], town]
            + ["-" if not by_route[r]["episodes"] else f"{by_route[r]['success_pct']:.0f}" for r in t.routes]
        )
        nf = sum(c.values())
        failure_rows.append(
            [g.display[a], town, str(nf)]
            + [f"{100.0 * c.get(m, 0) / nf:.0f}" if nf else "-" for m in t.modes]
        )
    return [
        "## Per-route success [%] (pooled across seeds: successes / episodes on that route)",
        "",
        *markdown_table(["Method", "Town", *t.routes], route_rows),
        "",
        "## Failure-mode composition among failed episodes [%] (pooled across seeds)",
        "",
        *markdown_table(["Method", "Town", "failed", *t.modes], failure_rows),
        "",
    ]


def _markdown(
    runs_dir: Path,
    g: _Grouped | None,
    t: _Tables | None,
    skipped: Sequence[str],
    baselines: Sequence[str],
    files: Sequence[Path],
    shift_md: Sequence[str] = (),
) -> str:
    """The report's Markdown, read from the tables: a header, then one section per table.

    ``g`` and ``t`` are None when no run has a clean evaluation (only shifts, ``shift_md``).
    """
    md = ["# Held-out evaluation report", ""]
    if g is not None:
        md.append(f"Runs: `{Path(runs_dir)}`; {len(g.runs)} evaluated runs, {len(g.algos)} algorithms.")
    else:
        md.append(f"Runs: `{Path(runs_dir)}`; no clean evaluation (`eval/`), held-out shifts only.")
    md.append("Metrics are computed per training seed over that seed's evaluation episodes, then reported as")
    md.append("mean +- standard deviation across seeds. Event rates are totals over distance per seed.")
    md.append("")
    if g is not None:
        md += evaluation_settings(g.runs)
    md += [f"- skipped {s}" for s in skipped]
    if skipped:
        md.append("")
    if g is not None and t is not None:
        md += _md_metric_tables(g, t) + _md_success_ci(g, t)
        if baselines:
            md += _md_paired(g, t)
        md += _md_routes_and_failures(g, t)
    md += list(shift_md)
    md += ["Files: " + ", ".join(p.name for p in files), ""]
    return "\n".join(md)


# --------------------------------------------------------------------------------------------
# held-out shifts


def group_by_shift(runs: Iterable[EvaluatedRun]) -> dict[str, list[EvaluatedRun]]:
    """Evaluations by held-out shift label, the clean one (``""``) first, then the labels sorted."""
    groups: dict[str, list[EvaluatedRun]] = defaultdict(list)
    for r in runs:
        groups[r.shift].append(r)
    return {k: groups[k] for k in sorted(groups, key=lambda k: (k != "", k))}


def trained_with(runs: Sequence[EvaluatedRun]) -> str:
    """What the runs were trained with for the shifted keys (their meta.json), e.g. ``weather=default``."""
    texts = []
    for r in runs:
        base = (r.meta or {}).get("trained_with")
        if isinstance(base, Mapping):
            text = ", ".join(f"{k}={'default' if v is None else v}" for k, v in sorted(base.items()))
        else:
            text = "not recorded"
        if text not in texts:
            texts.append(text)
    return " / ".join(texts)


#: Columns of ``shift_paired.csv``: each shift's success against the clean evaluation, seed-paired.
_SHIFT_PAIRED_FIELDS = (
    "shift",
    "town",
    "algo",
    "n",
    "seeds",
    "clean_success_pct",
    "shifted_success_pct",
    "mean_diff_pp",
    "ci_low",
    "ci_high",
    "t",
    "df",
    "p",
)


@dataclass
class _ShiftTables:
    """The shift section as data: per shift the grouped runs and their metric tables."""

    groups: dict[str, tuple[_Grouped, _Tables]] = field(default_factory=dict)
    rows: list[dict[str, Any]] = field(default_factory=list)  # shifts.csv
    paired: list[dict[str, Any]] = field(default_factory=list)  # shift_paired.csv


def _shift_tables(by_shift: dict[str, list[EvaluatedRun]], runs_dir: Path) -> _ShiftTables:
    """Metric tables per shift, and each shift's seed-paired success change against the clean runs."""
    st = _ShiftTables()
    clean = {(r.algo, r.seed): r for r in by_shift.get("", [])}
    for label, runs in by_shift.items():
        if not label:
            continue
        g = _group(runs, runs_dir, ())
        t = _Tables()
        _metric_tables(g, t)
        st.groups[label] = (g, t)
        st.rows += [{"shift": label, **row} for row in t.table]
        for town in g.towns:
            for a in g.algos:
                pairs = [
                    (clean[(a, r.seed)], r)
                    for r in g.by_algo[a]
                    if town in r.aggregates and (a, r.seed) in clean and town in clean[(a, r.seed)].aggregates
                ]
                if not pairs:
                    continue
                before = [float(c.aggregates[town]["success_pct"]) for c, _ in pairs]
                after = [float(r.aggregates[town]["success_pct"]) for _, r in pairs]
                seeds = [r.seed for _, r in pairs]
                row = {
                    "shift": label,
                    "town": town,
                    "algo": a,
                    "n": len(pairs),
                    "seeds": " ".join(map(str, seeds)),
                    "clean_success_pct": float(np.mean(before)),
                    "shifted_success_pct": float(np.mean(after)),
                }
                if len(pairs) >= 2:
                    d = paired_difference(after, before, seeds=seeds)
                    row.update(mean_diff_pp=d.mean, ci_low=d.low, ci_high=d.high, t=d.t, df=d.df, p=d.p)
                else:
                    row.update(mean_diff_pp=after[0] - before[0])
                st.paired.append(row)
    return st


def _md_shifts(st: _ShiftTables) -> list[str]:
    """The shift section: per shift its setting, one metric table per town, the change against clean."""
    md = [
        "## Held-out shifts",
        "",
        "The same selected checkpoints evaluated with one environment setting changed",
        "(`town-gym eval RUN --set env.KEY=VALUE`, files in `eval/shift_KEY=VALUE/`): trained in the",
        "run's setting, tested in the shifted one.",
        "",
    ]
    for label, (g, t) in st.groups.items():
        md += [f"### Shift `{label}` (trained with {trained_with(g.runs)})", ""]
        md += evaluation_settings(g.runs)
        md += _md_metric_tables(g, t, heading=f"#### {{town}}, tested with `{label}`")
        rows = []
        for row in st.paired:
            if row["shift"] != label:
                continue
            if "p" in row:
                change = [
                    _fmt(row["mean_diff_pp"], 1),
                    f"[{_fmt(row['ci_low'], 1)}, {_fmt(row['ci_high'], 1)}]",
                    _fmt_p(row["p"]),
                ]
            else:
                change = [_fmt(row["mean_diff_pp"], 1), "needs >= 2 shared seeds", ""]
            rows.append(
                [
                    row["town"],
                    g.display[row["algo"]],
                    str(row["n"]),
                    _fmt(row["clean_success_pct"], 1),
                    _fmt(row["shifted_success_pct"], 1),
                    *change,
                ]
            )
        if rows:
            headers = ["Town", "Method", "n", "clean [%]", "shifted [%]", "diff [pp]", "95% CI [pp]", "p"]
            md += [
                f"#### Success change under `{label}` (shifted - clean, seed-paired)",
                "",
                *markdown_table(headers, rows),
                "",
            ]
    return md


def build_report(
    runs_dir: Path,
    out_dir: Path | None = None,
    baselines: Sequence[str] = (),
    only: Sequence[Path] | None = None,
) -> ReportFiles:
    """Write the report for every evaluated run below ``runs_dir``.

    The phases: load the runs, group them, build the tables (data), then write the CSVs, the
    charts and the Markdown from those tables. The paper's tables come from the clean
    evaluations (``eval/``); held-out shifts (``eval/shift_<label>/``) get a section of their
    own, grouped by shift, with ``shifts.csv`` and ``shift_paired.csv`` (only when there are
    shifts, so a report without them has exactly the paper's files).

    Args:
        runs_dir: folder holding run directories (any depth).
        out_dir: where to write; defaults to ``runs_dir / "report"``.
        baselines: algorithm names; every other algorithm gets seed-paired success differences
            against each of them.
        only: report just these run directories (:func:`load_runs`).

    Returns:
        The paths written (Markdown, CSVs, PNGs).

    Raises:
        KeyError: a baseline that has no evaluated run.
    """
    runs, skipped, notes = load_runs(runs_dir, only)
    out_dir = Path(out_dir) if out_dir is not None else Path(runs_dir) / "report"
    by_shift = group_by_shift(runs)
    clean = by_shift.get("", [])
    if not clean and baselines:
        raise KeyError(f"baseline {baselines[0]!r} has no clean evaluation below {runs_dir} (only shifts)")
    g = t = None
    if clean:
        g = _group(clean, runs_dir, baselines)
        t = _Tables()
        _metric_tables(g, t)
        _success_ci_table(g, t)
        _paired_table(g, t, baselines)
        _route_tables(g, t)
        notes += [t.town_warnings[town] for town in g.towns if town in t.town_warnings]
    st = _shift_tables(by_shift, runs_dir) if len(by_shift) > (1 if clean else 0) else None

    out_dir.mkdir(parents=True, exist_ok=True)
    csvs, pngs = [], []
    if g is not None and t is not None:
        for name, cols, rows in _CSV_FILES:
            atomic_write_csv(out_dir / name, rows(t), list(cols))
            csvs.append(out_dir / name)
        pngs += [
            _success_chart(out_dir / "success.png", g.towns, g.algos, g.display, g.ac_input, t.summary),
            _failure_chart(out_dir / "failure_modes.png", g.towns, g.algos, g.display, t.failure, t.modes),
        ]
        curves = _validation_curves(out_dir / "validation.png", clean, g.algos, g.display)
        if curves is not None:
            pngs.append(curves)
    if st is not None:
        table_cols = next(cols for name, cols, _ in _CSV_FILES if name == "table.csv")
        atomic_write_csv(out_dir / "shifts.csv", st.rows, ["shift", *table_cols])
        atomic_write_csv(out_dir / "shift_paired.csv", st.paired, list(_SHIFT_PAIRED_FIELDS))
        csvs += [out_dir / "shifts.csv", out_dir / "shift_paired.csv"]
        notes += [w for _, (_, ts) in st.groups.items() for w in ts.town_warnings.values()]
    md_path = out_dir / "report.md"
    shift_md = _md_shifts(st) if st is not None else ()
    atomic_write_text(md_path, _markdown(runs_dir, g, t, skipped, baselines, (*csvs, *pngs), shift_md))
    return ReportFiles(md_path, tuple(csvs), tuple(pngs), tuple(notes))


_GROUP_TITLE = {
    "f_t": "actor-critic on f_t",
    "s_t": "actor-critic on s_t",
    "other": "other (SB3 / privileged)",
}


def _success_chart(path, towns, algos, display, ac_input, summary) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [g for g in ("f_t", "s_t", "other") if any(ac_input[a] == g for a in algos)]
    ordered = [a for g in groups for a in algos if ac_input[a] == g]
    colours = {"f_t": "tab:blue", "s_t": "tab:orange", "other": "tab:gray"}
    fig, axes = plt.subplots(
        1, len(towns), figsize=(max(4.0, 0.6 * len(ordered) + 2) * len(towns), 4.2), squeeze=False
    )
    for ax, town in zip(axes[0], towns, strict=True):
        xs, x = [], 0.0
        prev = None
        for a in ordered:
            if prev is not None and ac_input[a] != prev:
                x += 0.8
            xs.append(x)
            x += 1.0
            prev = ac_input[a]
        for xi, a in zip(xs, ordered, strict=True):
            iv = summary[town].get(a, {}).get("success_pct")
            if iv is None:
                continue
            lo, hi = _clip_pct(iv.low), _clip_pct(iv.high)
            yerr = None if math.isnan(lo) else [[iv.mean - lo], [hi - iv.mean]]
            ax.bar(
                xi, iv.mean, color=colours[ac_input[a]], yerr=yerr, capsize=3, label=_GROUP_TITLE[ac_input[a]]
            )
        ax.set_xticks(xs, [display[a] for a in ordered], rotation=45, ha="right", fontsize=8)
        ax.set_ylim(0, 100)
        ax.set_ylabel("success [%]")
        ax.set_title(f"{town}: success, mean across seeds (95% t-interval)", fontsize=9)
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles, strict=True))
        ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    fig.tight_layout()
    atomic_save(path, lambda tmp: fig.savefig(tmp, dpi=120))
    plt.close(fig)
    return path


def _validation_curves(path, runs, algos, display) -> Path | None:
    """Source-town validation success against training steps, one line per run (selection.csv)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = []
    for r in runs:
        if r.validation:
            rows = r.validation
            series.append((r, [int(x["step"]) for x in rows], [float(x["success_pct"]) for x in rows]))
    if not series:
        return None
    fig, ax = plt.subplots(figsize=(7, 4))
    cmap = plt.get_cmap("tab10")
    styles = ("-", "--", ":", "-.")
    seen: dict[str, int] = {}
    for r, steps, succ in series:
        k = seen[r.algo] = seen.get(r.algo, -1) + 1
        ax.plot(
            steps,
            succ,
            marker="o",
            ms=3,
            ls=styles[k % len(styles)],
            color=cmap(algos.index(r.algo) % 10),
            label=f"{display[r.algo]} seed {r.seed}",
        )
    ax.set_xlabel("training steps")
    ax.set_ylabel("source-town validation success [%]")
    ax.set_ylim(-2, 102)
    ax.set_title("Checkpoint selection: source-town validation")
    ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_save(path, lambda tmp: fig.savefig(tmp, dpi=120))
    plt.close(fig)
    return path


def _failure_chart(path, towns, algos, display, failure, modes) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(towns), figsize=(max(4.0, 0.6 * len(algos) + 2) * len(towns), 4.2), squeeze=False
    )
    cmap = plt.get_cmap("tab10")
    for ax, town in zip(axes[0], towns, strict=True):
        present = [a for a in algos if (town, a) in failure]
        bottom = np.zeros(len(present))
        for j, m in enumerate(modes):
            share = np.array(
                [
                    100.0 * failure[(town, a)].get(m, 0) / max(1, sum(failure[(town, a)].values()))
                    for a in present
                ]
            )
            ax.bar(range(len(present)), share, bottom=bottom, color=cmap(j % 10), label=m)
            bottom += share
        ax.set_xticks(range(len(present)), [display[a] for a in present], rotation=45, ha="right", fontsize=8)
        ax.set_ylim(0, 100)
        ax.set_ylabel("share of failed episodes [%]")
        ax.set_title(f"{town}: failure modes")
        if modes:
            ax.legend(fontsize=7)
    fig.tight_layout()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        atomic_save(path, lambda tmp: fig.savefig(tmp, dpi=120))
    plt.close(fig)
    return path
