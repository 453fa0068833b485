"""Every FMU runs its own code (docs/fmu.md): a host that already imported modules
named like ours (the project's own, or decoys) gets exactly a clean host's results,
and two different builds of an FMU in one process each run their own bundled code.
Each host is a fresh process: pythonfmu imports an FMU's Python into the host's
sys.modules, and before the bundles were renamed a decoy host crashed."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from fmu_host import host_script
from layering import ROOT
from shearer_host.build import FMU_SRC, build

RECORD = ["u", "w", "theta", "phi1", "phi2", "F_walk1", "E_kin"]
STEPS = 40

# A host: puts `path` first on sys.path, imports `preload`, then loads every FMU
# (fmpy's FMU2Slave, one instance each) and steps them in turn with the same loads.
_HOST = host_script(r"""
import importlib, json, math
spec = json.loads(sys.argv[1])
sys.path[:0] = spec["path"]
for name in spec["preload"]:
    importlib.import_module(name)
preloaded = {name: getattr(sys.modules[name], "__file__", None) for name in spec["preload"]}
fmus = [open_fmu(path, f"fmu{i}") for i, path in enumerate(spec["fmus"])]
rows = [[] for _ in fmus]
for k in range(spec["steps"]):
    loads = [800 + 500 * math.sin(0.05 * k), 800 + 500 * math.cos(0.05 * k), 700.0, 900.0]
    for (fmu, vr), out in zip(fmus, rows):
        fmu.setReal([vr[n] for n in ("f1", "f2", "f3", "f4")], loads)
        fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
        out.append(fmu.getReal([vr[n] for n in spec["record"]]))
for fmu, _ in fmus:
    fmu.terminate()
    fmu.freeInstance()
# the preloaded modules are still the host's own
assert all(getattr(sys.modules[n], "__file__", None) == f for n, f in preloaded.items())
print(json.dumps(rows))
""")


def _host(fmus, path=(), preload=(), tmp_path=None):
    spec = {"fmus": [str(f) for f in fmus], "path": [str(p) for p in path], "preload": list(preload),
            "steps": STEPS, "record": RECORD}
    env = dict(os.environ, SHEARER_JIT="0")     # what is checked is whose code runs, not how fast
    env.pop("PYTHONPATH", None)
    done = subprocess.run([sys.executable, "-c", _HOST, json.dumps(spec)], capture_output=True, text=True,
                          timeout=300, env=env, cwd=tmp_path)
    assert done.returncode == 0, f"host exited with {done.returncode}:\n{done.stderr[-3000:]}"
    return [np.array(rows) for rows in json.loads(done.stdout)]


def _replace(path, old, new):
    text = path.read_text()
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, 1))


def _decoys(folder, kind):
    """Modules named like the FMU's: a copy of shearer_core that is wrong in `kind` where
    the FMU really steps ("raises": HeldInputStepper.step_inputs, the doStep's call, raises;
    "garbage": the compiled engine's step doubles the output u, and the Python kernel's
    accelerations are doubled, for the fallbacks), a glue whose doStep reports success
    without stepping, and a coal_shearer_fmu that is no slave at all."""
    core = folder / "shearer_core"
    shutil.copytree(ROOT / "shearer_core", core, ignore=shutil.ignore_patterns("__pycache__"))
    if kind == "raises":
        stepper = core / "stepper.py"
        text, count = re.subn(r"(\n    def step(?:_inputs)?\(self.*?\)(?: -> [^\n]*)?:\n)",
                              r"\1        raise RuntimeError('decoy stepper')\n", stepper.read_text(), flags=re.S)
        assert count == 2      # step and step_inputs
        stepper.write_text(text)
    else:
        _replace(core / "compiled.py", "            return raw(x, last[1], last[3], inputs, derivatives, p, flag, outputs, work, where)\n",
                 "            status = raw(x, last[1], last[3], inputs, derivatives, p, flag, outputs, work, where)\n"
                 "            outputs[0] = 2.0 * outputs[0]\n            return status\n")
        _replace(core / "_kernel.py", "\n    out[0] = x0\n", "\n    out[0] = 2.0*x0\n")
    glue = folder / "shearer_fmi_glue"
    shutil.copytree(FMU_SRC / "shearer_fmi_glue", glue, ignore=shutil.ignore_patterns("__pycache__"))
    (glue / "__init__.py").write_text((glue / "__init__.py").read_text()
                                      + "\n\ndef guarded_step(slave, initialized, advance, current_time):\n    return True\n")
    (folder / "coal_shearer_fmu.py").write_text("class CoalShearer:\n    'a decoy, no Fmi2Slave'\n")
    return ["shearer_core", "shearer_core.stepper", "shearer_core._kernel", "shearer_core.backend",
            "shearer_core.compiled", "shearer_core.dostep", "shearer_core.interface", "shearer_core.params",
            "shearer_fmi_glue", "coal_shearer_fmu"]


# What the FMU's slave does with shearer_core (fmu_src/coal_shearer_fmu.py): the compiled
# doStep the FMU carries, the stepper on buffers, step_inputs. Prints u after 3 steps, or
# what was raised: run with the decoys first on sys.path, it shows they are wrong there.
_AS_THE_FMU_STEPS = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
from shearer_core import ShearerParams, compiled, dostep
from shearer_core.stepper import HeldInputStepper
engine = compiled.load(sys.argv[2])
stepper = HeldInputStepper(ShearerParams(), backend=engine)
inputs, outputs = engine.zeros(dostep.N_INPUTS), engine.zeros(dostep.N_OUTPUTS)
inputs[0], inputs[1], inputs[2], inputs[3] = 1300.0, 800.0, 700.0, 900.0
stepper.use_buffers(inputs, outputs)
try:
    for k in range(3):
        stepper.step_inputs(k * 1e-3, 1e-3)
except RuntimeError as error:
    print(json.dumps(str(error)))
else:
    print(json.dumps(outputs[0]))
"""


def _as_the_fmu_steps(core_parent, fmu, tmp_path):
    with zipfile.ZipFile(fmu) as archive:
        name = next(n for n in archive.namelist() if n.startswith("resources/dostep/linux64/"))
        library = archive.extract(name, tmp_path / "dostep")
    done = subprocess.run([sys.executable, "-c", _AS_THE_FMU_STEPS, str(core_parent), library],
                          capture_output=True, text=True, check=True, cwd=tmp_path)
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def clean(coal_shearer_fmu, tmp_path_factory):
    return _host([coal_shearer_fmu], tmp_path=tmp_path_factory.mktemp("clean"))[0]


@pytest.mark.parametrize("kind", ["raises", "garbage"])
def test_a_host_with_decoy_modules_of_our_names_gets_the_clean_results(coal_shearer_fmu, clean, tmp_path, kind):
    preload = _decoys(tmp_path / "decoys", kind)
    # the decoys are what they claim: the host itself sees the wrong code
    probe = subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv[1]); "
                            "import coal_shearer_fmu, shearer_core.stepper as s; "
                            "print(s.__file__, hasattr(coal_shearer_fmu.CoalShearer, 'do_step'))",
                            str(tmp_path / "decoys")], capture_output=True, text=True, check=True)
    assert probe.stdout.split() == [str(tmp_path / "decoys" / "shearer_core" / "stepper.py"), "False"]
    # and they are wrong where the FMU steps: its compiled doStep through step_inputs
    clean_u, decoy_u = (_as_the_fmu_steps(where, coal_shearer_fmu, tmp_path) for where in (ROOT, tmp_path / "decoys"))
    assert isinstance(clean_u, float) and clean_u != 0.0
    assert decoy_u == ("decoy stepper" if kind == "raises" else 2.0 * clean_u)
    decoyed = _host([coal_shearer_fmu], [tmp_path / "decoys"], preload, tmp_path)[0]
    assert np.all(np.isfinite(clean)) and not np.array_equal(clean[0], clean[-1])
    assert np.array_equal(decoyed, clean)


def test_a_host_that_imported_the_real_modules_gets_the_clean_results(coal_shearer_fmu, clean, tmp_path):
    preload = ["shearer_core", "shearer_core.stepper", "shearer_core.backend", "shearer_core.interface",
               "shearer_fmi_glue", "coal_shearer_fmu", "cutting_load_fmu"]
    host = _host([coal_shearer_fmu], [ROOT, FMU_SRC], preload, tmp_path)[0]
    assert np.array_equal(host, clean)


@pytest.fixture(scope="module")
def other_build(tmp_path_factory):
    """CoalShearer built from a copy of shearer_core whose default k1 is 7.5e6 N/m (5e6)."""
    folder = tmp_path_factory.mktemp("other_core")
    core = folder / "shearer_core"
    shutil.copytree(ROOT / "shearer_core", core, ignore=shutil.ignore_patterns("__pycache__"))
    _replace(core / "params.py", "    k1: float = 5e6\n", "    k1: float = 7.5e6\n")
    return build("CoalShearer", folder / "fmu", core=core)


def _slave_module(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return archive.read("resources/slavemodule.txt").decode()


def test_two_builds_of_an_fmu_in_one_process_each_run_their_own_code(coal_shearer_fmu, other_build,
                                                                     clean, tmp_path):
    other = _host([other_build], tmp_path=tmp_path)[0]
    assert not np.allclose(other, clean)          # the two builds differ
    # either loaded first, each runs exactly as it runs alone
    both = _host([coal_shearer_fmu, other_build], tmp_path=tmp_path)
    reverse = _host([other_build, coal_shearer_fmu], tmp_path=tmp_path)
    assert np.array_equal(both[0], clean) and np.array_equal(reverse[1], clean)
    assert np.array_equal(both[1], other) and np.array_equal(reverse[0], other)
    assert _slave_module(coal_shearer_fmu) != _slave_module(other_build)
