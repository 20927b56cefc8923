"""What produced a run: the harness's version (from the installed package's metadata, written
once in pyproject.toml), the commit, Python, numpy and the reference navigator's `--version`."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata

import numpy as np

from harness.fixtures import ORTHONAV, REPO

PACKAGE = "orthonav-hil"


def harness_version() -> str:
    try:
        return metadata.version(PACKAGE)
    except metadata.PackageNotFoundError:  # run from a checkout that was never installed
        return "unknown"


def versions() -> dict[str, str]:
    out = {"harness": harness_version(), "python": sys.version.split()[0], "numpy": np.__version__}
    try:
        out["commit"] = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, check=False,
        ).stdout.strip() or "unknown"
    except OSError:
        out["commit"] = "unknown"
    if ORTHONAV.exists():
        try:
            out["orthonav"] = subprocess.run(
                [str(ORTHONAV), "--version"], capture_output=True, text=True, timeout=10, check=False
            ).stdout.strip()
        except (OSError, subprocess.TimeoutExpired):
            out["orthonav"] = "unknown"
    return out
