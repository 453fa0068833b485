"""shearer_core.lifecycle as C: the allowed-state masks and moves of every fmi2
function, printed into the generated headers of the native layer
(`shearer_config.h`, shearer_host.native) and of the pythonfmu shim
(`shim_config.h`, shearer_host.shim), so the C restates nothing by hand.

Each state is one bit (ST_*); MASK_<function> is the states the function is
allowed in, ALLOWED_TEXT_<function> their names for the log, ON_OK_/ON_DISCARD_/
ON_ERROR_<function> the state a call leaves (ST_UNCHANGED, or ST_RESTORED for
the state saved in the FMU state). lifecycle_after() applies them.

`header_lines(table)` prints either life cycle: `shearer_core.lifecycle` (FMI 2.0, the
default) or `shearer_core.lifecycle_fmi3` (FMI 3.0, printed into `fmi3_lifecycle.h` for
the FMI 3.0 front, shearer_host.native_fmi3), which adds ST_INITIALIZED (eventMode or
stepMode, by interface type: the front's to apply) and IFACE_<function>, the interface
types a function serves (IF_ME, IF_CS).
"""
from __future__ import annotations

import re

from shearer_core import lifecycle


def state_macro(state: str) -> str:
    """"stepComplete" -> "ST_STEP_COMPLETE"."""
    return "ST_" + re.sub(r"(?<!^)(?=[A-Z])", "_", state).upper()


def _mask(states, table=lifecycle) -> str:
    named = [state_macro(s) for s in table.STATES if s in states]
    return "(" + " | ".join(named) + ")" if named else "0"


def _target(target, table=lifecycle) -> str:
    if target is None:
        return "ST_UNCHANGED"
    if target == getattr(table, "INITIALIZED", None):
        return "ST_INITIALIZED"
    return "ST_RESTORED" if target == table.RESTORED else state_macro(target)


def header_lines(table=lifecycle) -> list:
    """The C of a life-cycle table (shearer_core.lifecycle or lifecycle_fmi3)."""
    table.check()
    states = table.STATES
    version = getattr(table, "FMI_VERSION", 2)
    status_type = getattr(table, "STATUS_TYPE", "fmi2Status")
    prefix = status_type[:-len("Status")]
    savable = table.ALLOWED[getattr(table, "SAVE_FUNCTION", "fmi2GetFMUstate")] - table.NEVER_ENTERED
    source = table.__name__.rsplit(".", 1)[-1]
    title = "FMI 2.0 co-simulation" if version == 2 else "FMI 3.0 Model Exchange and Co-Simulation"
    lines = [f"/* The {title} life cycle (shearer_core/{source}.py; the standard's table of",
             "   allowed calls per state): one bit per state, a mask per function. */",
             "enum {",
             f"    {state_macro(table.START_END)} = 0,   /* no instance */",
             *(f"    {state_macro(s)} = 0x{1 << i:x}," for i, s in enumerate(states)),
             "    ST_UNCHANGED = -1, ST_RESTORED = -2" + (", ST_INITIALIZED = -3" if version == 3 else ""),
             "};",
             f"#define N_LIFECYCLE_STATES {len(states)}",
             f"#define ST_SAVABLE {_mask(savable, table)}"
             "   /* the states an FMU state can hold */",
             "static const char *const LIFECYCLE_STATE_NAMES[N_LIFECYCLE_STATES] = {"
             + ", ".join(f'"{s}"' for s in states) + "};",
             ""]
    interfaces = getattr(table, "INTERFACE", None)
    if interfaces is not None:
        lines += ["enum { IF_ME = 1, IF_CS = 2 };   /* the interface types (IFACE_<function>) */", ""]
    iface = {table.MODEL_EXCHANGE: "IF_ME", table.CO_SIMULATION: "IF_CS"} if interfaces is not None else {}
    for function, allowed in table.ALLOWED.items():
        moves = table.MOVES.get(function, {})
        text = ", ".join(s for s in (table.START_END, *states) if s in allowed)
        lines += [f"#define MASK_{function} {_mask(allowed, table)}",
                  f"#define ALLOWED_TEXT_{function} \"{text}\"",
                  *(f"#define ON_{status.upper()}_{function} {_target(moves.get(status), table)}"
                    for status in table.STATUSES)]
        if interfaces is not None:
            lines.append(f"#define IFACE_{function} {iface.get(interfaces.get(function), '(IF_ME | IF_CS)')}")
    lines += [
        "",
        "static inline const char *lifecycle_state_name(int state)",
        "{",
        "    for (int i = 0; i < N_LIFECYCLE_STATES; i++)",
        "        if (state == 1 << i) return LIFECYCLE_STATE_NAMES[i];",
        "    return \"(no state)\";",
        "}",
        "",
        f"/* The state a call allowed in `state` leaves after returning `status`: {prefix}Fatal is fatal",
        "   (lifecycle.after); restored" + (" and initialized are" if version == 3 else " is") + " the caller's to apply. */",
        f"static inline int lifecycle_after(int state, {status_type} status, int on_ok, int on_discard, int on_error)",
        "{",
        f"    int to = status <= {prefix}Warning ? on_ok : status == {prefix}Discard ? on_discard",
        f"             : status == {prefix}Error ? on_error : status == {prefix}Fatal ? ST_FATAL : ST_UNCHANGED;",
        "    return to == ST_UNCHANGED ? state : to;",
        "}",
        "#define LIFECYCLE_AFTER(F, state, status) lifecycle_after(state, status, ON_OK_##F, ON_DISCARD_##F, "
        "ON_ERROR_##F)",
    ]
    return lines
