"""`shearer modes --fmu`: equilibrium modes of any Model Exchange FMU (shearer_studies.fmu_modes).

- On the CoalShearer's state equations behind the ModelExchange interface (tests/me_standin.py,
  shearer_core alone): the equilibrium, eigenvalues and shapes equal `shearer modes`'
  (shearer_studies.analysis) to 1e-9, paper and guided, through directional derivatives; and
  with them hidden, through central differences, to the differences' own accuracy.
- On two independent FMUs, the Reference FMUs' VanDerPol (directional derivatives) and
  Dahlquist (none), built here with zig: their eigenvalues in closed form, through fmpy.
- The native CoalShearer's ME FMUs, FMI 2.0 and FMI 3.0 (the same instance code behind two
  fronts, read through two fmpy APIs): each equal to `shearer modes` to 1e-9 (measured
  7.7e-15 paper, 1.6e-15 guided), by differences to their accuracy (measured 2.3e-9,
  4.0e-9), and the command's table is `shearer modes`' own; the FMI 3.0 FMU's equilibrium
  and A are the FMI 2.0 FMU's bit for bit.
"""
from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

import reference_fmus
from me_standin import ShearerStandIn
from shearer_cli.cli import main
from shearer_core.model import COORDINATES
from shearer_core.params import ShearerParams
from shearer_host.model_exchange import ModelExchange, ModelExchangeError
from shearer_studies import analysis, fmu_modes

LOADS = (800.0,) * 4
SAME = 1e-9          # the bound, relative per eigenvalue (measured 8e-15 paper, 2e-15 guided)


def _reference(params, loads):
    q = analysis.find_equilibria(params, loads).q
    return q, analysis.modes(analysis.linearize(params, q, loads), params)


def _levers(params):
    return dict(zip(COORDINATES, analysis.levers(params)))


@pytest.mark.parametrize("preset", ["paper", "guided"])
def test_directional_modes_of_the_shearer_equations_equal_shearer_modes(preset):
    """Newton from rest reaches `find_equilibria`'s stable root; eigenvalues (hence ω_n, ζ,
    frequencies) and the lever-scaled shapes equal analysis.modes' to SAME."""
    params = ShearerParams.preset(preset)
    q, expected = _reference(params, LOADS)
    model = ShearerStandIn(params, LOADS)
    result = fmu_modes.fmu_modes(model, levers=_levers(params))
    assert result.linearization.method == "directional" and model.calls["directional"] > 0
    assert result.pairs == tuple((i, i + 5) for i in range(5))
    assert np.max(np.abs(result.equilibrium.x[:5] - q)) < 1e-12 and np.max(np.abs(result.equilibrium.x[5:])) < 1e-20
    assert [m.kind for m in result.modes] == [m.kind for m in expected]
    for got, want in zip(result.modes, expected):
        assert abs(got.eigenvalue - want.eigenvalue) <= SAME * abs(want.eigenvalue), (got, want)
        assert abs(got.frequency_hz - want.frequency_hz) <= SAME * want.frequency_hz
        assert got.dominant == want.dominant
        assert np.max(np.abs(got.shape - want.shape)) < SAME


@pytest.mark.parametrize("preset", ["paper", "guided"])
def test_differences_agree_with_the_directional_modes_to_their_accuracy(preset):
    """Directional derivatives hidden: A by central differences; each eigenvalue within
    error x max |A| of the exact one (first-order perturbation of a well-conditioned
    eigenproblem; measured 4e-7 relative paper, 7e-10 guided, error 6e-8 and 2e-9)."""
    params = ShearerParams.preset(preset)
    exact = fmu_modes.fmu_modes(ShearerStandIn(params, LOADS), levers=_levers(params))
    model = ShearerStandIn(params, LOADS, directional=False)
    result = fmu_modes.fmu_modes(model, levers=_levers(params))
    lin = result.linearization
    assert lin.method == "differences" and model.calls["directional"] == 0
    assert 0 < lin.error < 1e-6
    assert np.max(np.abs(result.equilibrium.x - exact.equilibrium.x)) < 1e-12
    bound = lin.error * np.max(np.abs(lin.A))
    for got, want in zip(result.modes, exact.modes):
        assert abs(got.eigenvalue - want.eigenvalue) <= bound, (got.eigenvalue, want.eigenvalue, bound)
    assert max(abs(g.eigenvalue - w.eigenvalue) for g, w in zip(result.modes, exact.modes)) > 0


def test_no_equilibrium_is_said_not_guessed():
    """Stopped short (the paper's loaded root takes ~67 steps from rest): not converged, and
    fmu_modes refuses rather than linearising somewhere else."""
    model = ShearerStandIn(ShearerParams(), LOADS)
    short = fmu_modes.find_equilibrium(model, max_iterations=3)
    assert not short.converged and short.residual > 1e-3 and short.iterations == 3
    assert "no equilibrium from this start" in short.message
    with pytest.raises(ValueError, match="no equilibrium from this start"):
        fmu_modes.fmu_modes(model, max_iterations=3)


def test_rate_pairs_need_the_row_to_be_the_rate_itself():
    """A state declared to depend on one other is a position only if x_i' equals it exactly."""
    params = ShearerParams()
    model = ShearerStandIn(params, LOADS)
    A = fmu_modes.linearize(model, np.zeros(10)).A
    assert fmu_modes.rate_pairs(model.states, A) == tuple((i, i + 5) for i in range(5))
    A[0, 5] = 2.0          # u' = 2 u_dot: not a rate
    assert (0, 5) not in fmu_modes.rate_pairs(model.states, A)


# -- independent FMUs through fmpy ---------------------------------------------------------------

@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference_fmus")
    return {name: reference_fmus.build(name, folder) for name in reference_fmus.MODELS}


def _vdp_eigenvalues(mu):
    root = cmath.sqrt(mu * mu - 4.0)
    return sorted([(mu + root) / 2, (mu - root) / 2], key=lambda v: (abs(v), v.imag))


@pytest.mark.parametrize("derivatives", ["directional", "differences"])
@pytest.mark.parametrize("mu", [1.0, 0.3, 3.0])
def test_van_der_pol_fmu_gives_its_closed_form_modes(reference, derivatives, mu):
    """x0' = x1, x1' = mu (1 - x0^2) x1 - x0: equilibrium 0, A = [[0, 1], [-1, mu]],
    lambda = (mu +- sqrt(mu^2 - 4)) / 2; x0 is a position with rate x1 (ModelStructure)."""
    with ModelExchange(reference["VanDerPol"], {"mu": mu}) as model:
        assert model.provides_directional_derivative
        result = fmu_modes.fmu_modes(model, method=derivatives)
    assert result.pairs == ((0, 1),) and result.shape_names == ("x0",)
    assert np.max(np.abs(result.equilibrium.x)) < 1e-12
    expected = [v for v in _vdp_eigenvalues(mu) if v.imag >= 0]
    got = [m.eigenvalue for m in result.modes]
    assert len(got) == len(expected)
    tol = 1e-14 if derivatives == "directional" else 1e-9
    for g, e in zip(got, expected):
        assert abs(g - e) <= tol * abs(e), (got, expected)
    if mu < 2:
        mode = result.modes[0]
        assert mode.kind == "oscillatory" and math.isclose(mode.omega_n, 1.0, rel_tol=tol)
        assert math.isclose(mode.zeta, -mu / 2, rel_tol=tol) and not mode.stable


def test_dahlquist_fmu_without_directional_derivatives_uses_differences(reference):
    """x' = -k x: one real mode -k, by differences (the FMU declares no directional derivatives);
    asking for them is refused by name."""
    with ModelExchange(reference["Dahlquist"], {"k": 2.5}) as model:
        assert not model.provides_directional_derivative
        result = fmu_modes.fmu_modes(model)
        with pytest.raises(ValueError, match="providesDirectionalDerivative"):
            fmu_modes.linearize(model, model.get_states(), "directional")
    assert result.linearization.method == "differences" and result.pairs == ()
    (mode,) = result.modes
    assert mode.kind == "real" and abs(mode.eigenvalue - (-2.5)) < 1e-9 and mode.stable


def test_cli_modes_fmu(reference, capsys):
    assert main(["modes", "--fmu", str(reference["VanDerPol"]), "--set", "mu=3", "--state", "0.1,0.2"]) == 0
    out = capsys.readouterr().out
    assert "fmi2GetDirectionalDerivative" in out and "x0' = x1" in out
    assert "| real | 0.382 |" in out and "| real | 2.618 |" in out
    assert main(["modes", "--fmu", str(reference["Dahlquist"]), "--derivatives", "differences"]) == 0
    assert "| real | 1 |" in capsys.readouterr().out


@pytest.mark.parametrize("argv, said", [
    (["--set", "nope=1"], "has no variable 'nope'"),
    (["--set", "mu"], "--set needs NAME=VALUE"),
    (["--set", "mu=abc"], "is Real: cannot set 'abc'"),
    (["--preset", "guided"], "is not a CoalShearer"),
    (["--state", "1,2,3"], "a start state of 3 values, where the FMU has 2 states"),
])
def test_cli_modes_fmu_refuses_bad_input_by_name(reference, capsys, argv, said):
    assert main(["modes", "--fmu", str(reference["VanDerPol"]), *argv]) == 2
    assert said in capsys.readouterr().err


def test_cli_modes_fmu_refuses_a_co_simulation_only_fmu(tmp_path, capsys):
    import zipfile
    fmu = tmp_path / "cs.fmu"
    md = (reference_fmus.SOURCES / "Dahlquist" / "FMI2.xml").read_text()
    start, end = md.index("<ModelExchange"), md.index("</ModelExchange>") + len("</ModelExchange>")
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.writestr("modelDescription.xml", md[:start] + md[end:])
    assert main(["modes", "--fmu", str(fmu)]) == 2
    assert "declares no ModelExchange" in capsys.readouterr().err
    with pytest.raises(ModelExchangeError, match="declares no ModelExchange"):
        ModelExchange(fmu)


# -- the native CoalShearer as Model Exchange ----------------------------------------------------

NATIVE = {"fmi2": "native_shearer_fmu", "fmi3": "native_fmi3_fmu"}


@pytest.fixture(params=sorted(NATIVE))
def native_me(request):
    """The native CoalShearer FMU of each FMI version (conftest's builds): both declare
    ModelExchange with directional derivatives, and ModelExchange reads both."""
    fmu = request.getfixturevalue(NATIVE[request.param])
    with ModelExchange(fmu) as model:
        assert model.provides_directional_derivative and model.fmi3 == (request.param == "fmi3")
    return fmu


@pytest.mark.parametrize("preset", ["paper", "guided"])
@pytest.mark.parametrize("derivatives", ["directional", "differences"])
def test_native_me_fmu_modes_equal_shearer_modes(native_me, preset, derivatives):
    """Ours: eigenvalues (so ω_n, f, ζ) equal analysis.modes' to SAME with the FMU's directional
    derivatives (measured 7.7e-15 paper, 1.6e-15 guided), and to the differences' accuracy
    without them (measured 2.3e-9 and 4.0e-9 relative, error estimates 5.9e-9 and 4.8e-10)."""
    params = ShearerParams.preset(preset)
    q, expected = _reference(params, LOADS)
    values = {**params.as_dict(), **dict(zip(("f1", "f2", "f3", "f4"), LOADS))}
    with ModelExchange(native_me, values) as model:
        result = fmu_modes.fmu_modes(model, method=derivatives, levers=_levers(params))
    assert np.max(np.abs(result.equilibrium.x[:5] - q)) < 1e-9
    lin = result.linearization
    bound = (lambda want: SAME * abs(want)) if derivatives == "directional" else \
        (lambda want: lin.error * np.max(np.abs(lin.A)))
    assert [m.kind for m in result.modes] == [m.kind for m in expected]
    for got, want in zip(result.modes, expected):
        assert abs(got.eigenvalue - want.eigenvalue) <= bound(want.eigenvalue), (got, want)


def test_an_fmu_without_a_binary_for_this_platform_is_refused_by_name(tmp_path, capsys):
    import zipfile
    fmu = tmp_path / "nobinary.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.write(reference_fmus.SOURCES / "VanDerPol" / "FMI2.xml", "modelDescription.xml")
    assert main(["modes", "--fmu", str(fmu)]) == 2
    assert "loading its binary failed" in capsys.readouterr().err


@pytest.mark.parametrize("preset", ["paper", "guided"])
def test_cli_modes_fmu_on_the_native_fmu_prints_the_table_of_shearer_modes(native_me, capsys, preset):
    """`shearer modes --fmu CoalShearer.fmu --preset P` (FMI 2.0 or 3.0) prints the same mode rows
    (every printed digit: ω_n, f, ζ, σ, decay, dominant, shape) as `shearer modes --preset P`
    under its loads, naming its version's calls."""
    from fmpy import read_model_description

    version = read_model_description(str(native_me)).fmiVersion
    assert main(["modes", "--preset", preset, "--scales", "1"]) == 0
    ours = capsys.readouterr().out.split("## Without load")[0]
    assert main(["modes", "--fmu", str(native_me), "--preset", preset]) == 0
    fmu = capsys.readouterr().out
    rows = [line for line in ours.splitlines() if line.startswith(("| oscillatory", "| real", "| zero"))]
    call = {"2.0": "fmi2GetDirectionalDerivative", "3.0": "fmi3GetDirectionalDerivative"}[version]
    assert len(rows) == 5 and f"FMI {version} Model Exchange" in fmu and call in fmu
    assert rows == [line for line in fmu.splitlines() if line.startswith(("| oscillatory", "| real", "| zero"))]


@pytest.mark.parametrize("derivatives", ["directional", "differences"])
def test_fmi3_model_exchange_gives_the_fmi2_fmus_equilibrium_and_jacobian_bit_for_bit(
        native_shearer_fmu, native_fmi3_fmu, derivatives):
    """The same instance code behind both fronts: Newton's equilibrium and A = dx'/dx through
    FMI 3.0's calls (fmi3GetContinuousStateDerivatives, fmi3GetDirectionalDerivative, Float64
    setters) are FMI 2.0's to the last bit, so the modes are too (the guided preset under
    four different loads)."""
    params = ShearerParams.guided()
    values = {**params.as_dict(), **dict(zip(("f1", "f2", "f3", "f4"), (900.0, 700.0, 800.0, 650.0)))}
    found = {}
    for name, fmu in (("fmi2", native_shearer_fmu), ("fmi3", native_fmi3_fmu)):
        with ModelExchange(fmu, values) as model:
            found[name] = fmu_modes.fmu_modes(model, method=derivatives, levers=_levers(params))
    two, three = found["fmi2"], found["fmi3"]
    assert three.equilibrium.converged and three.equilibrium.iterations == two.equilibrium.iterations
    assert three.equilibrium.x.tobytes() == two.equilibrium.x.tobytes()
    assert three.linearization.A.tobytes() == two.linearization.A.tobytes()
    assert np.array([m.eigenvalue for m in three.modes]).tobytes() == \
        np.array([m.eigenvalue for m in two.modes]).tobytes()
