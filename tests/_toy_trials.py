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
