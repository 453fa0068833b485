"""Independent Model Exchange FMUs for the tests: the Modelica Association's Reference FMUs.

`build(model, folder)` compiles one of the vendored models (tests/fixtures/reference_fmus:
VanDerPol, which provides fmi2GetDirectionalDerivative, and Dahlquist, which does not) as an
FMI 2.0 FMU for linux64 with the project's toolchain (zig cc), the way the Reference FMUs'
CMakeLists does: one all.c that includes fmi2Functions.c, the model and cosimulation.c,
FMI_VERSION=2, DISABLE_PREFIX. Returns the .fmu path; skips the test if no compiler.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

SOURCES = Path(__file__).parent / "fixtures" / "reference_fmus"
MODELS = ("VanDerPol", "Dahlquist")


def build(model, folder) -> Path:
    from shearer_host import toolchain

    if model not in MODELS:
        raise ValueError(f"no vendored Reference FMU {model!r} (have {MODELS})")
    if not toolchain.available("x86_64-linux"):
        pytest.skip("no C compiler for x86_64-linux (PyPI's ziglang is not installed)")
    folder = Path(folder) / model
    folder.mkdir(parents=True, exist_ok=True)
    all_c = folder / "all.c"
    all_c.write_text("#define FMI_VERSION 2\n#define DISABLE_PREFIX\n"
                     f'#include "{SOURCES / "src" / "fmi2Functions.c"}"\n'
                     f'#include "{SOURCES / model / "model.c"}"\n'
                     f'#include "{SOURCES / "src" / "cosimulation.c"}"\n')
    library = folder / f"{model}.so"
    toolchain.compile_library("x86_64-linux", [all_c], library,
                              include=[SOURCES / "include", SOURCES / model])
    fmu = Path(folder).parent / f"{model}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(SOURCES / model / "FMI2.xml", "modelDescription.xml")
        archive.write(library, f"binaries/linux64/{model}.so")
    return fmu
