"""vexatlab.refdata: the bundled reference data, the locator, the four format readers and the
per-study readers, and the layering rule that ``reports`` reads none of it."""

from __future__ import annotations

import hashlib
import math
import re
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reports import paper_values as pv
from vexatlab import refdata
from vexatlab.refdata import (
    ReferenceDataError,
    bundled_root,
    data_files,
    read_format_a,
    read_format_b,
    read_format_c,
    read_format_d,
    reference_data_record,
    reference_data_root,
    reference_file,
    sorted_by_x,
)
from vexatlab.refdata import kirsch1994 as k94
from vexatlab.refdata.locate import published_checksums, verify_bundled
from vexatlab.refdata.prado2005 import read_prado_2005

ROOT = Path(__file__).resolve().parents[1]
#: the published folder the bundled copy was made from (beside the repository), if present
SHARED = ROOT.parent / "shared" / "reference-data"
N_DATA_FILES = 24


def _files(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


# ---- the bundled data ---------------------------------------------------------------------------


@pytest.mark.skipif(not SHARED.is_dir(), reason="no shared/reference-data beside the repository")
def test_bundled_files_are_byte_identical_to_the_published_folder():
    bundled, shared = _files(bundled_root()), _files(SHARED)
    assert sorted(bundled) == sorted(shared)
    for name, data in shared.items():
        assert bundled[name] == data, name


def test_bundled_files_match_the_published_checksums():
    """SHA256SUMS lists every bundled data file with the published file's sha256 (checked
    against the published folder itself where it is here), and the bundled bytes match."""
    sums = published_checksums()
    assert sorted(sums) == data_files(bundled_root())
    verify_bundled(bundled_root())  # raises on any difference
    if SHARED.is_dir():
        for name, digest in sums.items():
            assert hashlib.sha256((SHARED / name).read_bytes()).hexdigest() == digest, name


def test_a_changed_bundled_file_is_an_error(tmp_path):
    copy = tmp_path / "data"
    shutil.copytree(bundled_root(), copy)
    target = copy / "kirsch1994" / "fig_KirschBoskovRymer1994_Fig12_K.csv"
    target.write_bytes(target.read_bytes().replace(b"1", b"7", 1))
    with pytest.raises(ReferenceDataError, match="Fig12_K.csv: bundled .* changed"):
        verify_bundled(copy)
    target.unlink()
    with pytest.raises(ReferenceDataError, match="Fig12_K.csv: bundled .* missing"):
        verify_bundled(copy)


def test_bundled_folder_layout():
    root = bundled_root()
    assert (root / "README.md").is_file()
    assert {p.name for p in root.iterdir() if p.is_dir()} == {
        "herzog-leonard1997", "herzog-leonard2002", "kirsch1994", "leonard2010", "netti1996",
        "prado2005", "trombitas1998",
    }  # fmt: skip
    assert len(data_files(root)) == N_DATA_FILES


def test_package_data_patterns_ship_every_bundled_file():
    """``pip install .`` (not editable) ships what pyproject's package-data lists."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["vexatlab.refdata"]
    package = ROOT / "vexatlab" / "refdata"
    shipped = {p.relative_to(package).as_posix() for pat in patterns for p in package.glob(pat)}
    on_disk = {f"data/{name}" for name in _files(package / "data")} | {"SHA256SUMS"}
    assert on_disk == shipped
    test_extra = config["project"]["optional-dependencies"]["test"]
    assert any(d.startswith("hypothesis") for d in test_extra)


# ---- the locator --------------------------------------------------------------------------------


def test_locator_default_is_the_bundled_folder():
    root = reference_data_root()
    assert root == reference_data_root(None) == bundled_root()
    assert root.parent == Path(refdata.__file__).parent and root.name == "data"


def test_locator_override(tmp_path):
    assert reference_data_root(tmp_path) == tmp_path
    assert reference_data_root(str(tmp_path)) == tmp_path


def test_locator_bad_override_is_an_error_never_the_bundled_folder(tmp_path):
    missing = re.escape(f"{tmp_path / 'nope'}: reference-data folder not found")
    with pytest.raises(ReferenceDataError, match=missing):
        reference_data_root(tmp_path / "nope")
    a_file = tmp_path / "f.csv"
    a_file.write_text("1\n")
    with pytest.raises(ReferenceDataError, match="is not a directory"):
        reference_data_root(a_file)
    assert issubclass(ReferenceDataError, ValueError)


def test_reference_file(tmp_path):
    path = reference_file(bundled_root(), f"{k94.FOLDER}/{k94.DAMPING_FILE}")
    assert path.is_file()
    with pytest.raises(ReferenceDataError, match=re.escape(str(tmp_path / "x" / "y.csv"))):
        reference_file(tmp_path, "x/y.csv")


def test_record_bundled_and_override(tmp_path):
    bundled = reference_data_record()
    assert bundled["source"] == "bundled" and "path" not in bundled
    assert re.fullmatch(r"[0-9a-f]{64}", bundled["sha256"]) and bundled["n_files"] == N_DATA_FILES
    copy = tmp_path / "copy"
    shutil.copytree(bundled_root(), copy)
    same = reference_data_record(copy)
    assert same == {"source": "directory", "path": str(copy.resolve()),
                    "sha256": bundled["sha256"], "n_files": N_DATA_FILES}  # fmt: skip
    f = copy / "netti1996" / "Netti1996Figure7.csv"
    f.write_bytes(f.read_bytes().replace(b"815.", b"816.", 1))
    assert reference_data_record(copy)["sha256"] != bundled["sha256"]
    with pytest.raises(ReferenceDataError, match="not found"):
        reference_data_record(tmp_path / "nope")


# ---- Format A -----------------------------------------------------------------------------------


def test_format_a_blocks(tmp_path):
    path = tmp_path / "f.csv"
    path.write_text("x,Curve1\n3,1.5\n1,0.5\n\nx,15Hz\n2,4\n\n\nx,Curve1\n5,6\nx,5\n-1e-3,7\n")
    series = read_format_a(path)
    assert list(series) == ["Curve1", "15Hz", "Curve1#2", "5"]  # a repeated label never merges
    np.testing.assert_array_equal(series["Curve1"], [[3, 1.5], [1, 0.5]])  # digitising order
    np.testing.assert_array_equal(sorted_by_x(series["Curve1"]), [[1, 0.5], [3, 1.5]])
    assert series["Curve1#2"].shape == (1, 2) and series["5"][0, 0] == -1e-3


@pytest.mark.parametrize(
    "text, message",
    [
        ("x,Curve1\n1,2,3\n", r"bad\.csv:2: expected 2 fields \(x,y\), got 3"),
        ("1,2\n", r"bad\.csv:1: data row before a header"),
        ("x,a\n1,2\n\n3,4\n", r"bad\.csv:4: data row before a header"),
        ("x,a\n1,2\n1,abc\n", r"bad\.csv:3: y value 'abc' is not a number"),
        ("x,a\n1,2\n1,\n", r"bad\.csv:3: y value '' is not a number"),
        ("x,a\n1,nan\n", r"bad\.csv:2: y value 'nan' is not a finite number"),
        ("x,a\ninf,1\n", r"bad\.csv:2: x value 'inf' is not a finite number"),
        ("x,a\n1,2\nx,b\n\nx,c\n3,4\n", r"bad\.csv:3: series 'b' has no data rows"),
        ("", r"bad\.csv: no series blocks found"),
        ("\n\n", r"bad\.csv: no series blocks found"),
    ],
)
def test_format_a_corrupt_input_names_file_and_line(tmp_path, text, message):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    with pytest.raises(ReferenceDataError, match=message) as info:
        read_format_a(bad)
    assert str(bad) in str(info.value) and "\n" not in str(info.value)


def test_format_a_missing_and_binary_files(tmp_path):
    with pytest.raises(ReferenceDataError, match=r"missing\.csv: file not found"):
        read_format_a(tmp_path / "missing.csv")
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"x,a\n1,\xff\n")
    with pytest.raises(ReferenceDataError, match=r"bin\.csv: not UTF-8"):
        read_format_a(binary)


_LABELS = st.text(
    alphabet=st.characters(
        blacklist_characters=",", blacklist_categories=("Cs", "Cc", "Zs", "Zl", "Zp")
    ),
    min_size=1,
    max_size=8,
)
_POINTS = st.lists(
    st.tuples(*(st.floats(allow_nan=False, allow_infinity=False, width=64),) * 2),
    min_size=1,
    max_size=6,
)


def _format_a_text(blocks: list[tuple[str, list[tuple[float, float]]]]) -> str:
    return "\n".join(
        "\n".join([f"x,{label}", *(f"{x!r},{y!r}" for x, y in pts)]) + "\n" for label, pts in blocks
    )


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(blocks=st.lists(st.tuples(_LABELS, _POINTS), min_size=1, max_size=5))
def test_format_a_round_trip(tmp_path, blocks):
    path = tmp_path / "fuzz.csv"
    path.write_text(_format_a_text(blocks))
    series = read_format_a(path)
    assert len(series) == len(blocks)
    for (label, pts), (name, arr) in zip(blocks, series.items(), strict=True):
        assert name == label or name.startswith(f"{label}#")  # repeats get #k, never merge
        np.testing.assert_array_equal(arr, np.asarray(pts, dtype=float).reshape(-1, 2))


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    blocks=st.lists(st.tuples(_LABELS, _POINTS), min_size=1, max_size=4),
    where=st.integers(min_value=0),
    junk=st.sampled_from(["abc", "1,2", "nan", "-inf", "1.2.3", "", "0x10", "1e", "--1"]),
)
def test_format_a_corrupt_cell_is_caught_with_its_line(tmp_path, blocks, where, junk):
    lines = _format_a_text(blocks).splitlines()
    data_rows = [i for i, line in enumerate(lines) if line and not line.startswith("x,")]
    row = data_rows[where % len(data_rows)]
    lines[row] = lines[row].split(",")[0] + "," + junk
    path = tmp_path / "fuzz.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReferenceDataError, match=re.escape(f"{path}:{row + 1}: ")):
        read_format_a(path)


# ---- Format B -----------------------------------------------------------------------------------


def test_format_b_columns_and_untimed_rows(tmp_path):
    path = tmp_path / "b.csv"
    path.write_text("Time (s),F43 (N),L43 (mm)\n0,1.5,0.1\n0.01,,0.2\n,,\n,2.0,3.0\n\n")
    data = read_format_b(path)
    assert list(data) == ["time_s", "F43_N", "L43_mm"]
    np.testing.assert_array_equal(data["time_s"], [0.0, 0.01])
    assert data["F43_N"][0] == 1.5 and math.isnan(data["F43_N"][1])  # empty timed field: NaN
    full = read_format_b(path, include_untimed=True)  # untimed rows after, empty fields 0
    np.testing.assert_array_equal(full["F43_N"][2:], [2.0])
    np.testing.assert_array_equal(full["time_s"], [0.0, 0.01, 0.0])


@pytest.mark.parametrize(
    "text, message",
    [
        ("Time (s),F1 (N)\n0,1\n0.01,1,2\n", r"b\.csv:3: expected 2 fields, got 3"),
        ("Time (s),F1 (N)\n0,1\n0.01,x\n", r"b\.csv:3: column 'F1 \(N\)' value 'x' is not a"),
        ("Time (s),F1 (N)\n0,1\n,bad\n", r"b\.csv:3: column 'F1 \(N\)' value 'bad'"),
        ("Force (N),F1 (N)\n0,1\n", r"b\.csv:1: the first column must be the time"),
        ("Time (s),F1\n0,1\n", r"b\.csv:1: header field 'F1' is not of the form"),
        ("Time (s),F1 (N),F1 (N)\n0,1,2\n", r"b\.csv:1: repeated column"),
        ("Time (s),F1 (N)\n,1\n", r"b\.csv: no data rows with a time value"),
        ("", r"b\.csv: empty file"),
    ],
)
def test_format_b_corrupt_input(tmp_path, text, message):
    path = tmp_path / "b.csv"
    path.write_text(text)
    with pytest.raises(ReferenceDataError, match=message):
        read_format_b(path)


def test_format_b_bundled_file():
    path = bundled_root() / "herzog-leonard2002" / "dataHerzogLeonard2002Figure6and7A.csv"
    timed = read_format_b(path)
    assert timed["time_s"].size == 1500 and timed["time_s"][-1] == pytest.approx(14.99)
    full = read_format_b(path, include_untimed=True)
    assert full["F50_N"].size == 15572  # README: 1500 timed + 14072 untimed rows
    assert np.all(full["time_s"][1500:] == 0.0) and np.isfinite(full["L50_mm"]).all()


# ---- Formats C and D ----------------------------------------------------------------------------


def test_format_c_bundled_prado_table():
    path = (
        bundled_root()
        / "prado2005"
        / "PradoMakarenkoAndresenKrugerOpitzLinke2005_TitinSegments.csv"
    )
    raw = read_format_c(path, numeric=("IgP",))
    assert [r["animal"] for r in raw] == ["human", "rabbit", "rabbit"] and raw[0]["IgP"] == 68.0
    rows = read_prado_2005(path)
    rabbit = [r for r in rows if r["animal"] == "rabbit"]
    mix = sum(r["fraction"] * r["igp_domains"] for r in rabbit)
    assert mix == pytest.approx(45.1)  # README: 45.1 IgP domains (Table 6 of Millard et al.)
    assert sum(r["fraction"] * r["pevk_residues"] for r in rabbit) == pytest.approx(695.0)


@pytest.mark.parametrize(
    "text, message",
    [
        ("a, b\n1, x,\n", r"c\.csv:2: column 'b' value 'x' is not a number"),
        ("a, b\n1, 2, 3\n", r"c\.csv:2: expected 2 fields, got 3"),
        ("a, c\n1, 2\n", r"c\.csv:1: no column 'b' in the header"),
        ("a, b\n\n", r"c\.csv: no data rows"),
        ("", r"c\.csv:1: expected a header line"),
    ],
)
def test_format_c_corrupt_input(tmp_path, text, message):
    path = tmp_path / "c.csv"
    path.write_text(text)
    with pytest.raises(ReferenceDataError, match=message):
        read_format_c(path, numeric=("a", "b"))


def test_format_d(tmp_path):
    path = bundled_root() / "herzog-leonard2002" / "simulationParametersHerzogLeonard2002.csv"
    assert read_format_d(path) == 0.9607448010823296
    d = tmp_path / "d.csv"
    d.write_text("1.5\n")
    assert read_format_d(d) == 1.5
    for text, message in (
        ("", r"d\.csv: empty file"),
        ("1.5\n2.5\n", r"d\.csv:2: expected a single number, found a second line"),
        ("1.5,2\n", r"d\.csv:1: expected a single number"),
        ("one\n", r"d\.csv:1: value 'one' is not a number"),
    ):
        d.write_text(text)
        with pytest.raises(ReferenceDataError, match=message):
            read_format_d(d)


# ---- Kirsch 1994 --------------------------------------------------------------------------------


def test_kirsch_normalised_reproduces_the_paper_columns():
    df = k94.kirsch_normalised().set_index(["quantity", "amplitude_mm", "bandwidth_hz"])
    k = df.loc["norm_stiffness_per_mm"]
    assert k.loc[(0.4, 15.0), "mean"] == pytest.approx(0.5635, abs=5e-5)
    assert k.loc[(1.6, 90.0), "mean"] == pytest.approx(0.5029, abs=5e-5)
    assert list(k["n_points"]) == [19, 12, 14, 13, 0, 0, 28, 8, 12]
    b = df.loc["norm_damping_s_per_mm"]
    assert b.loc[(0.8, 35.0), "n_points"] == 30
    for (amp, bw), row in k.iterrows():
        paper = pv.kirsch_value("A", amp, bw)
        if np.isnan(paper):
            assert np.isnan(row["mean"])
        else:
            assert f"{row['mean']:1.2f}" == f"{paper:1.2f}"
    for (amp, bw), row in b.iterrows():
        assert f"{row['mean']:1.4f}" == f"{pv.kirsch_value('B', amp, bw):1.4f}"


def test_read_kirsch1994_bundled():
    data = k94.read_kirsch1994()
    assert data.fig3["gain"][90.0].shape == (71, 2) and data.fig3["gain"][15.0].shape == (13, 2)
    assert data.fig3["coherence"][15.0].shape == (14, 2)
    assert np.all(np.diff(data.fig3["phase"][90.0][:, 0]) >= 0)
    assert data.fig12["K"]["soleus"].shape == (40, 2) and data.fig12["D"]["mg"].shape == (34, 2)
    assert np.all(np.diff(data.fig12["D"]["soleus"][:, 0]) >= 0)  # unsorted in the file
    assert len(data.normalised) == 18


def test_read_kirsch1994_broken_override_names_the_file(tmp_path):
    ref = tmp_path / "ref"
    shutil.copytree(bundled_root(), ref)
    gain = ref / "kirsch1994" / "fig_KirschBoskovRymer1994_Fig3_gain.csv"
    gain.write_text(gain.read_text().replace("x,Curve2", "x,Curve9"))
    with pytest.raises(ReferenceDataError, match=re.escape(f"{gain}: no series 'Curve2'")):
        k94.read_kirsch1994(ref)
    gain.unlink()
    with pytest.raises(ReferenceDataError, match=re.escape(f"{gain}: reference-data file not")):
        k94.read_kirsch1994(ref)
    with pytest.raises(ReferenceDataError, match="reference-data folder not found"):
        k94.read_kirsch1994(tmp_path / "nope")


# ---- layering -----------------------------------------------------------------------------------


@pytest.mark.parametrize("package", ["reports", "perturbations", "sysid"])
def test_lower_layers_never_import_vexatlab(package):
    offenders = [
        f"{p.relative_to(ROOT)}:{n}"
        for p in sorted((ROOT / package).rglob("*.py"))
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1)
        if re.match(r"\s*(import vexatlab|from vexatlab)", line)
    ]
    assert offenders == []


def test_one_reader_of_the_reference_data():
    """No module outside vexatlab/refdata parses the reference data itself."""
    offenders = []
    sources = [p for pkg in ("vexatlab", "reports", "perturbations", "sysid", "benchmarks")
               for p in sorted((ROOT / pkg).rglob("*.py"))]  # fmt: skip
    for p in sources:
        rel = p.relative_to(ROOT).as_posix()
        if rel.startswith("vexatlab/refdata/"):
            continue
        text = p.read_text(encoding="utf-8")
        if re.search(
            r"def (read_format_[a-d]|read_series_blocks|read_herzog_leonard_2002)\b", text
        ):
            offenders.append(rel)
        if "ReferenceDataError(ValueError)" in text:
            offenders.append(rel)
    assert offenders == []
