"""The import graph: the layer contracts of pyproject.toml hold, and no module imports itself
through a chain of others (no cycle), lazy imports included."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("vexatlab", "perturbations", "sysid", "reports")


def test_import_graph_has_no_cycle():
    graph = grimp.build_graph(*PACKAGES, exclude_type_checking_imports=True)
    cycles = sorted(
        (a, b)
        for a in graph.modules
        for b in graph.find_modules_directly_imported_by(a)
        if graph.find_shortest_chain(importer=b, imported=a)
    )
    assert cycles == []


def test_generic_packages_never_import_vexatlab():
    graph = grimp.build_graph(*PACKAGES, exclude_type_checking_imports=True)
    for package in ("perturbations", "sysid", "reports"):
        chains = graph.find_shortest_chains(importer=package, imported="vexatlab")
        assert not chains, (package, chains)


@pytest.mark.skipif(
    shutil.which("lint-imports") is None
    and not (Path(sys.executable).parent / "lint-imports").exists(),
    reason="import-linter not installed",
)
def test_lint_imports_contracts_kept():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    run = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:]
    assert "0 broken" in run.stdout
