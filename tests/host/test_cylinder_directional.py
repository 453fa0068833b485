"""HydraulicCylinder's fmi2GetDirectionalDerivative through fmpy and the built FMU (the shim's
channel to the slave's fmi_get_directional_derivative, engineer `shimfast`): equal to the
slave's law, to the engines' differences estimate to their accuracy, and a refused known
is fmi2Error with a log line naming it. Skipped while the built FMU does not declare
providesDirectionalDerivative. The slave itself: tests/core/test_cylinder_partials.py."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from shearer_host.build import build

SCRIPT = r"""
import json, sys
from fmpy.fmi1 import FMICallException
from shearer_host import engines
from shearer_core.hydraulics import Chamber

inst = engines._Instance("cylinder", sys.argv[1])
log = []
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: log.append(message.decode()))
inst.fmu.instantiate(callbacks=callbacks, loggingOn=True)
inst.fmu.setupExperiment(startTime=0.0)
inst.set("pressure_dynamics", True)
inst.set("s", 0.003)
inst.set("s_dot", 0.15)
inst.fmu.enterInitializationMode()
inst.fmu.exitInitializationMode()
for k in range(20):
    inst.fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
inst.set("s", 0.0061)
inst.set("s_dot", -0.08)
spec = engines.FOREIGN_CYLINDERS["cylinder_left"]
out = {"directional": engines._impedance(inst, spec, 0.02, 1e-3, engines.DIFFERENCES, "directional"),
       "differences": engines._impedance(inst, spec, 0.02, 1e-3, engines.DIFFERENCES, "differences")}
vr = {n: inst.variables[n].valueReference for n in ("F_cyl", "p", "K_cyl", "C_cyl", "s", "s_dot", "k")}
out["all"] = inst.fmu.getDirectionalDerivative([vr["F_cyl"], vr["p"], vr["K_cyl"], vr["C_cyl"]],
                                              [vr["s"], vr["s_dot"]], [1.0, 0.0])
out["p"] = inst.get_real("p")
try:
    inst.fmu.getDirectionalDerivative([vr["F_cyl"]], [vr["k"]], [1.0])
    out["refused"] = None
except FMICallException as error:
    out["refused"] = str(error)
out["log"] = log
sys.stdout.write("\n@@" + json.dumps(out))
"""


@pytest.fixture(scope="module")
def cylinder(tmp_path_factory):
    from fmpy import read_model_description

    fmu = build("HydraulicCylinder", tmp_path_factory.mktemp("cylinder"))
    if not read_model_description(str(fmu)).coSimulation.providesDirectionalDerivative:
        pytest.skip("the built HydraulicCylinder does not declare providesDirectionalDerivative (the shim's "
                    "channel and the build's FMI_CAPABILITIES, engineer `shimfast`, are not merged)")
    return fmu


def test_directional_derivatives_through_fmpy(cylinder):
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(cylinder)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.rsplit("\n@@", 1)[1])
    (K, C), (K_fd, C_fd) = out["directional"], out["differences"]
    # the slave's own tolerances (tests/host/test_impedance_estimate.py: measured 1.3e-10, 2.0e-6)
    assert abs(K_fd - K) <= 1e-9 * abs(K) and abs(C_fd - C) <= 4e-6 * abs(C)
    law = __import__("shearer_core.hydraulics", fromlist=["Chamber"]).Chamber()
    V = law.volume(0.0061)
    assert C == -law.c_v and abs(K + law.beta_e * law.A ** 2 / V) <= 1e-15 * abs(K)
    F_s, p_s, K_s, C_s = out["all"]
    assert F_s == K and abs(p_s + law.beta_e * law.A / V) <= 1e-15 * abs(p_s) and C_s == 0.0
    assert abs(K_s - law.beta_e * law.A ** 3 / V ** 2) <= 1e-15 * abs(K_s)
    assert out["refused"] is not None and any("directional derivative by k" in m for m in out["log"]), out
