"""The copied spec fixture (tests/fixtures/spec) is the spec's own section, when the spec is
beside the repository."""

from __future__ import annotations

import pytest

from tests._spec_fixtures import (
    _TABLE_NAMES,
    SECTION_START,
    SPEC,
    SPEC_SOURCE,
    _parse_tables,
    _section,
)


def test_control_point_fixture_is_the_spec_section():
    """The fixture holds every cat soleus table the stand-ins need and, when the spec is
    checked out beside the repository, is a verbatim copy of its §4.9 cat soleus part."""
    sets = _parse_tables()
    assert set(sets["ET"]) == set(_TABLE_NAMES.values())
    assert set(sets["RT"]) == {
        "active_force_length_calibrated", "fiber_force_length", "ecm_half", "titin_proximal",
        "titin_distal",
    }  # fmt: skip
    if not SPEC_SOURCE.is_file():
        pytest.skip(f"spec not checked out beside the repository ({SPEC_SOURCE})")
    copy = SPEC.read_text()
    assert _section(SPEC_SOURCE.read_text()) == copy[copy.index(SECTION_START) :]
