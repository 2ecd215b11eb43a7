import json

import numpy as np
import pytest

from tests._toy_trials import toy_trial
from vexatlab.study import StudyInterrupted, TrialCache, run_trials, trial_id


def _specs(n):
    return [{"x": float(i)} for i in range(n)]


def test_trial_id_is_stable_and_order_independent():
    assert trial_id({"a": 1, "b": 2.5}) == trial_id({"b": 2.5, "a": 1})
    assert trial_id({"a": 1}) != trial_id({"a": 2})


def test_runs_caches_and_skips(tmp_path):
    rows, counts = run_trials(_specs(4), toy_trial, tmp_path, progress=False)
    assert [r["y"] for r in rows] == [0.0, 1.0, 4.0, 9.0]
    assert counts == {"total": 4, "cached": 0, "computed": 4, "ok": 4, "failed": 0}
    arrays = TrialCache(tmp_path).load_arrays(rows[2]["trial_id"])
    np.testing.assert_array_equal(arrays["t"], [0.0, 2.0, 4.0])
    rows2, counts2 = run_trials(_specs(4), toy_trial, tmp_path, progress=False)
    assert counts2["cached"] == 4 and counts2["computed"] == 0
    assert [r["y"] for r in rows2] == [r["y"] for r in rows]


def test_failing_trial_is_recorded_and_rest_completes(tmp_path):
    specs = [{"x": 1.0}, {"x": -1.0}, {"x": 2.0}]
    rows, counts = run_trials(specs, toy_trial, tmp_path, progress=False)
    assert counts["failed"] == 1 and counts["ok"] == 2
    assert rows[1]["status"] == "failed"
    assert "x = -1.0 is negative" in rows[1]["error"]
    assert rows[2]["y"] == 4.0


def test_interrupt_then_resume_gives_the_same_rows(tmp_path):
    with pytest.raises(StudyInterrupted):
        run_trials(_specs(6), toy_trial, tmp_path / "a", progress=False, stop_after=2)
    assert len(list((tmp_path / "a" / "trials").glob("*.json"))) == 2
    rows, counts = run_trials(_specs(6), toy_trial, tmp_path / "a", progress=False)
    assert counts["cached"] == 2 and counts["computed"] == 4
    ref, _ = run_trials(_specs(6), toy_trial, tmp_path / "b", progress=False)
    strip = lambda rs: [{k: v for k, v in r.items() if k != "wall_s"} for r in rs]  # noqa: E731
    assert strip(rows) == strip(ref)


def test_parallel_workers_match_serial(tmp_path):
    rows_p, _ = run_trials(_specs(5), toy_trial, tmp_path / "p", jobs=2, progress=False)
    rows_s, _ = run_trials(_specs(5), toy_trial, tmp_path / "s", jobs=1, progress=False)
    assert [r["y"] for r in rows_p] == [r["y"] for r in rows_s]


def test_cache_files_are_complete_json(tmp_path):
    run_trials(_specs(2), toy_trial, tmp_path, progress=False)
    for p in (tmp_path / "trials").glob("*.json"):
        json.loads(p.read_text())
    assert not list(tmp_path.rglob("*.tmp"))


def test_warm_up_runs_once_in_the_parent_before_the_workers(tmp_path):
    calls = []
    rows, counts = run_trials(
        _specs(4), toy_trial, tmp_path, jobs=2, progress=False, warm_up=lambda: calls.append(1)
    )
    assert calls == [1] and counts["computed"] == 4
    # nothing left to do: no warm-up
    run_trials(
        _specs(4), toy_trial, tmp_path, jobs=2, progress=False, warm_up=lambda: calls.append(1)
    )
    assert calls == [1]
