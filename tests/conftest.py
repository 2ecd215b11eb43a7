"""Session-wide fixtures shared by several test modules."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def kirsch_quick_dir(tmp_path_factory):
    """A folder holding ``vexatlab study kirsch1994 --quick --out DIR --jobs 2`` (run once per
    session through the CLI; used by tests/test_kirsch_study.py and the golden tests)."""
    from tests._golden import run_quick_study

    return run_quick_study(tmp_path_factory.mktemp("kirsch_quick"), jobs=2)
