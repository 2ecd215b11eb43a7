"""``vexatlab models check``: the conformance suite passes for every registered model and the
example plugin, fails (exit 3, one FAIL line) for broken models, and the adding-a-model guide's
code is the example plugin's code."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from vexatlab.cli import main
from vexatlab.models import registry

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "plugins" / "vexatlab_sls" / "model.py"
CHECKS = ("contract", "initial-residual", "jacobian", "hold-drift", "finite-outputs",
          "determinism", "passivity")  # fmt: skip


def _lines(output: str) -> dict[str, str]:
    found = {}
    for line in output.splitlines():
        m = re.match(r"^\s+(PASS|FAIL|SKIP) ([a-z-]+): ", line)
        if m:
            found[m.group(2)] = m.group(1)
    return found


@pytest.mark.parametrize("name", [m.name for m in registry.BUILTIN_MODELS])
def test_every_builtin_model_passes(name):
    res = CliRunner().invoke(main, ["models", "check", name])
    assert res.exit_code == 0, res.output
    status = _lines(res.output)
    assert tuple(status) == CHECKS, res.output
    assert "FAIL" not in status.values()
    assert status["contract"] == status["initial-residual"] == "PASS"
    assert status["hold-drift"] == status["determinism"] == "PASS"
    assert status["finite-outputs"] == "PASS"


def test_the_example_plugin_passes_every_check():
    res = CliRunner().invoke(main, ["models", "check", str(EXAMPLE)])
    assert res.exit_code == 0, res.output
    assert set(_lines(res.output).values()) == {"PASS"}, res.output


@pytest.mark.parametrize(
    ("name", "edit", "failing"),
    [
        # a sign error in the analytic Jacobian
        ("sls-bad-jacobian", ("J[off, off] = -rate", "J[off, off] = rate"), "jacobian"),
        # the Maxwell arm's force counted backwards: the model generates energy
        ("sls-active", ("out[0] = parallel + arm", "out[0] = parallel - arm"), "passivity"),
    ],
)
def test_a_broken_model_fails_its_check_with_exit_3(tmp_path, name, edit, failing):
    text = EXAMPLE.read_text()
    assert edit[0] in text
    text = text.replace(edit[0], edit[1]).replace('"sls"', f'"{name}"')
    path = tmp_path / f"{name.replace('-', '_')}.py"
    path.write_text(text)
    res = CliRunner().invoke(main, ["models", "check", str(path)])
    assert res.exit_code == 3, res.output
    status = _lines(res.output)
    assert [k for k, v in status.items() if v == "FAIL"] == [failing], res.output
    assert f"{name}: 6 of 7 checks passed or skipped, 1 failed" in res.output


def test_an_unknown_model_is_exit_2():
    res = CliRunner().invoke(main, ["models", "check", "no-such-model"])
    assert res.exit_code == 2
    assert "not registered" in res.output


def _doc_files(text: str) -> dict[str, str]:
    """The guide's code blocks that are preceded by ``<!-- file: PATH -->``."""
    pattern = r"<!-- file: (\S+) -->\n```[a-z]*\n(.*?)```"
    return {path: body for path, body in re.findall(pattern, text, flags=re.S)}


def test_the_guide_s_code_is_the_example_plugin_s_code():
    text = (ROOT / "docs" / "adding-a-model.md").read_text(encoding="utf-8")
    files = _doc_files(text)
    skip = {"__pycache__", "build", "dist"}  # what building or installing it leaves
    example = sorted(
        str(p.relative_to(ROOT))
        for p in (ROOT / "examples" / "plugins").rglob("*")
        if p.is_file()
        and not skip & set(p.relative_to(ROOT).parts)
        and not any(part.endswith(".egg-info") for part in p.parts)
    )
    assert sorted(files) == example
    for path, body in files.items():
        assert body == (ROOT / path).read_text(encoding="utf-8"), path
