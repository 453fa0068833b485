"""One slave class per FMU instance, so that a class call knows its instance (_owner)."""
from __future__ import annotations

import gc
import weakref


def one_class_per_instance(module_globals, module_locals, name):
    """Called last in each slave module, so that each FMU instance has a class of
    its own, which then knows its instance. pythonfmu 0.7 calls
    _fmu_state_from_bytes on the class (fmi2DeSerializeFMUstate has no instance
    in Python) and then forwards the instance's log queue. Its C++ findClass
    re-executes the module's source in fresh locals for every instance and then
    takes the class from the module: publishing the fresh class there makes it
    that instance's (an import runs with locals() is globals(): nothing changes)."""
    if module_locals is not module_globals and name in module_locals:
        cls = module_locals[name]
        cls._instances = weakref.WeakSet()   # filled by attach()
        module_globals[name] = cls


def _owner(cls):
    """The one live instance of a per-instance class (one_class_per_instance), else
    None: never a guess. fmi2Reset makes a new instance of the same class; the old
    one may live on in a reference cycle until collected (only refusals ask)."""
    instances = cls.__dict__.get("_instances")
    if instances is None:
        return None
    if len(instances) > 1:
        gc.collect()
    alive = list(instances)
    return alive[0] if len(alive) == 1 else None
