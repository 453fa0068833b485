"""A Python host that ran the FMU exits cleanly (pythonfmu 0.7's exit-time
use-after-free is patched out of the built binary; see shearer_fmu/binary_patch.py)."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile

from shearer_host.binary_patch import patch_library

_HOST = """
import sys, fmpy
result = fmpy.simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=1e-3)
print(len(result))
"""


def test_built_fmu_carries_the_patched_binary(coal_shearer_fmu):
    with zipfile.ZipFile(coal_shearer_fmu) as fmu:
        libraries = [n for n in fmu.namelist() if n.startswith("binaries/linux64/")]
        assert libraries
        for name in libraries:
            assert patch_library(fmu.read(name))[1] == "already patched"


def test_python_host_exits_cleanly_after_running_the_fmu(coal_shearer_fmu, tmp_path):
    # A cold numba cache (compiling inside the FMU) made the unpatched binary
    # abort at exit every time on this machine; then warm runs.
    env = dict(os.environ, SHEARER_CACHE_DIR=str(tmp_path / "cache"))
    for run in range(3):
        done = subprocess.run([sys.executable, "-c", _HOST, str(coal_shearer_fmu)], env=env,
                              capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert done.returncode == 0, f"run {run}: rc {done.returncode}: {done.stderr[-2000:]}"
        assert done.stdout.strip() == "51"
