"""A minimal FMI host for test scripts run in fresh processes: fmpy's FMU2Slave,
direct calls. Imports only fmpy and the standard library (never the project), so
that what such a process has in sys.modules is what its test put there.

    python -c "$(host_script(BODY))" ...     # BODY may call open_fmu
"""
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def open_fmu(path, instance_name):
    """(fmu, {variable name: value reference}): instantiated and initialized at t = 0."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def host_script(body: str) -> str:
    """A `python -c` script: this module importable as fmu_host, then body."""
    return f"import sys\nsys.path.insert(0, {str(_HERE)!r})\nfrom fmu_host import open_fmu\n{body}"
