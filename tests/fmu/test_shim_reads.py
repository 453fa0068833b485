"""fmi2GetReal answered by the linux64 shim from the slave's buffer (fmu_src/shim/fmi2_shim.c).

The same script is played twice on the pythonfmu CoalShearer, in fresh processes:
with the shim's buffer reads (the default), and with SHEARER_FMU_FAST_READS=0,
where every read goes through pythonfmu to the slave's get_real. Every status,
value (bit for bit) and log line must agree, through every state a read can
see: provisional outputs before and after a start value changes, after
initialization, after steps, after a refused step, after a state restore and
after fmi2Reset; reads of unknown or non-Real value references are refused the
same way. A spy on the slave class's get_real shows which reads reached Python.
"""
from __future__ import annotations

import math
import os

from fmu_tools import DISCARD, ERROR, run_script
from shearer_core import interface

OUTPUTS = [v.name for v in interface.OUTPUTS]
REALS = [v.name for v in interface.VARIABLES if v.type == "Real"]   # inputs, parameters, outputs
BOOLEAN_VR = next(i for i, v in enumerate(interface.VARIABLES) if v.type == "Boolean")
FIRST_OUTPUT_VR = [v.name for v in interface.VARIABLES].index(OUTPUTS[0])
STEPS = 20


def _reads(id="a"):
    """All Real variables in one call, then one call each."""
    return [{"op": "get", "id": id, "names": REALS}, {"op": "get_each", "id": id, "names": REALS}]


def _loads(k):
    return {"f1": 800.0 + k, "f2": 1300.0 - 3 * k, "f3": -700.0, "f4": 900.0 + 0.5 * k}


SCRIPT = [{"op": "instantiate", "id": "a"}, {"op": "spy_reads", "id": "a"},
          {"op": "enter_init", "id": "a"}, *_reads(),                                  # 3: provisional
          {"op": "set_real", "id": "a", "values": {"u0": 0.002}}, *_reads(),          # 6: provisional, changed
          {"op": "exit_init", "id": "a"}, *_reads(),                                  # 9: initialized
          {"op": "python_reads", "id": "a"},                                          # 11
          {"op": "run", "id": "a", "t": 0.0, "steps": [1e-3] * STEPS, "record": OUTPUTS,
           "inputs_per_step": [_loads(k) for k in range(STEPS)]},                      # 12
          *_reads(), {"op": "python_reads", "id": "a"},                               # 13: stepped; 15
          {"op": "get_state", "id": "a", "slot": "s"},
          {"op": "set_real", "id": "a", "values": {"f2": -5e9}},
          {"op": "step", "id": "a", "t": STEPS * 1e-3, "h": 0.05}, *_reads(),         # 18 refused; 19
          {"op": "set_state", "id": "a", "slot": "s"}, *_reads(),                     # 22: restored
          {"op": "reset", "id": "a"}, {"op": "enter_init", "id": "a"}, *_reads(),     # 26: after reset
          {"op": "get_vr", "id": "a", "vrs": [9999]},                                 # 28
          {"op": "get_vr", "id": "a", "vrs": [FIRST_OUTPUT_VR, 9999]},                # 29
          {"op": "get_vr", "id": "a", "vrs": [BOOLEAN_VR]},                           # 30
          {"op": "python_reads", "id": "a"}]                                          # 31
READS = (3, 6, 9, 13, 19, 22, 26)   # each a batched read, then the same one variable a call


def _play(fmu, fast):
    env = dict(os.environ, SHEARER_JIT="0")
    env.pop("SHEARER_FMU_FAST_READS", None)
    if not fast:
        env["SHEARER_FMU_FAST_READS"] = "0"
    return run_script(fmu, SCRIPT, env=env)


def _same(a, b) -> bool:
    """Equal, NaN equal to NaN (a refused read answers NaN), nothing else loosened."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_reads_from_the_buffer_equal_reads_through_python_in_every_state(coal_shearer_fmu):
    fast, slow = _play(coal_shearer_fmu, True), _play(coal_shearer_fmu, False)
    for i, (op, a, b) in enumerate(zip(SCRIPT, fast, slow)):
        if op["op"] not in ("instantiate", "python_reads"):   # where each unzipped it; the counts
            assert _same(a, b), (i, op["op"], a, b)
    # one call for all and one call each agree, and the states the reads saw are the ones meant
    for i in READS:
        assert fast[i]["status"] == fast[i + 1]["status"] == 0 and fast[i]["values"] == fast[i + 1]["values"]
    assert fast[3]["values"]["u"] == 0.0 and fast[6]["values"]["u"] == 0.002
    assert [fast[13]["values"][n] for n in OUTPUTS] == fast[12]["rows"][-1] != fast[12]["rows"][0]
    assert fast[18]["status"] == DISCARD and fast[19]["values"] == fast[13]["values"] | {"f2": -5e9}
    assert fast[22]["values"] == fast[13]["values"]
    assert fast[26]["values"] == fast[3]["values"] and fast[26]["values"] != fast[22]["values"]
    for a in fast[28:31]:
        assert a["status"] == ERROR and any(e["status"] == ERROR for e in a["log"])
    assert "9999" in fast[28]["log"][0]["message"] and "9999" in fast[29]["log"][0]["message"]
    assert f"value reference {BOOLEAN_VR}" in fast[30]["log"][0]["message"]
    # who answered: with the buffer, no read after initialization reached Python but the first
    # after fmi2Reset (outputs provisional again) and the three refused ones; without, every one
    assert fast[11]["python_reads"] == 2   # the first read at 3 and at 6 (outputs stale)
    assert fast[15]["python_reads"] - fast[11]["python_reads"] == 0
    assert fast[31]["python_reads"] - fast[15]["python_reads"] == 1 + 3
    assert slow[15]["python_reads"] - slow[11]["python_reads"] == STEPS + 1 + len(REALS)
