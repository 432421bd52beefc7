"""Shared helpers: the `gnc` binary of the same build (GNC_BIN, set by tests/run.sh)."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


def gnc_bin() -> str:
    path = os.environ.get("GNC_BIN", str(REPO / "target" / "debug" / "gnc"))
    if not os.path.exists(path):
        pytest.fail(f"the gnc binary {path} does not exist: build it (cargo build -p gnc-cli) or set GNC_BIN")
    return path


def cli(*args: str, cwd: str | os.PathLike | None = None, check: bool = True) -> subprocess.CompletedProcess:
    """Run `gnc ARGS` and return the finished process (text output)."""
    p = subprocess.run([gnc_bin(), *args], capture_output=True, text=True, cwd=cwd)
    if check and p.returncode != 0:
        raise AssertionError(f"gnc {' '.join(args)} exited {p.returncode}: {p.stderr}")
    return p


def cli_json(*args: str, cwd: str | os.PathLike | None = None) -> dict:
    """`gnc ARGS --json`, parsed."""
    return json.loads(cli(*args, "--json", cwd=cwd).stdout)
