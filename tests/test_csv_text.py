"""``vexatlab._io.csv_text`` against its oracle, pandas' own ``to_csv``."""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.pandas import column, data_frames

from vexatlab._io import csv_text

FLOATS = st.floats(allow_nan=True, allow_infinity=True)


def _pandas(df: pd.DataFrame, float_format: str) -> str:
    return df.to_csv(index=False, float_format=float_format, lineterminator="\n")


@settings(max_examples=200, deadline=None)
@given(
    data_frames(
        [
            column("time_s", dtype=float, elements=FLOATS),
            column("n, steps", dtype=np.int64),
            column("flag", dtype=bool),
            column("x32", dtype=np.float32),
            column("u8", dtype=np.uint8),
        ]
    ),
    st.sampled_from(["%.10g", "%.12g", "%.17g", "%.3f"]),
)
def test_csv_text_equals_pandas(df, float_format):
    assert csv_text(df, float_format) == _pandas(df, float_format)


def test_csv_text_falls_back_for_other_columns():
    df = pd.DataFrame({"name": ["a", "b,c", None], "value": [1.5, np.nan, 3.0]})
    assert csv_text(df) == _pandas(df, "%.10g")
    dup = pd.DataFrame([[1.0, 2.0]], columns=["a", "a"])
    assert csv_text(dup) == _pandas(dup, "%.10g")
    assert csv_text(df.head(0)) == _pandas(df.head(0), "%.10g")


def test_csv_text_of_a_simulation_table():
    rng = np.random.default_rng(0)
    df = pd.DataFrame(
        {
            "time_s": np.arange(2000) / 333.0,
            "tendon_force_N": rng.normal(5.0, 1e-3, 2000) * 10.0 ** rng.integers(-9, 9, 2000),
            "is_clamped": rng.integers(0, 2, 2000),
        }
    )
    df.loc[7, "tendon_force_N"] = np.nan
    assert csv_text(df) == _pandas(df, "%.10g")
