import json

import numpy as np
import pytest

from tests._toy_trials import flaky_trial, toy_trial
from vexatlab import study
from vexatlab.study import (
    StudyInterrupted,
    TrialCache,
    code_fingerprint,
    run_trials,
    source_fingerprint,
    trial_id,
)


def _specs(n):
    return [{"x": float(i)} for i in range(n)]


def test_trial_id_is_stable_and_order_independent():
    assert trial_id({"a": 1, "b": 2.5}) == trial_id({"b": 2.5, "a": 1})
    assert trial_id({"a": 1}) != trial_id({"a": 2})


def test_runs_caches_and_skips(tmp_path):
    rows, counts = run_trials(_specs(4), toy_trial, tmp_path, progress=False)
    assert [r["y"] for r in rows] == [0.0, 1.0, 4.0, 9.0]
    assert counts == {"total": 4, "cached": 0, "computed": 4, "retried": 0, "ok": 4, "failed": 0}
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


def test_trial_id_includes_the_code_fingerprint():
    spec = {"a": 1}
    assert trial_id(spec) == trial_id(spec, code_fingerprint())
    assert trial_id(spec, "code-a") != trial_id(spec, "code-b")
    assert len(code_fingerprint()) == 64 and code_fingerprint() == code_fingerprint()


def test_source_fingerprint_sees_source_edits_only(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("X = 1\n")
    (pkg / "sub" / "mod.py").write_text("def f():\n    return 1\n")
    base = source_fingerprint({"pkg": pkg}, "v1")
    # caches, byte code and data files next to the source do not count
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "mod.cpython-312.pyc").write_bytes(b"\0\1")
    (pkg / "__pycache__" / "stale.py").write_text("ignored\n")
    (pkg / "notes.txt").write_text("ignored\n")
    assert source_fingerprint({"pkg": pkg}, "v1") == base
    assert source_fingerprint({"pkg": pkg}, "v2") != base  # the version counts
    # where the package lives does not matter
    moved = tmp_path / "elsewhere" / "pkg"
    moved.parent.mkdir()
    pkg.rename(moved)
    assert source_fingerprint({"pkg": moved}, "v1") == base
    (moved / "sub" / "mod.py").write_text("def f():\n    return 2\n")
    assert source_fingerprint({"pkg": moved}, "v1") != base


def test_code_change_recomputes_and_same_code_reuses(tmp_path, monkeypatch):
    _, counts = run_trials(_specs(3), toy_trial, tmp_path, progress=False)
    assert counts["computed"] == 3
    _, counts = run_trials(_specs(3), toy_trial, tmp_path, progress=False)
    assert counts == {"total": 3, "cached": 3, "computed": 0, "retried": 0, "ok": 3, "failed": 0}
    monkeypatch.setattr(study, "code_fingerprint", lambda: "edited code")
    rows, counts = run_trials(_specs(3), toy_trial, tmp_path, progress=False)
    assert counts["cached"] == 0 and counts["computed"] == 3
    assert {r["code_fingerprint"] for r in rows} == {"edited code"}


def test_failed_trial_is_retried_on_the_next_run(tmp_path):
    ready = tmp_path / "ready"
    specs = [{"x": 1.0}, {"ready": str(ready)}]

    def run():
        return run_trials(specs, _dispatch, tmp_path / "cache", progress=False)

    rows, counts = run()
    assert counts == {"total": 2, "cached": 0, "computed": 2, "retried": 0, "ok": 1, "failed": 1}
    assert rows[1]["status"] == "failed" and "is not there yet" in rows[1]["error"]
    ready.touch()
    rows, counts = run()
    # the finished trial is reused, the failed one is run again (and now succeeds)
    assert counts == {"total": 2, "cached": 1, "computed": 1, "retried": 1, "ok": 2, "failed": 0}
    assert rows[1]["status"] == "ok" and rows[1]["y"] == 1.0
    _, counts = run()
    assert counts["cached"] == 2 and counts["computed"] == 0


def _dispatch(spec):
    return flaky_trial(spec) if "ready" in spec else toy_trial(spec)


# ---- worker processes end with their parent (issue 24) ---------------------------------------

#: Process A starts process B, which watches A with the thread used where Linux's
#: PR_SET_PDEATHSIG is not available; A prints B's pid and sleeps.
_WATCHED_CHILD = """
import subprocess, sys, time
child = ("from vexatlab._io import watch_parent; import os, time; "
         "watch_parent(os.getppid(), 0.1); time.sleep(60)")
b = subprocess.Popen([sys.executable, "-c", child])
print(b.pid, flush=True)
time.sleep(60)
"""


def test_the_parent_watch_ends_a_child_whose_parent_was_killed():
    """Where the kernel cannot signal a parent's death, the watch thread ends the orphan."""
    import os
    import signal
    import subprocess
    import sys
    import time

    a = subprocess.Popen([sys.executable, "-c", _WATCHED_CHILD], stdout=subprocess.PIPE,
                         text=True)  # fmt: skip
    b = int(a.stdout.readline())
    try:
        time.sleep(1.0)
        assert _pid_alive(b), "the child did not start watching"
        os.kill(a.pid, signal.SIGKILL)
        a.wait()
        t0 = time.monotonic()
        while _pid_alive(b) and time.monotonic() - t0 < 5.0:
            time.sleep(0.05)
        assert not _pid_alive(b), "the child outlived its killed parent by 5 s"
    finally:
        if _pid_alive(b):
            os.kill(b, signal.SIGKILL)


def _pid_alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (ended, not yet reaped by its new parent) is not alive
        with open(f"/proc/{pid}/status") as fh:
            return "zombie" not in fh.read().lower()
    except OSError:
        return True


def test_pool_workers_end_with_their_parent(tmp_path):
    """A pool from study.process_pool: kill -9 its parent and the workers end."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    script = ("import os, sys, time\n"
              f"sys.path.insert(0, {str(Path(__file__).resolve().parents[1])!r})\n"
              "from vexatlab.study import process_pool\n"
              "pool = process_pool(2)\n"
              "pids = [pool.submit(os.getpid).result() for _ in range(4)]\n"
              "futs = [pool.submit(time.sleep, 60) for _ in range(2)]\n"
              "print(' '.join(map(str, sorted(set(pids)))), flush=True)\n"
              "time.sleep(60)\n")  # fmt: skip
    a = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    workers = [int(p) for p in a.stdout.readline().split()]
    try:
        assert workers and all(_pid_alive(p) for p in workers)
        os.kill(a.pid, signal.SIGKILL)
        a.wait()
        t0 = time.monotonic()
        while any(_pid_alive(p) for p in workers) and time.monotonic() - t0 < 5.0:
            time.sleep(0.05)
        assert not any(_pid_alive(p) for p in workers), "workers outlived their parent by 5 s"
    finally:
        for p in workers:
            if _pid_alive(p):
                os.kill(p, signal.SIGKILL)


def test_a_worker_killed_mid_trial_is_one_line_exit_2(tmp_path, monkeypatch):
    """A local worker that dies (killed by a signal, e.g. out of memory) ends the run with one
    line naming the cause, exit 2, not BrokenProcessPool's traceback and exit 1."""
    from click.testing import CliRunner

    from tests._toy_trials import dying_trial
    from vexatlab.cli import main
    from vexatlab.experiments import kirsch1994 as k94

    monkeypatch.setattr(k94, "run_trial", dying_trial)
    res = CliRunner().invoke(main, ["study", "kirsch1994", "--models", "spring-damper",
                                    "--tendons", "rigid", "--forces-n", "2.5", "--jobs", "2",
                                    "--no-progress", "--out", str(tmp_path / "s")])  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    errors = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "worker process ended abruptly" in errors[0], res.output
