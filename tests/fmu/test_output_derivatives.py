"""fmi2GetRealOutputDerivatives of the source FMUs (CuttingLoad, HydraulicCylinder), called
on the slaves directly in Python, as the linux64 shim calls them: the exact derivatives
against finite differences of the slave's own outputs over its own steps."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from shearer_core.interface import CUTTING_LOAD, HYDRAULIC_CYLINDER
from shearer_core.loads import write_trace_csv

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "fmu_src"))
import cutting_load_fmu  # noqa: E402
import hydraulic_cylinder_fmu  # noqa: E402

LOAD_VR = {v.name: i for i, v in enumerate(CUTTING_LOAD)}
CYL_VR = {v.name: i for i, v in enumerate(HYDRAULIC_CYLINDER)}
LOADS = [LOAD_VR[f"f{i}"] for i in range(1, 5)]


def _slave(cls, reals=None, strings=None, booleans=None):
    slave = cls(instance_name="direct")
    slave.setup_experiment(0.0)
    table = slave._table
    for kind, values in (("real", reals), ("string", strings), ("boolean", booleans)):
        if values:
            getattr(slave, f"set_{kind}")([table.vr[n] for n in values], list(values.values()))
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def _run(slave, vrs, H, n, inputs=None):
    """The outputs vrs at t = 0, H, ..., n H and their orders 1, 2 at each point."""
    values, first, second = [], [], []
    for k in range(n + 1):
        if k:
            if inputs:
                slave.set_real(*inputs(k * H - H))
            assert slave.do_step(k * H - H, H)
        values.append(slave.get_real(vrs))
        first.append(slave.fmi_get_output_derivatives(vrs, [1] * len(vrs)))
        second.append(slave.fmi_get_output_derivatives(vrs, [2] * len(vrs)))
    return np.array(values), np.array(first), np.array(second)


def _central(values, H):
    return (values[2:] - values[:-2]) / (2 * H), (values[2:] - 2 * values[1:-1] + values[:-2]) / H ** 2


def test_both_declare_second_order_output_derivatives():
    for cls in (cutting_load_fmu.CuttingLoad, hydraulic_cylinder_fmu.HydraulicCylinder):
        assert cls.FMI_CAPABILITIES.get("maxOutputDerivativeOrder") == "2"


def test_cutting_load_derivatives_of_eq8_are_its_outputs_differences():
    """Eq. 8 with its own parameters: central differences of the outputs over 0.1 ms steps
    (truncation (omega H)^2 / 6 = 6e-8 and / 12) against the exact orders 1 and 2."""
    slave = _slave(cutting_load_fmu.CuttingLoad, {"omega_2": 11.0, "F_3": 200.0, "beta_4": 0.3})
    H = 1e-4
    values, first, second = _run(slave, LOADS, H, 40)
    d1, d2 = _central(values, H)
    assert np.max(np.abs(d1 - first[1:-1])) <= 1e-7 * np.max(np.abs(first))
    assert np.max(np.abs(d2 - second[1:-1])) <= 1e-5 * np.max(np.abs(second))
    # at t = 0: F_i omega_i cos(beta_i), the parameters as set
    assert np.max(np.abs(first[0] - [500 * 6, 0.0, 200 * 6, 500 * 6 * np.cos(0.3)])) < 1e-9
    assert np.max(np.abs(second[0] - [0.0, -500 * 121, 0.0, -500 * 36 * np.sin(0.3)])) < 1e-9


def test_cutting_load_derivatives_of_a_trace_are_the_interpolants_slopes(tmp_path):
    """A trace with knots every 1 ms, stepped at 0.5 ms: the order-1 answer at each point is
    the slope of the segment ahead (the forward difference of the outputs), order 2 is 0."""
    time = np.arange(0.0, 0.0105, 1e-3)
    rng = np.random.default_rng(7)
    loads = rng.normal(0.0, 1e3, (time.size, 4))
    path = tmp_path / "trace.csv"
    write_trace_csv(path, time, loads)
    slave = _slave(cutting_load_fmu.CuttingLoad, strings={"trace_file": str(path)})
    H = 5e-4
    values, first, second = _run(slave, LOADS, H, 20)
    forward = (values[1:] - values[:-1]) / H
    assert np.max(np.abs(forward - first[:-1])) <= 1e-9 * np.max(np.abs(forward))
    assert np.array_equal(second, np.zeros_like(second))
    assert np.array_equal(first[-1], np.zeros(4))                  # the held end


def test_cylinder_derivatives_at_a_fixed_stroke_are_its_outputs_differences():
    """Mode 2 at a fixed stroke (s_dot = 0): F_cyl and p move with the supply flow; their
    central differences over 1 ms steps are the orders 1 and 2; K_cyl, C_cyl do not move."""
    slave = _slave(hydraulic_cylinder_fmu.HydraulicCylinder, {"s": 4e-3, "lambda_s": 2.0, "rk4_max_step": 1e-5},
                   booleans={"pressure_dynamics": True})
    names = ["F_cyl", "p", "K_cyl", "C_cyl"]
    vrs = [CYL_VR[n] for n in names]
    H = 1e-3
    values, first, second = _run(slave, vrs, H, 30)
    d1, d2 = _central(values, H)
    for j in (0, 1):     # (lambda H)^2 / 6 = 7e-7, / 12
        assert np.max(np.abs(d1[:, j] - first[1:-1, j])) <= 2e-6 * np.max(np.abs(first[:, j]))
        assert np.max(np.abs(d2[:, j] - second[1:-1, j])) <= 2e-5 * np.max(np.abs(second[:, j]))
    assert np.all(np.abs(first[:, 0]) > 1.0)
    assert np.array_equal(first[:, 2:], np.zeros((31, 2))) and np.array_equal(d1[:, 2:], np.zeros((29, 2)))


def test_spring_cylinder_derivatives_are_zero_at_fixed_strokes():
    slave = _slave(hydraulic_cylinder_fmu.HydraulicCylinder, {"s": 4e-3, "s_dot": 0.01})
    vrs = [CYL_VR[n] for n in ("F_cyl", "p", "K_cyl", "C_cyl")]
    _, first, second = _run(slave, vrs, 1e-3, 3)
    assert np.array_equal(first, np.zeros_like(first)) and np.array_equal(second, np.zeros_like(second))


@pytest.mark.parametrize("cls, vrs, orders, words", [
    (cutting_load_fmu.CuttingLoad, [LOAD_VR["F0_1"]], [1], "parameter F0_1"),
    (cutting_load_fmu.CuttingLoad, [LOAD_VR["f2"]], [3], "order 3 for output f2"),
    (cutting_load_fmu.CuttingLoad, [LOAD_VR["f2"]], [0], "order 0 for output f2"),
    (cutting_load_fmu.CuttingLoad, [99], [1], "value reference 99"),
    (cutting_load_fmu.CuttingLoad, [0, 1], [1], "2 value references but 1 orders"),
    (hydraulic_cylinder_fmu.HydraulicCylinder, [CYL_VR["s"]], [1], "input s"),
    (hydraulic_cylinder_fmu.HydraulicCylinder, [CYL_VR["F_cyl"]], [3], "order 3 for output F_cyl"),
])
def test_requests_it_cannot_answer_are_refused_by_name(cls, vrs, orders, words):
    with pytest.raises(ValueError, match=words):
        _slave(cls).fmi_get_output_derivatives(vrs, orders)


@pytest.mark.parametrize("cls", [cutting_load_fmu.CuttingLoad, hydraulic_cylinder_fmu.HydraulicCylinder])
def test_derivatives_before_initialization_are_refused(cls):
    slave = cls(instance_name="early")
    with pytest.raises(ValueError, match="before a successful exitInitializationMode"):
        slave.fmi_get_output_derivatives([slave._table.outputs and min(slave._table.outputs)], [1])


# -- through FMI: the built FMUs in fmpy, the shim answering fmi2GetRealOutputDerivatives --------

_FMPY_SCRIPT = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, vrs, bad, reals, flags = sys.argv[1], *(json.loads(a) for a in sys.argv[2:6])
md = read_model_description(path)
messages = []
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="x", fmiCallLogger=None)
fmu.instantiate(loggingOn=True, callbacks=None)
fmu.setupExperiment(startTime=0.0)
if reals: fmu.setReal([int(k) for k in reals], list(reals.values()))
if flags: fmu.setBoolean([int(k) for k in flags], list(flags.values()))
fmu.enterInitializationMode(); fmu.exitInitializationMode()
rows = []
for k in range(3):
    rows.append([fmu.getReal(vrs), fmu.getRealOutputDerivatives(vrs * 2, [1] * len(vrs) + [2] * len(vrs))])
    fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
try:
    fmu.getRealOutputDerivatives(bad[0], bad[1])
    refused = None
except Exception as error:
    refused = str(error)
print(json.dumps({"max_order": md.coSimulation.maxOutputDerivativeOrder, "rows": rows, "refused": refused}))
"""


def _through_fmpy(fmu, vrs, bad, reals=None, flags=None):
    import json
    import subprocess
    args = [json.dumps(a) for a in (vrs, bad, reals or {}, flags or {})]
    done = subprocess.run([sys.executable, "-c", _FMPY_SCRIPT, str(fmu), *args],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1]), done.stdout + done.stderr


@pytest.fixture(scope="module")
def source_fmus(tmp_path_factory):
    from shearer_host.build import build
    folder = tmp_path_factory.mktemp("sources")
    return {name: build(name, folder) for name in ("CuttingLoad", "HydraulicCylinder")}


def test_cutting_load_fmu_answers_fmpys_output_derivatives(source_fmus):
    """Through the shim: fmpy's getRealOutputDerivatives gives Eq. 8's exact derivatives at
    each communication point; an order beyond 2 is fmi2Error, the reason in the log."""
    from shearer_core.loads import HarmonicLoads
    result, log = _through_fmpy(source_fmus["CuttingLoad"], LOADS, [[LOAD_VR["f3"]], [3]])
    assert result["max_order"] == 2
    for k, (values, derivatives) in enumerate(result["rows"]):
        t = k * 1e-3
        assert values == pytest.approx(list(HarmonicLoads()(t)), rel=1e-15)
        expected = list(HarmonicLoads().derivative(t, 1)) + list(HarmonicLoads().derivative(t, 2))
        assert derivatives == pytest.approx(expected, rel=1e-15, abs=1e-9)
    assert result["refused"] is not None and "order 3 for output f3" in log


def test_hydraulic_cylinder_fmu_answers_fmpys_output_derivatives(source_fmus):
    """Mode 2 at a fixed stroke through the shim: the rates of CylinderStepper with the same
    law and steps, bit for bit (F_cyl, p; K_cyl, C_cyl 0); an input's derivative is refused."""
    from shearer_core.hydraulics import Chamber, CylinderStepper
    names = ("F_cyl", "p", "K_cyl", "C_cyl")
    reals = {CYL_VR["s"]: 4e-3, CYL_VR["lambda_s"]: 2.0, CYL_VR["rk4_max_step"]: 1e-4}
    result, log = _through_fmpy(source_fmus["HydraulicCylinder"], [CYL_VR[n] for n in names],
                                [[CYL_VR["s_dot"]], [1]], reals, {CYL_VR["pressure_dynamics"]: True})
    assert result["max_order"] == 2
    stepper = CylinderStepper(Chamber(lambda_s=2.0), max_step=1e-4, s=4e-3)
    for k, (_, derivatives) in enumerate(result["rows"]):
        if k:
            stepper.step((k - 1) * 1e-3, 1e-3, 4e-3, 0.0)
        rates = stepper.F_cyl_rates, stepper.p_rates
        assert derivatives == [rates[0][0], rates[1][0], 0.0, 0.0, rates[0][1], rates[1][1], 0.0, 0.0]
        assert abs(rates[0][0]) > 1.0
    assert result["refused"] is not None and "input s_dot" in log
