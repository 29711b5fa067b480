"""Shared fixtures: the CLI binary the package is compared against, and the repository root."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def losloc_bin() -> pathlib.Path:
    """The `losloc` binary: $LOSLOC_BIN, else target/release/losloc, else target/debug/losloc."""
    env = os.environ.get("LOSLOC_BIN")
    candidates = [pathlib.Path(env)] if env else [
        ROOT / "target" / "release" / "losloc",
        ROOT / "target" / "debug" / "losloc",
    ]
    for c in candidates:
        if c.is_file():
            return c
    pytest.fail(
        "no losloc binary to compare against: build it (cargo build --release) or set LOSLOC_BIN"
    )


@pytest.fixture(scope="session")
def cli(losloc_bin):
    """Runs the CLI; returns the CompletedProcess (text)."""

    def run(*args, check=True):
        return subprocess.run(
            [str(losloc_bin), *map(str, args)], capture_output=True, text=True, check=check
        )

    return run
