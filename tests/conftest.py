"""Shared test fixtures: repository paths, the BARN folder beside the checkout, an unwritable folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BARN_DIR = REPO.parent / "shared" / "barn"


@pytest.fixture
def barn_dir() -> Path:
    if not (BARN_DIR / "cylinder_files").is_dir():
        pytest.skip(f"BARN dataset not found at {BARN_DIR}")
    return BARN_DIR


def unwritable_folder(tmp: Path) -> Path | None:
    """A folder this process cannot write in: ``tmp/ro`` at mode 555, or for root (who ignores
    modes) ``/sys``; None when root can write even there."""
    if os.geteuid() != 0:
        d = tmp / "ro"
        d.mkdir()
        d.chmod(0o555)
        return d
    try:
        fd = os.open("/sys/.cerlp-probe", os.O_CREAT | os.O_WRONLY)
    except OSError:
        return Path("/sys")
    os.close(fd)
    os.unlink("/sys/.cerlp-probe")
    return None

