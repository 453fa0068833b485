"""pythonfmu glue shared by the project's FMUs (bundled into each FMU's resources).

(pythonfmu's modelDescription.xml lacks units, min, exact start values and
InitialUnknowns: shearer_host.build completes it after the build, with the
code that writes the native FMU's.) A `Table` of `shearer_core.interface.Variable` gives each
variable its value reference (its position); `register` declares them to
pythonfmu (for the model description) and the `slave` decorator makes the slave's
get_real/set_real/... read and write one buffer indexed by value reference,
with no Python per variable, never raising (an exception escaping a slave
method is fmi2Fatal and kills the instance). On linux64 `attach_shim` hands that
buffer, and the slave's fmi_* derivative methods, to the C shim in front of
pythonfmu (fmu_src/shim/fmi2_shim.c), which then answers fmi2GetReal without
Python and gives hosts what pythonfmu 0.7 lacks: input, output and directional
derivatives (on win64 the same code, not run here: Wine has no Windows Python).

One module a concern; the slaves use only the names below (`glue.attach`, ...):
- table.py: the value-reference table and pythonfmu's registration;
- binding.py: the `slave` decorator, attach, the first log line (identity);
- access.py: get/set through the table and their refusals;
- derivatives.py: input and output derivatives;
- lifecycle.py: start time, initialization, the guarded doStep;
- states.py: the values in an FMU state, its checks and its bytes;
- shim.py: the hand-over to the C shim (ctypes); threads.py: one thread state per host thread;
- instances.py: one class per instance, so that a class call finds its instance.
The build bundles the package as shearer_fmi_glue_<digest> (shearer_host.build): its
modules import each other relatively, shearer_core absolutely.
"""
from .binding import SOURCES_DIGEST, TOOL_VERSION, attach, identity, slave
from .access import fix_parameters, no_provisional
from .derivatives import (attach_derivatives, derivatives_state, output_derivatives, reset_derivatives,
                          restore_derivatives, set_input_derivatives)
from .instances import one_class_per_instance
from .lifecycle import guarded_step, initialization_failed, logging_notes, quietly, remember_start_time
from .shim import FAST_READS_VARIABLE, attach_shim, handover_structure
from .states import (RefusedState, check_state, checked_values_state, restore_values, state_from_bytes,
                     state_refused, state_to_bytes, state_token, values_schema, values_state)
from .table import Table, register
from .threads import keep_thread_state

__all__ = ["FAST_READS_VARIABLE", "SOURCES_DIGEST", "TOOL_VERSION", "RefusedState", "Table", "attach",
           "attach_derivatives", "attach_shim", "check_state", "checked_values_state", "derivatives_state",
           "fix_parameters", "guarded_step", "handover_structure", "identity", "initialization_failed",
           "keep_thread_state", "logging_notes", "no_provisional", "one_class_per_instance", "output_derivatives",
           "quietly", "register", "remember_start_time", "reset_derivatives", "restore_derivatives",
           "restore_values", "set_input_derivatives", "slave", "state_from_bytes", "state_refused", "state_to_bytes",
           "state_token", "values_schema", "values_state"]
