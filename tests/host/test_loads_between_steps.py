"""Loads between communication points: a co-simulation that hands on its sources' output
derivatives approaches the continuous-load solution with second order in H (issue 20).

On core objects (shearer_host.jacobi, the coupling every engine runs), through the
CoalShearer FMU with an input table (shearer_host.run, `shearer run --fmu`), and through
the SSP system ShearerWithCuttingLoadGuided in our fmpy master (libcosim and ecos hand on
no derivatives: docs/cosimulation.md). Errors: max |difference| over 10 s / the range
(max - min) of each coordinate in the continuous-load solution (shearer_core.simulate at
5e-5 s, Eq. 8 at every RK4 stage)."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from cosim_tools import run_parallel
from shearer_core import HarmonicLoads, ShearerParams
from shearer_core.model import COORDINATES
from shearer_core.stepper import HeldInputStepper
from shearer_host.jacobi import continuous_reference, jacobi_run, observed_orders, range_error
from shearer_host.run import input_table, simulate_fmu, simulate_with_derivatives, start_values, table_derivatives

GUIDED = ShearerParams.guided()
T, FINE = 10.0, 5e-5
STEPS = (4e-3, 2e-3, 1e-3, 5e-4)
BOUND = 1e-5          # issue 20: guided, 10 s at 1 ms, first-order derivatives
HELD = 2.3e-3         # issue 20: the same with held loads (measured 2.32e-3, theta)
MIN_ORDER = 1.9


@pytest.fixture(scope="module")
def reference():
    return continuous_reference(T, FINE, GUIDED, backend=None)


def _errors(runs, reference):
    return {H: range_error(q, reference[::round(H / FINE)]) for H, q in runs.items()}


@pytest.fixture(scope="module")
def core_errors(reference):
    runs = {(H, d): jacobi_run(H, T, derivatives=d, params=GUIDED, backend=None) for H in STEPS for d in (0, 1)}
    return {d: _errors({H: runs[H, d] for H in STEPS}, reference) for d in (0, 1)}


def test_core_coupling_with_first_order_derivatives_is_within_the_bound(core_errors):
    """Measured 2.7e-6 worst (theta) with derivatives, 2.32e-3 held."""
    with_rates, held = core_errors[1][1e-3], core_errors[0][1e-3]
    print(f"guided 10 s at 1 ms, error / range: held {held}, first-order derivatives {with_rates}")
    assert np.all(with_rates <= BOUND), with_rates
    assert max(held) == pytest.approx(HELD, rel=0.05)          # what the derivatives remove


def test_core_coupling_with_derivatives_converges_with_second_order(core_errors):
    worst = [max(core_errors[1][H]) for H in STEPS]
    orders = observed_orders(STEPS, worst)
    print(f"H = {STEPS}: worst {[f'{e:.3g}' for e in worst]}, orders {[f'{p:.3f}' for p in orders]}")
    # measured: worst 4.3e-05, 1.1e-05, 2.7e-06, 6.7e-07; orders 2.00, 1.98, 2.02
    assert min(orders) >= MIN_ORDER, orders
    held = observed_orders(STEPS, [max(core_errors[0][H]) for H in STEPS])
    assert max(held) < 1.1                                     # held loads: first order


# -- shearer run --fmu: an input table and its own derivatives -------------------------------

def test_table_derivatives_are_the_slopes_over_the_step_ahead():
    table = input_table(HarmonicLoads(), 0.01, 1e-3)
    slopes = table_derivatives(table)
    loads = np.stack([table[f"f{i}"] for i in range(1, 5)], axis=-1)
    assert np.allclose(slopes[:-1], np.diff(loads, axis=0) / 1e-3, rtol=1e-12, atol=1e-9)
    assert np.array_equal(slopes[-1], np.zeros(4))             # the table's held end


def test_our_loop_without_derivatives_is_fmpys_run(coal_shearer_fmu):
    """simulate_with_derivatives(order=0) makes fmpy.simulate_fmu's calls: the same bits."""
    values = start_values(GUIDED, rk4_max_step=1e-3)
    table = input_table(HarmonicLoads(), 0.2, 1e-3)
    ours = simulate_with_derivatives(coal_shearer_fmu, values, table, 0.2, list(COORDINATES), order=0)
    fmpys = simulate_fmu(GUIDED, HarmonicLoads(), 0.2, 1e-3, fmu=coal_shearer_fmu)
    for name in ("time",) + tuple(COORDINATES):
        assert np.array_equal(ours[name], fmpys[name]), name


def _interpolates(fmu) -> bool:
    return bool(read_model_description(str(fmu)).coSimulation.canInterpolateInputs)


def test_shearer_run_fmu_with_the_tables_derivatives_is_the_core_with_them(coal_shearer_fmu, reference):
    """The FMU handed the table's slopes equals the core stepper handed the same slopes (the
    same steps t_k+1 - t_k, bit for bit), and is within the bound of the continuous-load
    solution (the table's interpolant is O(H^2) off Eq. 8)."""
    if not _interpolates(coal_shearer_fmu):
        pytest.skip("this build's CoalShearer does not declare canInterpolateInputs yet (issue 20 item 1)")
    H = 1e-3
    fmu = simulate_fmu(GUIDED, HarmonicLoads(), T, H, fmu=coal_shearer_fmu, rk4_max_step=1e-3,
                       input_derivatives=True)
    q = np.stack([fmu[name] for name in COORDINATES], axis=-1)
    table = input_table(HarmonicLoads(), T, H)
    slopes = table_derivatives(table)
    stepper, times = HeldInputStepper(GUIDED, None, 1e-3), table["time"]
    core = [stepper.x[:5]]
    for k in range(table.size - 1):
        stepper.step(times[k], times[k + 1] - times[k], [table[f"f{i}"][k] for i in range(1, 5)],
                     load_derivatives=[slopes[k]])
        core.append(stepper.x[:5])
    assert np.array_equal(q, np.array(core))
    error = range_error(q, reference[::round(H / FINE)])
    print(f"FMU with the table's derivatives, 10 s at 1 ms: error / range {error}")
    assert np.all(error <= BOUND), error


# -- the SSP system in our master (libcosim, ecos: no derivatives) ------------------------------

@pytest.fixture(scope="module")
def guided_ssp(tmp_path_factory, coal_shearer_fmu):
    from shearer_host.build import build
    from shearer_host.ssp import shearer_with_cutting_load, write_ssp
    folder = tmp_path_factory.mktemp("derivatives")
    build("CuttingLoad", folder)
    system = shearer_with_cutting_load(GUIDED, "ShearerWithCuttingLoadGuided")
    return write_ssp(system, folder / "ShearerWithCuttingLoadGuided.ssp", folder,
                     {"CoalShearer": coal_shearer_fmu})


def _hands_on(ssp_path) -> bool:
    """Whether the system's FMUs declare both sides (a source with maxOutputDerivativeOrder
    >= 1 into a shearer that canInterpolateInputs) in this build."""
    import zipfile
    import io
    with zipfile.ZipFile(ssp_path) as archive:
        mds = {name: read_model_description(io.BytesIO(archive.read(f"resources/{name}.fmu")))
               for name in ("CuttingLoad", "CoalShearer")}
    return mds["CuttingLoad"].coSimulation.maxOutputDerivativeOrder >= 1 and \
        mds["CoalShearer"].coSimulation.canInterpolateInputs


def test_the_guided_ssp_system_with_derivatives_is_second_order_and_within_the_bound(guided_ssp, reference):
    if not _hands_on(guided_ssp):
        pytest.skip("this build's FMUs do not declare maxOutputDerivativeOrder (CuttingLoad through the shim) "
                    "and canInterpolateInputs (CoalShearer) yet (issue 20 items 1, 2)")
    record = [f"shearer.{name}" for name in COORDINATES]
    jobs = {(H, d): ("fmpy_master", (guided_ssp, T, H, record), {"input_derivatives": d})
            for H in STEPS for d in (1,)}
    jobs[1e-3, 0] = ("fmpy_master", (guided_ssp, T, 1e-3, record), {"input_derivatives": 0})
    runs = {key: np.stack([run[name] for name in record], axis=-1) for key, run in run_parallel(jobs).items()}
    errors = _errors({H: runs[H, 1] for H in STEPS}, reference)
    print(f"ShearerWithCuttingLoadGuided with derivatives, error / range: {errors}")
    assert np.all(errors[1e-3] <= BOUND), errors[1e-3]
    assert min(observed_orders(STEPS, [max(errors[H]) for H in STEPS])) >= MIN_ORDER
    # held, the system is the held core coupling (2.3e-3); with derivatives the core's to round-off
    assert max(range_error(runs[1e-3, 0], reference[::20])) == pytest.approx(HELD, rel=0.05)
    core = jacobi_run(1e-3, T, derivatives=1, params=GUIDED, backend=None)
    print("SSP vs core:", np.max(np.abs(runs[1e-3, 1] - core)) / np.max(np.abs(core)))
    assert np.max(np.abs(runs[1e-3, 1] - core)) <= 1e-13 * np.max(np.abs(core))   # measured 4.1e-15


# -- the FMI 3.0 FMU: the same interpolant through intermediate update ------------------------------

def test_shearer_run_gives_an_fmi3_fmu_the_interpolant_through_intermediate_update(native_fmi3_fmu,
                                                                                  native_shearer_fmu, reference):
    """FMI 3.0 has no input derivatives: shearer_host.run sets f1..f4 to the table's interpolant
    at each intermediate update instead. The FMI 3.0 FMU then gives the FMI 2.0 FMU's run with
    the table's derivatives to round-off (time - t_k against the FMU's own tau), within the
    bound of the continuous-load solution; held, it is not."""
    H = 1e-3
    runs = {name: simulate_fmu(GUIDED, HarmonicLoads(), T, H, fmu=fmu, rk4_max_step=1e-3, input_derivatives=d)
            for name, fmu, d in (("fmi3", native_fmi3_fmu, True), ("fmi2", native_shearer_fmu, True),
                                 ("fmi3 held", native_fmi3_fmu, False))}
    q = {name: np.stack([run[name_] for name_ in COORDINATES], axis=-1) for name, run in runs.items()}
    scale = np.ptp(q["fmi2"], axis=0)
    twin = np.max(np.abs(q["fmi3"] - q["fmi2"]) / scale)
    assert twin <= 1e-12, twin
    error = range_error(q["fmi3"], reference[::round(H / FINE)])
    held = range_error(q["fmi3 held"], reference[::round(H / FINE)])
    print(f"FMI 3.0 FMU, the table's interpolant by intermediate update, 10 s at 1 ms: error / range "
          f"{np.max(error):.3g} (held {np.max(held):.3g}), from the FMI 2.0 FMU with the derivatives {twin:.3g}")
    assert np.all(error <= BOUND) and np.max(held) >= HELD / 2, (error, held)
