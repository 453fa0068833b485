"""A missing system tool skips its tests, except where SHEARER_REQUIRE_TOOLS (set by .ci/run
after installing the tool) requires it: there the tests fail rather than pass by skipping."""
import pytest

from system_tools import require_tool


def test_a_missing_tool_skips_naming_why_and_fails_where_required(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))          # nothing on it
    monkeypatch.delenv("SHEARER_REQUIRE_TOOLS", raising=False)
    with pytest.raises(pytest.skip.Exception, match="valgrind is not installed.*apt-get install -y valgrind.*why"):
        require_tool("valgrind", "why")
    monkeypatch.setenv("SHEARER_REQUIRE_TOOLS", "wine, valgrind")
    with pytest.raises(pytest.fail.Exception, match="valgrind is not installed, and SHEARER_REQUIRE_TOOLS requires it"):
        require_tool("valgrind", "why")


def test_a_tool_on_path_is_found(monkeypatch, tmp_path):
    tool = tmp_path / "valgrind"
    tool.write_text("#!/bin/sh\n")
    tool.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert require_tool("valgrind", "why") == str(tool)
