"""The pythonfmu FMU carries its modules' bytecode (shearer_host.bytecode): a host's instantiation
reads each bundled module from its .pyc instead of compiling the source, and a .pyc whose source
changed is not read (checked by hash, not by the extraction's timestamps)."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile

import pytest


def _imports(resources, module):
    """{module file: 'pyc' or 'source'}, how a fresh Python (writing no bytecode) loaded each
    module under resources while importing `module` (python -v names the file it read)."""
    done = subprocess.run([sys.executable, "-v", "-c", f"import sys; sys.path.insert(0, {str(resources)!r}); "
                           f"import {module}"], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"))
    assert done.returncode == 0, done.stderr[-3000:]
    read = {}
    for line in done.stderr.splitlines():
        if line.startswith("# code object from ") and str(resources) in line:
            path = line.split("# code object from ", 1)[1].strip("'")
            read[path] = "pyc" if path.endswith(".pyc") else "source"
    return read


@pytest.fixture(scope="module")
def resources(coal_shearer_fmu, tmp_path_factory):
    folder = tmp_path_factory.mktemp("extracted")
    with zipfile.ZipFile(coal_shearer_fmu) as archive:
        archive.extractall(folder)
    return folder / "resources"


def test_every_bundled_module_has_its_bytecode_and_instantiation_compiles_none(resources):
    sources = sorted(p for p in resources.rglob("*.py"))
    assert len(sources) > 20
    for source in sources:
        assert (source.parent / "__pycache__" / f"{source.stem}.{sys.implementation.cache_tag}.pyc").is_file(), source
    slave = (resources / "slavemodule.txt").read_text().strip()
    read = _imports(resources, slave)
    assert len(read) >= 15 and set(read.values()) == {"pyc"}, read


def test_a_module_whose_source_changed_is_compiled_from_its_source(resources, tmp_path):
    """The hash in the .pyc is checked: after an edit of the source the import compiles the edit."""
    import shutil

    copy = tmp_path / "resources"
    shutil.copytree(resources, copy)
    package = next(p for p in copy.glob("shearer_fmi_glue_*") if p.is_dir())   # the glue, renamed per build
    glue = package / "states.py"
    glue.write_text(glue.read_text() + "\nEDITED = True\n")
    read = _imports(copy, f"{package.name}.states")
    assert read[str(glue)] == "source"
    assert [kind for path, kind in read.items() if path != str(glue)] == ["pyc"] * (len(read) - 1)


def test_the_slave_imports_pythonfmu_without_its_builder(resources):
    """pythonfmu's FmuBuilder (argparse, xml.dom.minidom, zipfile, ...) is left out of the
    instantiation's imports, and is still there for whoever asks for it."""
    slave = (resources / "slavemodule.txt").read_text().strip()
    probe = (f"import sys; sys.path.insert(0, {str(resources)!r}); import {slave}, pythonfmu; "
             "assert pythonfmu.__file__.startswith(sys.path[0]), pythonfmu.__file__; "
             "print(sorted(m for m in ('pythonfmu.builder', 'argparse', 'xml.dom.minidom') if m in sys.modules)); "
             "print(pythonfmu.FmuBuilder.__name__)")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split("\n")[:2] == ["[]", "FmuBuilder"], done.stdout
