"""The packages are layers and the arrows point one way (docs/architecture.md).

Checked statically over every import statement of every first-party file,
lazy imports inside functions included, and once at run time."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from layering import PACKAGES, ROOT, first_party_files, imported_modules, package_of

# package -> the first-party packages it may import (CLI -> studies -> host -> core; codegen -> core)
ALLOWED = {
    "shearer_core": set(),
    "shearer_codegen": {"shearer_core"},
    "shearer_host": {"shearer_core"},
    "shearer_studies": {"shearer_host", "shearer_core"},
    "shearer_cli": {"shearer_studies", "shearer_host", "shearer_core"},
}
# what the runtime may import besides the standard library (numba: optional, inside backend)
CORE_THIRD_PARTY = {"numpy", "numba"}


def _top(name):
    return name.split(".")[0]


def _violations(files=None):
    """files: (path, the dotted package it belongs to) pairs; default every first-party file."""
    found = []
    for path, package in files or [(path, package_of(path)) for path in first_party_files()]:
        own, shown = _top(package), "/".join(package.split(".") + [path.name])   # its path from ROOT
        for name in sorted(imported_modules(path, package)):
            top = _top(name)
            if top in PACKAGES and top != own and top not in ALLOWED[own]:
                found.append(f"{shown} imports {name}")
            if own == "shearer_core" and top not in PACKAGES and top not in sys.stdlib_module_names \
                    and top not in CORE_THIRD_PARTY:
                found.append(f"{shown} imports {name} (the runtime allows only numpy/numba)")
    return found


def test_every_import_statement_follows_the_layers():
    assert _violations() == []


def test_fmu_sources_import_only_the_runtime_and_pythonfmu():
    from shearer_host.build import BUILD_INFO   # the module the build writes into every bundle

    allowed = {"shearer_core", "pythonfmu", "shearer_fmi_glue", BUILD_INFO}
    glue = sorted((ROOT / "fmu_src" / "shearer_fmi_glue").glob("*.py"))
    assert len(glue) > 1   # the glue package is read too, its relative imports resolved in it
    sources = [(path, "") for path in sorted((ROOT / "fmu_src").glob("*.py"))] + [(p, "shearer_fmi_glue") for p in glue]
    found = [f"{path.name} imports {name}" for path, package in sources
             for name in imported_modules(path, package)
             if _top(name) not in allowed and _top(name) not in sys.stdlib_module_names]
    assert found == []


def test_the_check_sees_lazy_imports_inside_functions(tmp_path):
    """The check can fail: a runtime module with an upward import inside a function."""
    bad = tmp_path / "_layering_probe.py"   # checked as if it were in shearer_core, never written there
    bad.write_text("def plot():\n    from shearer_studies import plots\n    import sympy\n")
    found = _violations([(bad, "shearer_core")])
    assert found == ["shearer_core/_layering_probe.py imports shearer_studies",
                     "shearer_core/_layering_probe.py imports shearer_studies.plots",
                     "shearer_core/_layering_probe.py imports sympy (the runtime allows only numpy/numba)"]


@pytest.mark.parametrize("module", ["shearer_core", "shearer_core.stepper", "shearer_core.interface"])
def test_running_the_runtime_loads_no_other_first_party_or_heavy_package(module):
    """At run time too: simulate a paper case and step the stepper, then look at sys.modules
    (pure-Python backend: numba itself imports scipy when it is installed)."""
    code = (f"import importlib, pkgutil, sys, {module}\n"
            "import shearer_core\n"
            "for found in pkgutil.iter_modules(shearer_core.__path__):\n"   # every runtime module
            "    importlib.import_module('shearer_core.' + found.name)\n"
            "from shearer_core import ShearerParams, HarmonicLoads, simulate\n"
            "from shearer_core.stepper import HeldInputStepper\n"
            "simulate(ShearerParams(), HarmonicLoads(), t_end=0.01, dt=1e-3)\n"
            "HeldInputStepper(ShearerParams(), backend='python').step(0.0, 1e-3, (800.0,) * 4)\n"
            "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          timeout=300, env=dict(os.environ, SHEARER_JIT="0"))
    assert done.returncode == 0, done.stderr
    loaded = set(done.stdout.split())
    assert "shearer_core" in loaded
    assert loaded & (set(PACKAGES) - {"shearer_core"}) == set()
    assert loaded & {"sympy", "matplotlib", "dask", "distributed", "fmpy", "pythonfmu", "scipy", "pandas"} == set()
