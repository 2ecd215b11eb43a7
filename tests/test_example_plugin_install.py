"""The example plugin installed as a distribution (pip, from ``examples/plugins/``): its entry
point registers it, ``models list`` shows it, and ``models check`` passes it.

The other plugin tests fake the install with a dist-info folder; this one builds and installs
the real distribution (into a target folder, so the test venv is left as it was).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE_DIR = ROOT / "examples" / "plugins"


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict[str, str]:
    """Environment of a process that sees the example plugin installed by pip."""
    work = tmp_path_factory.mktemp("plugin")
    source = work / "src"
    # built from a copy: a build writes build/ and *.egg-info/ next to its sources
    shutil.copytree(EXAMPLE_DIR, source, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    target = work / "site"
    done = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
         str(target), str(source)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(target), env.get("PYTHONPATH")]))
    env["VEXATLAB_KERNEL_CACHE"] = str(work / "kernels")
    return env


def _vexatlab(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vexatlab.cli", *args], capture_output=True, text=True,
        env=env, timeout=900,
    )  # fmt: skip


def test_the_installed_plugin_is_listed_from_its_entry_point(installed):
    done = _vexatlab(installed, "models", "list")
    assert done.returncode == 0, done.stderr
    assert "sls: standard linear solid" in done.stdout
    assert "from: entry point sls = vexatlab_sls.model (vexatlab-sls 0.1.0)" in done.stdout


def test_the_installed_plugin_passes_models_check(installed):
    done = _vexatlab(installed, "models", "check", "sls")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 failed" in done.stdout
    assert "FAIL" not in done.stdout
