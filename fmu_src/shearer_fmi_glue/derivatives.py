"""Input derivatives (fmi2SetRealInputDerivatives) and output derivatives (fmi2GetRealOutputDerivatives), through the shim."""
from __future__ import annotations

import ctypes

# FMI 2.0, 4.2.1: "Inputs and their derivatives are set with respect to the beginning of a
# communication time step." A value set anew is a new beginning: the derivatives given for
# the old one no longer describe it, so an input set by fmi2SetReal has zero derivatives
# until fmi2SetRealInputDerivatives gives new ones. Otherwise they stay as set, like the
# values ("Restrictions on using the function are the same as for the fmi2SetReal
# function"): a doStep changes neither, and the FMU state holds both.

def attach_derivatives(slave, orders: int):
    """Give the slave a buffer of input derivatives: `orders` rows (order 1, 2, ...) of one
    double per input, the inputs in value-reference order (zeros: held inputs)."""
    inputs = [vr for vr, v in enumerate(slave._table.variables) if v.causality == "input"]
    slave._input_slots = {vr: slot for slot, vr in enumerate(inputs)}
    slave._derivative_orders = orders
    slave._derivatives = (ctypes.c_double * (orders * len(inputs)))()


def set_input_derivatives(slave, vrs, orders, values):
    """fmi_set_input_derivatives of the shim's contract: every (vr, order, value) is
    checked first, then all are stored (a refused call changes nothing). ValueError
    naming the variable for a vr that is no input, an order other than 1..orders, or a
    value that is no number (the message without the function's name, which the shim's
    line puts before it); non-finite and absurd values are refused by the doStep, as
    the inputs' own values are."""
    table, slots, n_orders = slave._table, slave._input_slots, slave._derivative_orders
    if not len(vrs) == len(orders) == len(values):
        raise ValueError(f"{len(vrs)} value references, {len(orders)} orders and "
                         f"{len(values)} values; nothing set")
    checked = []
    for vr, order, value in zip(vrs, orders, values):
        if vr not in slots:
            raise ValueError(f"{table.describe(vr)} is not an input; nothing set")
        name = table.variables[vr].name
        if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= n_orders:
            raise ValueError(f"derivative order {order!r} of input {name} refused: "
                             f"orders 1 to {n_orders} are taken; nothing set")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"der({name}, {order}) = {value!r} is not a number; "
                             "nothing set")
        checked.append((vr, (order - 1) * len(slots) + slots[vr], float(value)))
    for vr, index, value in checked:
        slave._derivatives[index] = value
        slave._rated[vr] = slots[vr]


def reset_derivatives(slave, vrs):
    """Zero the derivatives of each input in vrs (a value was set: the rule above)."""
    rated, buffer, row = slave._rated, slave._derivatives, len(slave._input_slots)
    for vr in vrs:
        slot = rated.pop(vr, None)
        if slot is not None:
            for order in range(slave._derivative_orders):
                buffer[order * row + slot] = 0.0


def derivatives_state(slave) -> list:
    """The input derivatives for an FMU state (a copy)."""
    return list(slave._derivatives)


def restore_derivatives(slave, values):
    """Apply a derivatives_state (checked with the whole state): the buffer and which inputs are rated."""
    slave._derivatives[:] = values
    row = len(slave._input_slots)
    slave._rated = {vr: slot for vr, slot in slave._input_slots.items()
                    if any(values[order * row + slot] != 0.0 for order in range(slave._derivative_orders))}


def output_derivatives(slave, vrs, orders, rate) -> list:
    """fmi2GetRealOutputDerivatives for a slave's fmi_get_output_derivatives (the shim
    calls it): rate(vr, order) for each pair, after checking that vrs and orders pair
    up, that each vr is one of the table's Real outputs and each order a whole number
    from 1 to the class's FMI_CAPABILITIES["maxOutputDerivativeOrder"]. A refusal
    raises ValueError naming the variable (the shim logs it and answers fmi2Error)."""
    table = slave._table
    top = int(type(slave).FMI_CAPABILITIES["maxOutputDerivativeOrder"])
    if len(vrs) != len(orders):
        raise ValueError(f"fmi2GetRealOutputDerivatives: {len(vrs)} value references but {len(orders)} orders")
    out = []
    for vr, order in zip(vrs, orders):
        if vr not in table.outputs or vr not in table.typed["Real"]:
            raise ValueError(f"fmi2GetRealOutputDerivatives: {table.describe(vr)} is not a Real output")
        if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= top:
            raise ValueError(f"fmi2GetRealOutputDerivatives: order {order!r} for {table.describe(vr)}: "
                             f"{table.fmu_name} gives orders 1 to {top} (maxOutputDerivativeOrder)")
        out.append(float(rate(vr, order)))
    return out
