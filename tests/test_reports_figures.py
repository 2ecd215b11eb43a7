"""The Kirsch 1994 figures: files, resolution, and no crash on missing data."""

from __future__ import annotations

import struct
from pathlib import Path

import pandas as pd
import pytest

from reports import figures_kirsch as fk
from reports.summary import TRIAL_COLUMNS, read_trials, summarise
from tests._support import spy_legends
from tests._synthetic_study import make_study
from vexatlab.refdata.kirsch1994 import read_kirsch1994


def png_size_and_dpi(path: Path) -> tuple[int, int, float]:
    """Width, height (px) and dots per inch of a PNG, from its IHDR and pHYs chunks."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    i = data.index(b"pHYs")
    ppm_x = struct.unpack(">I", data[i + 4 : i + 8])[0]
    return width, height, ppm_x * 0.0254


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_study(tmp_path_factory.mktemp("figs"))


def test_all_figures_written_at_150_dpi(study: Path, tmp_path: Path) -> None:
    trials = read_trials(study / "trials.csv")
    kirsch = read_kirsch1994()
    written = fk.write_kirsch_figures(study, summarise(trials), trials, kirsch, out_dir=tmp_path)
    assert [p.name for p in written] == list(fk.FIG_FILES.values())
    for path in written:
        width, height, dpi = png_size_and_dpi(path)
        assert dpi == pytest.approx(150, abs=0.5)
        assert width > 600 and height > 250  # real figures, not the small placeholder
    width, height, _ = png_size_and_dpi(tmp_path / fk.FIG_FILES["fig8"])
    assert (width, height) == (12 * 150, 8 * 150)


def test_kirsch_overlays_are_drawn_from_the_data_given(
    study: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen = spy_legends(monkeypatch)
    trials = read_trials(study / "trials.csv")
    summary = summarise(trials)
    fk.write_kirsch_figures(study, summary, trials, read_kirsch1994(), out_dir=tmp_path / "a")
    with_data = dict(seen)
    fk.write_kirsch_figures(study, summary, trials, None, out_dir=tmp_path / "b")
    expected = [
        ("fig6", "Kirsch Fig. 3"),
        ("fig16", "Kirsch Fig. 3"),
        ("fig7", "Kirsch Fig. 12 soleus"),
        ("fig7", "Kirsch Fig. 12 mg"),
    ]
    for key, label in expected:
        assert label in with_data[fk.FIG_FILES[key]], (key, with_data[fk.FIG_FILES[key]])
        assert label not in seen[fk.FIG_FILES[key]], key


def test_a_model_without_a_colour_is_drawn_not_dropped(
    study: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A model the figures have no colour or label for (any registered model) gets a stable
    colour and its name as label in Figs 6-8, and its own columns in Tables 4/5."""
    from reports import tables

    seen = spy_legends(monkeypatch)
    trials = read_trials(study / "trials.csv")
    trials.loc[trials["model"] == "hill", "model"] = "my-model"
    summary = summarise(trials)
    fk.write_kirsch_figures(study, summary, trials, None, out_dir=tmp_path)
    assert "my-model" in seen[fk.FIG_FILES["fig7"]]
    assert {"my-model ET", "my-model RT"} <= seen[fk.FIG_FILES["fig8"]]
    assert fk.model_color("my-model") == fk.model_color("my-model") in fk.EXTRA_COLORS
    two = ["vexat", "model-a", "model-b"]
    assert fk.model_color("model-a", two) != fk.model_color("model-b", two)
    cells = tables.table_cells(summary, "elastic")
    assert "my-model" in set(cells["column"])
    assert "my-model" in tables.table_html(cells)


def test_missing_data_gives_placeholders(tmp_path: Path) -> None:
    study = make_study(tmp_path, with_fig3=False, with_waveforms=False)
    trials = read_trials(study / "trials.csv")
    written = fk.write_kirsch_figures(study, summarise(trials), trials)
    assert len(written) == 5 and all(p.is_file() for p in written)
    small = {p.name for p in written if png_size_and_dpi(p)[1] <= 2 * 150}
    assert small == {fk.FIG_FILES["fig5"], fk.FIG_FILES["fig6"], fk.FIG_FILES["fig16"]}


def test_empty_study_does_not_crash(tmp_path: Path) -> None:
    trials = pd.DataFrame(columns=list(TRIAL_COLUMNS))
    written = fk.write_kirsch_figures(tmp_path, summarise(trials), trials)
    assert [p.name for p in written] == list(fk.FIG_FILES.values())
    assert all(p.stat().st_size > 0 for p in written)


def test_missing_trace_is_noted_not_fatal(study: Path, tmp_path: Path) -> None:
    trials = read_trials(study / "trials.csv")
    out = fk.fig_frequency_response(trials, tmp_path / "no-traces", "elastic", tmp_path / "f6.png")
    assert out.is_file()


def test_amplitude_spectrum_peak() -> None:
    import numpy as np

    t = np.arange(512) / 256.0
    f, p = fk.amplitude_spectrum(0.5 * np.sin(2 * np.pi * 16.0 * t), 256.0)
    assert f[np.argmax(p)] == pytest.approx(16.0)
    assert p.max() == pytest.approx(0.5)


def test_rmse_against_digitised_curve_inside_its_range() -> None:
    import numpy as np

    ref = np.array([[4.0, 1.0], [10.0, 1.0]])
    x = np.array([3.0, 5.0, 9.0, 12.0])
    y = np.array([100.0, 2.0, 0.0, 100.0])  # bins outside 4..10 Hz are ignored
    assert fk._rmse(x, y, ref) == pytest.approx(1.0)
    assert np.isnan(fk._rmse(np.array([20.0]), np.array([1.0]), ref))


def test_figures_drawn_in_parallel_are_the_same_bytes(study: Path, tmp_path: Path) -> None:
    import hashlib

    trials = read_trials(study / "trials.csv")
    summary = summarise(trials)
    kirsch = read_kirsch1994()
    serial = fk.write_kirsch_figures(study, summary, trials, kirsch, out_dir=tmp_path / "1",
                                     workers=1)  # fmt: skip
    parallel = fk.write_kirsch_figures(study, summary, trials, kirsch, out_dir=tmp_path / "2",
                                       workers=2)  # fmt: skip
    assert [p.name for p in parallel] == [p.name for p in serial]
    for a, b in zip(serial, parallel, strict=True):
        assert hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest()
