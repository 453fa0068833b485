"""What pythonfmu 0.7 lacks, through the linux64 shim: input, output and directional
derivatives answered by the slave's fmi_* methods (fmu_src/shim/fmi2_shim.c,
shearer_fmi_glue.attach_shim), and the FMI_CAPABILITIES the build declares for them.

The FMU under test is tests/fmu/derivative_probe_fmu.py (answers known by hand),
built here; bench/null_fmu's NullShearer defines none of the methods. Played
through fmpy (tests/fmu_harness.py) and in a C host of our own
(tests/fmu/channel_host.c, the `shearer host-env` settings).
"""
from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from fmu_tools import ERROR, OK, run_script
from shearer_core.interface import VARIABLES

U_VR = [v.name for v in VARIABLES].index("u")   # the probe FMU has the CoalShearer's variables

HERE = Path(__file__).resolve().parent
PROBE = HERE / "derivative_probe_fmu.py"
NULL_SLAVE = HERE.parent.parent / "bench" / "null_fmu" / "null_shearer_fmu.py"
CHANNEL_HOST = HERE / "channel_host.c"


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory):
    from shearer_host.build import build
    return build("NullShearer", tmp_path_factory.mktemp("probe"), script=PROBE)   # its modules and variables


@pytest.fixture(scope="module")
def null_fmu(tmp_path_factory):
    from shearer_host.build import build
    return build("NullShearer", tmp_path_factory.mktemp("null"), script=NULL_SLAVE)


def _messages(result, status=None):
    return " | ".join(e["message"] for e in result["log"] if status is None or e["status"] == status)


START = [{"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"},
         {"op": "set_real", "id": "a", "values": {"f1": 1.0, "f2": 2.0}}]


def test_the_build_declares_what_the_slave_class_declares(probe_fmu, null_fmu):
    from fmpy import read_model_description
    probe, null = (read_model_description(str(f)).coSimulation for f in (probe_fmu, null_fmu))
    assert (probe.canInterpolateInputs, probe.maxOutputDerivativeOrder, probe.providesDirectionalDerivative) \
        == (True, 2, True)
    assert (null.canInterpolateInputs, null.maxOutputDerivativeOrder, null.providesDirectionalDerivative) \
        == (False, 0, False)


@pytest.mark.parametrize("capabilities, words", [
    ({"canHandleVariableCommunicationStepSize": "true"}, "only canInterpolateInputs"),
    ({"canInterpolateInputs": True}, "FMI 2.0 allows \"true\" or \"false\""),
    ({"maxOutputDerivativeOrder": "-1"}, "non-negative integer"),
    ({"providesDirectionalDerivative": "true"}, "defines no fmi_get_directional_derivative"),
    ({"maxOutputDerivativeOrder": "1"}, "defines no fmi_get_output_derivatives"),
])
def test_the_build_refuses_capabilities_it_cannot_declare(capabilities, words):
    from shearer_host.build import slave_capabilities

    class Slave:
        FMI_CAPABILITIES = capabilities

    with pytest.raises(ValueError, match=words.replace("(", r"\(")):
        slave_capabilities(Slave)


def test_a_capability_declared_false_needs_no_method():
    from shearer_host.build import slave_capabilities

    class Slave:
        FMI_CAPABILITIES = {"canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0"}

    assert slave_capabilities(Slave) == Slave.FMI_CAPABILITIES


def test_derivatives_reach_the_slave_and_come_back_through_fmpy(probe_fmu):
    ops = START + [{"op": "set_input_derivatives", "id": "a", "names": ["f1", "f1"], "orders": [1, 2],
                    "values": [3.0, 4.0]},
                   {"op": "step", "id": "a", "t": 0.0, "h": 0.5}, {"op": "get", "id": "a", "names": ["u"]},
                   {"op": "get_output_derivatives", "id": "a", "names": ["u", "u"], "orders": [2, 1]},
                   {"op": "directional", "id": "a", "unknowns": ["u", "s1"], "knowns": ["f1", "f2"],
                    "seed": [1.0, 10.0]}]
    results = run_script(probe_fmu, ops)
    assert [r["status"] for r in results] == [OK] * len(ops)
    # the line the method logged is sent within its own call (pythonfmu would send it at its next)
    assert "input derivatives set: [(1, 3.0), (2, 4.0)]" in _messages(results[3])
    assert results[5]["values"]["u"] == 1.0 + 3.0 * 0.5 + 4.0 * 0.5 ** 2 / 2 + 2 * 2.0
    assert results[6]["values"] == [4.0, 3.0]
    assert results[7]["values"] == [1.0 + 2 * 10.0, 0.0]


@pytest.mark.parametrize("op, words", [
    ({"op": "set_input_derivatives", "names": ["u"], "orders": [1], "values": [1.0]},
     f"fmi2SetRealInputDerivatives: output u (value reference {U_VR}, Real) is not an input"),
    ({"op": "set_input_derivatives", "names": ["f1"], "orders": [3], "values": [1.0]},
     "fmi2SetRealInputDerivatives: input f1 (value reference 0, Real): derivative order 3 (only 1 and 2)"),
    ({"op": "get_output_derivatives", "names": ["s1"], "orders": [1]},
     "fmi2GetRealOutputDerivatives: output s1"),
    ({"op": "get_output_derivatives", "names": ["u"], "orders": [9]},
     "fmi2GetRealOutputDerivatives: ZeroDivisionError: division by zero"),
    ({"op": "directional", "unknowns": ["u"], "knowns": ["u"], "seed": [1.0]},
     f"fmi2GetDirectionalDerivative: output u (value reference {U_VR}, Real) is not an input"),
])
def test_a_refusal_is_an_error_with_its_reason_and_changes_nothing(probe_fmu, op, words):
    rates = {"op": "get_output_derivatives", "id": "a", "names": ["u"], "orders": [1]}
    step = {"op": "step", "id": "a", "t": 0.0, "h": 0.5}
    ops = START + [{"op": "set_input_derivatives", "id": "a", "names": ["f1"], "orders": [1], "values": [3.0]},
                   {"op": "get_state", "id": "a", "slot": "s"},
                   {**op, "id": "a"}, rates, step, {"op": "set_state", "id": "a", "slot": "s"}, step]
    results = run_script(probe_fmu, ops)
    refused = results[5]
    assert refused["status"] == ERROR and words in _messages(refused, ERROR)
    assert results[6]["status"] == OK and results[6]["values"] == [3.0]   # the instance is as it was
    # in the error state (FMI 2.0.5, 2.1.3): no step; a state saved before goes on
    assert results[7]["status"] == ERROR and "not allowed in state error" in _messages(results[7], ERROR)
    assert results[9]["status"] == OK


def test_the_host_log_filter_decides_whether_a_refusal_is_logged(probe_fmu):
    refusal = {"op": "get_output_derivatives", "id": "a", "names": ["s1"], "orders": [1]}
    ops = START + [{"op": "debug_logging", "id": "a", "on": False, "categories": ["logStatusError"]}, refusal,
                   {"op": "debug_logging", "id": "a", "on": True, "categories": ["logStatusError"]}, refusal]
    results = run_script(probe_fmu, ops)
    assert results[4]["status"] == ERROR and results[4]["log"] == []
    assert results[6]["status"] == ERROR and "output s1" in _messages(results[6], ERROR)


def test_the_life_cycle_table_governs_the_derivative_calls(probe_fmu):
    ops = [{"op": "instantiate", "id": "a"}, {"op": "enter_init", "id": "a"},
           {"op": "get_output_derivatives", "id": "a", "names": ["u"], "orders": [1]},   # not in initializationMode
           {"op": "reset", "id": "a"}, {"op": "enter_init", "id": "a"},   # out of the error state it left
           {"op": "exit_init", "id": "a"}, {"op": "terminate_only", "id": "a"},
           {"op": "get_output_derivatives", "id": "a", "names": ["u"], "orders": [1]},    # allowed when terminated
           {"op": "set_input_derivatives", "id": "a", "names": ["f1"], "orders": [1], "values": [1.0]}]
    results = run_script(probe_fmu, ops)
    assert results[2]["status"] == ERROR
    assert "fmi2GetRealOutputDerivatives is not allowed in state initializationMode" in _messages(results[2])
    assert [r["status"] for r in results[3:7]] == [OK] * 4
    assert results[7]["status"] == OK and results[7]["values"] == [0.0]
    assert results[8]["status"] == ERROR
    assert "fmi2SetRealInputDerivatives is not allowed in state terminated" in _messages(results[8])


def test_after_reset_and_state_restore_the_new_slave_answers(probe_fmu):
    rates = {"op": "get_output_derivatives", "id": "a", "names": ["u"], "orders": [1]}
    ops = START + [{"op": "set_input_derivatives", "id": "a", "names": ["f1"], "orders": [1], "values": [3.0]},
                   {"op": "get_state", "id": "a", "slot": "s"},
                   {"op": "set_input_derivatives", "id": "a", "names": ["f1"], "orders": [1], "values": [5.0]},
                   rates, {"op": "set_state", "id": "a", "slot": "s"}, rates,
                   {"op": "reset", "id": "a"}, {"op": "init", "id": "a"}, rates]
    results = run_script(probe_fmu, ops)
    assert [r["status"] for r in results] == [OK] * len(ops)
    assert [results[i]["values"] for i in (6, 8, 11)] == [[5.0], [3.0], [0.0]]


@pytest.mark.parametrize("op, function, attribute", [
    ({"op": "set_input_derivatives", "names": ["f1"], "orders": [1], "values": [1.0]},
     "fmi2SetRealInputDerivatives", "canInterpolateInputs"),
    ({"op": "get_output_derivatives", "names": ["u"], "orders": [1]},
     "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder"),
    ({"op": "directional", "unknowns": ["u"], "knowns": ["f1"], "seed": [1.0]},
     "fmi2GetDirectionalDerivative", "providesDirectionalDerivative"),
])
def test_a_slave_without_the_method_refuses_the_call(null_fmu, op, function, attribute):
    results = run_script(null_fmu, START + [{**op, "id": "a"}])
    assert results[-1]["status"] == ERROR
    assert f"{function}: NullShearer does not provide it" in _messages(results[-1], ERROR)
    assert attribute in _messages(results[-1], ERROR)


def test_the_channel_in_a_c_host(probe_fmu, tmp_path):
    """The same calls from C (no Python of its own), the host-env settings."""
    import zipfile

    from fmpy import read_model_description

    from shearer_host.host_env import host_environment
    from shearer_host.native import fmi_headers_dir
    from system_tools import c_compiler

    cc = c_compiler("the channel host cannot be built")
    host = tmp_path / "channel_host"
    subprocess.run([*cc, "-O1", "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers_dir()}", str(CHANNEL_HOST),
                    "-ldl", "-o", str(host)], check=True)
    md = read_model_description(str(probe_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    with zipfile.ZipFile(probe_fmu) as archive:
        archive.extractall(tmp_path / "fmu")
    done = subprocess.run([str(host), str(tmp_path / "fmu" / "binaries" / "linux64" / "DerivativeProbe.so"),
                           (tmp_path / "fmu" / "resources").as_uri(), md.guid,
                           *(str(vr[n]) for n in ("f1", "f2", "u", "s1"))],
                          capture_output=True, text=True, timeout=300, env=dict(os.environ, **host_environment()))
    assert done.returncode == 0, done.stderr
    lines = [json.loads(line) for line in done.stdout.splitlines()]
    calls = {line["call"]: line for line in lines if "call" in line}
    logs = [line for line in lines if "log" in line]
    assert calls["set_input_derivatives"]["status"] == OK
    assert calls["step"]["status"] == OK
    assert calls["get_u"]["values"] == [1.0 + 3.0 * 0.5 + 4.0 * 0.5 ** 2 / 2 + 2 * 2.0]
    assert calls["get_output_derivatives"] == {"call": "get_output_derivatives", "status": OK, "values": [4.0, 3.0]}
    assert calls["directional"] == {"call": "directional", "status": OK, "values": [21.0, 0.0]}
    assert calls["refused"]["status"] == ERROR
    assert any(log["status"] == ERROR and "fmi2GetRealOutputDerivatives: output s1" in log["log"] for log in logs)
    assert any("input derivatives set" in log["log"] for log in logs)
    for call, words in [("null_get_real", "fmi2GetReal: refused, vr is NULL with nvr = 1"),
                        ("null_set_input_derivatives", "fmi2SetRealInputDerivatives: refused, order is NULL"),
                        ("null_get_output_derivatives", "fmi2GetRealOutputDerivatives: refused, value is NULL"),
                        ("null_directional", "fmi2GetDirectionalDerivative: refused, vKnown_ref is NULL"),
                        ("null_state_size", "fmi2SerializedFMUstateSize: size is NULL"),
                        ("null_serialize", "fmi2SerializeFMUstate: serializedState is NULL")]:
        assert calls[call]["status"] == ERROR
        assert any(log["status"] == ERROR and words in log["log"] for log in logs), call
