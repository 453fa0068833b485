"""The hydraulic SSP against shearer_core: the FMUs and the master implement exactly the
documented Jacobi coupling, and mode 1 converges to the internal k3, c3 model with first order."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim_tools import COORDINATES, build_all, coupling_error, jacobi_run, run_parallel
from shearer_core import ShearerParams
from shearer_core.hydraulics import Chamber, SpringDamper

T = 1.0       # s: long enough to see the coupling error, short of the model's sensitive regime
STEPS = (1e-3, 5e-4)
SHEARER = [f"shearer.{n}" for n in COORDINATES]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    paths = build_all(tmp_path_factory.mktemp("coupling"))
    jobs = {}
    for H in STEPS:
        jobs["mode1", H] = ("fmpy_master", (paths["ShearerWithHydraulicsMode1"], T, H, SHEARER), {})
        jobs["internal", H] = ("fmpy_master", (paths["ShearerWithCuttingLoad"], T, H, SHEARER), {})
    jobs["mode2", STEPS[0]] = ("fmpy_master", (paths["ShearerWithHydraulics"], T, STEPS[0], SHEARER), {})
    return {key: np.column_stack([run[n] for n in SHEARER]) for key, run in run_parallel(jobs).items()}


@pytest.mark.parametrize("mode, law", [("mode1", SpringDamper(ShearerParams().k3, ShearerParams().c3)),
                                       ("mode2", Chamber())])
def test_cosimulation_is_the_core_jacobi_coupling(runs, mode, law):
    """The FMUs in the SSP equal shearer_core's HeldInputStepper and CylinderStepper coupled
    by hand: loads at t_k held, strokes at t_k in, cylinder forces at t_k out."""
    H = STEPS[0]
    assert coupling_error(runs[mode, H], jacobi_run(H, T, law)) < 1e-9


def test_mode1_cosimulation_converges_to_the_internal_model_with_first_order(runs):
    errors = [coupling_error(runs["mode1", H], runs["internal", H]) for H in STEPS]
    order = math.log(errors[0] / errors[1]) / math.log(STEPS[0] / STEPS[1])
    assert 0.9 < order < 1.3, (errors, order)
    assert errors[1] < errors[0] < 0.2

