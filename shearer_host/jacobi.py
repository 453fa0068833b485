"""The hydraulic SSP's fixed-step Jacobi coupling done on shearer_core objects, without FMI.

What every engine does with ShearerWithHydraulics / ShearerWithSpringCylinders
(docs/cosimulation.md), written out once so that tests and bench/ can compare
the FMU systems with it and measure the coupling error cheaply: at each t_k the
shearer steps with the loads at t_k held and the cylinders' outputs at t_k on its
port (`shearer_core.hydraulics.PortReference`), the cylinders step with the shearer's strokes at t_k.

With `derivatives=1` or 2 the sources' output derivatives at t_k go along, as
the FMU masters hand them over (fmi2GetRealOutputDerivatives ->
fmi2SetRealInputDerivatives): the loads' (`HarmonicLoads.derivative`) and the
cylinders' F_cyl rates at fixed strokes (`CylinderStepper.F_cyl_rates`), up to
that order; the shearer extrapolates them over the step instead of holding.
"""
from __future__ import annotations

import math

import numpy as np

from shearer_core import HarmonicLoads, ShearerParams
from shearer_core.hydraulics import CylinderStepper, SpringDamper
from shearer_core.hydraulics import PortReference, strokes_of
from shearer_core.stepper import HeldInputStepper


def jacobi_run(H, t_end, law=None, *, impedance=True, backend="python", load_period=None, max_step=1e-3,
               derivatives=0, params=None):
    """Coordinates u, w, theta, phi1, phi2 at t_0..t_n, shape (n + 1, 5).

    law: None for the internal k3, c3, k4, c4, else a hydraulics law (SpringDamper,
    Chamber) for both cylinders (external hydraulics); impedance: hand K_cyl, C_cyl
    over (False: the force-only port). load_period: sample the paper's loads on that
    grid (s, a multiple of H) instead of at every t_k, so runs at different H see the
    same held loads and differ by the coupling alone. max_step: the largest RK4
    substep of the shearer and the cylinders (s). derivatives: 0 (held inputs), 1 or 2, the
    highest order of the sources' output derivatives handed on (not with load_period: a
    load held on a grid has none). params: ShearerParams (default the paper's).
    """
    params, loads = params or ShearerParams(), HarmonicLoads()
    if derivatives not in (0, 1, 2) or (derivatives and load_period is not None):
        raise ValueError(f"derivatives = {derivatives!r} must be 0, 1 or 2, and 0 with a load_period")
    orders = range(1, derivatives + 1)
    n = round(t_end / H)
    every = 1 if load_period is None else round(load_period / H)
    if abs(n * H - t_end) > 1e-9 * t_end or (load_period is not None and abs(every * H - load_period) > 1e-9 * H):
        raise ValueError(f"t_end = {t_end!r} s and load_period = {load_period!r} s must be whole numbers of "
                         f"H = {H!r} s")
    shearer = HeldInputStepper(params, None, max_step, external_hydraulics=law is not None, backend=backend)
    cylinders = [CylinderStepper(law or SpringDamper(), max_step=max_step) for _ in range(2)]
    port = PortReference(strokes_of(shearer.outputs))
    q = [shearer.x[:5]]
    for k in range(n):
        strokes = strokes_of(shearer.outputs)
        F = tuple(c.F_cyl for c in cylinders)
        K, C = (tuple(c.K_cyl for c in cylinders), tuple(c.C_cyl for c in cylinders)) if impedance \
            else ((0.0, 0.0), (0.0, 0.0))
        rates = {}
        if derivatives:
            rates = {"load_derivatives": [loads.derivative(k * H, order) for order in orders],
                     "F_cyl_derivatives": [[c.F_cyl_rates[order - 1] for c in cylinders] for order in orders]}
        port.step(shearer, k * H, H, loads((k - k % every) * H), F, K, C, **rates)
        for i, cylinder in enumerate(cylinders):
            cylinder.step(k * H, H, strokes[2 * i], strokes[2 * i + 1])
        q.append(shearer.x[:5])
    return np.array(q)


def continuous_reference(t_end, dt, params=None, *, every=1, backend="numba") -> np.ndarray:
    """Coordinates with the loads continuous in time (shearer_core.simulate: Eq. 8 at every
    RK4 stage), at dt (s), every `every`-th step kept: the answer a co-simulation that
    holds or extrapolates its loads over a step approaches, internal cylinders."""
    from shearer_core.simulation import simulate

    return simulate(params or ShearerParams(), HarmonicLoads(), t_end, dt, every=every, backend=backend).q


def coupling_error(coupled, reference) -> np.ndarray:
    """Largest deviation of each coordinate over the rows, relative to its peak in reference
    (both on the same time grid: subsample a finer run with [::m] first)."""
    coupled, reference = np.asarray(coupled), np.asarray(reference)
    return np.max(np.abs(coupled - reference), axis=0) / np.max(np.abs(reference), axis=0)


def range_error(coupled, reference) -> np.ndarray:
    """Largest deviation of each coordinate over the rows, relative to its range (max - min)
    in reference: issue 20's measure (held loads at 1 ms: 2.3e-3 on the guided preset)."""
    coupled, reference = np.asarray(coupled), np.asarray(reference)
    return np.max(np.abs(coupled - reference), axis=0) / np.ptp(reference, axis=0)


def observed_orders(steps, errors) -> list:
    """log(e_i / e_{i+1}) / log(H_i / H_{i+1}) between successive step sizes."""
    return [math.log(a / b) / math.log(h / g) for (h, a), (g, b) in zip(zip(steps, errors),
                                                                          zip(steps[1:], errors[1:]))]
