"""A million FMU steps: memory stays flat and the state does not drift from the
model stepped with the same held inputs (computed independently, by the C kernel).

Runs in `make test` (about a minute); `-m "not soak"` leaves it out."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from fmu_host import host_script
from fmu_tools import c_kernel
from shearer_codegen.codegen_c import N_PORT
from shearer_core import ShearerParams

STEPS, CHECK, BLOCK, H = 1_000_000, 100_000, 100, 1e-3
STATE = ["u", "w", "theta", "phi1", "phi2", "u_dot", "w_dot", "theta_dot", "phi1_dot", "phi2_dot"]


def block_loads(k):
    """Loads (N) held over block k (BLOCK steps): the paper's Eq. 8 sampled at the block's start."""
    t = k * BLOCK * H
    return [800 + 500 * math.sin(6 * t), 800 + 500 * math.sin(6 * t + math.pi / 2),
            800 + 500 * math.sin(6 * t), 800 + 500 * math.sin(6 * t + math.pi / 2)]


# fmpy's FMU2Slave, direct calls: new loads every BLOCK steps, the state and RSS at every CHECK.
# It imports nothing of the project (the plan comes on stdin).
_HOST = host_script(r"""
import json
plan = json.load(sys.stdin)
BLOCK, CHECK, H, STATE, loads = plan["block"], plan["check"], plan["h"], plan["state"], plan["loads"]

def rss_mb():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:")) / 1024

fmu, vr = open_fmu(sys.argv[1], "soak")
inputs, state = [vr[n] for n in ("f1", "f2", "f3", "f4")], [vr[n] for n in STATE]
do_step, checks = fmu.doStep, {}
for k, f in enumerate(loads):
    fmu.setReal(inputs, f)
    for i in range(k * BLOCK, (k + 1) * BLOCK):
        do_step(currentCommunicationPoint=i * H, communicationStepSize=H)
    if (k + 1) * BLOCK % CHECK == 0:
        checks[(k + 1) * BLOCK] = {"state": fmu.getReal(state), "rss_mb": rss_mb()}
fmu.terminate()
fmu.freeInstance()
print(json.dumps(checks))
""")


@pytest.mark.soak
def test_a_million_steps_keep_memory_flat_and_the_state_on_the_model(coal_shearer_fmu):
    plan = {"block": BLOCK, "check": CHECK, "h": H, "state": STATE,
            "loads": [block_loads(k) for k in range(STEPS // BLOCK)]}
    done = subprocess.run([sys.executable, "-c", _HOST, str(coal_shearer_fmu)], input=json.dumps(plan),
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    checks = {int(n): c for n, c in json.loads(done.stdout).items()}
    assert sorted(checks) == list(range(CHECK, STEPS + 1, CHECK))
    # the reference: the same held loads, one RK4 step of H per step, in C
    kernel, p, x = c_kernel(), ShearerParams().as_tuple(), np.zeros(10)
    for k in range(STEPS // BLOCK):
        x, _ = kernel.integrate(x, H, BLOCK, np.tile(block_loads(k), (2 * BLOCK + 1, 1)), [0.0] * N_PORT, p)
        n = (k + 1) * BLOCK
        if n in checks:
            assert checks[n]["state"] == x.tolist(), f"the FMU's state left the model's after {n} steps"
    assert np.max(np.abs(x[:5])) > 1e-4                         # it moved
    growth = checks[STEPS]["rss_mb"] - checks[CHECK]["rss_mb"]
    print(f"RSS after {CHECK} steps {checks[CHECK]['rss_mb']:.1f} MB, after {STEPS}: "
          f"{checks[STEPS]['rss_mb']:.1f} MB")
    assert growth < 4.0, f"RSS grew by {growth:.1f} MB from step {CHECK} to step {STEPS}"
