"""A module-level toy trial function for the study-runner tests (picklable for workers)."""

import numpy as np

from vexatlab.study import TrialResult


def toy_trial(spec):
    if spec["x"] < 0:
        raise ValueError(f"x = {spec['x']} is negative; allowed x >= 0")
    return TrialResult(row={"y": spec["x"] ** 2}, arrays={"t": np.arange(3.0) * spec["x"]})


def flaky_trial(spec):
    """Fails until the file ``spec["ready"]`` exists (a transient failure)."""
    from pathlib import Path

    if not Path(spec["ready"]).exists():
        raise RuntimeError(f"{spec['ready']} is not there yet")
    return TrialResult(row={"y": 1.0})


def passive_force_at(params, length_norm):
    """f^PE of a parameter set at one length (module-level, so a worker process can run it)."""
    return float(params.curves["fiber_force_length"](length_norm))


def suicidal_trial(spec):
    """Kills its own worker process the first time it meets ``spec["die"]`` (a marker file
    records that it did), to test that a lost worker's trials are run again, once."""
    import os
    from pathlib import Path

    marker = Path(spec["marker"])
    if spec.get("die") and not marker.exists():
        marker.write_text("died once")
        os._exit(1)
    return TrialResult(row={"y": spec["x"] ** 2})


def sleepy_trial(spec):
    """Sleeps ``spec["sleep_s"]`` seconds (a trial still running when its run is killed)."""
    import time

    time.sleep(spec["sleep_s"])
    return TrialResult(row={"y": spec["x"]})


def sleepy_part(
    part, out, quick, jobs, reference_data, command, simulation_tables=False, progress=False
):
    """Stands in for :func:`vexatlab.experiments.paper.run_part`: holds the part's folder lock,
    as a part does, while ``jobs`` workers run trials of ``VEXATLAB_TEST_SLEEP_S`` seconds."""
    import os
    import time

    from vexatlab._io import output_lock
    from vexatlab.experiments.paper import PARTS
    from vexatlab.study import run_trials

    t0 = time.perf_counter()
    folder = out / PARTS[part]
    sleep_s = float(os.environ.get("VEXATLAB_TEST_SLEEP_S", "0"))
    with output_lock(folder):
        specs = [{"x": float(i), "sleep_s": sleep_s, "part": part} for i in range(jobs)]
        _, counts = run_trials(specs, sleepy_trial, folder / "cache", jobs=jobs, progress=False)
    return {"folder": PARTS[part], "wall_s": time.perf_counter() - t0, "counts": counts}


def dying_trial(spec):
    """Ends its worker process abruptly, every time (as the OS's out-of-memory killer would)."""
    import os

    os._exit(1)


def dying_part(part, out, quick, jobs, reference_data, command, simulation_tables=False,
               progress=False):  # fmt: skip
    """Stands in for :func:`vexatlab.experiments.paper.run_part`: the part's process dies."""
    import os

    os._exit(1)
