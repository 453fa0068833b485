"""Tests that need a system tool (valgrind, ...), which `make test` cannot install from PyPI:
they skip, naming why, where it is missing. `.ci/run` installs the tool after `make test`
has passed and runs those tests again with SHEARER_REQUIRE_TOOLS naming it: then a missing
tool fails instead, so a CI run whose memory tests only skipped cannot pass."""
from __future__ import annotations

import os
import shutil

import pytest


def require_tool(name: str, why: str) -> str:
    """The path of `name` on PATH; otherwise skip with `why` (fail when SHEARER_REQUIRE_TOOLS,
    a comma-separated list, names it)."""
    path = shutil.which(name)
    if path is None:
        required = [tool.strip() for tool in os.environ.get("SHEARER_REQUIRE_TOOLS", "").split(",")]
        if name in required:
            pytest.fail(f"{name} is not installed, and SHEARER_REQUIRE_TOOLS requires it: {why}")
        pytest.skip(f"{name} is not installed (apt-get install -y {name}): {why}")
    return path
