"""``plan_sweep``: the body of ``town-gym sweep``'s checks, callable without click."""

from pathlib import Path

import pytest

from cli.sweep import Backend, SweepNotStarted, SweepUsageError, plan_sweep


def test_local_defaults_resolve(tmp_path):
    spec, backend = plan_sweep("ppo, a2c", "2,3", budget="debug", out=tmp_path, towns="Town03")
    assert backend == Backend("local", jobs=1)
    assert spec.algos == ("ppo", "a2c") and spec.seeds == (2, 3) and spec.towns == ("Town03",)
    assert spec.out == Path(tmp_path).absolute() and spec.budget == "debug"
    assert not list(tmp_path.iterdir())  # planning writes nothing


def test_ray_defaults_resolve_without_reaching_a_local_cluster(tmp_path):
    _, backend = plan_sweep("ppo", "2", out=tmp_path, backend="ray", address="local")
    assert backend == Backend("ray", address="local", gpus_per_run=0.0, cpus_per_run=1.0, max_retries=3)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"algos": ""}, "--algos is empty"),
        ({"seeds": "2,x"}, "--seeds must be integers, got '2,x'"),
        ({"jobs": 0}, "--jobs must be at least 1"),
        ({"cpus_per_run": 2.0}, "--cpus-per-run is an option of --backend ray"),
        ({"backend": "ray", "address": "local", "cpus_per_run": 0.0}, "--cpus-per-run > 0"),
        ({"algos": "nope"}, "nope"),
    ],
)
def test_usage_errors_are_plain_exceptions(tmp_path, kwargs, needle):
    args = {"algos": "ppo", "seeds": "2", "out": tmp_path, **kwargs}
    with pytest.raises(SweepUsageError) as e:
        plan_sweep(**args)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_an_unparsable_ray_address_does_not_start(tmp_path):
    with pytest.raises(SweepNotStarted, match="is not auto, local, HOST:PORT"):
        plan_sweep("ppo", "2", out=tmp_path, backend="ray", address="nowhere")
