"""Property-based fuzzing of every reader of user files (issue 17): whatever the bytes, a reader
returns a result or raises one of our errors (each names the file), never another exception.

Readers: the TOML parameter reader (``registry.load_parameters``, every model), the four
digitised-data formats (``vexatlab.refdata``), the ``.osim`` reader and the CSV recording reader
of ``vexatlab sysid``. Inputs are random bytes, random text, and random edits of valid files
(the edits find what random bytes almost never reach: a valid structure with one bad value).
Examples are bounded so the whole file runs in seconds.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vexatlab.models import registry
from vexatlab.muscle_io.opensim import OsimError, muscle_parameters_from_osim, read_osim_muscle
from vexatlab.refdata import (
    ReferenceDataError,
    bundled_root,
    read_format_a,
    read_format_b,
    read_format_c,
    read_format_d,
)

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
OSIM = Path(__file__).parent / "fixtures" / "opensim" / "two_muscle_model.osim"
OSIM_MILLARD = OSIM.parent / "millard_custom.osim"

# values an edit may put in place of a token: numbers of every kind, and things that are not
JUNK = st.one_of(
    st.sampled_from(["", "nan", "inf", "-inf", "1e400", "-0", "0", "x", "[]", "{}", '"s"',
                     "true", "\x00", "é", "1,2", "[[a]]", "= 3", "\n[muscle]\n"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**30, 10**30).map(str),
    st.text(max_size=8),
)  # fmt: skip


def _write(data: bytes) -> tuple[tempfile.TemporaryDirectory, Path]:
    folder = tempfile.TemporaryDirectory()
    path = Path(folder.name) / "input"
    path.write_bytes(data)
    return folder, path


@st.composite
def edited(draw, original: str) -> bytes:
    """``original`` with a few of its tokens (numbers, words) replaced, lines dropped or cut."""
    text = original
    tokens = list(re.finditer(r"[-+.\w]+", text))
    for _ in range(draw(st.integers(1, 3))):
        if not tokens:
            break
        m = tokens[draw(st.integers(0, len(tokens) - 1))]
        text = text[: m.start()] + draw(JUNK) + text[m.end():]
        tokens = list(re.finditer(r"[-+.\w]+", text))
    if draw(st.booleans()):
        lines = text.splitlines(keepends=True)
        if lines:
            del lines[draw(st.integers(0, len(lines) - 1))]
        text = "".join(lines)
    if draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]
    return text.encode("utf-8", "surrogatepass")


ANY_BYTES = st.binary(max_size=400)


# ---- TOML parameter files ------------------------------------------------------------------------


def _templates() -> list[str]:
    import tomli_w

    texts = []
    for model in registry.MODELS:
        for tendon in model.tendons:
            texts.append(tomli_w.dumps(model.default_parameters(tendon).to_dict()))
    # an OpenSim muscle: a hill set with an [opensim] table and its curve sub-tables
    opensim_set, _ = muscle_parameters_from_osim(OSIM_MILLARD, "millard_custom")
    texts.append(tomli_w.dumps(opensim_set.to_dict()))
    return texts


TOML_TEMPLATES = _templates()


def _load_toml(data: bytes) -> None:
    folder, path = _write(data)
    with folder:
        try:
            registry.load_parameters(path)
        except ValueError as exc:  # every schema error, with the file named
            assert str(path) in str(exc), exc


@FUZZ
@given(st.sampled_from(TOML_TEMPLATES).flatmap(edited))
def test_parameter_reader_edited_files(data):
    _load_toml(data)


@FUZZ
@given(st.one_of(ANY_BYTES, st.text(max_size=300).map(str.encode)))
def test_parameter_reader_random_input(data):
    _load_toml(data)


# ---- digitised reference data --------------------------------------------------------------------

ROOT = bundled_root()
FORMAT_FILES = {
    read_format_a: (ROOT / "kirsch1994" / "fig_KirschBoskovRymer1994_Fig12_K.csv").read_text(),
    read_format_b: "".join(
        (ROOT / "herzog-leonard2002" / "dataHerzogLeonard2002Figure7C.csv")
        .read_text().splitlines(keepends=True)[:12]
    ),  # fmt: skip
    read_format_d: (ROOT / "herzog-leonard2002" / "simulationParametersHerzogLeonard2002.csv")
    .read_text(),
}


def _read_reference(reader, data: bytes) -> None:
    folder, path = _write(data)
    with folder:
        try:
            reader(path)
        except ReferenceDataError as exc:
            assert str(path) in str(exc), exc


@FUZZ
@given(st.sampled_from(sorted(FORMAT_FILES, key=lambda f: f.__name__)).flatmap(
    lambda reader: st.tuples(st.just(reader), edited(FORMAT_FILES[reader]))))  # fmt: skip
def test_reference_readers_edited_files(case):
    reader, data = case
    _read_reference(reader, data)


@FUZZ
@given(st.sampled_from([read_format_a, read_format_b, read_format_c, read_format_d]), ANY_BYTES)
def test_reference_readers_random_input(reader, data):
    _read_reference(reader, data)


def test_format_a_nan_cell_is_an_error_naming_the_line(tmp_path):
    path = tmp_path / "a.csv"
    path.write_text("x,K\n1,2\n3,nan\n")
    try:
        read_format_a(path)
    except ReferenceDataError as exc:
        assert f"{path}:3" in str(exc)
    else:  # pragma: no cover - the assertion below reports it
        raise AssertionError("a NaN cell was read as data")


def test_format_a_non_numeric_row_is_an_error_not_a_new_series(tmp_path):
    """The reported defect: one bad cell started a new series and shifted every fit."""
    path = tmp_path / "a.csv"
    path.write_text("x,K\n1,2\nabc,4\n5,6\n")
    try:
        series = read_format_a(path)
    except ReferenceDataError as exc:
        assert f"{path}:3" in str(exc) and "'abc'" in str(exc)
    else:  # pragma: no cover
        raise AssertionError(f"read as {sorted(series)}")


# ---- .osim files ---------------------------------------------------------------------------------

OSIM_TEXT = OSIM.read_text()


def _read_osim(data: bytes) -> None:
    folder, path = _write(data)
    with folder:
        for muscle in ("cat_soleus", "thelen_muscle"):
            try:
                read_osim_muscle(path, muscle)
                muscle_parameters_from_osim(path, muscle)
            except OsimError as exc:
                assert str(path) in str(exc), exc
            except ValueError as exc:  # a parameter set that does not validate
                assert "=" in str(exc) or "allowed" in str(exc), exc


@FUZZ
@given(edited(OSIM_TEXT))
def test_osim_reader_edited_files(data):
    _read_osim(data)


def _read_osim_muscle_file(data: bytes, muscle: str) -> None:
    folder, path = _write(data)
    with folder:
        try:
            muscle_parameters_from_osim(path, muscle)
        except OsimError as exc:
            assert str(path) in str(exc), exc
        except ValueError as exc:  # a parameter set that does not validate
            assert "=" in str(exc) or "allowed" in str(exc), exc


@FUZZ
@given(edited(OSIM_MILLARD.read_text()))
def test_osim_reader_edited_millard_curves(data):
    """Edits of an OpenSim-written Millard muscle with all four curve elements."""
    _read_osim_muscle_file(data, "millard_custom")


@FUZZ
@given(edited((OSIM.parent / "degroote_cat.osim").read_text()))
def test_osim_reader_edited_degroote(data):
    _read_osim_muscle_file(data, "degroote_cat")


@FUZZ
@given(ANY_BYTES)
def test_osim_reader_random_input(data):
    _read_osim(data)


def test_osim_deep_nesting_is_refused(tmp_path):
    path = tmp_path / "deep.osim"
    path.write_text("<OpenSimDocument>" + "<a>" * 3000 + "</a>" * 3000 + "</OpenSimDocument>")
    try:
        read_osim_muscle(path, "m")
    except OsimError as exc:
        assert "nested" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("no error")


# ---- CSV recordings (vexatlab sysid) -------------------------------------------------------------


def _recording_text() -> str:
    fs = 500.0
    t = np.arange(64) / fs
    x = np.sin(2 * np.pi * 20 * t) * 1e-3
    return "time_s,length_m,force_N\n" + "".join(
        f"{a:.6f},{b:.6e},{3000 * b:.6e}\n" for a, b in zip(t, x, strict=True)
    )


RECORDING = _recording_text()


def _sysid(data: bytes) -> None:
    from vexatlab.cli import main

    folder, path = _write(data)
    with folder:
        res = CliRunner().invoke(
            main,
            ["sysid", str(path), "--input", "length_m", "--output", "force_N",
             "--out", str(Path(folder.name) / "out")],
        )  # fmt: skip
        assert res.exit_code in (0, 2), (res.exit_code, res.output, res.exception)
        assert "Traceback" not in res.output


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(edited(RECORDING), ANY_BYTES))
def test_sysid_recording_reader(data):
    _sysid(data)
