"""Shared fixtures: built-in robots are loaded once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from planner import load_robot

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference"


@pytest.fixture(scope="session")
def so101():
    return load_robot("so101")


@pytest.fixture(scope="session")
def so100():
    return load_robot("so100")


@pytest.fixture(scope="session")
def koch():
    return load_robot("koch")


@pytest.fixture(scope="session")
def lekiwi():
    return load_robot("lekiwi")


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    if not REFERENCE.is_dir():
        pytest.skip(f"reference descriptions not found at {REFERENCE}")
    return REFERENCE
