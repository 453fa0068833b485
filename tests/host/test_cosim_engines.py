"""The same systems in four independent engines: fmpy (simulate_fmu, our Jacobi master,
fmpy.ssp), libcosim and ecos, each run in its own process."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim_tools import COORDINATES, ROOT, build_all, fmpy_input_run, relative_difference, run_parallel
from shearer_core import HarmonicLoads, ShearerParams
from shearer_host import ssp
from shearer_host.engines import ssd_parameters

T, DT = 1.0, 1e-3
N = round(T / DT)
TRACE = ROOT / "examples" / "traces" / "cutting_load_trace.csv"
HYDRAULIC = ("ShearerWithHydraulics", "ShearerWithSpringCylinders", "ShearerWithHydraulicsForceOnly")
SYSTEMS = ("ShearerWithCuttingLoad",) + HYDRAULIC
SHEARER = [f"shearer.{n}" for n in COORDINATES] + ["shearer.F_hyd1", "shearer.F_hyd2"]
LOADS = [f"cutting_load.f{i}" for i in range(1, 5)]
PORT = [f"{c}.{v}" for c in ("cylinder_left", "cylinder_right") for v in ("F_cyl", "K_cyl", "C_cyl")] + \
    ["cylinder_left.p"] + [f"shearer.{v}" for v in ("s3", "s3_dot", "s4", "s4_dot")]
RECORD = {"ShearerWithCuttingLoad": SHEARER + LOADS, **{system: SHEARER + LOADS + PORT for system in HYDRAULIC}}
# fmpy.ssp records connectors only, and the force-only system leaves K_cyl, C_cyl unconnected
RECORD["ShearerWithHydraulicsForceOnly"] = [n for n in RECORD["ShearerWithHydraulicsForceOnly"]
                                            if not n.endswith(("K_cyl", "C_cyl"))]
ENGINES = ("fmpy_master", "libcosim_ssp", "ecos_ssp")
# Engines that run the same FMUs agree to round-off, relative to each signal's peak: measured
# at most 6.8e-14 (libcosim against ecos, ShearerWithHydraulicsForceOnly), 1e-14 to 4e-14 elsewhere.
AGREE = 1e-13
# fmpy.ssp feeds 0 to every input during the first step (the loads are missing for one step):
# docs/cosimulation.md states that offset per system, and its proportionality to H, in figures
# that test_the_doc_states_fmpy_ssps_offset computes.
DOC = " ".join((ROOT / "docs" / "cosimulation.md").read_text().split())   # lines joined
OFFSET_STEPS = (2e-3, 5e-4)   # besides DT, for the cutting-load system


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    return build_all(tmp_path_factory.mktemp("cosim"))


@pytest.fixture(scope="module")
def runs(paths):
    t = np.arange(N + 1) * DT
    loads = HarmonicLoads()(t)
    single = {"start_values": {"alpha2": math.radians(45), "c3": 1500.0},
              "inputs": {f"f{j + 1}": loads[:, j].tolist() for j in range(4)}}
    jobs = {("fmu", e): (e, (paths["CoalShearer"], T, DT, COORDINATES + ["F_hyd1"]), single)
            for e in ("fmpy_fmu", "libcosim_fmu", "ecos_fmu")}
    for system in SYSTEMS:
        for engine in ENGINES + ("fmpy_ssp",):
            jobs[system, engine] = (engine, (paths[system], T, DT, RECORD[system]), {})
        jobs[system, "zero_first_step"] = ("fmpy_master", (paths[system], T, DT, RECORD[system]),
                                           {"zero_first_step": True})
    for h in OFFSET_STEPS:
        for key, options in (("fmpy_master", {}), ("zero_first_step", {"zero_first_step": True})):
            jobs["ShearerWithCuttingLoad", key, h] = ("fmpy_master", (paths["ShearerWithCuttingLoad"], T, h, SHEARER[:5]),
                                                     options)
    jobs["ShearerWithSpringCylindersForceOnly", "fmpy_master"] = (
        "fmpy_master", (paths["ShearerWithSpringCylindersForceOnly"], T, DT, SHEARER), {})
    jobs["trace", "fmpy_master"] = ("fmpy_master", (paths["ShearerWithCuttingLoad"], T, DT, SHEARER),
                                    {"parameters": {"cutting_load.trace_file": str(TRACE)}})
    trace = f"TraceLoads.from_csv({str(TRACE)!r})"
    jobs["trace", "input"] = (fmpy_input_run, (paths["CoalShearer"], trace, T, DT), {})
    jobs["harmonic", "input"] = (fmpy_input_run, (paths["CoalShearer"], "HarmonicLoads()", T, DT), {})
    guided = GUIDED_RECORD + ["shearer.F_trac1", "shearer.F_trac2"]
    for engine in ("fmpy_master", "libcosim_ssp"):
        jobs["guided", engine] = (engine, (paths["ShearerWithCuttingLoadGuided"], T, DT, guided), {})
    four = {name: getattr(ShearerParams.guided(), name) for name in ("k5", "k6", "c5", "c6")}
    jobs["guided", "fmpy_fmu"] = ("fmpy_fmu", (paths["CoalShearer"], T, DT, [n[8:] for n in guided]),
                                  {"start_values": four, "inputs": single["inputs"]})
    # our master holds the inputs here, as libcosim, ecos and fmpy do: none of them hands on
    # output derivatives (docs/cosimulation.md; tests/host/test_loads_between_steps.py runs them)
    jobs = {key: (runner, args, {"input_derivatives": 0, **options}) if runner == "fmpy_master"
            else (runner, args, options) for key, (runner, args, options) in jobs.items()}
    return run_parallel(jobs)


GUIDED_RECORD = [f"shearer.{n}" for n in COORDINATES]


def _shearer(run, prefix="shearer."):
    return {name: run[prefix + name] for name in COORDINATES}


def _rows_at_steps(run):
    """A result without fmpy.ssp's missing t_0 row: rows 1..n."""
    return {k: v[1:] for k, v in run.items()}


def test_every_engine_steps_on_the_same_communication_points(runs):
    for key, run in runs.items():
        if len(key) == 3:          # the runs at OFFSET_STEPS
            h = key[2]
            assert run["time"] == pytest.approx([k * h for k in range(round(T / h) + 1)], abs=1e-12), key
        elif key[1] == "fmpy_ssp":
            assert run["time"] == pytest.approx([(k + 1) * DT for k in range(N)], abs=1e-12), key
        else:
            assert run["time"] == pytest.approx([k * DT for k in range(N + 1)], abs=1e-12), key


def test_engines_run_the_shearer_fmu_alone_identically(runs):
    fmpy = runs["fmu", "fmpy_fmu"]
    names = COORDINATES + ["F_hyd1"]
    for engine in ("libcosim_fmu", "ecos_fmu"):
        assert relative_difference(runs["fmu", engine], fmpy, names) < AGREE, engine
    # the start values took effect (alpha2 = 45 deg, c3 = 1500 instead of the paper's)
    assert relative_difference(fmpy, runs["harmonic", "input"], names) > 1e-2


@pytest.mark.parametrize("engine", ENGINES)
def test_cutting_load_cosimulation_equals_the_shearer_fed_input_arrays(runs, engine):
    """The load FMU's output at t_k is f(t_k), held by the shearer over the step: exactly what
    fmpy does with an input table sampled at the communication points."""
    run = runs["ShearerWithCuttingLoad", engine]
    reference = runs["harmonic", "input"]
    assert relative_difference(_shearer(run), reference, COORDINATES) < AGREE
    t = np.arange(N + 1) * DT
    eq8 = [[800 + 500 * math.sin(6 * tk + beta) for beta in (0, math.pi / 2, 0, math.pi / 2)] for tk in t]
    assert np.allclose(np.column_stack([run[name] for name in LOADS]), eq8, rtol=1e-13, atol=0)


def test_recorded_trace_cosimulation_equals_the_trace_as_fmpy_input(runs):
    run, reference = runs["trace", "fmpy_master"], runs["trace", "input"]
    assert relative_difference(_shearer(run), reference, COORDINATES) < AGREE
    assert relative_difference(_shearer(run), runs["harmonic", "input"], COORDINATES) > 1e-2


@pytest.mark.parametrize("system", SYSTEMS)
def test_libcosim_and_ecos_agree_with_the_fmpy_master(runs, system):
    master = runs[system, "fmpy_master"]
    names = [n for n in RECORD[system] if n != "shearer.F_hyd1" or system != "ShearerWithCuttingLoad"]
    for engine in ("libcosim_ssp", "ecos_ssp"):
        assert relative_difference(runs[system, engine], master, names) < AGREE, engine
    assert relative_difference(runs[system, "libcosim_ssp"], runs[system, "ecos_ssp"], names) < AGREE


@pytest.mark.parametrize("system", SYSTEMS)
def test_fmpy_ssp_differs_only_by_its_zero_first_step(runs, system):
    """fmpy.ssp equals the Jacobi master when that master zeroes every input in step 0; the
    missing first-step loads are its whole offset from the other engines."""
    fmpy_ssp, names = runs[system, "fmpy_ssp"], RECORD[system]
    zeroed = _rows_at_steps(runs[system, "zero_first_step"])
    assert relative_difference(fmpy_ssp, zeroed, names) < AGREE
    offset = relative_difference(fmpy_ssp, _rows_at_steps(runs[system, "fmpy_master"]), SHEARER[:5])
    assert offset > 1e-4


def _percent(fraction):
    return f"{100 * fraction:.2g} %"


def test_the_doc_states_fmpy_ssps_offset(runs):
    """docs/cosimulation.md's figures for fmpy.ssp's offset from the other engines (worst
    coordinate, relative to its peak, over 1 s) are this run's, per system at 1 ms and for
    the cutting load at 2, 1 and 0.5 ms."""
    for system in SYSTEMS:
        offset = relative_difference(runs[system, "fmpy_ssp"], _rows_at_steps(runs[system, "fmpy_master"]), SHEARER[:5])
        assert f"{_percent(offset)} (`{system}`)" in DOC, (system, _percent(offset))
    system = "ShearerWithCuttingLoad"
    offsets = {DT: relative_difference(runs[system, "fmpy_ssp"], _rows_at_steps(runs[system, "fmpy_master"]),
                                       SHEARER[:5])}
    offsets.update({h: relative_difference(runs[system, "zero_first_step", h], runs[system, "fmpy_master", h],
                                           SHEARER[:5]) for h in OFFSET_STEPS})
    steps = sorted(offsets, reverse=True)
    stated = ", ".join(_percent(offsets[h]) for h in steps) + " at " + ", ".join(f"{h * 1e3:g}" for h in steps) + " ms"
    assert stated in DOC, stated


@pytest.mark.parametrize("engine", ENGINES)
def test_spring_cylinders_through_the_impedance_port_equal_the_internal_cylinders(runs, engine):
    """ShearerWithSpringCylinders (mode-1 cylinders bound to k3, c3, k4, c4, external
    hydraulics) equals the CoalShearer alone with its internal cylinders fed the same held
    loads, to round-off; the force-only connection of the same cylinders does not."""
    reference = runs["harmonic", "input"]
    run = runs["ShearerWithSpringCylinders", engine]
    errors = [relative_difference(_shearer(run), reference, [n]) for n in COORDINATES]
    print(engine, "ShearerWithSpringCylinders vs internal cylinders:", " ".join(f"{e:.2g}" for e in errors))
    assert max(errors) < AGREE
    force_only = runs["ShearerWithSpringCylindersForceOnly", "fmpy_master"]
    assert relative_difference(_shearer(force_only), reference, COORDINATES) > 1e-2


@pytest.mark.parametrize("engine", ENGINES + ("fmpy_ssp",))
def test_impedance_port_applies_the_cylinders_linearization_in_every_engine(runs, engine):
    """-shearer.F_hyd1 at t_{k+1} is the port's force at the end of step k: the cylinder's
    F_cyl + K_cyl (s - s_ref) + C_cyl (s_dot - s_dot_ref) at t_k's outputs, about the point
    it evaluated them, s_ref = s_{k-1} + H s_dot_{k-1}, s_dot_ref = s_dot_{k-1}."""
    run = {k: np.asarray(v) for k, v in runs["ShearerWithHydraulics", engine].items()}
    for j, side in ((1, "left"), (2, "right")):
        s, v = run[f"shearer.s{j + 2}"], run[f"shearer.s{j + 2}_dot"]
        F, K, C = (run[f"cylinder_{side}.{name}"] for name in ("F_cyl", "K_cyl", "C_cyl"))
        k = np.arange(1, len(s) - 1)        # row k: the step from row k's time (fmpy.ssp's rows start at t_1)
        expected = F[k] + K[k] * (s[k + 1] - (s[k - 1] + DT * v[k - 1])) + C[k] * (v[k + 1] - v[k - 1])
        applied = -run[f"shearer.F_hyd{j}"][k + 1]
        assert np.max(np.abs(applied - expected)) <= 1e-9 * np.max(np.abs(F))
        assert np.max(np.abs(applied - F[k])) > 1e-3 * np.max(np.abs(F))   # K and C did act
        assert np.all(K < -1e6) and np.all(C == -1000.0)


@pytest.mark.parametrize("engine", ENGINES + ("fmpy_ssp",))
def test_force_only_hydraulic_port_is_coupled_the_jacobi_way_in_every_engine(runs, engine):
    """Without the K, C connections (a cylinder FMU that has no such outputs): shearer.F_hyd1
    at t_{k+1} reports -F_cyl1 applied over step k, which must be the cylinder's output at
    t_k; it also shows external_hydraulics = true was bound (else F_hyd1 would be
    k3 s3 + c3 s3_dot)."""
    run = runs["ShearerWithHydraulicsForceOnly", engine]
    for j, side in ((1, "left"), (2, "right")):
        applied = -np.asarray(run[f"shearer.F_hyd{j}"][1:])
        given = np.asarray(run[f"cylinder_{side}.F_cyl"][:-1])
        if engine == "fmpy_ssp":       # its rows start at t_1, and step 0 got F_cyl = 0
            assert run[f"shearer.F_hyd{j}"][0] == 0.0
        assert np.max(np.abs(applied - given)) <= 1e-12 * np.max(np.abs(given))
        assert np.max(np.abs(given)) > 1e3


def test_guided_ssp_binds_exactly_the_four_traction_values(paths):
    from fmpy.ssp.ssd import read_ssd

    bound = {key: float(value) for key, (_, value) in ssd_parameters(read_ssd(str(paths["ShearerWithCuttingLoadGuided"]))).items()}
    guided = ShearerParams.guided()
    assert bound == {f"shearer.{n}": getattr(guided, n) for n in ("k5", "k6", "c5", "c6")}
    assert ssp.changed_parameters(ShearerParams()) == {}


@pytest.mark.parametrize("engine", ["fmpy_master", "libcosim_ssp"])
def test_guided_ssp_equals_the_shearer_fmu_run_with_the_four_start_values(runs, engine):
    """ShearerWithCuttingLoadGuided.ssp in two engines = CoalShearer.fmu alone, its
    k5, k6, c5, c6 start values set to the guided preset and fed Eq. 8 as input arrays."""
    run, alone = runs["guided", engine], runs["guided", "fmpy_fmu"]
    names = COORDINATES + ["F_trac1", "F_trac2"]
    assert relative_difference(_shearer(run) | {n: run[f"shearer.{n}"] for n in names[5:]}, alone, names) < AGREE
    # the bindings took effect: the held machine is not the paper's (whose F_trac is 0)
    assert relative_difference(_shearer(run), _shearer(runs["ShearerWithCuttingLoad", engine]), COORDINATES) > 0.5
    assert np.max(np.abs(alone["F_trac1"])) > 1e3
