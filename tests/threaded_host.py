"""Several CoalShearer instances, stepped serially or from several threads at once, in a fresh process.

    python threaded_host.py fmpy|libcosim FMU serial|threads STEPS RESULT.json

Imports only fmpy, libcosimpy and the standard library (never the project).
fmpy: six instances, each on a threading.Thread of its own (or one after the
other on the main thread), started together by a barrier; each sets its
parameters, reads the provisional outputs, initializes, steps with held loads
reading every output, and half-way saves its FMU state, steps on and restores
it (the three places where plausibility notes are built). Each instance's log
is kept apart by the name pythonfmu passes to the logger. libcosim: two
executions of three instances, each execution on libcosim's own worker
thread(s), the two simulated at once from two Python threads (or one after the
other); libcosim prints the FMUs' log lines (warnings and worse) to stdout itself.

Writes {"outputs": {instance: [[float.hex of every output] per step]},
"log": {instance: [[status, message], ...]}} (libcosim: "log" is empty).
"""
import json
import sys
import threading

DT = 1e-3
# h in m: accepted, each with a plausibility note of its own value (mm given as m?)
WARNED = {"shearer1": 50.0, "shearer4": 40.0}
NAMES = [f"shearer{i}" for i in range(6)]
LOADS = {"f1": 800.0, "f2": 1300.0, "f3": -700.0, "f4": 900.0}


def run_together(jobs, threaded):
    """Run the callables, each on its own thread started by one barrier (threaded), or in turn."""
    if not threaded:
        return [job() for job in jobs]
    barrier, results, errors = threading.Barrier(len(jobs)), [None] * len(jobs), []

    def work(i):
        barrier.wait()
        try:
            results[i] = jobs[i]()
        except BaseException as error:   # reported by the main thread
            errors.append(repr(error))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(jobs))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    if errors:
        raise RuntimeError(errors)
    return results


def fmpy_run(path, threaded, steps):
    from fmpy import calloc, extract, free, read_model_description
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    md = read_model_description(path)
    unzipped = extract(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    log = {name: [] for name in NAMES}

    def logger(env, instance, status, category, message):
        log[instance.decode()].append([status, message.decode()])

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmus = {}
    for name in NAMES:
        fmus[name] = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, instanceName=name,
                               modelIdentifier=md.coSimulation.modelIdentifier)
        fmus[name].instantiate(callbacks=callbacks, loggingOn=True)

    def simulate(name):
        fmu, rows = fmus[name], []
        if name in WARNED:
            fmu.setReal([vr["h"]], [WARNED[name]])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        rows.append(fmu.getReal(outputs))           # provisional outputs, built from the start values
        fmu.exitInitializationMode()
        fmu.setReal([vr[n] for n in LOADS], list(LOADS.values()))
        t, k = 0.0, 0
        while k < steps:
            fmu.doStep(t, DT)
            t, k = t + DT, k + 1
            rows.append(fmu.getReal(outputs))
            if k == steps // 2:                     # save, step on, restore: the state path
                state, saved = fmu.getFMUstate(), (t, k, len(rows))
                for _ in range(3):
                    fmu.doStep(t, DT)
                    t += DT
                fmu.setFMUstate(state)
                fmu.freeFMUstate(state)
                t, k, _ = saved
        fmu.terminate()
        return [[x.hex() for x in row] for row in rows]

    results = run_together([lambda name=name: simulate(name) for name in NAMES], threaded)
    for fmu in fmus.values():
        fmu.freeInstance()
    return {"outputs": dict(zip(NAMES, results)), "log": log}


def libcosim_run(path, threaded, steps):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    groups, keep = [NAMES[:3], NAMES[3:]], []
    executions = []
    for group in groups:
        execution = CosimExecution.from_step_size(step_size=round(DT * 1e9))
        observer = CosimObserver.create_last_value()
        assert execution.add_observer(observer)
        slaves = {}
        for name in group:
            keep.append(CosimLocalSlave(fmu_path=str(path), instance_name=name))
            slaves[name] = execution.add_local_slave(local_slave=keep[-1])
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(next(iter(slaves.values())))}
        outputs = sorted(v.reference for v in execution.slave_variables(next(iter(slaves.values())))
                         if v.causality == 2)   # CosimVariableCausality.OUTPUT
        for name, index in slaves.items():
            if name in WARNED:
                assert execution.real_initial_value(index, refs["h"], WARNED[name])
            for load, value in LOADS.items():
                assert execution.real_initial_value(index, refs[load], value)
        executions.append((execution, observer, slaves, outputs))

    def simulate(execution, observer, slaves, outputs):
        rows = {name: [] for name in slaves}
        for _ in range(steps):
            assert execution.step(), "libcosim step failed"
            for name, index in slaves.items():
                rows[name].append([x.hex() for x in observer.last_real_values(index, outputs)])
        return rows

    results = run_together([lambda e=e: simulate(*e) for e in executions], threaded)
    return {"outputs": {name: rows for result in results for name, rows in result.items()}, "log": {}}


def main(engine, path, mode, steps, out):
    run = {"fmpy": fmpy_run, "libcosim": libcosim_run}[engine]
    result = run(path, {"serial": False, "threads": True}[mode], int(steps))
    with open(out, "w") as file:
        json.dump(result, file)


if __name__ == "__main__":
    main(*sys.argv[1:])
