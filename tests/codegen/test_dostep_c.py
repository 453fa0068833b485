"""The committed doStep C (shearer_core/_dostep.c, _dostep.h) is what the generator makes now."""
from __future__ import annotations

import inspect

import pytest

from shearer_codegen import codegen_c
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
        body = inspect.getsource(function).split('"""')[-1]
        python = [line.strip() for line in body.splitlines() if " = " in line]
        assert not [line for line in python if line not in c_lines], function.__name__
    exported = [line for line in source.splitlines()
                if line[:1].isalpha() and "(" in line and not line.startswith(("static", "#"))]
    assert [line.split("(")[0] for line in exported] == [
        "int shearer_input_code", "int shearer_do_step", "int shearer_do_step_sourced", "void shearer_outputs",
        "int shearer_check_state", "int shearer_time_matches",
        "long shearer_substep_count", "void shearer_port_strokes", "void shearer_refer_port",
        "void shearer_next_reference"]
