"""One FMU measurement in this (fresh) process; prints one line of JSON.

    python bench/fmu_probe.py simulate FMU T_END DT   # shearer_host.run.simulate_fmu, timed
    python bench/fmu_probe.py startup FMU             # instantiate .. first doStep, timed
    python bench/fmu_probe.py memory FMU N_STEPS      # N doSteps through FMU2Slave, peak RSS
    python bench/fmu_probe.py calls FMU               # us per setReal, doStep, getReal

pythonfmu caches modules per process, so each measurement gets its own
process (bench/common.py `fresh`). The backend inside the FMU follows
SHEARER_JIT and its JIT cache SHEARER_CACHE_DIR, from the environment.
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path


def _status_kb(field) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return -1


def _backend_in_fmu():
    backend = sys.modules.get("shearer_core.backend")
    built = getattr(backend, "_BACKENDS", {})
    return next(iter(built), None)


def simulate(fmu, t_end, dt):
    from shearer_core import HarmonicLoads, ShearerParams
    from shearer_host.run import simulate_fmu

    first_step = []

    def step_finished(time_, recorder):   # marks the end of start-up: the first doStep is done
        if not first_step:
            first_step.append(time.perf_counter())
        return True

    start = time.perf_counter()
    result = simulate_fmu(ShearerParams(), HarmonicLoads(), float(t_end), float(dt), fmu=fmu,
                          step_finished=step_finished)
    end = time.perf_counter()
    steps = int(result["time"].size) - 1
    return {"seconds": end - start, "startup_s": first_step[0] - start,
            "per_step_us": (end - first_step[0]) / (steps - 1) * 1e6, "steps": steps,
            "backend": _backend_in_fmu()}


class _Slave:
    """An instantiated and initialized FMU2Slave, with value references by name."""

    def __init__(self, fmu, timings=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        description = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        unzipdir = extract(fmu)
        start = time.perf_counter()
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipdir,
                             modelIdentifier=description.coSimulation.modelIdentifier, instanceName="probe")
        self.fmu.instantiate()
        instantiated = time.perf_counter()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        initialized = time.perf_counter()
        if timings is not None:
            timings.update(start=start, instantiate_s=instantiated - start,
                           initialize_s=initialized - instantiated)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def startup(fmu):
    timings = {}
    slave = _Slave(fmu, timings)
    slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    done = time.perf_counter()
    first_step = done - timings["start"] - timings["instantiate_s"] - timings["initialize_s"]
    slave.close()
    return {"instantiate_to_first_step_s": done - timings["start"], "instantiate_s": timings["instantiate_s"],
            "initialize_s": timings["initialize_s"], "first_step_s": first_step, "backend": _backend_in_fmu()}


def memory(fmu, n_steps, dt=1e-3):
    """Peak RSS of n_steps doSteps with the paper's loads set before each; outputs read, not stored."""
    slave = _Slave(fmu)
    inputs = [slave.vr[name] for name in ("f1", "f2", "f3", "f4")]
    outputs = [slave.vr[name] for name in ("u", "w", "theta")]
    checkpoints, peak_u, t = {}, 0.0, 0.0
    for k in range(int(n_steps)):
        s, c = math.sin(6.0 * t), math.cos(6.0 * t)   # Eq. 8, the paper's case: beta = 0, pi/2
        slave.fmu.setReal(inputs, [800.0 + 500.0 * s, 800.0 + 500.0 * c, 800.0 + 500.0 * s, 800.0 + 500.0 * c])
        slave.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t = (k + 1) * dt
        peak_u = max(peak_u, abs(slave.fmu.getReal(outputs)[0]))
        if k + 1 in (10_000, 100_000, 1_000_000):
            checkpoints[k + 1] = {"rss_kb": _status_kb("VmRSS"), "peak_rss_kb": _status_kb("VmHWM")}
    slave.close()
    return {"steps": int(n_steps), "peak_rss_kb": _status_kb("VmHWM"), "checkpoints": checkpoints,
            "max_abs_u": peak_u, "backend": _backend_in_fmu()}


def calls(fmu, n_steps=20_000, dt=1e-3):
    """Mean time (us) of setReal (4 loads), doStep and getReal (every output) over n_steps."""
    from shearer_core.interface import OUTPUTS

    slave = _Slave(fmu)
    inputs = [slave.vr[name] for name in ("f1", "f2", "f3", "f4")]
    outputs = [slave.vr[v.name] for v in OUTPUTS]
    totals, t, clock = [0.0, 0.0, 0.0], 0.0, time.perf_counter
    for k in range(int(n_steps)):
        a = clock()
        slave.fmu.setReal(inputs, [800.0, 1300.0, 800.0, 1300.0])
        b = clock()
        slave.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        c = clock()
        slave.fmu.getReal(outputs)
        d = clock()
        t = (k + 1) * dt
        if k:   # the first doStep loads or compiles the JIT code
            totals[0], totals[1], totals[2] = totals[0] + b - a, totals[1] + c - b, totals[2] + d - c
    slave.close()
    per = [1e6 * total / (int(n_steps) - 1) for total in totals]
    return {"setReal_us": per[0], "doStep_us": per[1], "getReal_us": per[2], "backend": _backend_in_fmu()}


def main(argv):
    mode, fmu, *rest = argv
    modes = {"simulate": simulate, "startup": startup, "memory": memory, "calls": calls}
    result = modes[mode](fmu, *rest)
    print(json.dumps(result))


if __name__ == "__main__":
    main(sys.argv[1:])
