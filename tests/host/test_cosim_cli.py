"""A non-Python host: `shearer host-env` and the ecos command-line tool on our SSP."""
from __future__ import annotations

import os
import shlex
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim_tools import ROOT, build_all, run_parallel
from shearer_host.engines import ecos_cli_command, read_ecos_csv
from shearer_host.host_env import PYTHON_VARIABLES, library_path_environment

T, DT = 0.2, 1e-3
RECORD = ["shearer.u", "shearer.w", "shearer.phi1", "shearer.phi2", "shearer.F_hyd1",
          "cylinder_left.F_cyl", "cylinder_right.p", "cutting_load.f2"]
ENV_NAMES = PYTHON_VARIABLES + ("LD_LIBRARY_PATH",)


@pytest.fixture(scope="module")
def ssp_path(tmp_path_factory):
    return build_all(tmp_path_factory.mktemp("cli"))["ShearerWithHydraulics"]


def _host_env(*extra):
    return subprocess.run([sys.executable, "-m", "shearer_cli.cli", "host-env", *extra],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)


def _bare_environment():
    return {k: v for k, v in os.environ.items() if k not in ENV_NAMES}


def test_host_env_prints_the_settings_of_this_interpreter():
    done = _host_env("--check")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert [line.split("=", 1)[0] for line in lines] == [f"export {n}" for n in ENV_NAMES]
    values = dict(shlex.split(line[len("export "):])[0].split("=", 1) for line in lines)
    library = Path(values["LD_PRELOAD"])
    assert library.is_file() and library.name.startswith(f"libpython{sys.version_info.major}.")
    stdlib = Path(values["PYTHONHOME"]) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    assert (stdlib / "os.py").is_file()
    import numpy
    assert str(Path(numpy.__file__).parent.parent) in values["PYTHONPATH"].split(os.pathsep)
    # the tbb wheel's folder, where ecos finds libtbb.so.12 on a machine without a system TBB
    assert (Path(values["LD_LIBRARY_PATH"].split(os.pathsep)[0]) / "libtbb.so.12").is_file()


def test_ecos_cli_with_those_settings_matches_the_python_engines(ssp_path, tmp_path):
    """The exports are eval'ed by a shell, as a user would; the CSV has 6 decimals."""
    script = f'eval "$({shlex.quote(sys.executable)} -m shearer_cli.cli host-env)"\n' + \
        shlex.join(ecos_cli_command(ssp_path, T, DT)) + "\n"
    done = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=_bare_environment(),
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    cli = read_ecos_csv(tmp_path / "ShearerWithHydraulics.csv", RECORD)
    # our master holds the inputs as ecos does (it hands on no output derivatives)
    held = {"fmpy_master": {"input_derivatives": 0}, "libcosim_ssp": {}}
    python = run_parallel({e: (e, (ssp_path, T, DT, RECORD), held[e]) for e in held})
    n = round(T / DT)
    assert cli["time"] == pytest.approx([k * DT for k in range(n + 1)], abs=1e-9)
    for engine, run in python.items():
        for name in RECORD:
            printed, exact = np.asarray(cli[name]), np.asarray(run[name])
            # 6 decimals: half a unit of the last printed digit, plus the double's own rounding
            assert np.all(np.abs(printed - exact) <= 5e-7 + 1e-15 * np.abs(exact)), (engine, name)
    assert max(abs(x) for x in cli["cylinder_left.F_cyl"]) > 1e3      # the system did move


def test_without_the_python_settings_the_c_host_cannot_load_the_fmus(ssp_path, tmp_path):
    """Only the library path to libtbb: ecos itself starts, the pythonfmu binaries do not."""
    env = dict(_bare_environment(), **library_path_environment({}))
    done = subprocess.run(ecos_cli_command(ssp_path, T, DT), cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode != 0
    assert not (tmp_path / "ShearerWithHydraulics.csv").exists()
    # ecos itself was loaded (libtbb found): the dynamic loader did not refuse it
    assert "error while loading shared libraries" not in done.stderr, done.stderr[-2000:]
    assert done.returncode != 127
    # ecos dies without a word (SIGSEGV); the cause is the FMU binary's unresolved libpython symbols
    with zipfile.ZipFile(ssp_path.with_name("CoalShearer.fmu")) as fmu:
        fmu.extract("binaries/linux64/CoalShearer.so", tmp_path)
    linked = subprocess.run(["ldd", "-r", str(tmp_path / "binaries/linux64/CoalShearer.so")], env=env,
                            capture_output=True, text=True, timeout=60)
    assert "undefined symbol: _Py_NoneStruct" in linked.stdout + linked.stderr
