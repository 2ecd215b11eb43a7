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

    with pytest.raises(study.ExecutorError, match="other code than the client"):
        study._execute_batch(toy_trial, [("id", {"x": 1.0})], "not this code", False)


# ---- the streaming batch runner (bounded client memory, one cache file a batch) --------------


def _toy_specs(n, **extra):
    return [{"x": float(i)} | extra for i in range(n)]


def test_batches_resume_after_a_killed_client(tmp_path):
    from tests._toy_trials import toy_trial
    from vexatlab.study import StudyInterrupted, iter_batch_rows, run_batches

    with pytest.raises(StudyInterrupted):
        run_batches(_toy_specs(10), toy_trial, tmp_path, batch_size=3, progress=False,
                    stop_after=4)  # fmt: skip
    # batches of 3: the client stopped after two batches (6 trials), and they are on disk
    assert len(list((tmp_path / "batches").glob("*.json.gz"))) == 2
    bids, counts = run_batches(_toy_specs(10), toy_trial, tmp_path, batch_size=3,
                               progress=False)  # fmt: skip
    assert (counts["total"], counts["cached"], counts["computed"]) == (10, 6, 4)
    assert len(bids) == 4  # 3 + 3 + 3 + 1
    rows = [r for batch in iter_batch_rows(tmp_path, bids) for r in batch]
    assert [r["y"] for r in rows] == [float(i) ** 2 for i in range(10)]
    _, counts = run_batches(_toy_specs(10), toy_trial, tmp_path, batch_size=3, progress=False)
    assert (counts["cached"], counts["computed"]) == (10, 0)


def test_a_rerun_keeps_the_cache_batch_size(tmp_path):
    from tests._toy_trials import toy_trial
    from vexatlab.study import run_batches

    notes = []
    run_batches(_toy_specs(6), toy_trial, tmp_path, batch_size=2, progress=False)
    bids, counts = run_batches(_toy_specs(6), toy_trial, tmp_path, batch_size=5,
                               progress=False, echo=notes.append)  # fmt: skip
    assert counts["computed"] == 0 and counts["batch_size"] == 2 and len(bids) == 3
    assert "batches of 2 trials" in notes[0]


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "other trials"])
def test_a_corrupt_batch_file_is_recomputed_with_a_warning(tmp_path, damage):
    import gzip

    from tests._toy_trials import toy_trial
    from vexatlab.study import BatchCache, iter_batch_rows, run_batches

    bids, _ = run_batches(_toy_specs(6), toy_trial, tmp_path, batch_size=3, progress=False)
    path = BatchCache(tmp_path).path(bids[1])
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x1f\x8b" + bytes(range(200)))
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a valid file, but of the first batch's trials
        path.write_bytes(BatchCache(tmp_path).path(bids[0]).read_bytes())
    assert gzip.decompress(raw)  # the original was a valid gzip file
    notes = []
    bids2, counts = run_batches(_toy_specs(6), toy_trial, tmp_path, batch_size=3,
                                progress=False, echo=notes.append)  # fmt: skip
    assert bids2 == bids
    assert (counts["cached"], counts["computed"]) == (3, 3)
    assert any("could not be read" in n and str(path) in n for n in notes)
    rows = [r for batch in iter_batch_rows(tmp_path, bids) for r in batch]
    assert [r["y"] for r in rows] == [float(i) ** 2 for i in range(6)]


def test_only_the_failed_trials_of_a_batch_are_rerun(tmp_path):
    from tests._toy_trials import flaky_trial
    from vexatlab.study import iter_batch_rows, run_batches

    ready = tmp_path / "ready"
    specs = [{"x": float(i), "ready": str(ready if i == 1 else tmp_path)} for i in range(4)]
    bids, counts = run_batches(specs, flaky_trial, tmp_path / "c", batch_size=4, progress=False)
    assert (counts["ok"], counts["failed"]) == (3, 1)
    first = [r["wall_s"] for r in next(iter_batch_rows(tmp_path / "c", bids))]
    ready.write_text("now")
    bids, counts = run_batches(specs, flaky_trial, tmp_path / "c", batch_size=4, progress=False)
    assert counts == {"total": 4, "cached": 3, "computed": 1, "retried": 1, "ok": 4,
                      "failed": 0, "batch_size": 4}  # fmt: skip
    again = next(iter_batch_rows(tmp_path / "c", bids))
    assert [r["status"] for r in again] == ["ok"] * 4
    # the three finished rows are the cached ones (same wall time), the failed one was rerun
    assert [again[i]["wall_s"] for i in (0, 2, 3)] == [first[i] for i in (0, 2, 3)]


def test_local_pool_batches_equal_the_in_process_ones(tmp_path):
    from tests._toy_trials import toy_trial
    from vexatlab.study import iter_batch_rows, run_batches

    a, _ = run_batches(_toy_specs(7), toy_trial, tmp_path / "a", batch_size=2, progress=False)
    b, _ = run_batches(_toy_specs(7), toy_trial, tmp_path / "b", batch_size=2, jobs=2,
                       progress=False)  # fmt: skip
    assert a == b
    ya = [r["y"] for rows in iter_batch_rows(tmp_path / "a", a) for r in rows]
    yb = [r["y"] for rows in iter_batch_rows(tmp_path / "b", b) for r in rows]
    assert ya == yb == [float(i) ** 2 for i in range(7)]


def test_a_killed_dask_worker_loses_no_batch(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    from tests._toy_trials import suicidal_trial
    from vexatlab.study import iter_batch_rows, run_batches

    marker = tmp_path / "died"
    specs = [{"x": float(i), "die": i == 5, "marker": str(marker)} for i in range(12)]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:  # fmt: skip
        bids, counts = run_batches(specs, suicidal_trial, tmp_path / "cache", progress=False,
                                   executor=client.get_executor(), slots=2,
                                   batch_size=2)  # fmt: skip
    assert marker.exists()  # a worker did die mid-sweep
    rows = [r for batch in iter_batch_rows(tmp_path / "cache", bids) for r in batch]
    assert [r["y"] for r in rows] == [float(i) ** 2 for i in range(12)]
    assert counts["total"] == counts["ok"] == counts["computed"] == 12
    assert len(list((tmp_path / "cache" / "batches").glob("*.json.gz"))) == 6


def test_a_sweep_killed_midway_resumes_with_the_same_results(tmp_path):
    from vexatlab.study import StudyInterrupted

    path = _spec(tmp_path)
    with pytest.raises(StudyInterrupted):
        sw.run_sweep(path, tmp_path / "x", batch_size=3, progress=False, echo=lambda m: None,
                     stop_after=3)  # fmt: skip
    assert not (tmp_path / "x" / "results.csv").exists()
    m = sw.run_sweep(path, tmp_path / "x", batch_size=3, progress=False, echo=lambda m: None)
    assert (m["counts"]["cached"], m["counts"]["computed"]) == (3, 8)
    whole = sw.run_sweep(path, tmp_path / "y", batch_size=20, progress=False,
                         echo=lambda m: None)  # fmt: skip
    assert whole["counts"]["computed"] == 11
    a = pd.read_csv(tmp_path / "x" / "results.csv").drop(columns="wall_s")
    b = pd.read_csv(tmp_path / "y" / "results.csv").drop(columns="wall_s")
    pd.testing.assert_frame_equal(a, b)
    pq = pd.read_parquet(tmp_path / "x" / "results.parquet").drop(columns="wall_s")
    text = ["parameter", "error"]  # CSV reads their empty strings as NaN
    pd.testing.assert_frame_equal(pq.drop(columns=text), a.drop(columns=text), check_dtype=False)
    assert (pq[text].to_numpy() == a[text].astype(object).fillna("").to_numpy()).all()


def test_lazy_trial_plan_matches_the_list(tmp_path):
    spec = sw.load_spec(_spec(tmp_path))
    plan = sw.TrialPlan(spec)
    assert len(plan) == sw.n_trials(spec) == 11
    assert list(plan) == list(plan) == sw.trial_specs(spec)


def test_repeated_grid_values_are_an_error(tmp_path):
    path = _spec(tmp_path, SPRING.replace("[5.0, 10.0]", "[5.0, 5.0]"))
    with pytest.raises(sw.SweepError, match="distinct values"):
        sw.load_spec(path)


def _synthetic_batches(tmp_path, n_batches, per_batch=1):
    """A random-sample spring-damper sweep of ``n_batches * per_batch`` points, its rows
    written straight to a batch cache (no trial runs): the spec and the batch ids."""
    from vexatlab.study import BatchCache

    n = n_batches * per_batch
    text = SPRING.replace('method = "grid"', f'method = "random"\nn = {n}')
    text = text.replace("relative_step = 0.05", "relative_step = 0.0")
    text = text.replace(", n = 3}", "}")
    text = text.replace("{values = [5.0, 10.0]}", "{min = 5.0, max = 10.0}")
    spec = sw.load_spec(_spec(tmp_path, text))
    cache, bids, i = BatchCache(tmp_path / "cache"), [], 0
    for b in range(n_batches):
        rows = []
        for _ in range(per_batch):
            k, d = 1000.0 + i, 5.0 + i / n
            rows.append({"kind": "point", "point": i, "parameter": "", "status": "ok",
                         "error": "", "trial_id": f"t{i}", "wall_s": 0.0,
                         "overrides": {"stiffness_N_per_m": k, "damping_Ns_per_m": d},
                         "stiffness_N_per_m": k, "damping_Ns_per_m": d, "vaf_percent": 99.0,
                         "norm_stiffness_per_mm": k / 5e3, "norm_damping_s_per_mm": d / 5e3,
                         "band_lo_hz": 4.0, "band_hi_hz": 90.0, "nominal_force_N": 5.0,
                         "activation": 0.2})  # fmt: skip
            i += 1
        bid = f"b{b:06d}"
        cache.store(bid, [r["trial_id"] for r in rows], rows)
        bids.append(bid)
    return spec, bids


def test_streamed_assembly_keeps_every_kth_point(tmp_path, monkeypatch):
    """The figure's rows (every k-th point) are the same however many batches' frames were
    merged on the way (PLOTTED_FRAMES)."""
    monkeypatch.setattr(sw, "MAX_PLOTTED_POINTS", 12)
    monkeypatch.setattr(sw, "PLOTTED_FRAMES", 4)
    spec, bids = _synthetic_batches(tmp_path, 23, per_batch=3)  # 69 points: every 6th
    _, extra = sw.write_results_streamed(tmp_path, bids, spec, echo=lambda _m: None)
    results = pd.read_csv(tmp_path / "results.csv")
    assert len(results) == 69 and extra["n_points"] == 69
    shown = list(extra["plotted"]["param.stiffness_N_per_m"])
    assert shown == [1000.0 + i for i in range(0, 69, 6)]


def test_streamed_assembly_memory_does_not_grow_with_the_batches(tmp_path, monkeypatch):
    """The client's Python memory while assembling the results is bounded: 6x the batches
    (the same number of plotted points and Parquet rows a group) costs < 0.8 MB more at its
    peak. It kept one small pandas frame a batch (~17 KB each: +1.7 MB here) until the
    frames were merged every PLOTTED_FRAMES batches."""
    import gc
    import tracemalloc

    monkeypatch.setattr(sw, "MAX_PLOTTED_POINTS", 20)
    monkeypatch.setattr(sw, "PARQUET_ROW_GROUP", 20)
    monkeypatch.setattr(sw, "PLOTTED_FRAMES", 8)
    peaks = []
    for n_batches in (20, 120):
        spec, bids = _synthetic_batches(tmp_path / str(n_batches), n_batches)
        sw.write_results_streamed(tmp_path / str(n_batches), bids[:2], spec, echo=lambda _m: None)
        gc.collect()
        tracemalloc.start()
        try:
            sw.write_results_streamed(tmp_path / str(n_batches), bids, spec,
                                      echo=lambda _m: None)  # fmt: skip
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
    assert peaks[1] - peaks[0] < 0.8e6, peaks


# ---- a Dask cluster that cannot run the sweep: one line, exit 2, nothing cached (issue 24) -----

#: Worker preloads (run in each Dask worker as it starts): a worker whose code fingerprint is
#: not the client's (another vexatlab or library version on a node), and a worker that dies
#: in every trial it runs (so the scheduler gives the task up: distributed's KilledWorker).
_PRELOADS = {
    "other code": "import vexatlab.study\nvexatlab.study.code_fingerprint = lambda: 'other'\n",
    "workers keep dying": (
        "import os\nimport vexatlab.experiments.sweep as sw\n"
        "def sweep_trial(spec):\n    os._exit(1)\n"
        "sw.sweep_trial = sweep_trial\n"
    ),
}
_SMALL = SPRING.replace("relative_step = 0.05", "relative_step = 0.0").replace(
    "{values = [5.0, 10.0]}", "{values = [5.0]}")  # fmt: skip


@pytest.mark.parametrize("case, message", [
    ("other code", "runs other code than the client"),
    ("workers keep dying", "workers that ran it died (distributed KilledWorker"),
])  # fmt: skip
def test_a_cluster_that_cannot_run_the_sweep_is_one_line_exit_2(tmp_path, case, message):
    """The reported defect: both cases were handled (nothing cached) but printed a full
    traceback and exited 1, the status of a bug."""
    import os
    import subprocess
    import sys

    pytest.importorskip("dask.distributed")
    spec = _spec(tmp_path, _SMALL)
    preload = tmp_path / "preload.py"
    preload.write_text(_PRELOADS[case])
    env = os.environ | {
        "DASK_DISTRIBUTED__WORKER__PRELOAD": repr([str(preload)]),
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",
        "DASK_DISTRIBUTED__LOGGING__DISTRIBUTED": "critical",
    }
    out = tmp_path / "out"
    res = subprocess.run(
        [sys.executable, "-m", "vexatlab.cli", "sweep", str(spec), "--out", str(out),
         "--executor", "dask-local", "--workers", "1", "--batch-size", "1", "--no-progress"],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    errors = [line for line in res.stderr.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and message in errors[0], res.stderr
    assert not list((out / "cache").glob("batches/*.json.gz"))  # nothing cached
    # the rerun on a sound executor computes every trial and gives the local results
    rerun = CliRunner().invoke(main, ["sweep", str(spec), "--out", str(out), "--jobs", "1",
                                      "--no-progress"])  # fmt: skip
    assert rerun.exit_code == 0, rerun.output
    fresh = CliRunner().invoke(main, ["sweep", str(spec), "--out", str(tmp_path / "fresh"),
                                      "--jobs", "1", "--no-progress"])  # fmt: skip
    assert fresh.exit_code == 0, fresh.output
    a = pd.read_csv(out / "results.csv").drop(columns="wall_s")
    b = pd.read_csv(tmp_path / "fresh" / "results.csv").drop(columns="wall_s")
    pd.testing.assert_frame_equal(a, b)


def test_a_lost_task_is_one_line_naming_its_last_worker():
    """distributed's KilledWorker (a task whose workers all died) becomes an ExecutorError
    (one line, exit 2 at the command line); any other error of a task passes unchanged."""
    from types import SimpleNamespace

    distributed = pytest.importorskip("distributed")
    from vexatlab import study

    class Failed:
        def __init__(self, exc):
            self.exc = exc

        def result(self):
            raise self.exc

    lost = distributed.KilledWorker("task-x", SimpleNamespace(address="tcp://node:1"), 3)
    with pytest.raises(study.ExecutorError) as info:
        study.task_result(Failed(lost), "20 trials")
    text = str(info.value)
    assert "\n" not in text and "20 trials" in text and "all 4 workers" in text
    assert "tcp://node:1" in text and "not cached" in text
    with pytest.raises(ZeroDivisionError):
        study.task_result(Failed(ZeroDivisionError("a bug")), "1 trial")


# ---- --workers is capped by the machine (issue 24) --------------------------------------------


def _capture_run_sweep(monkeypatch):
    """Replace run_sweep by a stub that records its keyword arguments (no work is done)."""
    seen = {}

    def fake(spec_file, out_dir, **kw):
        seen.update(kw)
        return {"counts": {"total": 0, "cached": 0, "computed": 0, "ok": 0, "failed": 0},
                "sensitivity": {}, "wall_s": 0.0}  # fmt: skip

    monkeypatch.setattr(sw, "run_sweep", fake)
    return seen


def test_workers_beyond_the_machine_are_capped_with_a_warning(tmp_path, monkeypatch):
    """The reported defect: --workers 64 on 2 cores started 64 workers (~8 GB)."""
    pytest.importorskip("dask.distributed")
    from vexatlab.commands import _runs

    monkeypatch.setattr(_runs, "available_cores", lambda: 2)
    monkeypatch.setattr(_runs, "available_memory_mib", lambda: 64_000.0)
    seen = _capture_run_sweep(monkeypatch)
    res = CliRunner().invoke(main, ["sweep", str(_spec(tmp_path)), "--out", str(tmp_path / "o"),
                                    "--executor", "dask-local", "--workers", "64"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert seen["workers"] == 2
    assert "warning: --workers 64 is more than" in res.output and "using 2" in res.output
    assert "2 available core(s)" in res.output


def test_workers_beyond_the_memory_are_capped_naming_it(monkeypatch):
    """64 cores but 1 GB available: as many workers as the memory holds, and it says so."""
    import click

    from vexatlab.commands import _runs

    monkeypatch.setattr(_runs, "available_cores", lambda: 64)
    monkeypatch.setattr(_runs, "available_memory_mib", lambda: 1000.0)
    messages = []
    monkeypatch.setattr(click, "echo", lambda msg="", **kw: messages.append(str(msg)))
    n = int(1000.0 // _runs.WORKER_MEMORY_MIB)
    assert _runs.cap_processes(64, "--workers") == n
    assert "--workers 64" in messages[-1] and "available memory" in messages[-1]
    assert f"using {n}" in messages[-1] and "core" not in messages[-1]  # the cores are enough
    assert _runs.cap_processes(None, "--jobs") == n and "not one per core" in messages[-1]
    assert _runs.cap_processes(2, "--workers") == 2
    monkeypatch.setattr(_runs, "available_memory_mib", lambda: None)  # the OS does not say
    assert _runs.cap_processes(64, "--workers") == 64


@pytest.mark.parametrize("args, option", [
    (["--workers", "3"], "--workers"),  # local: --jobs
    (["--executor", "dask-local", "--jobs", "3"], "--jobs"),  # dask-local: --workers
])  # fmt: skip
def test_a_worker_count_for_another_executor_is_refused(tmp_path, monkeypatch, args, option):
    """An option the user gave is never dropped: --workers with the local executor, or
    --jobs with Dask, used to be ignored with exit 0."""
    seen = _capture_run_sweep(monkeypatch)
    res = CliRunner().invoke(main, ["sweep", str(_spec(tmp_path)), "--out", str(tmp_path / "o"),
                                    *args])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert option in res.output and "applies to --executor" in res.output
    assert not seen
