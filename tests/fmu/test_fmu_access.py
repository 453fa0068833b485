"""Variable access through the value-reference table (fmu_src/shearer_fmi_glue/access.py):
bad value references and writes are errors in the log, never a crash, and the
fast path's cache of checked references follows initialization."""
from __future__ import annotations

import pytest

from fmu_tools import ERROR, run_script
from shearer_core import ShearerParams, observables
from shearer_core.interface import CUTTING_LOAD, VARIABLES

VR = {v.name: i for i, v in enumerate(VARIABLES)}
BOOLEAN = VR["external_hydraulics"]
NOT_A_VR = len(VARIABLES) + 7


def _logs(result):
    return " | ".join(entry["message"] for entry in result["log"])


def _errors(result):
    return [entry for entry in result["log"] if entry["status"] == 3]


def test_value_references_follow_the_interface_table(coal_shearer_fmu):
    from fmpy import read_model_description
    md = read_model_description(str(coal_shearer_fmu))
    assert [(v.name, v.valueReference) for v in md.modelVariables] == list(VR.items())


def test_bad_value_references_in_get_real_are_named_and_answered_with_nan(coal_shearer_fmu):
    ops = [{"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"},
           {"op": "get_vr", "id": "a", "vrs": [VR["u"], NOT_A_VR, BOOLEAN, VR["k1"]]},
           {"op": "step", "id": "a", "t": 0.0, "h": 1e-3}, {"op": "get", "id": "a", "names": ["u"]}]
    results = run_script(coal_shearer_fmu, ops)
    got = results[2]
    assert got["status"] == ERROR                 # the error the slave logged, not fmi2Fatal (the shim)
    messages = [e["message"] for e in _errors(got)]
    assert len(messages) == 2
    assert f"value reference {NOT_A_VR}" in messages[0] and "external_hydraulics" in messages[1]
    # the error state (FMI 2.0.5, 2.1.3): no step, the getters still answer
    assert results[3]["status"] == ERROR and "fmi2DoStep is not allowed in state error" in _logs(results[3])
    assert results[4]["status"] == 0 and results[4]["values"]["u"] == 0.0


def test_writes_that_are_not_allowed_are_named_and_change_nothing(coal_shearer_fmu):
    writes = [{"op": "set_vr", "id": "a", "vrs": [VR["u"], VR["f1"]], "values": [3.0, 900.0]},   # an output
              {"op": "set_vr", "id": "a", "vrs": [BOOLEAN], "values": [1.5]},                   # not a Real
              {"op": "set_vr", "id": "a", "vrs": [VR["k1"]], "values": [1], "type": "Boolean"},  # not a Boolean
              {"op": "set_vr", "id": "a", "vrs": [NOT_A_VR], "values": ["x"], "type": "String"}]
    # each refusal leaves the instance in the error state (FMI 2.0.5, 2.1.3): read there with
    # the getters, then fmi2Reset for the next write
    reads = [{"op": "get", "id": "a", "names": ["u", "f1", "k1"]},
             {"op": "get_boolean", "id": "a", "names": ["external_hydraulics"]}, {"op": "reset", "id": "a"}]
    ops = [{"op": "instantiate", "id": "a"}] + [op for write in writes for op in [write] + reads]
    results = run_script(coal_shearer_fmu, ops)
    for k, named in enumerate(("output u", "external_hydraulics", "k1", f"value reference {NOT_A_VR}")):
        i = 1 + 4 * k
        assert results[i]["status"] == ERROR and len(_errors(results[i])) == 1, i
        assert named in _logs(results[i]), (i, _logs(results[i]))
        # a refused set changes nothing: f1 = 900 beside the output u is not stored either
        assert results[i + 1]["values"] == {"u": 0.0, "f1": 0.0, "k1": 5e6}, i
        assert results[i + 2]["values"] == {"external_hydraulics": False}, i
        assert results[i + 3]["status"] == 0, i


def test_a_reference_list_checked_before_initialization_is_checked_again_after(coal_shearer_fmu):
    # The same list (an input and a parameter) passes before initialization; after it
    # the parameter is fixed, so the cached fast path must not take it.
    both = {"f1": 900.0, "k1": 4e6}
    ops = [{"op": "instantiate", "id": "a"}, {"op": "set_real", "id": "a", "values": both},
           {"op": "set_real", "id": "a", "values": both},
           {"op": "init", "id": "a"}, {"op": "set_real", "id": "a", "values": {"f1": 950.0, "k1": 1.0}},
           {"op": "get", "id": "a", "names": ["f1", "k1"]}]
    results = run_script(coal_shearer_fmu, ops)
    assert _errors(results[2]) == []
    assert "parameter k1 is fixed after initialization" in _logs(results[4])
    assert results[5]["values"] == {"f1": 900.0, "k1": 4e6}   # refused for k1: f1 = 950 not stored either


def test_outputs_follow_every_change_of_the_start_values_before_initialization(coal_shearer_fmu):
    # in initialization mode (FMI 2.0 allows no get before it), where start values may still be set
    ops = [{"op": "instantiate", "id": "a"}, {"op": "enter_init", "id": "a"},
           {"op": "get", "id": "a", "names": ["u", "s1"]},
           {"op": "set_real", "id": "a", "values": {"u0": 0.002}}, {"op": "get", "id": "a", "names": ["u"]},
           {"op": "set_real", "id": "a", "values": {"u0": 0.004}}, {"op": "get", "id": "a", "names": ["u"]},
           {"op": "set_real", "id": "a", "values": {"theta0": 2.0}}, {"op": "get", "id": "a", "names": ["u"]},
           {"op": "exit_init", "id": "a"}, {"op": "get", "id": "a", "names": ["u"]}]
    results = run_script(coal_shearer_fmu, ops)
    at_rest = observables([0.0] * 5, [0.0] * 5, ShearerParams())   # s1 is round-off, not 0
    assert results[2]["values"] == {"u": 0.0, "s1": at_rest["s1"]}
    assert results[4]["values"]["u"] == 0.002 and results[6]["values"]["u"] == 0.004
    assert results[8]["values"]["u"] == 0.0     # an invalid start state: zeros, initialization says why
    assert results[9]["status"] == ERROR and "theta" in _logs(results[9]) and results[10]["values"]["u"] == 0.0


def test_cutting_load_strings_and_booleans_through_the_table(tmp_path):
    from shearer_host.build import build
    fmu = build("CuttingLoad", tmp_path)
    vr = {v.name: i for i, v in enumerate(CUTTING_LOAD)}
    ops = [{"op": "instantiate", "id": "load"},
           {"op": "set_string", "id": "load", "values": {"trace_file": "no/such.csv"}},
           {"op": "enter_init", "id": "load"},
           {"op": "get_string", "id": "load", "names": ["trace_file"]},
           {"op": "get_vr", "id": "load", "vrs": [vr["trace_file"]]},
           {"op": "get_vr", "id": "load", "vrs": [vr["F0_1"], vr["trace_file"]], "type": "String"}]
    results = run_script(fmu, ops)
    assert results[3]["values"] == {"trace_file": "no/such.csv"}
    assert results[4]["status"] == ERROR and "trace_file" in _logs(results[4])
    assert results[5]["status"] == ERROR and "F0_1" in _logs(results[5])
