"""Parameter sweeps (issue 14): the sweep file, its points, a known-answer sweep, executors."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.experiments import sweep as sw

SPRING = """
model = "spring-damper"
base = "preset"
[protocol]
amplitude_mm = 1.6
bandwidth_hz = 90.0
force_N = 5.0
variant = "paper"
[sample]
method = "grid"
[sensitivity]
relative_step = 0.05
[parameters]
stiffness_N_per_m = {min = 1000.0, max = 3000.0, n = 3}
damping_Ns_per_m = {values = [5.0, 10.0]}
"""


def _spec(tmp_path, text=SPRING, name="sweep.toml"):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_grid_points_and_trials(tmp_path):
    spec = sw.load_spec(_spec(tmp_path))
    pts = sw.points(spec)
    assert len(pts) == 6
    assert {p["stiffness_N_per_m"] for p in pts} == {1000.0, 2000.0, 3000.0}
    specs = sw.trial_specs(spec)
    assert len(specs) == 6 + 1 + 2 * 2  # points, base, ± each parameter
    plus = [s for s in specs if s["kind"] == "plus" and s["parameter"] == "stiffness_N_per_m"]
    assert plus[0]["overrides"] == {"stiffness_N_per_m": pytest.approx(3712.0 * 1.05)}


@pytest.mark.parametrize("method", ["random", "latin-hypercube"])
def test_sampled_points_lie_in_their_ranges(tmp_path, method):
    text = SPRING.replace('method = "grid"', f'method = "{method}"\nn = 50').replace(
        "damping_Ns_per_m = {values = [5.0, 10.0]}",
        'damping_Ns_per_m = {min = 1.0, max = 100.0, scale = "log"}').replace(
        ", n = 3}", "}")  # fmt: skip
    spec = sw.load_spec(_spec(tmp_path, text))
    pts = pd.DataFrame(sw.points(spec))
    assert len(pts) == 50
    assert pts["stiffness_N_per_m"].between(1000, 3000).all()
    assert pts["damping_Ns_per_m"].between(1, 100).all()
    if method == "latin-hypercube":  # one point in each of the 50 strata of every axis
        strata = np.floor((pts["stiffness_N_per_m"] - 1000) / 2000 * 50).astype(int)
        assert sorted(strata) == list(range(50))
    assert sw.points(spec) == sw.points(sw.load_spec(_spec(tmp_path, text, "again.toml")))


@pytest.mark.parametrize("edit, message", [
    (("stiffness_N_per_m = {", "stiffnes_N_per_m = {"), "allowed: stiffness_N_per_m, damping"),
    (("min = 1000.0, max = 3000.0", "min = 3000.0, max = 1000.0"), "min < max"),
    (('model = "spring-damper"', 'model = "nope"'), "registered models"),
    (("n = 3}", "n = 1}"), "integer >= 2"),
    (("force_N = 5.0", "force_N = -5.0"), "protocol.force_N"),
    (("[sensitivity]", "[sensitivty]"), "unknown key"),
    (("damping_Ns_per_m = {values", "force_offset_N = {values"), "is 0 in the base set"),
])  # fmt: skip
def test_bad_sweep_files_name_the_field(tmp_path, edit, message):
    path = _spec(tmp_path, SPRING.replace(*edit))
    with pytest.raises(sw.SweepError, match=message):
        sw.load_spec(path)
    res = CliRunner().invoke(main, ["sweep", str(path), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()


def test_apply_validates_nested_fields():
    from vexatlab.presets import cat_soleus

    p = cat_soleus()
    q = sw.apply(p, {"sarcomere.crossbridge_stiffness_norm": 60.0})
    assert q.sarcomere.crossbridge_stiffness_norm == 60.0
    assert q.architecture == p.architecture
    with pytest.raises(ValueError):
        sw.apply(p, {"architecture.max_isometric_force_N": -1.0})
    assert "sarcomere.crossbridge_damping_norm" in sw.parameter_names(p)


def _sweep(tmp_path, *args):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["sweep", str(_spec(tmp_path)), "--out", str(out),
                                    "--no-progress", *args])  # fmt: skip
    assert res.exit_code == 0, res.output
    return out, res


def test_known_answer_sweep(tmp_path):
    """A spring-damper sweep returns the K and B it was given, and K's sensitivity to K is 1."""
    out, res = _sweep(tmp_path, "--jobs", "1")
    results = pd.read_csv(out / "results.csv")
    pts = results[results["kind"] == "point"]
    assert (pts["status"] == "ok").all() and len(pts) == 6
    # identified against set (paper variant: the exact derivative, so B within 0.1 %)
    np.testing.assert_allclose(pts["stiffness_N_per_m"], pts["param.stiffness_N_per_m"],
                               rtol=2e-3)  # fmt: skip
    np.testing.assert_allclose(pts["damping_Ns_per_m"], pts["param.damping_Ns_per_m"], rtol=2e-3)
    manifest = json.loads((out / "manifest.json").read_text())
    sens = manifest["sensitivity"]["stiffness_N_per_m"]
    assert sens["stiffness_N_per_m"] == pytest.approx(1.0, abs=5e-3)
    assert abs(sens["damping_Ns_per_m"]) < 5e-3
    for name in ("results.parquet", "sweep_outputs.png", "sensitivity.png"):
        assert (out / name).is_file(), name
    assert not list((out / "cache").glob("traces/*.npz"))  # no traces unless --keep-traces
    # a rerun computes nothing
    _, res = _sweep(tmp_path, "--jobs", "1")
    assert "11 from cache, 0 computed" in res.output


def test_dask_local_gives_the_local_results(tmp_path):
    pytest.importorskip("dask.distributed")
    local, _ = _sweep(tmp_path / "a", "--jobs", "1")
    dask, res = _sweep(tmp_path / "b", "--executor", "dask-local", "--workers", "2",
                       "--batch-size", "3")  # fmt: skip
    assert "Dask dashboard" in res.output
    a = pd.read_csv(local / "results.csv").drop(columns="wall_s")
    b = pd.read_csv(dask / "results.csv").drop(columns="wall_s")
    pd.testing.assert_frame_equal(a, b)


def test_a_killed_dask_worker_loses_no_trial(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    from tests._toy_trials import suicidal_trial
    from vexatlab.study import run_trials

    marker = tmp_path / "died"
    specs = [{"x": float(i), "die": i == 5, "marker": str(marker)} for i in range(12)]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:  # fmt: skip
        rows, counts = run_trials(specs, suicidal_trial, tmp_path / "cache", progress=False,
                                  executor=client.get_executor(), batch_size=2)  # fmt: skip
    assert marker.exists()  # a worker did die mid-sweep
    assert [r["y"] for r in rows] == [float(i) ** 2 for i in range(12)]
    assert counts["total"] == counts["ok"] == 12 and counts["failed"] == 0
    assert len(list((tmp_path / "cache" / "trials").glob("*.json"))) == 12


def test_a_worker_with_other_code_is_refused(tmp_path):
    from tests._toy_trials import toy_trial
    from vexatlab import study

    with pytest.raises(RuntimeError, match="other code than the client"):
        study._execute_batch(toy_trial, [("id", {"x": 1.0})], "not this code", False)
