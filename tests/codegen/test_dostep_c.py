"""The committed doStep C (shearer_core/_dostep.c, _dostep.h) is what the generator makes now."""
from __future__ import annotations


import pytest

from shearer_codegen import codegen_c
from kernel_lines import read_assignments
from shearer_core import _kernel


def test_committed_dostep_c_hash_matches_its_sources():
    assert codegen_c.committed_dostep_hash(codegen_c.DOSTEP_C) == codegen_c.dostep_source_hash(), \
        "shearer_core/_dostep.c is stale: run python -m shearer_codegen.codegen"
    assert codegen_c.committed_dostep_hash(codegen_c.DOSTEP_H) == codegen_c.dostep_source_hash(), \
        "shearer_core/_dostep.h is stale: run python -m shearer_codegen.codegen"


def _sympy_version():
    line = codegen_c.DOSTEP_C.read_text().splitlines()[2]
    return line.split("sympy-version: ", 1)[1].split()[0]


def test_regenerating_the_dostep_c_reproduces_the_committed_text():
    import sympy
    if _sympy_version() != sympy.__version__:
        pytest.skip(f"_dostep.c generated with sympy {_sympy_version()}, installed {sympy.__version__}")
    assert codegen_c.generate_dostep_h() == codegen_c.DOSTEP_H.read_text()
    assert codegen_c.generate_dostep_c() == codegen_c.DOSTEP_C.read_text()


def test_the_dostep_c_holds_the_kernel_translated_and_exports_only_the_api():
    source = codegen_c.DOSTEP_C.read_text()
    c_lines = {line.strip().removeprefix("const double ").rstrip(";") for line in source.splitlines()}
    for function in (_kernel.accelerations_into, _kernel.observables_into, _kernel.port_forces_into,
                     _kernel.port_strokes_into):
        python = read_assignments(function)
        assert len(python) > 10 and not [line for line in python if line not in c_lines], function.__name__
    exported = [line for line in source.splitlines()
                if line[:1].isalpha() and "(" in line and not line.startswith(("static", "#"))]
    assert [line.split("(")[0] for line in exported] == [
        "int shearer_input_code", "int shearer_do_step", "int shearer_do_step_sourced",
        "int shearer_check_state", "int shearer_time_matches",
        "long shearer_substep_count", "void shearer_port_strokes", "void shearer_refer_port",
        "void shearer_next_reference", "void shearer_outputs"]


@pytest.mark.parametrize("compiler", ["gcc", "clang"])
def test_the_generated_c_compiles_without_a_warning(compiler, tmp_path):
    """-Wall -Wextra (and the native FMU's strict set: c99, pedantic, shadow) as errors, with gcc and
    clang (PyPI's zig cc): _jacobian.c, the native FMU's generated translation unit (it includes
    _dostep.c), and _dostep.c alone, as the pythonfmu FMU's doStep library builds it."""
    import subprocess
    import sys

    from shearer_codegen import codegen_jacobian
    from shearer_host import native, toolchain
    from system_tools import require_tool

    if compiler == "gcc":
        command = [require_tool("gcc", "the generated C is held free of gcc's warnings")]
    else:
        if toolchain.zig() is None:
            pytest.skip("PyPI's ziglang is not installed")
        command = [sys.executable, "-m", "ziglang", "cc"]
    flags = [*native.CFLAGS, "-Wall", "-Wextra", *native.STRICT, "-Werror"]
    for source, defines in ((codegen_jacobian.JACOBIAN_C, ()), (codegen_c.DOSTEP_C, ("-DSHEARER_DOSTEP_EXPORT",))):
        done = subprocess.run([*command, *flags, *defines, "-c", str(source), "-o", str(tmp_path / "unit.o")],
                              capture_output=True, text=True)
        assert done.returncode == 0, f"{source.name} with {compiler}:\n{done.stderr[-3000:]}"
