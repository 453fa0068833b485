"""Any FMI 2.0 or FMI 3.0 Model Exchange FMU as the function x' = f(x) of its continuous states
(through fmpy).

`ModelExchange(fmu, values)` instantiates the FMU as Model Exchange, sets `values`
(name -> start value of a parameter, an input or a state; the FMU's start values
otherwise), initializes it and enters continuous-time mode. Then:

- `states`: one `State` per continuous state, in the FMU's order (ModelStructure's
  `<Derivatives>`): the state's and its derivative's variable, the derivative's
  declared dependencies on the other states, its nominal;
- `get_states()`, `derivatives(x)` (fmi2SetContinuousStates + fmi2GetDerivatives; FMI 3.0:
  fmi3SetContinuousStates + fmi3GetContinuousStateDerivatives);
- `directional_derivative(seed)`: d x'/dx times seed by fmi2GetDirectionalDerivative
  (fmi3GetDirectionalDerivative), when the FMU declares `providesDirectionalDerivative`
  (FMI 3.0: `providesDirectionalDerivatives`; `provides_directional_derivative`);
- `get_real(names)`: any Real (FMI 3.0: Float64) variable's value (parameters read back, for example).

The two versions differ here only in their calls' names and the initialization's sequence
(FMI 3.0 has no setupExperiment: the start time goes to fmi3EnterInitializationMode, and
fmi3UpdateDiscreteStates is the event iteration); `call(name)` gives a call's name in the
FMU's version, for messages.

Errors: `ModelExchangeError`, whose message names the FMI call and carries what
the FMU logged. This module only gives access; the equilibrium and the modes are
`shearer_studies.fmu_modes`.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass

import numpy as np


class ModelExchangeError(RuntimeError):
    """An FMU that cannot be used as asked: the call and what the FMU logged."""


@dataclass(frozen=True)
class State:
    """One continuous state x_i.

    name, vr: the state variable; derivative, derivative_vr: the variable that is x_i'
    (declared with derivative= the state); depends_on: indices of the states x_i'
    depends on (None: not declared, so on all of them and on every input);
    on_inputs: whether x_i' is declared to depend on anything that is not a state;
    nominal: the state variable's nominal (1.0 if none is declared).
    """

    name: str
    vr: int
    derivative: str
    derivative_vr: int
    depends_on: tuple | None
    on_inputs: bool
    nominal: float


def _typed_setter(fmu, variable, fmi3):
    """fmpy's setter of one variable, FMI 2.0's types or FMI 3.0's."""
    name = {"Enumeration": "Int64" if fmi3 else "Integer"}.get(variable.type, variable.type)
    setter = getattr(fmu, f"set{name}", None)
    if setter is None or variable.type not in KINDS:
        raise ModelExchangeError(f"variable {variable.name!r} is {variable.type}: this sets no such variable")
    return setter


def _boolean(value):
    if isinstance(value, str):
        text = value.strip().lower()
        if text not in ("true", "false", "1", "0"):
            raise ValueError(f"not a Boolean: {value!r}")
        return text in ("true", "1")
    return bool(value)


# a variable's declared type (FMI 2.0's and FMI 3.0's names) -> the Python value fmpy sets
KINDS = {"Real": float, "Float64": float, "Float32": float, "Boolean": _boolean, "String": str,
         "Integer": int, "Enumeration": int, **{f"{u}Int{bits}": int for u in ("", "U") for bits in (8, 16, 32, 64)}}


def typed_value(variable, value):
    """value (a number, a bool or its text, e.g. from the command line) as the Python value of the
    variable's declared type; ValueError naming the variable and its type."""
    try:
        return KINDS[variable.type](value)
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"variable {variable.name!r} is {variable.type}: cannot set {value!r}") from None


def _provides_directional_derivatives(path, md) -> bool:
    """FMI 2.0's providesDirectionalDerivative, or FMI 3.0's providesDirectionalDerivatives on
    <ModelExchange> (fmpy 0.3 reads only the first name, so FMI 3.0's is read from the XML)."""
    if md.fmiVersion == "2.0":
        return bool(md.modelExchange.providesDirectionalDerivative)
    import zipfile
    from xml.etree import ElementTree

    with zipfile.ZipFile(path) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    element = root.find("ModelExchange")
    return element is not None and element.get("providesDirectionalDerivatives") in ("true", "1")


class ModelExchange:
    """One Model Exchange instance in continuous-time mode (see the module docstring)."""

    def __init__(self, fmu, values=None, *, instance_name="shearer_modes", start_time=None):
        from fmpy import extract

        self.path = str(fmu)
        md = _description(self.path)
        if md.fmiVersion not in ("2.0", "3.0"):
            raise ModelExchangeError(f"{self.path} is FMI {md.fmiVersion}; this reads FMI 2.0 and 3.0 "
                                     "Model Exchange")
        self.fmi3 = md.fmiVersion == "3.0"
        if md.modelExchange is None:
            raise ModelExchangeError(f"{self.path} declares no ModelExchange interface (only co-simulation)")
        if not md.derivatives:
            raise ModelExchangeError(f"{self.path} has no continuous states (ModelStructure declares no "
                                     "Derivatives)")
        self.description = md
        self.variables = {v.name: v for v in md.modelVariables}
        self.provides_directional_derivative = _provides_directional_derivatives(self.path, md)
        self.states = _states(md)
        self.log = []
        self._unzipdir, self._fmu, self._instantiated = None, None, False
        try:
            self._unzipdir = extract(self.path)
            self._instantiate(md, instance_name)
            self._instantiated = True
            self._initialize(values or {}, start_time)
        except BaseException:
            self.close()
            raise
        self._x = np.zeros(len(self.states))
        self._dx = np.zeros(len(self.states))
        self._vr_states = [s.vr for s in self.states]
        self._vr_derivatives = [s.derivative_vr for s in self.states]

    # -- set-up ----------------------------------------------------------------------------
    def call(self, name) -> str:
        """An FMI call's name in this FMU's version: call("GetDirectionalDerivative")."""
        return ("fmi3" if self.fmi3 else "fmi2") + name

    def _instantiate(self, md, instance_name):
        model = dict(guid=md.guid, unzipDirectory=self._unzipdir,
                     modelIdentifier=md.modelExchange.modelIdentifier, instanceName=instance_name)
        if self.fmi3:
            from fmpy.fmi3 import FMU3Model

            self._fmu = self._call("loading its binary", FMU3Model, **model)
            self._call("fmi3InstantiateModelExchange", self._fmu.instantiate, loggingOn=True,
                       logMessage=lambda env, status, category, message: self._logger(message))
            return
        from fmpy.fmi2 import FMU2Model, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, instance, status, category, message: self._logger(message))
        self._fmu = self._call("loading its binary", FMU2Model, **model)
        self._call("fmi2Instantiate", self._fmu.instantiate, callbacks=self._callbacks, loggingOn=True)

    def _logger(self, message):
        self.log.append(message.decode(errors="replace"))

    def _call(self, what, function, *args, **kwargs):
        """function(*args) with an FMI error turned into a ModelExchangeError that carries the log."""
        from fmpy.fmi1 import FMICallException

        before = len(self.log)
        try:
            return function(*args, **kwargs)
        except FMICallException as error:
            said = "; ".join(self.log[before:]) or "nothing logged"
            raise ModelExchangeError(f"{what} failed ({error}): {said}") from None
        except Exception as error:   # fmpy raises plain Exception when fmi2Instantiate returns NULL
            said = "; ".join(self.log[before:]) or "nothing logged"
            raise ModelExchangeError(f"{what} failed ({error}): {said}") from None

    def _initialize(self, values, start_time):
        md, fmu = self.description, self._fmu
        t0 = start_time if start_time is not None else (
            float(md.defaultExperiment.startTime) if md.defaultExperiment and md.defaultExperiment.startTime
            else 0.0)
        if not self.fmi3:
            self._call("fmi2SetupExperiment", fmu.setupExperiment, startTime=t0)
        for name, value in values.items():
            variable = self.variables.get(name)
            if variable is None:
                raise ModelExchangeError(f"{self.path} has no variable {name!r}")
            if variable.causality not in ("parameter", "input") and variable.initial not in ("exact", "approx"):
                raise ModelExchangeError(f"variable {name!r} ({variable.causality}, initial "
                                         f"{variable.initial}) has no start value to set")
            setter = _typed_setter(fmu, variable, self.fmi3)
            try:
                typed = typed_value(variable, value)
            except ValueError as error:
                raise ModelExchangeError(str(error)) from None
            self._call(f"setting {name} = {value!r}", setter, [variable.valueReference], [typed])
        if self.fmi3:
            self._call("fmi3EnterInitializationMode", fmu.enterInitializationMode, startTime=t0)
        else:
            self._call("fmi2EnterInitializationMode", fmu.enterInitializationMode)
        self._call(self.call("ExitInitializationMode"), fmu.exitInitializationMode)
        discrete = (self.call("UpdateDiscreteStates"), fmu.updateDiscreteStates) if self.fmi3 else \
            ("fmi2NewDiscreteStates", fmu.newDiscreteStates)
        for _ in range(100):   # event iteration at the initial time (the standard's loop)
            needed, terminate, *_ = self._call(*discrete)
            if terminate:
                raise ModelExchangeError("the FMU asked to terminate at initialization")
            if not needed:
                break
        else:
            raise ModelExchangeError("the event iteration at initialization did not end in 100 rounds")
        self._call(self.call("EnterContinuousTimeMode"), fmu.enterContinuousTimeMode)

    def close(self):
        if self._fmu is not None and self._instantiated:
            try:
                self._fmu.terminate()
            except Exception:   # a failed instance may refuse terminate; it is freed all the same
                pass
            self._fmu.freeInstance()
            self._instantiated = False
        if self._unzipdir:
            shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- evaluation --------------------------------------------------------------------------
    @property
    def names(self) -> tuple:
        return tuple(s.name for s in self.states)

    def get_states(self) -> np.ndarray:
        from ctypes import POINTER, c_double

        x = np.zeros(len(self.states))
        self._call(self.call("GetContinuousStates"), self._fmu.getContinuousStates,
                   x.ctypes.data_as(POINTER(c_double)), x.size)
        return x

    def set_states(self, x):
        from ctypes import POINTER, c_double

        self._x[:] = np.asarray(x, dtype=float).reshape(self._x.shape)
        self._call(self.call("SetContinuousStates"), self._fmu.setContinuousStates,
                   self._x.ctypes.data_as(POINTER(c_double)), self._x.size)

    def derivatives(self, x=None) -> np.ndarray:
        """x' at the states x (default: the current ones)."""
        from ctypes import POINTER, c_double

        if x is not None:
            self.set_states(x)
        get = (("fmi3GetContinuousStateDerivatives", self._fmu.getContinuousStateDerivatives) if self.fmi3
               else ("fmi2GetDerivatives", self._fmu.getDerivatives))
        self._call(*get, self._dx.ctypes.data_as(POINTER(c_double)), self._dx.size)
        return self._dx.copy()

    def directional_derivative(self, seed, x=None) -> np.ndarray:
        """(d x'/dx) seed at the states x (default: the current ones), by fmi2GetDirectionalDerivative
        (fmi3GetDirectionalDerivative)."""
        if not self.provides_directional_derivative:
            raise ModelExchangeError(f"{self.path} does not declare providesDirectionalDerivative")
        if x is not None:
            self.set_states(x)
        return np.array(self._call(self.call("GetDirectionalDerivative"), self._fmu.getDirectionalDerivative,
                                   self._vr_derivatives, self._vr_states,
                                   [float(v) for v in np.asarray(seed, dtype=float).reshape(-1)]))

    def get_real(self, names) -> list:
        vrs = []
        for name in names:
            variable = self.variables.get(name)
            if variable is None or variable.type != ("Float64" if self.fmi3 else "Real"):
                raise ModelExchangeError(f"{self.path} has no {'Float64' if self.fmi3 else 'Real'} variable "
                                         f"{name!r}")
            vrs.append(variable.valueReference)
        if self.fmi3:
            return list(self._call("fmi3GetFloat64", self._fmu.getFloat64, vrs))
        return list(self._call("fmi2GetReal", self._fmu.getReal, vrs))


def _states(md) -> tuple:
    """The continuous states in ModelStructure's order, with what is declared about them."""
    derivative_of = [unknown.variable for unknown in md.derivatives]
    state_vars = []
    for variable in derivative_of:
        if variable.derivative is None:
            raise ValueError(f"derivative {variable.name!r} names no state (its derivative attribute)")
        state_vars.append(variable.derivative)
    index = {id(v): i for i, v in enumerate(state_vars)}
    states = []
    for unknown, state in zip(md.derivatives, state_vars):
        depends_on, on_inputs = None, True
        if unknown.dependencies is not None:   # fmpy: None when the attribute is absent
            depends_on = tuple(sorted(index[id(v)] for v in unknown.dependencies if id(v) in index))
            on_inputs = any(id(v) not in index for v in unknown.dependencies)
        nominal = float(state.nominal) if getattr(state, "nominal", None) not in (None, "") else 1.0
        states.append(State(state.name, state.valueReference, unknown.variable.name,
                            unknown.variable.valueReference, depends_on, on_inputs, nominal))
    return tuple(states)



def _description(fmu):
    """fmpy's ModelDescription of an FMU; ModelExchangeError, one line, if it has none to read."""
    from fmpy import read_model_description

    try:
        return read_model_description(str(fmu))
    except Exception as error:   # not an FMU, or an invalid modelDescription
        raise ModelExchangeError(f"{fmu}: cannot read its modelDescription.xml ({error})") from None


def variable_names(fmu) -> set:
    """The names of an FMU's variables, from its modelDescription.xml (nothing instantiated)."""
    return {v.name for v in _description(fmu).modelVariables}


def parameters(fmu) -> dict:
    """name -> fmpy's ModelVariable of every parameter (causality "parameter") that the FMU's
    modelDescription.xml declares, FMI 2.0 or 3.0 (nothing instantiated)."""
    return {v.name: v for v in _description(fmu).modelVariables if v.causality == "parameter"}
