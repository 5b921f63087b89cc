"""Fixtures of the plug-in's tests: where the real recordings are.

The real recordings live in mocapflow's ``../shared/data`` (or ``$MOCAPFLOW_SHARED_DATA``),
as for mocapflow's own tests; tests that need them are skipped without them.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
SHARED_DATA = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real recordings (``../shared/data``, or ``$MOCAPFLOW_SHARED_DATA``)."""
    if not (SHARED_DATA / "MANIFEST.md").exists():
        pytest.skip(f"real recordings not found at {SHARED_DATA}")
    return SHARED_DATA
