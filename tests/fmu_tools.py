"""Test helpers for built FMUs (conftest.py builds them): play FMI scripts in a
fresh process (tests/fmu_harness.py), and a held-input reference from the core."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from shearer_core.integrator import rk4_step
from shearer_core.stepper import substep_count

HARNESS = Path(__file__).with_name("fmu_harness.py")


def run_script(fmu, ops, python=sys.executable, env=None):
    """Play a list of FMI operations on `fmu` in a new process; one result per op."""
    done = subprocess.run([python, str(HARNESS), str(fmu)], input=json.dumps(ops),
                          capture_output=True, text=True, timeout=600, env=env)
    if done.returncode != 0:
        raise RuntimeError(f"harness failed ({done.returncode}):\n{done.stderr[-4000:]}")
    return json.loads(done.stdout)


def held_input_reference(params, x0, steps, loads_per_step, max_step, F_cyl=(0.0, 0.0), p=None):
    """States after each communication step, each step h split into
    ceil(h / max_step) RK4 substeps with the loads held: what one doStep means."""
    p = params.as_tuple() if p is None else p
    x, x_new, work, states = list(x0), [0.0] * 10, [[0.0] * 10 for _ in range(6)], []
    for h, f in zip(steps, loads_per_step):
        n = substep_count(h, max_step)
        for _ in range(n):
            rk4_step(x, h / n, f, f, f, list(F_cyl) + [0.0] * 8, p, x_new, work)   # held forces only
            x, x_new = x_new, x
        states.append(list(x))
    return states
