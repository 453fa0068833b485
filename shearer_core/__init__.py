"""shearer_core: the 5-DOF nonlinear multibody model of a double-drum coal shearer.

Zhang, Yao, Zhang, J. Cent. South Univ. 2021, 28:2120-2130; conventions fixed
by docs/model.md. Pure Python + numpy; never imports pythonfmu or fmpy.
"""
from .loads import HarmonicLoads, TraceLoads
from .model import (COORDINATES, ELEMENT_FORCES, OBSERVABLES, RATES, accelerations,
                    deformations, energies, observables, state_problem)
from .params import ShearerParams
from .simulation import SimulationResult, simulate

__all__ = [
    "ShearerParams", "HarmonicLoads", "TraceLoads", "simulate", "SimulationResult",
    "accelerations", "energies", "deformations", "observables",
    "state_problem", "COORDINATES", "RATES", "OBSERVABLES", "ELEMENT_FORCES",
]
