"""Shared test fixtures: repository paths and the BARN folder beside the checkout."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BARN_DIR = REPO.parent / "shared" / "barn"


@pytest.fixture
def barn_dir() -> Path:
    if not (BARN_DIR / "cylinder_files").is_dir():
        pytest.skip(f"BARN dataset not found at {BARN_DIR}")
    return BARN_DIR
