"""Drive a built FMU through fmpy's low-level FMI 2.0 API, in a fresh process.

    python fmu_harness.py FMU < script.json > results.json

pythonfmu caches Python modules per process, so tests never load an FMU into
the pytest process: they write a script (a list of FMI calls) and this
harness, which imports only fmpy and the standard library, plays it and
prints one result per call: the FMI status, values read, and the FMU's log
messages. Values may be NaN or Infinity (Python's JSON accepts both).
"""
import contextlib
import io
import json
import sys
from pathlib import Path

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)


class Harness:
    def __init__(self, fmu_path):
        self.path = str(fmu_path)
        self.description = read_model_description(fmu_path)
        self.unzipdir = extract(fmu_path)
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.instances, self.states, self.blobs = {}, {}, {}
        self.log = []
        self.backends = {}   # instance -> the doStep backend its log named
        self.python_reads = {}   # instance -> fmi2GetReal calls that reached the slave's get_real
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _logger(self, env, instance, status, category, message):
        self.log.append({"instance": instance.decode(), "status": status, "message": message.decode()})
        if b"doStep backend: " in message:   # CoalShearer's instantiation line: c, numba or python
            self.backends[instance.decode()] = message.decode().split("doStep backend: ")[1].split(" ")[0]

    def play(self, op):
        handler = getattr(self, "op_" + op["op"])
        self.log = []
        try:
            result = {"status": 0, **(handler(**{k: v for k, v in op.items() if k != "op"}) or {})}
        except FMICallException as error:
            result = {"status": _status_of(error), "error": str(error)}
        result["log"] = self.log
        return result

    def op_instantiate(self, id, logging=True):
        fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.description.coSimulation.modelIdentifier,
                        instanceName=id)
        fmu.instantiate(callbacks=self.callbacks, loggingOn=logging)
        self.instances[id] = fmu
        core = _bundled("shearer_core", self.unzipdir)
        heavy = [name for name in ("scipy", "sympy", "matplotlib") if name in sys.modules]
        return {"shearer_core_file": getattr(core, "__file__", None), "unzipdir": str(self.unzipdir),
                "heavy_modules_loaded": heavy}

    def op_set_real(self, id, values):
        self.instances[id].setReal([self.vr[n] for n in values], list(values.values()))

    def op_set_boolean(self, id, values):
        self.instances[id].setBoolean([self.vr[n] for n in values], list(values.values()))

    def op_set_integer(self, id, values):
        self.instances[id].setInteger([self.vr[n] for n in values], list(values.values()))

    def op_set_string(self, id, values):
        self.instances[id].setString([self.vr[n] for n in values], list(values.values()))

    def op_init(self, id, start_time=0.0):
        fmu = self.instances[id]
        fmu.setupExperiment(startTime=start_time)
        fmu.enterInitializationMode()
        return {"returned": int(fmu.exitInitializationMode() or 0)}   # 0 ok or 1 warning

    def op_enter_init(self, id, start_time=0.0):
        fmu = self.instances[id]
        fmu.setupExperiment(startTime=start_time)
        fmu.enterInitializationMode()

    def op_exit_init(self, id):
        return {"returned": int(self.instances[id].exitInitializationMode() or 0)}

    def op_step(self, id, t, h):
        self.instances[id].doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def op_get(self, id, names):
        return {"values": dict(zip(names, self.instances[id].getReal([self.vr[n] for n in names])))}

    def op_get_each(self, id, names):
        """One fmi2GetReal per variable (as the FMI Compliance Checker reads)."""
        fmu = self.instances[id]
        return {"values": {n: fmu.getReal([self.vr[n]])[0] for n in names}}

    def op_spy_reads(self, id):
        """From now on, count the fmi2GetReal calls that reach the Python slave's get_real
        (the shim answers the others from the slave's buffer). The class is the one this
        instance was made from (the module's newest: one_class_per_instance), which fmi2Reset
        makes its next slave from too."""
        module = sys.modules[(Path(self.unzipdir) / "resources" / "slavemodule.txt").read_text().strip()]
        cls = getattr(module, self.description.coSimulation.modelIdentifier)
        original, counts = cls.get_real, self.python_reads
        counts[id] = 0

        def counted(slave, vrs):
            counts[id] += 1
            return original(slave, vrs)
        cls.get_real = counted

    def op_python_reads(self, id):
        return {"python_reads": self.python_reads[id]}

    def op_set_input_derivatives(self, id, names, orders, values):
        self.instances[id].setRealInputDerivatives([self.vr[n] for n in names], orders, values)

    def op_get_output_derivatives(self, id, names, orders):
        return {"values": self.instances[id].getRealOutputDerivatives([self.vr[n] for n in names], orders)}

    def op_directional(self, id, unknowns, knowns, seed):
        fmu = self.instances[id]
        return {"values": fmu.getDirectionalDerivative([self.vr[n] for n in unknowns],
                                                       [self.vr[n] for n in knowns], seed)}

    def op_status(self, id, query, kind):
        """fmi2Get<query>Status(kind) (query "", "Real", "Integer", "Boolean", "String"; kind
        the fmi2StatusKind's number); the value read, bytes as text."""
        value = getattr(self.instances[id], f"get{query}Status")(kind)
        return {"value": value.decode() if isinstance(value, bytes) else value}

    def op_status_null(self, id, query, kind):
        """fmi2Get<query>Status(kind) with a NULL value pointer: the status alone."""
        fmu = self.instances[id]
        getattr(fmu, f"fmi2Get{query}Status")(fmu.component, kind, None)

    def op_simulate(self, id, stop_time, dt, start_values, inputs=None):
        """fmpy.simulate_fmu of this FMU (id unused): its row count and last time, or the
        exception it raised. inputs: {name: [value at each k dt]}."""
        import numpy as np
        from fmpy import simulate_fmu

        signals = None
        if inputs:
            n = len(next(iter(inputs.values())))
            signals = np.zeros(n, dtype=[("time", float)] + [(name, float) for name in inputs])
            signals["time"] = np.arange(n) * dt
            for name, values in inputs.items():
                signals[name] = values
        printed = io.StringIO()   # fmpy's default logger prints the FMU's lines: not into our JSON
        try:
            with contextlib.redirect_stdout(printed):
                result = simulate_fmu(self.path, stop_time=stop_time, output_interval=dt,
                                      start_values=start_values, input=signals)
        except Exception as error:
            return {"raised": type(error).__name__, "message": str(error), "printed": printed.getvalue()}
        return {"rows": len(result), "last_time": float(result["time"][-1]), "printed": printed.getvalue()}

    def op_debug_logging(self, id, on, categories):
        self.instances[id].setDebugLogging(on, categories)

    def op_terminate_only(self, id):
        self.instances[id].terminate()

    def op_get_vr(self, id, vrs, type="Real"):
        """Raw value references, valid or not (the FMU must answer, never crash)."""
        values = getattr(self.instances[id], "get" + type)(vrs)
        return {"values": [v.decode() if isinstance(v, bytes) else v for v in values]}

    def op_set_vr(self, id, vrs, values, type="Real"):
        getattr(self.instances[id], "set" + type)(vrs, values)

    def op_get_boolean(self, id, names):
        return {"values": dict(zip(names, self.instances[id].getBoolean([self.vr[n] for n in names])))}

    def op_get_string(self, id, names):
        values = self.instances[id].getString([self.vr[n] for n in names])
        return {"values": dict(zip(names, [v.decode() if isinstance(v, bytes) else v for v in values]))}

    def op_modules(self, id, names):
        """Which of these modules the host process has imported (FMUs share sys.modules)."""
        return {"loaded": [name for name in names if name in sys.modules]}

    def op_run(self, id, t, steps, record, inputs_per_step=None, record_every=1, derivatives_per_step=None):
        """Many steps at once: steps = list of h; inputs_per_step = list of {name: value}
        set before each step, then derivatives_per_step = list of [names, orders, values]
        (fmi2SetRealInputDerivatives); returns the recorded outputs after every
        record_every-th step and after the last."""
        fmu, rows = self.instances[id], []
        vrs = [self.vr[n] for n in record]
        for i, h in enumerate(steps):
            if inputs_per_step:
                inputs = inputs_per_step[i]
                fmu.setReal([self.vr[n] for n in inputs], list(inputs.values()))
            if derivatives_per_step:
                names, orders, values = derivatives_per_step[i]
                fmu.setRealInputDerivatives([self.vr[n] for n in names], orders, values)
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
            if (i + 1) % record_every == 0 or i + 1 == len(steps):
                rows.append(fmu.getReal(vrs))
        return {"rows": rows, "t": t}

    def op_get_state(self, id, slot):
        self.states[slot] = self.instances[id].getFMUstate()

    def op_set_state(self, id, slot):
        if slot not in self.states:   # its deserialization was refused
            return {"skipped": f"no state {slot!r}"}
        self.instances[id].setFMUstate(self.states[slot])

    def op_serialize(self, id, slot, blob):
        self.blobs[blob] = self.instances[id].serializeFMUstate(self.states[slot])
        return {"size": len(self.blobs[blob])}

    def op_blob(self, id, blob):
        """A serialized state's bytes, as hex (tests cut, flip and transplant them)."""
        return {"hex": bytes(self.blobs[blob]).hex()}

    def op_deserialize_raw(self, id, hex, slot):
        self.states[slot] = self.instances[id].deSerializeFMUstate(bytes.fromhex(hex))

    def op_deserialize(self, id, blob, slot):
        self.states[slot] = self.instances[id].deSerializeFMUstate(self.blobs[blob])

    def op_jit_stats(self, id):
        """Which backend the FMU's stepper uses (as its log named it), and numba's cache
        hits/misses per function when numba runs."""
        core = _bundled("shearer_core", self.unzipdir)
        backend = sys.modules.get(f"{core.__name__}.backend") if core else None
        compiled = getattr(backend, "_BACKENDS", {}).get("numba")
        named = self.backends.get(id)
        if compiled is None or named not in (None, "numba"):
            return {"backend": named or "python"}
        stats = {name: {"hits": sum(getattr(compiled, name).stats.cache_hits.values()),
                        "misses": sum(getattr(compiled, name).stats.cache_misses.values())}
                 for name in ("do_step", "outputs")}   # what the stepper calls
        return {"backend": "numba", "stats": stats}

    def op_reset(self, id):
        self.instances[id].reset()

    def op_terminate(self, id):
        fmu = self.instances.pop(id)
        fmu.terminate()
        fmu.freeInstance()


def _bundled(package, unzipdir):
    """The FMU's own copy of `package` (bundled as package_<digest>, shearer_host.build)."""
    for name, module in list(sys.modules.items()):
        if name.startswith(package + "_") and "." not in name and \
                str(getattr(module, "__file__", "")).startswith(str(unzipdir)):
            return module
    return None


def _status_of(error):
    text = str(error)
    for code, label in enumerate(("ok", "warning", "discard", "error", "fatal")):
        if f"({label})" in text:
            return code
    return -1


def main():
    harness = Harness(sys.argv[1])
    script = json.load(sys.stdin)
    results = [harness.play(op) for op in script]
    json.dump(results, sys.stdout)


if __name__ == "__main__":
    main()
