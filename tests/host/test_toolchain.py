"""shearer_host.toolchain: the platform table and which compiler each target gets.
What the compiled binaries export and import: tests/fmu/test_binaries.py."""
from __future__ import annotations

import shutil

import pytest

from shearer_host import toolchain


def test_the_table_names_the_fmi2_and_fmi3_platform_folders():
    assert {t.name: t.fmi2 for t in toolchain.TARGETS.values()} == {
        "x86_64-linux": "linux64", "x86_64-windows": "win64", "x86_64-darwin": "darwin64",
        "aarch64-darwin": None, "aarch64-linux": None}
    assert [t.fmi2 for t in toolchain.FMI2_TARGETS] == ["linux64", "win64", "darwin64"]
    assert toolchain.target("win64") is toolchain.target("x86_64-windows") is toolchain.TARGETS["x86_64-windows"]
    with pytest.raises(KeyError, match="linux64"):
        toolchain.target("linux32")
    assert toolchain.target("win64").binary("M") == "binaries/win64/M.dll"
    assert toolchain.target("darwin64").binary("M", 3) == "binaries/x86_64-darwin/M.dylib"
    assert toolchain.target("aarch64-darwin").binary("M", 3) == "binaries/aarch64-darwin/M.dylib"
    with pytest.raises(ValueError, match="FMI 2.0 defines no"):
        toolchain.target("aarch64-linux").binary("M", 2)


def test_zig_cross_compiles_every_target_and_cc_selects_only_this_machines(monkeypatch):
    if toolchain.zig() is None:
        pytest.skip("ziglang not installed")
    monkeypatch.delenv("CC", raising=False)
    for t in toolchain.TARGETS.values():
        assert toolchain.compiler(t) == [str(toolchain.zig()), "cc", "-target", t.zig]
    own = toolchain.native_target()
    cc = shutil.which("sh")   # any executable: only its selection is tested here
    monkeypatch.setenv("CC", cc)
    for t in toolchain.TARGETS.values():
        assert toolchain.compiler(t) == ([cc] if t == own else [str(toolchain.zig()), "cc", "-target", t.zig])
    monkeypatch.setenv("CC", "no-such-compiler")
    if own is not None:
        with pytest.raises(toolchain.ToolchainUnavailable, match="no-such-compiler"):
            toolchain.compiler(own)


def test_without_zig_a_cross_target_is_unavailable(monkeypatch):
    monkeypatch.setattr(toolchain, "zig", lambda: None)
    monkeypatch.delenv("CC", raising=False)
    assert not toolchain.available("win64")
    with pytest.raises(toolchain.ToolchainUnavailable, match="ziglang"):
        toolchain.compiler("darwin64")
