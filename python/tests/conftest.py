"""Shared paths of the Python tests: the repository, its examples and the CLI binary."""

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def opq_binary() -> str:
    """The `opq` command line to compare with: $OPQ_BIN, else the repository's build."""
    env = os.environ.get("OPQ_BIN")
    if env:
        return env
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "opq"
        if p.exists():
            return str(p)
    found = shutil.which("opq")
    if found:
        return found
    raise RuntimeError("no opq binary: build it (cargo build --release) or set OPQ_BIN")


@pytest.fixture(scope="session")
def cli() -> str:
    return opq_binary()
