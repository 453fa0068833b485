"""The one-call doStep (shearer_core.dostep) and its compiled C twin (shearer_core/_dostep.c
through shearer_core.compiled): the same bits as the Python path over whole runs, every
status code reachable and turned into the message the checks that define it give."""
from __future__ import annotations

import ctypes
import importlib.util
import math

import numpy as np
import pytest

from shearer_core import HarmonicLoads, ShearerParams, backend, compiled, dostep
from shearer_core.stepper import HeldInputStepper, StepError

from dostep_engines import engines
from system_tools import c_compiler
from compare import assert_same_bits, same_bits

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="numba is not installed")
GUIDED = ShearerParams(k5=1e8, k6=1e8, c5=2e5, c6=2e5)
X0 = (0.004, -0.003, 0.002, 0.05, -0.04, 0.1, -0.05, 0.02, 0.3, -0.2)


def held_paper_loads(k, H=1e-3):
    return tuple(HarmonicLoads()(k * H))


def run(engine, params, steps, port=None, external=False, x0=None):
    """Outputs after every 1 ms doStep (rk4_max_step 1e-3), the paper's loads held over each step;
    port(stepper) -> (F_cyl, K_cyl, C_cyl) for the step about to start."""
    stepper = HeldInputStepper(params, x0, 1e-3, external_hydraulics=external, backend=engine)
    rows = [list(stepper.outputs)]
    for k in range(steps):
        stepper.step(k * 1e-3, 1e-3, held_paper_loads(k), *(port(stepper) if port else ()))
        rows.append(list(stepper.outputs))
    return np.array(rows)


def spring_port(params):
    """Mode-1 cylinders of the paper's k3, c3 through the impedance port."""
    s3, s4 = 10 + 2, 10 + 3
    s3_dot, s4_dot = 10 + 6, 10 + 7

    def port(stepper):
        out = stepper.outputs
        return ((-(params.k3 * out[s3] + params.c3 * out[s3_dot]) + 50.0,
                 -(params.k4 * out[s4] + params.c4 * out[s4_dot])),
                (-params.k3, -0.5 * params.k4), (-params.c3, -2.0 * params.c4))
    return port


# The pure-Python engine takes ~1.8 ms per doStep (its sin and cos are Python too): it runs the
# first 5 s of each case (one differing bit at any step would show; the angles, and so the sin/cos
# paths taken, already span most of their 30 s range: paper phi1 0.019 of 0.022 rad, theta all),
# and C and numba run all 30 s.
PYTHON_STEPS = 5_000


@pytest.mark.parametrize("case", ["paper", "guided", "impedance-port", "machine", "machine-impedance-port"])
def test_the_c_and_numba_do_step_equal_the_python_one_bit_for_bit_over_30_s(c_engine, case):
    """30 s of 1 ms doSteps with the paper's held loads: the paper's model, the guided traction
    element, and external cylinders through the impedance port (guided, spring cylinders); the
    machine preset held and through the port."""
    params = ShearerParams.preset("machine") if case.startswith("machine") else (
        ShearerParams() if case == "paper" else GUIDED)
    kwargs = dict(port=spring_port(params), external=True) if case.endswith("impedance-port") else {}
    runs = {name: run(engine, params, PYTHON_STEPS if name == "python" else 30_000, **kwargs)
            for name, engine in engines(c_engine).items()}
    reference = runs.pop("c")
    assert np.ptp(reference[:, 3]) > 1e-5            # the rocker moved
    for name, rows in runs.items():
        print(f"{case}: {name} vs c over {(len(rows) - 1) * 1e-3:g} s, "
              f"bit-identical: {same_bits(rows, reference[:len(rows)])}")
        assert_same_bits(rows, reference[:len(rows)], name)


def test_the_c_outputs_of_a_state_equal_the_python_ones(c_engine):
    rng = np.random.default_rng(4)
    python, work = backend.get("python"), backend.get("python").work()
    for external in (False, True):
        for _ in range(20):
            x = (np.array(X0) * rng.uniform(0.5, 1.5, 10)).tolist()
            inputs = rng.normal(0.0, [1e3] * 6 + [1e6, 1e3, 1e6, 1e3]).tolist()
            p = GUIDED.as_tuple()
            ours = [0.0] * dostep.N_OUTPUTS
            python.outputs(x, inputs, p, external, ours, work)
            theirs = c_engine.zeros(dostep.N_OUTPUTS)
            c_engine.outputs(c_engine.vector(x), c_engine.vector(inputs), c_engine.params(p), external, theirs)
            assert_same_bits(np.array(theirs[:]), np.array(ours), "outputs")
            if external:   # a step starting at x applies -F_cyl: that is what F_hyd reports
                assert ours[dostep._F_HYD:dostep._F_HYD + 2] == [-inputs[4], -inputs[5]]


# --- Status codes ---------------------------------------------------------------------

def raw_step(engine, x, inputs, params=ShearerParams(), external=True, H=1e-9):
    """(status, where, x after) of one engine.do_step call."""
    x_buf, where, out = engine.vector(x), engine.index(), engine.zeros(dostep.N_OUTPUTS)
    status = engine.do_step(x_buf, H, 1, engine.vector(inputs), engine.zeros(dostep.N_DERIVATIVES),
                            engine.params(params.as_tuple()), external, out, engine.work(), where)
    return status, int(where[0]), engine.tolist(x_buf)


@pytest.mark.parametrize("index", range(dostep.N_INPUTS))
@pytest.mark.parametrize("value, status, word", [
    (math.nan, dostep.INPUT_NOT_FINITE, "not finite"), (-math.inf, dostep.INPUT_NOT_FINITE, "not finite"),
    (1.5e12, dostep.INPUT_TOO_LARGE, "beyond any physical value")])
def test_every_input_code_is_reached_and_named_in_the_message(c_engine, index, value, status, word):
    inputs = [800.0, 800.0, 800.0, 800.0, 1e3, -1e3, -2e6, -1e3, -2e6, -1e3, 2e3, -1e3]
    inputs[index] = value
    for name, engine in engines(c_engine).items():
        assert raw_step(engine, X0, inputs)[:2] == (status, index), name
        assert raw_step(engine, X0, inputs)[2] == list(X0), name           # the state is untouched
        stepper = HeldInputStepper(ShearerParams(), X0, 1e-3, external_hydraulics=True, backend=engine)
        with pytest.raises(StepError) as refused:
            stepper.step(0.0, 1e-3, inputs[0:4], inputs[4:6], inputs[6:10:2], inputs[7:10:2], tau_arm=inputs[10:12])
        message = str(refused.value)
        assert f"input {dostep.INPUTS[index]} = " in message and word in message, (name, message)
        assert stepper.x == list(X0) and stepper.time == 0.0


def test_port_inputs_are_not_checked_with_the_internal_hydraulics(c_engine):
    """The hydraulic port's inputs are not read without external hydraulics; the arm torques are."""
    for name, engine in engines(c_engine).items():
        status, _, x = raw_step(engine, X0, [800.0] * 4 + [math.nan] * 6 + [0.0, 0.0], external=False)
        assert status == dostep.OK and x != list(X0), name
        for arm in (dostep.ARM, dostep.ARM + 1):
            inputs = [800.0] * 4 + [math.nan] * 6 + [0.0, 0.0]
            inputs[arm] = math.nan
            assert raw_step(engine, X0, inputs, external=False)[:2] == (dostep.INPUT_NOT_FINITE, arm), name


def walking_unit_2_shortened_to(fraction, theta=-0.02, p=ShearerParams()):
    dx = p.R * math.cos(theta) + p.H / 2 * math.sin(theta) - p.R
    dy = p.R * math.sin(theta) - p.H / 2 * math.cos(theta) + p.H / 2
    return [-dx, -dy - (1 - fraction) * p.h, theta, 0.0, 0.0]


# (code, state, params, words the message must hold): one refused state per check reachable
# through a real step (a non-finite value spreads to all ten by the end of a step: code 0).
REFUSED = [
    (0, [math.nan] + [0.0] * 9, ShearerParams(), ("state u = nan", "not finite")),
    (10, [0, 0, 0.8, 0, 0] + [0.0] * 5, ShearerParams(), ("theta", "45")),
    (11, [0, 0, 0, math.radians(31), 0] + [0.0] * 5, ShearerParams(), ("rocker 1", "phi1")),
    (12, [0, 0, 0, 0, -math.radians(121)] + [0.0] * 5, ShearerParams(), ("rocker 2", "phi2")),
    (13, [0, -0.95 * 0.05, 0, 0, 0] + [0.0] * 5, ShearerParams(), ("walking unit 1",)),
    (14, walking_unit_2_shortened_to(0.05) + [0.0] * 5, ShearerParams(), ("walking unit 2",)),
    (15, [0, 0, 0, -math.asin(0.1), 0] + [0.0] * 5, ShearerParams(R1=1.0, b1=0.1), ("cylinder 1",)),
    (16, [0, 0, 0, 0, -math.asin(0.1)] + [0.0] * 5, ShearerParams(R2=1.0, b2=0.1), ("cylinder 2",)),
    (17, [0.0] * 5 + [150, 0, 0, 0, 0], ShearerParams(), ("u_dot",)),
    (18, [0.0] * 5 + [0, -150, 0, 0, 0], ShearerParams(), ("w_dot",)),
    (19, [0.0] * 5 + [0, 0, 2e3, 0, 0], ShearerParams(), ("theta_dot",)),
    (20, [0.0] * 5 + [0, 0, 0, 2e3, 0], ShearerParams(), ("phi1_dot",)),
    (21, [0.0] * 5 + [0, 0, 0, 0, -2e3], ShearerParams(), ("phi2_dot",)),
]


@pytest.mark.parametrize("code, x, params, words", REFUSED, ids=[str(case[0]) for case in REFUSED])
def test_every_reachable_state_code_is_reached_and_gives_the_state_problem_message(c_engine, code, x, params,
                                                                                    words):
    for name, engine in engines(c_engine).items():
        status, where, after = raw_step(engine, x, [0.0] * dostep.N_INPUTS, params)
        assert (status, where) == (dostep.STATE_REFUSED, code), name
        assert after[1:] == x[1:] and (after[0] == x[0] or math.isnan(x[0])), name
        stepper = HeldInputStepper(params, None, 1e-3, backend=engine)
        stepper.set_state({"x": x, "time": 0.0, "last_substeps": 0, "applied_F_cyl": [0.0, 0.0]})
        with pytest.raises(StepError) as refused:
            stepper.step(0.0, 1e-9, (0.0,) * 4)
        message = str(refused.value)
        assert message.startswith("step from t = 0.0 s by 1e-09 s refused, it would give "), (name, message)
        for word in words:
            assert word in message, (name, message)
        assert all(a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(stepper.x, x))


STATE_CODE_WRAPPER = """
#include "_dostep.c"
long test_state_code(const double *x, const double *p, double *obs) { return state_code(x, p, obs); }
"""


@pytest.fixture(scope="module")
def c_state_code(tmp_path_factory):
    """The C state check itself (static in _dostep.c), through a wrapper that includes the file."""
    cc = c_compiler("the C state check is not tested")
    directory = tmp_path_factory.mktemp("state_code")
    (directory / "wrapper.c").write_text(STATE_CODE_WRAPPER)
    library = compiled.compile_shared(directory / "wrapper.c", directory / "wrapper.so", cc,
                                      include=[compiled.SOURCE.parent])
    function = ctypes.CDLL(str(library)).test_state_code
    function.argtypes = [ctypes.POINTER(ctypes.c_double)] * 3
    function.restype = ctypes.c_long
    return function


@pytest.mark.parametrize("code", range(len(dostep.STATE_CHECKS)))
def test_every_state_code_of_the_check_itself_python_and_c(c_state_code, code):
    """Codes 1..9 (a single non-finite value) are not reachable through a step: the check itself."""
    cases = {c: (x, p) for c, x, p, _ in REFUSED}
    if code < dostep.N_STATES:
        x, params = list(X0), ShearerParams()
        x[code] = math.inf if code % 2 else math.nan
    else:
        x, params = cases[code]
    p = params.as_tuple()
    obs = [0.0] * dostep.N_OBSERVABLES
    assert dostep.state_code(x, p, obs) == code
    buffers = [(ctypes.c_double * len(v))(*v) for v in (x, p, obs)]
    assert c_state_code(*buffers) == code
    good = (ctypes.c_double * 10)(*X0)
    assert dostep.state_code(list(X0), p, obs) == c_state_code(good, buffers[1], buffers[2]) == -1


def test_the_stepper_runs_the_engine_it_was_given(c_engine):
    assert HeldInputStepper(ShearerParams(), backend=c_engine).backend == "c"
    assert HeldInputStepper(ShearerParams(), backend="python").backend == "python"


def test_build_says_when_there_is_no_compiler(monkeypatch, tmp_path):
    monkeypatch.setattr(compiled, "compiler", lambda: None)
    with pytest.raises(compiled.CompilerUnavailable, match="no C compiler"):
        compiled.build(tmp_path)
    with pytest.raises(RuntimeError, match="failed"):
        compiled.build(tmp_path, cc="false")


# -- the decisions around a step, defined once in dostep.py and printed as C (the native FMU calls them) --

def _c_function(c_engine, name, restype, *argtypes):
    function = c_engine._lib[name]
    function.argtypes, function.restype = list(argtypes), restype
    return function


def _doubles(values):
    return (ctypes.c_double * len(values))(*values)


def test_check_state_decides_as_the_python_one_for_every_refused_state(c_engine):
    check = _c_function(c_engine, "shearer_check_state", ctypes.c_int, *[ctypes.POINTER(ctypes.c_double)] * 2,
                        ctypes.c_int, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long))
    cases = [(list(X0), ShearerParams())] + [(x, params) for _, x, params, _ in REFUSED]
    cases += [([0.0] * 9 + [value], ShearerParams()) for value in (math.nan, math.inf, 1e308)]
    codes = set()
    for x, params in cases:
        for external in (False, True):
            where, c_where = [-1], ctypes.c_long(-1)
            python = dostep.check_state(x, params.as_tuple(), external, backend.get("python").work(), where)
            c = check(_doubles(x), _doubles(params.as_tuple()), int(external), _doubles([0.0] * dostep.WORK_SIZE),
                      ctypes.byref(c_where))
            assert (c, c_where.value if c else -1) == (python, where[0] if python else -1), (x, external)
            codes.add(where[0] if python else -1)
    assert codes == {-1, dostep.N_STATES - 1} | {code for code, *_ in REFUSED}   # every check, and a good state


def test_substep_count_is_the_same_in_c_including_its_limits(c_engine):
    count = _c_function(c_engine, "shearer_substep_count", ctypes.c_long, ctypes.c_double, ctypes.c_double)
    limit = dostep.MAX_SUBSTEPS
    cases = [(1e-3, 1e-4), (3e-3, 3e-4), (1e-3, 1e-3), (1e-5, 1e-3), (5e-324, 1e-3), (limit * 1e-3, 1e-3),
             (limit * 1e-3 * (1 + 1e-11), 1e-3), (1e300, 1e-12), (1.7976931348623157e308, 1e-12), (math.inf, 1.0)]
    rng = np.random.default_rng(17)
    cases += [(10.0 ** rng.uniform(-8, 3), 10.0 ** rng.uniform(-12, 0)) for _ in range(2000)]
    counts = [dostep.substep_count(H, h) for H, h in cases]
    assert [count(H, h) for H, h in cases] == counts
    assert counts[:10] == [10, 10, 1, 1, 1, limit, 0, 0, 0, 0] and len(set(counts)) > 100


def test_the_port_is_referred_as_the_python_does_bit_for_bit(c_engine):
    refer = _c_function(c_engine, "shearer_refer_port", None, *[ctypes.POINTER(ctypes.c_double)] * 3)
    following = _c_function(c_engine, "shearer_next_reference", None, ctypes.POINTER(ctypes.c_double),
                            ctypes.c_double, ctypes.POINTER(ctypes.c_double))
    strokes_of = _c_function(c_engine, "shearer_port_strokes", None, *[ctypes.POINTER(ctypes.c_double)] * 2)
    rng = np.random.default_rng(18)
    moved = 0
    for k in range(500):
        inputs = list(rng.normal(0.0, 1e6, dostep.N_INPUTS))
        if k % 5 == 0:   # an unusable F, K or C: nothing is moved, for the doStep to refuse it by name
            inputs[dostep.PORT_SLOTS[k % 3][k % 2]] = [math.nan, math.inf, 2e12][k % 3]
        outputs, reference, H = list(rng.normal(0.0, 1e-2, dostep.N_OUTPUTS)), list(rng.normal(0.0, 1e-2, 4)), 1e-3
        strokes = [0.0] * 4
        dostep.port_strokes(outputs, strokes)
        c_strokes = _doubles([0.0] * 4)
        strokes_of(_doubles(outputs), c_strokes)
        assert_same_bits(np.array(list(c_strokes)), np.array(strokes), "port_strokes")
        python, c = list(inputs), _doubles(inputs)
        dostep.refer_port(python, strokes, reference)
        refer(c, _doubles(strokes), _doubles(reference))
        assert_same_bits(np.array(list(c)), np.array(python), "refer_port")
        moved += python != inputs
        c_reference = _doubles(reference)
        dostep.next_reference(strokes, H, reference)
        following(_doubles(strokes), H, c_reference)
        assert_same_bits(np.array(list(c_reference)), np.array(reference), "next_reference")
    assert moved == 400   # every usable port was moved, no unusable one


def test_the_time_check_is_the_same_in_c(c_engine):
    matches = _c_function(c_engine, "shearer_time_matches", ctypes.c_int, ctypes.c_double, ctypes.c_double)
    cases = [(0.0, 0.0), (1e-9, 0.0), (1.1e-9, 0.0), (100.0, 100.0 + 1e-7), (100.0, 100.0 + 1.1e-7),
             (math.nan, 0.0), (math.inf, 1.0), (1e308, -1e308), (-0.0, 0.0)]
    answers = [dostep.time_matches(t, model_time) for t, model_time in cases]
    assert [bool(matches(t, model_time)) for t, model_time in cases] == answers
    assert answers == [True, True, False, True, False, False, False, False, True]
