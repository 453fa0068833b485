"""The FMU carries its own model: it runs where the project is not installed."""
from __future__ import annotations

import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import numpy as np

from fmu_tools import run_script

# What a bare host needs: numpy (the FMU's one runtime dependency) and fmpy with
# its own imports (attrs, lxml). Nothing of the project, no scipy or sympy.
_HOST_PACKAGES = ("numpy", "numpy.libs", "fmpy", "attr", "attrs", "lxml")


def _bare_env(root: Path) -> Path:
    venv.create(root, with_pip=False)
    python = root / "bin" / "python"
    site = Path(subprocess.check_output(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True).strip())
    ours = Path(sysconfig.get_paths()["purelib"])
    for name in _HOST_PACKAGES:
        if (ours / name).exists():
            (site / name).symlink_to(ours / name)
    return python


def test_fmu_runs_in_a_fresh_venv_without_the_project(coal_shearer_fmu, tmp_path):
    python = _bare_env(tmp_path / "env")
    for module in ("shearer_core", "scipy", "sympy"):
        probe = subprocess.run([python, "-c", f"import {module}"], capture_output=True, cwd=tmp_path)
        assert probe.returncode != 0, f"{module} should not be importable in the bare env"
    steps = [1e-3] * 100
    ops = [{"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"},
           {"op": "run", "id": "a", "t": 0.0, "steps": steps,
            "inputs_per_step": [{"f1": 800.0, "f2": 800.0, "f3": 800.0, "f4": 800.0}] * len(steps),
            "record": ["u", "w", "theta", "E_kin"]}]
    bare = run_script(coal_shearer_fmu, ops, python=python)
    full = run_script(coal_shearer_fmu, ops, python=sys.executable)
    assert bare[0]["shearer_core_file"].startswith(bare[0]["unzipdir"])
    assert bare[0]["heavy_modules_loaded"] == []
    assert bare[-1]["status"] == 0
    rows = np.array(bare[-1]["rows"])
    assert np.all(np.isfinite(rows)) and np.max(np.abs(rows[:, 0])) > 0
    assert np.array_equal(rows, np.array(full[-1]["rows"]))
