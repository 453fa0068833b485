"""Each FMU bundles exactly the runtime modules the slaves import (shearer_host.build.RUNTIME_MODULES)."""
from __future__ import annotations

import zipfile

import pytest

from layering import ROOT, core_closure
from shearer_host.build import FMU_SRC, FMUS, RUNTIME_MODULES, _GLUE, build

SLAVES = dict(FMUS, NullShearer=ROOT / "bench" / "null_fmu" / "null_shearer_fmu.py")


@pytest.mark.parametrize("name", sorted(SLAVES))
def test_the_bundle_list_is_the_import_closure_of_all_slaves_and_the_glue(name):
    # one list for all: FMUs share sys.modules, the first one loaded provides shearer_core
    slaves = [FMU_SRC / path if other in FMUS else path for other, path in SLAVES.items()]
    assert set(RUNTIME_MODULES[name]) == core_closure([*slaves, FMU_SRC / _GLUE])


def test_nothing_above_the_runtime_is_bundled():
    for modules in RUNTIME_MODULES.values():
        assert all((ROOT / "shearer_core" / f"{m}.py").is_file() for m in modules)


@pytest.fixture(scope="module")
def built(tmp_path_factory, coal_shearer_fmu):
    out = tmp_path_factory.mktemp("bundles")
    return {"CoalShearer": coal_shearer_fmu, **{n: build(n, out) for n in ("CuttingLoad", "HydraulicCylinder")}}


@pytest.mark.parametrize("name", ["CoalShearer", "CuttingLoad", "HydraulicCylinder"])
def test_the_built_fmu_holds_exactly_the_listed_modules(built, name):
    with zipfile.ZipFile(built[name]) as fmu:
        python = [n[len("resources/"):] for n in fmu.namelist()
                  if n.startswith("resources/") and n.endswith(".py")]
    core = sorted(p.split("/", 1)[1][:-3] for p in python if p.startswith("shearer_core/"))
    # pythonfmu ships its own package in every FMU it builds
    others = sorted(p for p in python if not p.startswith(("shearer_core/", "pythonfmu/")))
    assert core == sorted(RUNTIME_MODULES[name])
    assert others == sorted([FMUS[name], _GLUE])


def test_every_fmu_bundles_the_same_runtime():
    """The first pythonfmu FMU a host loads provides shearer_core to all of them (one
    sys.modules per process): a module only one FMU carries would be missing when another
    FMU is loaded first (the ecos CLI then segfaults on instantiation)."""
    assert len({frozenset(modules) for modules in RUNTIME_MODULES.values()}) == 1
