"""The hydraulic SSPs against shearer_core: the FMUs and the master implement exactly the
documented Jacobi coupling; the force-only port converges to the internal k3, c3 model with
first order, the impedance port makes mode 2 accurate at 1 ms; and the fmpy master gives a
cylinder without K, C outputs the impedance port by differences through its state."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim_tools import COORDINATES, build_all, coupling_error, jacobi_run, run_parallel
from shearer_core import ShearerParams
from shearer_core.hydraulics import Chamber, SpringDamper
from shearer_host import engines, jacobi
from shearer_host.engines import FOREIGN_CYLINDERS

T = 1.0       # s: long enough to see the coupling error, short of the model's sensitive regime
H = 1e-3
STEPS = (1e-3, 5e-4)
SHEARER = [f"shearer.{n}" for n in COORDINATES]
# a foreign cylinder's K, C by differences against the connected outputs (measured 6e-8)
DIFFERENCES_AGREE = 1e-6
# the run with K, C by directional derivatives against the run by differences (measured 1.1e-8)
DIRECTIONAL_AGREE = 1e-7


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    paths = build_all(tmp_path_factory.mktemp("coupling"))
    jobs = {}
    for h in STEPS:
        jobs["mode1 force-only", h] = ("fmpy_master", (paths["ShearerWithSpringCylindersForceOnly"], T, h, SHEARER), {})
        jobs["internal", h] = ("fmpy_master", (paths["ShearerWithCuttingLoad"], T, h, SHEARER), {})
    jobs["mode1", H] = ("fmpy_master", (paths["ShearerWithSpringCylinders"], T, H, SHEARER), {})
    jobs["mode2", H] = ("fmpy_master", (paths["ShearerWithHydraulics"], T, H, SHEARER), {})
    jobs["mode2", H / 16] = ("fmpy_master", (paths["ShearerWithHydraulics"], T, H / 16, SHEARER), {})
    jobs["mode2 force-only", H] = ("fmpy_master", (paths["ShearerWithHydraulicsForceOnly"], T, H, SHEARER), {})
    jobs["mode2 differences", H] = ("fmpy_master", (paths["ShearerWithHydraulicsForceOnly"], T, H, SHEARER),
                                    {"foreign_impedance": FOREIGN_CYLINDERS, "estimate": "differences"})
    jobs["mode2 directional", H] = ("fmpy_master", (paths["ShearerWithHydraulicsForceOnly"], T, H, SHEARER),
                                    {"foreign_impedance": FOREIGN_CYLINDERS, "estimate": "directional"})
    jobs = {key: (runner, args, {"input_derivatives": 0, **options})   # held: jacobi_run's default
            for key, (runner, args, options) in jobs.items()}
    for mode, system in (("mode1", "ShearerWithSpringCylinders"), ("mode2", "ShearerWithHydraulics"),
                         ("mode2 force-only", "ShearerWithHydraulicsForceOnly")):
        jobs[mode + " derivatives", H] = ("fmpy_master", (paths[system], T, H, SHEARER), {})   # orders 1, 2
    results = {key: np.column_stack([run[n] for n in SHEARER]) for key, run in run_parallel(jobs).items()}
    return {**results, "paths": paths}


@pytest.mark.parametrize("mode, law, impedance", [
    ("mode1", SpringDamper(ShearerParams().k3, ShearerParams().c3), True),
    ("mode1 force-only", SpringDamper(ShearerParams().k3, ShearerParams().c3), False),
    ("mode2", Chamber(), True), ("mode2 force-only", Chamber(), False)])
def test_cosimulation_is_the_core_jacobi_coupling(runs, mode, law, impedance):
    """The FMUs in the SSP equal shearer_core's HeldInputStepper and CylinderStepper coupled
    by hand (shearer_host.jacobi): loads at t_k held, strokes at t_k in, the cylinders'
    outputs at t_k on the port, referred to where they were evaluated."""
    # round-off: measured 5e-15 to 1.8e-14 (mode 1 with the impedance port)
    assert coupling_error(runs[mode, H], jacobi_run(H, T, law, impedance=impedance)) < 1e-13


@pytest.mark.parametrize("mode, law, impedance", [
    ("mode1", SpringDamper(ShearerParams().k3, ShearerParams().c3), True),
    ("mode2", Chamber(), True), ("mode2 force-only", Chamber(), False)])
def test_cosimulation_with_derivatives_is_the_core_coupling_with_them(runs, mode, law, impedance):
    """With the master's default hand-on of output derivatives (orders 1 and 2: the loads'
    from CuttingLoad, F_cyl's at fixed strokes from HydraulicCylinder, through the shim) the
    FMUs equal jacobi_run(derivatives=2), and differ from the held run."""
    core = jacobi_run(H, T, law, impedance=impedance, derivatives=2)
    error = coupling_error(runs[mode + " derivatives", H], core)
    print(f"{mode} with derivatives against the core: {error:.2g}")
    assert error < 1e-13
    assert coupling_error(runs[mode, H], core) > 1e-4


def test_force_only_cosimulation_converges_to_the_internal_model_with_first_order(runs):
    errors = [coupling_error(runs["mode1 force-only", h], runs["internal", h]) for h in STEPS]
    order = math.log(errors[0] / errors[1]) / math.log(STEPS[0] / STEPS[1])
    assert 0.9 < order < 1.3, (errors, order)
    assert errors[1] < errors[0] < 0.2


def test_impedance_port_makes_mode2_at_1ms_agree_with_a_run_at_h_over_16_within_1_percent(runs):
    """The issue's criterion, on the FMU system as shipped (loads held at each t_k): at most
    1 % on every coordinate over 1 s. What remains at 1 ms is mostly the loads' hold, which
    the internal cylinders see as well; the force-only port is ~12 % off."""
    reference = runs["mode2", H / 16][::16]
    impedance = jacobi.coupling_error(runs["mode2", H], reference)
    force_only = jacobi.coupling_error(runs["mode2 force-only", H], reference)
    internal_hold = jacobi.coupling_error(jacobi_run(H, T), jacobi_run(H / 16, T, backend="numba")[::16])
    print("mode 2 at 1 ms against H/16, impedance: " + " ".join(f"{e:.2g}" for e in impedance)
          + "; force-only: " + " ".join(f"{e:.2g}" for e in force_only)
          + "; internal cylinders, the loads' hold alone: " + " ".join(f"{e:.2g}" for e in internal_hold))
    assert np.all(impedance <= 1e-2), impedance
    assert np.max(force_only) > 5e-2
    assert np.max(impedance) < 1.2 * np.max(internal_hold)   # the hydraulic coupling adds little


def test_fmpy_master_gives_a_foreign_cylinder_the_port_by_differences(runs):
    """HydraulicCylinder treated as foreign (K_cyl, C_cyl unconnected): the master's estimate
    through fmi2GetFMUstate / fmi2SetFMUstate gives the run with K, C connected, within
    DIFFERENCES_AGREE of each coordinate's peak, and not the force-only one."""
    estimated = jacobi.coupling_error(runs["mode2 differences", H], runs["mode2", H])
    print("differences against connected K, C: " + " ".join(f"{e:.2g}" for e in estimated))
    assert np.all(estimated < DIFFERENCES_AGREE), estimated
    assert coupling_error(runs["mode2 force-only", H], runs["mode2", H]) > 1e-2


def test_fmpy_master_gives_a_foreign_cylinder_the_port_by_its_directional_derivatives(runs):
    """The same foreign cylinder, K and C from its fmi2GetDirectionalDerivative (exact, at its
    state and inputs): the run equals the one by differences within DIRECTIONAL_AGREE (their
    accuracy) and the one with K, C connected within DIFFERENCES_AGREE."""
    directional = runs["mode2 directional", H]
    by_differences = jacobi.coupling_error(directional, runs["mode2 differences", H])
    connected = jacobi.coupling_error(directional, runs["mode2", H])
    print("directional against differences: " + " ".join(f"{e:.2g}" for e in by_differences)
          + "; against connected K, C: " + " ".join(f"{e:.2g}" for e in connected))
    assert np.all(by_differences < DIRECTIONAL_AGREE), by_differences
    assert np.all(connected < DIFFERENCES_AGREE), connected   # measured 5e-8
    assert np.max(by_differences) > 0   # two estimates, not one run twice
