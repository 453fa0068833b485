"""DerivativeProbe: a test-only slave for the shim's derivative channel (tests/fmu/test_shim_channel.py).

Built in a test's tmp_path as the NullShearer is (shearer_host.build with this
script: CoalShearer's variables, the same glue), it defines the three methods
the linux64 shim calls for what pythonfmu 0.7 lacks, with answers a test can
compute by hand:

- doStep sets u = f1 + 2 f2, f1 extrapolated over the step by the derivatives
  set for it: f1 + f1' h + f1'' h^2 / 2;
- u's output derivatives (orders 1 and 2) are f1's input derivatives;
- d u = d f1 + 2 d f2 (every other partial derivative is 0).

Refusals raise ValueError naming the variable; an output derivative of order 9
raises ZeroDivisionError (anything else escaping); setting an input derivative
logs one info line (queued by pythonfmu, sent by the shim within the call).
"""
from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status
from pythonfmu.default_experiment import DefaultExperiment

import shearer_fmi_glue as glue
from shearer_core import interface
from shearer_core.state_bytes import Floats, Record


@glue.slave
class DerivativeProbe(Fmi2Slave):
    author = "shearer-fmu tests"
    description = "the shim's derivative channel, with answers known by hand"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)
    FMI_CAPABILITIES = {"canInterpolateInputs": "true", "maxOutputDerivativeOrder": "2",
                        "providesDirectionalDerivative": "true"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        glue.attach(self, _TABLE)
        self._rates = [0.0, 0.0]   # f1', f1''
        glue.register(self, _TABLE)

    def exit_initialization_mode(self):
        glue.fix_parameters(self, True)

    def do_step(self, current_time, step_size):
        f1 = self._real[_F1] + self._rates[0] * step_size + self._rates[1] * step_size ** 2 / 2
        self._real[_U] = f1 + 2.0 * self._real[_F2]
        return True

    def fmi_set_input_derivatives(self, vrs, orders, values):
        for vr, order in zip(vrs, orders):
            if vr not in _TABLE.settable["Real", True]:
                raise ValueError(f"{_TABLE.describe(vr)} is not an input")
            if order not in (1, 2):
                raise ValueError(f"{_TABLE.describe(vr)}: derivative order {order} (only 1 and 2)")
            if vr != _F1:
                raise ValueError(f"{_TABLE.describe(vr)}: the probe interpolates only f1")
        for order, value in zip(orders, values):
            self._rates[order - 1] = value
        self.log(f"input derivatives set: {list(zip(orders, values))}", Fmi2Status.ok)

    def fmi_get_output_derivatives(self, vrs, orders):
        if 9 in orders:
            return [1 / 0 for _ in vrs]
        for vr, order in zip(vrs, orders):
            if vr != _U:
                raise ValueError(f"{_TABLE.describe(vr)} has no derivatives here (only u)")
            if order not in (1, 2):
                raise ValueError(f"{_TABLE.describe(vr)}: derivative order {order} (only 1 and 2)")
        return [self._rates[order - 1] for order in orders]

    def fmi_get_directional_derivative(self, unknowns, knowns, seed):
        for vr in unknowns:
            if vr not in _TABLE.outputs:
                raise ValueError(f"{_TABLE.describe(vr)} is not an output")
        for vr in knowns:
            if vr not in _TABLE.settable["Real", True]:
                raise ValueError(f"{_TABLE.describe(vr)} is not an input")
        partial = {_F1: 1.0, _F2: 2.0}
        return [sum(partial.get(k, 0.0) * s for k, s in zip(knowns, seed)) if vr == _U else 0.0 for vr in unknowns]

    @staticmethod
    def _state_schema():
        return _STATE_SCHEMA

    def _get_fmu_state(self):
        return {"values": glue.values_state(self), "rates": list(self._rates)}

    def _set_fmu_state(self, state):
        try:
            glue.check_state(self, state)
            values = glue.checked_values_state(self, state["values"])
        except Exception as error:
            glue.state_refused(self, error)
            return
        glue.restore_values(self, *values)
        self._rates = list(state["rates"])


_TABLE = glue.Table(interface.VARIABLES, "DerivativeProbe")
_U, _F1, _F2 = _TABLE.vr["u"], _TABLE.vr["f1"], _TABLE.vr["f2"]
_STATE_SCHEMA = Record({"values": glue.values_schema(_TABLE), "rates": Floats(2)})
glue.one_class_per_instance(globals(), locals(), "DerivativeProbe")
