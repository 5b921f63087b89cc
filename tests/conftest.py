"""Shared fixtures: where the real recordings are, and hypothesis profiles; how the tests share workers.

``make test`` runs the suite on pytest-xdist workers with ``--dist loadgroup``: the tests of a module that
uses a module-scoped fixture (a server and its browser page, a Dask cluster, a built wheel, executed
notebooks) are one group, run by one worker in file order, so the fixture is made once and the browser
tests that build on each other keep their order; every other test goes to whichever worker is free.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

REPO = Path(__file__).resolve().parents[1]
# Tests never write into the repository: hypothesis keeps its example database and constants cache in the
# user's cache folder (as pytest's cache_dir in pyproject.toml), not in ./.hypothesis.
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", str(Path.home() / ".cache" / "mocapflow-hypothesis"))
SHARED_DATA = Path(os.environ.get("MOCAPFLOW_SHARED_DATA", REPO.parent / "shared" / "data"))

# The same examples on every run (CI cannot flake on a new one); HYPOTHESIS_PROFILE=explore draws new
# examples each run, to look for bugs by hand.
settings.register_profile("repeatable", max_examples=60, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real recordings (``../shared/data``, or ``$MOCAPFLOW_SHARED_DATA``)."""
    if not (SHARED_DATA / "MANIFEST.md").exists():
        pytest.skip(f"real recordings not found at {SHARED_DATA}")
    return SHARED_DATA


def _uses_a_module_fixture(item: pytest.Item) -> bool:
    info = getattr(item, "_fixtureinfo", None)
    return bool(info) and any(d.scope in ("module", "class", "package") for defs in info.name2fixturedefs.values()
                              for d in defs)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Put the tests of each module that uses a module-scoped fixture in one xdist group (its module's path)."""
    grouped = {item.module.__name__ for item in items
               if getattr(item, "module", None) is not None and _uses_a_module_fixture(item)}
    for item in items:
        module = getattr(item, "module", None)
        if module is not None and module.__name__ in grouped and not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))
