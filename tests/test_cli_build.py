"""`shearer build fmu|native|ssp --out DIR` (issue 29 item 1) writes build/'s layout under DIR,
and nothing else: run as a user would, in a subprocess from an empty folder. (From the
installed wheel, outside the checkout: tests/test_wheel.py.)"""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def shearer(argv, folder):
    done = subprocess.run([sys.executable, "-m", "shearer_cli", *argv], cwd=folder, capture_output=True,
                          text=True, timeout=1800, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def files(folder: Path) -> set:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def test_build_native_fmi_3_writes_only_the_fmi3_fmu_under_out(tmp_path):
    out = shearer(["build", "native", "--fmi", "3", "--out", "dist"], tmp_path)
    assert files(tmp_path) == {"dist/native/fmi3/CoalShearer.fmu"}
    assert out.split() == ["built", str(Path("dist/native/fmi3/CoalShearer.fmu"))]


def test_build_ssp_writes_the_systems_and_the_fmus_they_pack_under_out(tmp_path):
    shearer(["build", "ssp", "--out", "dist"], tmp_path)
    systems = {"ShearerWithCuttingLoad", "ShearerWithCuttingLoadGuided", "ShearerWithHydraulics",
               "ShearerWithSpringCylinders", "ShearerWithDrumCutting",
               "ShearerWithHydraulicsForceOnly", "ShearerWithSpringCylindersForceOnly"}   # docs' examples
    fmus = {"CoalShearer", "CuttingLoad", "HydraulicCylinder"}
    assert files(tmp_path) == {f"dist/{name}.ssp" for name in systems} | {f"dist/{name}.fmu" for name in fmus}
    with zipfile.ZipFile(tmp_path / "dist" / "ShearerWithHydraulics.ssp") as ssp:
        packed = ssp.read("resources/CoalShearer.fmu")
    assert packed == (tmp_path / "dist" / "CoalShearer.fmu").read_bytes()   # the FMU this build wrote
