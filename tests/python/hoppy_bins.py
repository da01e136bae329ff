"""Locating our release binaries for the Python tests (HOPPY_BIN_DIR overrides)."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN_DIR = Path(os.environ.get("HOPPY_BIN_DIR", ROOT / "target" / "release"))


def binary(name: str) -> Path:
    """Path of a built binary or example; skips the test, saying why, if it is not built."""
    for candidate in (BIN_DIR / name, BIN_DIR / "examples" / name):
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    pytest.skip(
        f"{name} is not built in {BIN_DIR} (run `cargo build --release --workspace --all-targets`)"
    )
