"""Exit statuses and one-line errors of every command (issue 17).

Every command is run against an ``--out`` it cannot create — below a plain file (not a
directory) and in a folder it may not write — and must stop with exit status 2 and one line
naming the path, never a traceback. Then the study's own statuses: 3 when trials failed, 2 for
bad input caught before any work, and the output-folder lock.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.commands._errors import EXIT_INPUT, EXIT_TRIALS_FAILED

FIXTURE_OSIM = Path(__file__).parent / "fixtures" / "opensim" / "two_muscle_model.osim"


def _cli(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "rec.csv"
    fs = 1000.0
    t = np.arange(2000) / fs
    x = np.random.default_rng(0).standard_normal(t.size) * 1e-4
    y = 3000.0 * x
    path.write_text("time_s,length_m,force_N\n" + "\n".join(
        f"{a:.6f},{b:.9e},{c:.9e}" for a, b, c in zip(t, x, y, strict=True)))  # fmt: skip
    (path.parent / "ensemble.csv").write_text("r,time_s,length_m,force_N\n" + "\n".join(
        f"{r},{a:.6f},{b:.9e},{3000 * b:.9e}" for r in range(4)
        for a, b in zip(t[:200], x[200 * r : 200 * r + 200], strict=True)))  # fmt: skip
    (path.parent / "sweep.toml").write_text(
        'model = "spring-damper"\n[parameters]\n'
        "stiffness_N_per_m = {min = 1000.0, max = 2000.0, n = 2}\n"
    )
    return path


def _commands(out: Path, recording: Path) -> dict[str, list]:
    """A valid invocation of every command that writes, with ``out`` as its output."""
    toml = out / "set.toml"
    return {
        "study": ["study", "kirsch1994", "--quick", "--no-progress", "--out", out],
        "experiment": ["experiment", "leonard-2010", "--quick", "--no-progress", "--out", out],
        "fit": ["fit", "crossbridge", "--out", out],
        "fit all": ["fit", "all", "--out", out],
        "simulate": ["simulate", "--model", "spring-damper", "--t-end", "0.01", "--out", out],
        "perturb": ["perturb", "--out", out],
        "sysid": ["sysid", recording, "--input", "length_m", "--output", "force_N", "--out", out],
        "curves": ["curves", "--out", out],
        "muscle new": ["muscle", "new", "--max-isometric-force-N", "20",
                       "--optimal-fiber-length-m", "0.04", "--pennation-deg", "7",
                       "--max-contraction-velocity", "4.5", "--tendon-slack-length-m", "0.03",
                       "--out", toml],  # fmt: skip
        "muscle from-opensim": ["muscle", "from-opensim", FIXTURE_OSIM, "--muscle", "cat_soleus",
                                "--out", toml],  # fmt: skip
        "models template": ["models", "template", "vexat", "--out", toml],
        "compare": ["compare", "--models", "spring-damper", "--quick", "--no-progress",
                    "--out", out],  # fmt: skip
        "paper": ["paper", "--only", "leonard-2010", "--quick", "--no-progress", "--out", out],
        "sweep": ["sweep", recording.parent / "sweep.toml", "--no-progress", "--out", out],
        "sysid-ensemble": ["sysid-ensemble", recording.parent / "ensemble.csv", "--input",
                           "length_m", "--output", "force_N", "--realisation-col", "r",
                           "--out", out],  # fmt: skip
    }


def _unwritable_folder(tmp_path: Path) -> Path:
    """A folder in which nothing can be created, for root as for anyone else."""
    if os.geteuid() == 0:  # root writes through permissions; sysfs refuses everyone
        return Path("/sys/kernel")
    ro = tmp_path / "read-only"
    ro.mkdir()
    ro.chmod(0o555)
    return ro


COMMAND_NAMES = list(_commands(Path("x"), Path("r")))


@pytest.mark.parametrize("where", ["below-a-file", "read-only"])
@pytest.mark.parametrize("name", COMMAND_NAMES)
def test_unwritable_out_is_one_line_and_exit_2(tmp_path, recording, name, where):
    if where == "below-a-file":
        blocker = tmp_path / "a-file"
        blocker.write_text("not a folder")
        out = blocker / "out"
    else:
        out = _unwritable_folder(tmp_path) / "vexatlab-test-out"
    res = _cli(*_commands(out, recording)[name])
    assert res.exit_code == EXIT_INPUT, (res.exit_code, res.output)
    assert "Traceback" not in res.output
    assert isinstance(res.exception, SystemExit)
    errors = [ln for ln in res.output.splitlines() if ln.startswith("Error")]
    assert len(errors) == 1, res.output
    assert str(out.parent) in errors[0] or str(out) in errors[0], errors[0]


def test_debug_flag_and_environment_show_the_traceback(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    args = ["experiment", "leonard-2010", "--quick", "--no-progress", "--out", blocker / "o"]
    quiet = _cli(*args)
    assert quiet.exit_code == EXIT_INPUT and "--debug" in quiet.output
    loud = _cli("--debug", *args)
    assert isinstance(loud.exception, NotADirectoryError)  # raised through to the traceback
    env = _cli(*args, env={"VEXATLAB_DEBUG": "1"})
    assert isinstance(env.exception, NotADirectoryError)


@pytest.mark.parametrize(
    "forces, message",
    [("5,5", "given more than once"), ("1:1e-9:2", "allowed at most"), ("inf", "finite"),
     ("nan", "finite"), ("-1", "finite and > 0")],
)  # fmt: skip
def test_study_forces_are_checked_before_any_work(tmp_path, forces, message):
    out = tmp_path / "study"
    res = _cli("study", "kirsch1994", "--forces-n", forces, "--no-progress", "--out", out)
    assert res.exit_code == 2 and message in res.output, res.output
    assert not out.exists()


@pytest.mark.parametrize("option", ["--t-end", "--fs-hz"])
@pytest.mark.parametrize("value", ["inf", "nan", "-1"])
def test_simulate_non_finite_times_are_input_errors(tmp_path, option, value):
    res = _cli("simulate", "--model", "spring-damper", option, value, "--out", tmp_path / "o")
    assert res.exit_code == 2 and option in res.output and "Traceback" not in res.output


def test_simulate_sample_cap(tmp_path):
    res = _cli("simulate", "--model", "spring-damper", "--t-end", "1e5", "--fs-hz", "1000",
               "--out", tmp_path / "o")  # fmt: skip
    assert res.exit_code == 2 and "allowed at most" in res.output


def test_jobs_beyond_the_cores_is_capped_with_a_warning(monkeypatch):
    import click

    from vexatlab.commands import _runs

    monkeypatch.setattr(_runs, "available_cores", lambda: 2)
    messages = []
    monkeypatch.setattr(click, "echo", lambda msg="", **kw: messages.append(str(msg)))
    assert _runs.resolve_jobs(16) == 2
    assert any("--jobs 16" in m and "using 2" in m for m in messages)
    assert _runs.resolve_jobs(None) == 2 and _runs.resolve_jobs(1) == 1


def test_study_with_failed_trials_exits_3_with_the_count(tmp_path, monkeypatch):
    """Every trial raising: the study completes, records them, and exits 3 saying how many."""
    from vexatlab.experiments import kirsch1994 as k94

    def broken(spec):
        raise FloatingPointError("injected failure")

    monkeypatch.setattr(k94, "run_trial", broken)
    out = tmp_path / "study"
    res = _cli("study", "kirsch1994", "--models", "spring-damper", "--tendons", "rigid",
               "--forces-n", "2.5", "--jobs", "1", "--no-progress", "--out", out)  # fmt: skip
    assert res.exit_code == EXIT_TRIALS_FAILED, res.output
    last = res.output.strip().splitlines()[-1]
    assert "failed" in last and "exit status 3" in last, last
    assert (out / "trials.csv").is_file()  # the run completed: tables and report written


def test_output_lock_keeps_a_second_run_out(tmp_path):
    from vexatlab._io import output_lock

    out = tmp_path / "out"
    with output_lock(out):
        child = subprocess.run(
            [sys.executable, "-c",
             "import sys; from vexatlab._io import output_lock\n"
             f"with output_lock({str(out)!r}): pass"],
            capture_output=True, text=True,
        )  # fmt: skip
        assert child.returncode != 0
        assert f"pid {os.getpid()}" in child.stderr and "another vexatlab run" in child.stderr
    with output_lock(out):  # released: the next run gets it
        pass


def test_a_lock_left_to_the_children_of_an_ended_run_says_so(tmp_path):
    """flock dies with its holders, children included: a run that ended while a process it
    forked (outside vexatlab's pools, which end with it) still runs keeps the folder locked;
    the refusal names the ended run and the lock file, not a run that is "writing"."""
    from vexatlab._io import output_lock

    out = tmp_path / "out"
    script = ("import os, sys, time\n"
              "from vexatlab._io import output_lock\n"
              f"with output_lock({str(out)!r}):\n"
              "    child = os.fork()\n"
              "    if child == 0:\n"
              "        time.sleep(30); os._exit(0)\n"
              "    print(child, flush=True)\n")  # fmt: skip
    a = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child = int(a.stdout.readline())
    try:
        a.wait()  # the run ended; its forked child holds the lock on
        with pytest.raises(BlockingIOError) as info:
            with output_lock(out):
                pass
        assert f"pid {a.pid}) that locked this folder has ended" in str(info.value)
        assert ".vexatlab.lock" in str(info.value)
    finally:
        os.kill(child, signal.SIGKILL)
    deadline = time.monotonic() + 5
    while True:  # the last holder dead (once the kernel closed its files): the lock is free
        try:
            with output_lock(out):
                break
        except BlockingIOError:
            assert time.monotonic() < deadline, "the lock outlived its holders"
            time.sleep(0.05)


def test_study_workers_end_with_the_main_process(tmp_path):
    """kill -9 of the main study process: its workers end too (no orphans)."""
    out = tmp_path / "study"
    proc = subprocess.Popen(
        [sys.executable, "-m", "vexatlab.cli", "study", "kirsch1994", "--models", "vexat",
         "--jobs", "2", "--no-progress", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    children: list[int] = []
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(children) < 2:
        time.sleep(0.5)
        path = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
        if path.exists():
            children = [int(c) for c in path.read_text().split()]
    if len(children) < 2:
        proc.kill()
        pytest.skip("the study did not start its workers in time")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 30
    alive = children
    while alive and time.monotonic() < deadline:
        time.sleep(0.2)
        alive = [c for c in children if Path(f"/proc/{c}").exists()
                 and "zombie" not in Path(f"/proc/{c}/status").read_text().lower()]  # fmt: skip
    assert not alive, f"workers {alive} outlived the main process"


# ---- reference data that is wrong is an error --------------------------------------------------


def _broken_copy(tmp_path: Path) -> Path:
    import shutil

    from vexatlab.refdata import bundled_root

    copy = tmp_path / "ref"
    shutil.copytree(bundled_root(), copy)
    return copy


def test_fit_with_a_non_numeric_reference_cell_is_exit_2_naming_the_line(tmp_path):
    """The reported defect: ``abc`` in a Kirsch Fig. 12 row started a new series, and `fit all`
    wrote a crossbridge stiffness 567 % off with exit 0."""
    ref = _broken_copy(tmp_path)
    bad = ref / "kirsch1994" / "fig_KirschBoskovRymer1994_Fig12_K.csv"
    lines = bad.read_text().splitlines()
    lines[2] = "abc," + lines[2].split(",")[1]
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "fit"
    res = _cli("fit", "crossbridge", "--reference-data", ref, "--out", out)
    assert res.exit_code == EXIT_INPUT, res.output
    assert f"{bad}:3: x value 'abc' is not a number" in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize("damage", ["truncated", "empty-cell", "nan-cell"])
def test_hl2002_damaged_trace_is_exit_2(tmp_path, damage):
    ref = _broken_copy(tmp_path)
    bad = ref / "herzog-leonard2002" / "dataHerzogLeonard2002Figure7C.csv"
    lines = bad.read_text().splitlines()
    header = lines[0].split(",")
    column = header.index("F65 (N)")  # the 27 mm/s 0->9 mm active trial
    if damage == "truncated":
        lines = lines[: len(lines) // 2]
        expected = "a truncated trace"
    else:
        fields = lines[100].split(",")
        fields[column] = "" if damage == "empty-cell" else "nan"
        lines[100] = ",".join(fields)
        expected = f"{bad}:101:" if damage == "empty-cell" else f"{bad}:101: column"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "hl"
    res = _cli("experiment", "herzog-leonard-2002", "--speeds", "27", "--trials", "3", "--quick",
               "--reference-data", ref, "--no-progress", "--out", out)  # fmt: skip
    assert res.exit_code == EXIT_INPUT, res.output
    assert expected in res.output and "Traceback" not in res.output
    assert not (out / "metrics.csv").exists()


def test_empty_cached_trial_file_is_discarded_with_a_warning(tmp_path, capsys):
    from tests._toy_trials import toy_trial
    from vexatlab.study import TrialCache, run_trials, trial_id

    specs = [{"x": float(i)} for i in range(3)]
    run_trials(specs, toy_trial, tmp_path, progress=False)
    empty = TrialCache(tmp_path).row_path(trial_id(specs[1]))
    empty.write_bytes(b"")
    capsys.readouterr()
    res_rows, counts = run_trials(specs, toy_trial, tmp_path, progress=False)
    assert counts["cached"] == 2 and counts["computed"] == 1
    assert [r["y"] for r in res_rows] == [0.0, 1.0, 4.0]
    warning = capsys.readouterr().err
    assert "1 cached trial file(s) could not be read" in warning and str(empty) in warning
