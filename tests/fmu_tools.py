"""Test helpers for built FMUs (conftest.py builds them): play FMI scripts in a
fresh process (tests/fmu_harness.py), and a held-input reference from the core."""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from shearer_core.integrator import rk4_step
from shearer_core.stepper import substep_count

HARNESS = Path(__file__).with_name("fmu_harness.py")
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


@dataclass(frozen=True)
class ShearerFmu:
    """One build of CoalShearer under test: "pythonfmu" (build/CoalShearer.fmu) or
    "native" (build/native/CoalShearer.fmu). Where pythonfmu 0.7 cannot return a
    status (docs/fmu.md, Errors) the native FMU returns the one FMI intends; the
    properties say which status each build gives."""
    kind: str
    path: Path

    @property
    def native(self) -> bool:
        return self.kind == "native"

    @property
    def init_error_status(self) -> int:
        """exitInitializationMode with invalid parameters."""
        return ERROR if self.native else OK

    @property
    def out_of_order_status(self) -> int:
        """doStep before (or after a failed) initialization."""
        return ERROR if self.native else DISCARD

    @property
    def fixed_parameter_status(self) -> int:
        """setReal of a fixed parameter after initialization."""
        return ERROR if self.native else OK

    @property
    def refusal_log_status(self) -> int:
        """The status of the log line that explains a discarded doStep."""
        return DISCARD if self.native else ERROR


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
