"""One FMU measurement in this (fresh) process; prints one line of JSON.

    python bench/fmu_probe.py simulate FMU T_END DT   # shearer_host.run.simulate_fmu, timed
    python bench/fmu_probe.py startup FMU             # instantiate .. first doStep, timed
    python bench/fmu_probe.py memory FMU N_STEPS      # N doSteps through FMU2Slave, peak RSS
    python bench/fmu_probe.py calls FMU               # us per setReal, doStep, getReal
    python bench/fmu_probe.py split FMU               # one doStep's us: host (fmpy), pythonfmu, ours

pythonfmu caches modules per process, so each measurement gets its own
process (bench/common.py `fresh`). The backend inside CoalShearer is the
compiled C doStep unless SHEARER_FMU_BACKEND says otherwise (numba's JIT
cache in SHEARER_CACHE_DIR, SHEARER_JIT=0 for python); every mode reports
the one the FMU's log names.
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


_MESSAGES = []   # what the FMU logged (its first line names the doStep backend)


def _logger(component_environment, instance_name, status, category, message):
    _MESSAGES.append(message.decode(errors="replace"))


def _backend_in_fmu():
    """The backend the FMU's instantiation log line names (CoalShearer), else None."""
    for message in _MESSAGES:
        if "doStep backend: " in message:
            return message.split("doStep backend: ", 1)[1].split(" ", 1)[0]
    return None


def _callbacks():
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(_logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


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
                          step_finished=step_finished, logger=_logger, debug_logging=True)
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
        self._callbacks = _callbacks()
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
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


def _slave_class(fmu_path):
    """The FMU's Python slave class, found in this process's modules (FMU modules
    share the host's sys.modules) by its model identifier."""
    from fmpy import read_model_description

    name = read_model_description(fmu_path).coSimulation.modelIdentifier
    for module in list(sys.modules.values()):
        cls = getattr(module, name, None)
        if isinstance(cls, type) and any(base.__name__ == "Fmi2Slave" for base in cls.__mro__):
            return cls
    raise LookupError(f"no slave class {name} among the loaded modules")


def split(fmu, n_steps=20_000, dt=1e-3, rounds=3):
    """Where one doStep's time goes (us, mean over n_steps, best of `rounds`):
    host = fmpy's FMU2Slave.doStep wrapper (status check, call logging) around
    the raw fmi2DoStep; pythonfmu = the raw fmi2DoStep into the C++ layer and
    back, with the slave's do_step replaced by `return True`; ours = the rest,
    what the slave's do_step itself costs."""
    slave = _Slave(fmu)
    f = slave.fmu
    f.setReal([slave.vr[name] for name in ("f1", "f2", "f3", "f4")], [800.0, 1300.0, 800.0, 1300.0])
    raw, component, clock, n = f.dll.fmi2DoStep, f.component, time.perf_counter, int(n_steps)
    try:
        cls = _slave_class(fmu)
    except LookupError:   # a native FMU: no Python slave, its whole doStep is "ours"
        cls = None
    own_do_step = cls.do_step if cls else None
    state = {"t": 0.0}

    def wrapped():
        t = state["t"]
        start = clock()
        for _ in range(n):
            f.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            t += dt
        state["t"] = t
        return clock() - start

    def direct():
        t = state["t"]
        start = clock()
        for _ in range(n):
            raw(component, t, dt, 1)
            t += dt
        state["t"] = t
        return clock() - start

    def trivial():
        if cls is None:
            return 0.0
        cls.do_step = lambda self, current_time, step_size: True
        try:
            t = state["t"]   # time does not move: the trivial step keeps nothing
            start = clock()
            for _ in range(n):
                raw(component, t, dt, 1)
            return clock() - start
        finally:
            cls.do_step = own_do_step

    wrapped()   # warm-up (first doStep, caches)
    best = {"wrapped": math.inf, "direct": math.inf, "trivial": math.inf}
    for _ in range(int(rounds)):
        for key, loop in (("wrapped", wrapped), ("direct", direct), ("trivial", trivial)):
            best[key] = min(best[key], loop() / n * 1e6)
    slave.close()
    return {"doStep_us": best["wrapped"], "host_us": best["wrapped"] - best["direct"],
            "pythonfmu_us": best["trivial"] if cls else None, "ours_us": best["direct"] - best["trivial"],
            "steps": n, "backend": _backend_in_fmu(), "last_time": state["t"]}


def main(argv):
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    modes = parser.add_subparsers(dest="mode", required=True)
    for name, function, arguments in (("simulate", simulate, (("t_end", float), ("dt", float))),
                                      ("startup", startup, ()), ("memory", memory, (("n_steps", int),)),
                                      ("calls", calls, (("n_steps", int, 20_000),)),
                                      ("split", split, (("n_steps", int, 20_000),))):
        mode = modes.add_parser(name, help=function.__doc__.split("\n")[0] if function.__doc__ else None)
        mode.set_defaults(function=function)
        mode.add_argument("fmu")
        for argument, kind, *default in arguments:
            mode.add_argument(argument, type=kind, **({"nargs": "?", "default": default[0]} if default else {}))
    args = vars(parser.parse_args(argv))
    function = args.pop("function")
    args.pop("mode")
    print(json.dumps(function(**args)))


if __name__ == "__main__":
    main(sys.argv[1:])
