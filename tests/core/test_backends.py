"""The python and numba backends run the same generated code: same simulate() results,
same held-input steps; SHEARER_JIT=0 selects python; inside a built FMU the numba JIT
cache is missed by the first process and hit by the next (shearer_core.backend)."""
from __future__ import annotations

import importlib.util
import math
import os
from pathlib import Path

import numpy as np
import pytest

from fmu_tools import run_script
from shearer_core import HarmonicLoads, ShearerParams, backend, simulate
from shearer_core.stepper import HeldInputStepper, StepError

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="numba is not installed: only the python backend exists here")


def states(result):
    return np.hstack([result.q, result.qd])


@needs_numba
def test_python_and_numba_simulate_agree_on_the_paper_case():
    params, loads = ShearerParams(), HarmonicLoads()
    python = simulate(params, loads, 1.0, 1e-4, every=10, backend="python")
    numba = simulate(params, loads, 1.0, 1e-4, every=10, backend="numba")
    scale = np.max(np.abs(states(python)), axis=0)
    error = np.max(np.abs(states(numba) - states(python)), axis=0) / scale
    same_bits = np.array_equal(states(numba), states(python)) and all(
        np.array_equal(numba.observables[k], python.observables[k]) for k in python.observables)
    print(f"python vs numba over 1 s: max relative difference {error.max():.3g}, bit-identical: {same_bits}")
    assert np.all(error == 0.0), error
    assert same_bits    # docs/model.md and bench/README.md promise the same bits


def _drive(stepper, plan):
    """Play (H, loads, F_cyl) steps; a refused step is recorded as None, the state must not move."""
    t, trace = 0.0, []
    for H, loads, F_cyl in plan:
        before = stepper.x
        try:
            stepper.step(t, H, loads, F_cyl)
        except StepError:
            assert stepper.x == before
            trace.append(None)
            continue
        t += H
        trace.append((list(stepper.outputs), stepper.last_substeps))
    return trace


def _plan(seed=3):
    rng = np.random.default_rng(seed)
    plan = []
    for k in range(150):
        H = float(rng.choice([1e-4, 1e-3, 2.5e-3, 7e-3]))
        loads = (800.0 + 500.0 * math.sin(6 * k * 1e-3), 800.0 + 500.0 * math.cos(6 * k * 1e-3),
                 float(rng.normal(800, 300)), float(rng.normal(800, 300)))
        plan.append((H, loads, tuple(rng.normal(0.0, 2e3, 2))))
    plan[40] = (1e-3, (math.nan, 0.0, 0.0, 0.0), (0.0, 0.0))     # refused on both
    return plan


@needs_numba
@pytest.mark.parametrize("external", [False, True], ids=["internal-hydraulics", "external-hydraulics"])
def test_held_input_stepper_takes_the_same_steps_on_both_backends(external):
    x0 = (0.004, -0.003, 0.002, 0.05, -0.04, 0.1, -0.05, 0.02, 0.3, -0.2)
    runs = {name: _drive(HeldInputStepper(ShearerParams(), x0, max_step=1e-3, external_hydraulics=external,
                                          backend=name), _plan())
            for name in ("python", "numba")}
    assert runs["python"][40] is None and runs["numba"][40] is None
    for k, (a, b) in enumerate(zip(runs["python"], runs["numba"])):
        if a is None:
            assert b is None, k
            continue
        assert a[1] == b[1], k
        # the same bits, as docs/scale.md promises (measured: identical at every step)
        assert b[0] == a[0], f"step {k}: largest difference {max(abs(p - q) for p, q in zip(a[0], b[0])):.3g}"


def test_shearer_jit_0_selects_the_python_backend(monkeypatch):
    monkeypatch.setenv("SHEARER_JIT", "0")
    assert backend.get().name == "python"
    assert HeldInputStepper(ShearerParams())._engine.name == "python"


@needs_numba
def test_the_default_backend_is_numba_when_installed(monkeypatch):
    monkeypatch.delenv("SHEARER_JIT", raising=False)
    assert backend.get().name == "numba"


def _jit_stats(fmu, cache_dir):
    # numba inside the FMU: its fallback backend (it steps with the compiled C by default)
    env = dict(os.environ, SHEARER_CACHE_DIR=str(cache_dir), SHEARER_FMU_BACKEND="numba")
    env.pop("SHEARER_JIT", None)
    ops = [{"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"},
           {"op": "step", "id": "a", "t": 0.0, "h": 1e-3}, {"op": "jit_stats", "id": "a"},
           {"op": "terminate", "id": "a"}]
    results = run_script(fmu, ops, env=env)
    assert all(r["status"] == 0 for r in results), results
    return results[3]


@needs_numba
def test_the_fmu_compiles_once_then_reuses_the_jit_cache(coal_shearer_fmu, tmp_path):
    cache = tmp_path / "jit-cache"
    first = _jit_stats(coal_shearer_fmu, cache)
    second = _jit_stats(coal_shearer_fmu, cache)
    print(f"first process: {first['stats']}, second: {second['stats']}")
    assert first["backend"] == second["backend"] == "numba"
    for name in ("do_step", "outputs"):   # the stepper's two entry points
        assert first["stats"][name]["misses"] >= 1 and first["stats"][name]["hits"] == 0, first
        assert second["stats"][name]["hits"] >= 1 and second["stats"][name]["misses"] == 0, second
    assert any((cache / "numba").rglob("*.nbi")), "the compiled code was not written under SHEARER_CACHE_DIR"


_PLAIN_RUN = """
from shearer_core import HarmonicLoads, ShearerParams, simulate
from shearer_core.stepper import HeldInputStepper
stepper = HeldInputStepper(ShearerParams(), backend="numba")
stepper.step(0.0, 1e-3, (800.0, 800.0, 800.0, 800.0))
simulate(ShearerParams(), HarmonicLoads(), 0.01, 1e-3, backend="numba")
print(stepper.outputs[0])
"""


@needs_numba
def test_the_project_and_an_fmu_share_a_jit_cache_folder_without_mixing_entries(coal_shearer_fmu, tmp_path):
    """The FMU's copy of the package has another name (shearer_host.build); numba's
    cached code imports its module by name, so the two must not read each other's entries."""
    import subprocess
    import sys

    cache = tmp_path / "jit-cache"
    assert _jit_stats(coal_shearer_fmu, cache)["backend"] == "numba"     # the FMU fills the cache
    env = dict(os.environ, SHEARER_CACHE_DIR=str(cache))
    done = subprocess.run([sys.executable, "-c", _PLAIN_RUN], capture_output=True, text=True, env=env,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert _jit_stats(coal_shearer_fmu, cache)["backend"] == "numba"     # and still finds its own


STALE_CHECK = """
import sys
sys.path.insert(0, sys.argv[1])
import shearer_core
assert shearer_core.__file__.startswith(sys.argv[1]), shearer_core.__file__
from shearer_core import HarmonicLoads, ShearerParams, simulate
runs = [simulate(ShearerParams(), HarmonicLoads(), 0.05, 1e-3, backend=name).q[-1].tolist()
        for name in ("numba", "python")]
print(runs[0] == runs[1], runs)
"""


@needs_numba
def test_a_changed_kernel_is_not_served_from_a_stale_jit_cache(tmp_path):
    """A regenerated kernel must reach the compiled drivers: numba then agrees with python again."""
    import shutil
    import subprocess
    import sys

    package = tmp_path / "copy"
    shutil.copytree(Path(backend.__file__).parent, package / "shearer_core",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, SHEARER_CACHE_DIR=str(tmp_path / "cache"))

    def numba_matches_python():
        done = subprocess.run([sys.executable, "-c", STALE_CHECK, str(package)], capture_output=True,
                              text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        return done.stdout.startswith("True")

    assert numba_matches_python()          # compiles and fills the cache
    kernel = package / "shearer_core" / "_kernel.py"
    source = kernel.read_text()
    assert "\n    out[0] = x0\n" in source
    kernel.write_text(source.replace("\n    out[0] = x0\n", "\n    out[0] = 2.0*x0\n", 1))   # other dynamics
    assert numba_matches_python()
