"""Each FMU bundles exactly the runtime modules its slave imports (shearer_host.build.RUNTIME_MODULES)."""
from __future__ import annotations

import zipfile

import pytest

from layering import ROOT, core_closure
from shearer_host.build import (FMU_SRC, FMUS, RUNTIME_MODULES, _GLUE, build, build_digest, bundle_sources, glue_files,
                                rename_imports)

SLAVES = dict(FMUS, NullShearer=ROOT / "bench" / "null_fmu" / "null_shearer_fmu.py")


@pytest.mark.parametrize("name", sorted(SLAVES))
def test_the_bundle_list_is_the_import_closure_of_the_slave_and_the_glue(name):
    slave = FMU_SRC / SLAVES[name] if name in FMUS else SLAVES[name]
    assert set(RUNTIME_MODULES[name]) == core_closure([slave, *glue_files()])


def test_nothing_above_the_runtime_is_bundled():
    for modules in RUNTIME_MODULES.values():
        assert all((ROOT / "shearer_core" / f"{m}.py").is_file() for m in modules)


@pytest.fixture(scope="module")
def built(tmp_path_factory, coal_shearer_fmu):
    out = tmp_path_factory.mktemp("bundles")
    return {"CoalShearer": coal_shearer_fmu, **{n: build(n, out) for n in ("CuttingLoad", "HydraulicCylinder")}}


@pytest.mark.parametrize("name", ["CoalShearer", "CuttingLoad", "HydraulicCylinder"])
def test_the_built_fmu_holds_exactly_the_listed_modules_under_names_of_its_own(built, name):
    with zipfile.ZipFile(built[name]) as fmu:
        python = [n[len("resources/"):] for n in fmu.namelist()
                  if n.startswith("resources/") and n.endswith(".py")]
        slave_module = fmu.read("resources/slavemodule.txt").decode().strip()
    digest = build_digest(bundle_sources(FMU_SRC / FMUS[name], RUNTIME_MODULES[name]))
    package = f"shearer_core_{digest}/"
    core = sorted(p[len(package):-3] for p in python if p.startswith(package))
    # pythonfmu ships its own package in every FMU it builds
    others = sorted(p for p in python if not p.startswith((package, "pythonfmu/")))
    assert core == sorted(RUNTIME_MODULES[name])
    stem = FMUS[name][:-3]
    glue = sorted(f"shearer_fmi_glue_{digest}/{p.name}" for p in glue_files())
    assert len(glue) > 1 and f"shearer_fmi_glue_{digest}/__init__.py" in glue
    assert others == sorted([f"{stem}_{digest}.py", *glue, f"shearer_build_info_{digest}.py"])
    assert slave_module == f"{stem}_{digest}"


def test_three_fmus_share_no_module_name(built):
    tops = {}
    for name, path in built.items():
        with zipfile.ZipFile(path) as fmu:
            tops[name] = {n.split("/")[1].removesuffix(".py") for n in fmu.namelist()
                          if n.startswith("resources/") and n.endswith(".py") and "/pythonfmu/" not in n}
    for a in tops:
        for b in tops:
            assert a == b or not tops[a] & tops[b], (a, b)


_SLAVE = """import math
import shearer_fmi_glue as glue
from shearer_core import interface
from shearer_core.params import (ShearerParams,
                                 field_names)
import shearer_core
import shearer_core.stepper as stepper, json
from . import sibling
from shearer_core_old import x  # another package
text = "import shearer_core"
"""


def test_renaming_rewrites_every_import_of_a_bundled_module_and_nothing_else():
    names = {"shearer_core": "shearer_core_abc", "shearer_fmi_glue": "shearer_fmi_glue_abc"}
    assert rename_imports(_SLAVE, names).splitlines() == [
        "import math",
        "import shearer_fmi_glue_abc as glue",
        "from shearer_core_abc import interface",
        "from shearer_core_abc.params import (ShearerParams,",
        "                                 field_names)",
        "import shearer_core_abc as shearer_core",
        "import shearer_core_abc.stepper as stepper, json",
        "from . import sibling",
        "from shearer_core_old import x  # another package",
        'text = "import shearer_core"',
    ]


def test_an_import_the_renaming_cannot_keep_working_is_refused_by_name():
    with pytest.raises(ValueError, match="slave.py:2: `import shearer_core.stepper`"):
        rename_imports("import math\nimport shearer_core.stepper\n", {"shearer_core": "x"}, "slave.py")


def test_the_digest_changes_with_any_bundled_byte():
    sources = bundle_sources(FMU_SRC / FMUS["CoalShearer"], RUNTIME_MODULES["CoalShearer"])
    changed = {top: dict(files) for top, files in sources.items()}
    changed["shearer_core"]["shearer_core/params.py"] += "\n"
    assert build_digest(sources) == build_digest(bundle_sources(FMU_SRC / FMUS["CoalShearer"],
                                                                RUNTIME_MODULES["CoalShearer"]))
    assert build_digest(changed) != build_digest(sources)
