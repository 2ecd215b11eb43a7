"""A module-level toy trial function for the study-runner tests (picklable for workers)."""

import numpy as np

from vexatlab.study import TrialResult


def toy_trial(spec):
    if spec["x"] < 0:
        raise ValueError(f"x = {spec['x']} is negative; allowed x >= 0")
    return TrialResult(row={"y": spec["x"] ** 2}, arrays={"t": np.arange(3.0) * spec["x"]})
