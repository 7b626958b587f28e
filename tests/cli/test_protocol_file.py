"""The protocol file under the algorithm files: the same resolved values, only deviations, budgets merge."""

from pathlib import Path

import pytest
import yaml

from cli import registry

RECORDED = yaml.safe_load((Path(__file__).parent / "data" / "resolved_hyperparams.yaml").read_text())


def _with_file() -> list[str]:
    return sorted(n for n in registry.algorithms() if registry.hyperparams_path(n) is not None)


def test_every_algorithm_with_a_file_is_recorded():
    assert _with_file() == sorted(RECORDED)  # a new algorithm's budgets are recorded with it


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_layered_files_resolve_to_the_recorded_hyperparameters(name):
    assert sorted(registry.budgets(name)) == sorted(RECORDED[name])
    for budget, expected in RECORDED[name].items():
        assert registry.resolve_hyperparams(name, budget) == expected, (name, budget)


def _leaves(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict) and v:
            yield from _leaves(v, (*prefix, k))
        else:
            yield (*prefix, k), v


def _get(d, path):
    for k in path:
        if not isinstance(d, dict) or k not in d:
            return "<unset>"
        d = d[k]
    return d


@pytest.mark.parametrize("path", sorted(registry.HYPERPARAMS_DIR.glob("*.yaml")), ids=lambda p: p.stem)
def test_algorithm_files_hold_only_their_deviations_from_the_protocol(path):
    if path.stem == registry.PROTOCOL_NAME:
        return
    proto = yaml.safe_load(registry.protocol_path().read_text())
    data = yaml.safe_load(path.read_text())
    base = proto["defaults"]
    for key, value in _leaves(data.get("defaults") or {}):
        assert _get(base, key) != value, f"{path.name}: defaults.{'.'.join(key)} restates the protocol"
    base = registry._deep_merge(base, data.get("defaults") or {})
    for budget, table in (data.get("budgets") or {}).items():
        under = registry._deep_merge(base, (proto["budgets"].get(budget) or {}))
        for key, value in _leaves(table or {}):
            where = f"{path.name}: budgets.{budget}.{'.'.join(key)}"
            assert _get(under, key) != value, f"{where} restates a lower layer"


def test_budgets_merge_left_to_right():
    cpu_debug = registry.resolve_hyperparams("ppo", "cpu,debug")
    assert cpu_debug == registry.resolve_hyperparams("ppo", ["cpu", "debug"])
    assert cpu_debug == registry.resolve_hyperparams("ppo", ["cpu,", " debug"])
    # debug's values win where both set one; cpu's stay where debug sets none
    assert (cpu_debug["steps"], cpu_debug["n_envs"], cpu_debug["algo"]["n_steps"]) == (256, 1, 64)
    assert cpu_debug["val_episodes"] == 2 and cpu_debug["eval_every"] == 128
    debug_cpu = registry.resolve_hyperparams("ppo", "debug,cpu")
    assert (debug_cpu["steps"], debug_cpu["n_envs"], debug_cpu["algo"]["n_steps"]) == (300000, 4, 512)
    # a budget layered on paper keeps the paper's camera where it sets no camera field of its own
    assert registry.resolve_hyperparams("ppo", "paper,cpu_camera")["env"]["camera"] == {
        "supersample": 4, "width": 64, "height": 64,
    }


def test_budget_errors_name_the_choices(tmp_path, monkeypatch):
    with pytest.raises(registry.RegistryError, match=r"unknown budget 'cpux' for ppo; valid: paper, cpu, "):
        registry.resolve_hyperparams("ppo", "debug,cpux")
    with pytest.raises(registry.RegistryError, match="no budget named"):
        registry.resolve_hyperparams("ppo", " , ")
    with pytest.raises(registry.RegistryError, match="unknown budget 'demo' for ppo"):
        registry.resolve_hyperparams("ppo", "demo")  # dreamer.yaml's own budget is not the protocol's
    monkeypatch.setattr(registry, "HYPERPARAMS_DIR", tmp_path)
    (tmp_path / "algo.yaml").write_text("defaults: {steps: 10}\npresets: {debug: {}}\n")
    with pytest.raises(registry.RegistryError, match=r"algo.yaml: unknown top-level .*'presets' is now"):
        registry.resolve_hyperparams("algo", "debug")
    (tmp_path / "algo.yaml").write_text("defaults: {steps: 10}\nbudgets: {debug: {}}\n")
    with pytest.raises(registry.RegistryError, match=r"protocol.yaml is missing"):
        registry.resolve_hyperparams("algo", "debug")
    protocol = "defaults: {steps: 5, eval_every: 1}\nbudgets: {short: {steps: 2}}\n"
    (tmp_path / "protocol.yaml").write_text(protocol)
    assert registry.budgets("algo") == ["short", "debug"]
    resolved = registry.resolve_hyperparams("algo", "debug")
    assert resolved == {"steps": 10, "eval_every": 1, "env": {}, "algo": {}}
    assert registry.resolve_hyperparams("algo", "debug,short")["steps"] == 2
    assert registry.hyperparams_path("protocol") is None  # the protocol is no algorithm's file
    (tmp_path / "protocol.yaml").write_text("defaults: {}\nvariants: {}\n")
    with pytest.raises(registry.RegistryError, match=r"protocol.yaml: unknown top-level keys \['variants'\]"):
        registry.resolve_hyperparams("algo", "debug")
