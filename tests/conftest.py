"""Shared fixtures. The real COLD-semCTG data is read in place (never copied):
from ``$SEMMAP_DATA`` if set, else ``../shared/data/cold-semctg`` beside the repo."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]

# CI runs the property tests on fixed examples (same commit, same result) and
# without per-example deadlines (the machines are shared and noisy); locally
# hypothesis keeps exploring new examples on every run.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def cold_data_dir() -> Path | None:
    env = os.environ.get("SEMMAP_DATA")
    path = Path(env) if env else REPO.parent / "shared" / "data" / "cold-semctg"
    return path if (path / "paths").is_dir() else None


@pytest.fixture(scope="session")
def cold_dir() -> Path:
    path = cold_data_dir()
    if path is None:
        pytest.skip("COLD-semCTG data not found (set SEMMAP_DATA or put ../shared beside the repo)")
    return path


@pytest.fixture(scope="session")
def cold_sequences(cold_dir):
    from semmap.datasets import load_cold

    return load_cold(cold_dir)
