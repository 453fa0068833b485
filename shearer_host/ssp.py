"""Write the project's SSP 1.0 systems (SystemStructure.ssd + FMUs under resources/).

    python -m shearer_host.ssp        # build/*.fmu -> build/*.ssp (`shearer ssp` takes folders)
    shearer ssp --native              # the same systems with the native CoalShearer -> build/native/

- ShearerWithCuttingLoad.ssp: `cutting_load` (CuttingLoad.fmu, Eq. 8) drives
  `shearer` (CoalShearer.fmu) through f1..f4.
- ShearerWithCuttingLoadGuided.ssp: the same with the guided preset's values
  (`ShearerParams.guided()`: the traction element k5, k6, c5, c6) bound as
  parameter bindings of `shearer`; the FMU itself keeps the paper's defaults.
- ShearerWithHydraulics.ssp: the same plus `shearer.external_hydraulics =
  true` and two HydraulicCylinder.fmu instances, `cylinder_left` (s3, s3_dot
  -> F_cyl1, K_cyl1, C_cyl1) and `cylinder_right` (s4, s4_dot -> F_cyl2,
  K_cyl2, C_cyl2), in mode 2 (oil chamber) unless written with
  `pressure_dynamics=False`; `impedance=False` leaves K and C unconnected
  (the force-only port, what a cylinder FMU without those outputs gives).
- ShearerWithSpringCylinders.ssp: the hydraulic system with mode-1 cylinders
  bound to the paper's k3, c3, k4, c4: through the impedance port it equals
  the CoalShearer alone with its internal cylinders.
- ShearerWithDrumCutting.ssp: the closed cutting loop (issue 28). `shearer`
  has the machine preset (`ShearerParams.machine()`) bound, `cutting_load`
  load_model = "picks" with the machine's drums (`MACHINE_DRUM`, the rest
  positions of its geometry: `PickLoads.for_machine`) on a coal of
  cutting_resistance = `DRUM_CUTTING_COAL` (the default coal puts the machine past
  its chatter boundary, docs/cutting.md). shearer.drum1_x..drum2_y ->
  cutting_load; its f1..f4, tau_arm1, tau_arm2 -> shearer.

The SSD is the form that fmpy.ssp, libcosim and ecos all accept: the ssd,
ssc, ssv prefixes exactly, version="1.0", a type element (<ssc:Real/> ...) in
every connector, parameter sets inline (named `initialValues`, the name ecos
must be told), and the OSP fixed-step annotation.

Any FMU of a system can be taken from another file than <fmu_dir>/<name>.fmu
(`fmus=`): `NATIVE` swaps in the native CoalShearer (shearer_host.native),
a drop-in twin with the same variables, so the SSD does not change.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from shearer_core.cutting import DRUM_INPUTS, PickLoads, pick_field_names
from shearer_core.loads import LOAD_COLUMNS
from shearer_core.model import COORDINATES, RATES
from shearer_core.params import MACHINE_DRUM, ShearerParams

from .build import BUILD, VARIABLES
from .native import BUILD as NATIVE_BUILD

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
PARAMETER_SET = "initialValues"
NATIVE = {"CoalShearer": NATIVE_BUILD / "CoalShearer.fmu"}   # `make fmu-native`
SYSTEMS = ("ShearerWithCuttingLoad", "ShearerWithCuttingLoadGuided", "ShearerWithHydraulics",
           "ShearerWithSpringCylinders", "ShearerWithDrumCutting")
# The hydraulic systems' force-only variants (K_cyl, C_cyl left unconnected), as a cylinder FMU
# without those outputs gives: what docs/cosimulation.md's foreign-cylinder example runs.
FORCE_ONLY = {"ShearerWithHydraulicsForceOnly": dict(pressure_dynamics=True, impedance=False),
              "ShearerWithSpringCylindersForceOnly": dict(pressure_dynamics=False, impedance=False)}
# N/m per pick: the soft coal of shearer_studies.cutting_roof (SOFT_COAL), 0.32 of the machine's
# regenerative boundary A = 6.34e4 N/m at 30 rpm, the arm torques acting (`shearer stability --preset
# machine`, docs/cutting.md); the default 2e5 is 3.15 times past it and the loop chatters
DRUM_CUTTING_COAL = 2e4


@dataclass
class Component:
    name: str
    fmu: str                                        # a key of VARIABLES
    parameters: dict = field(default_factory=dict)  # bound in the SSD's parameter set
    observed: tuple = ()    # unconnected outputs declared as connectors (fmpy.ssp records only those)


@dataclass
class System:
    name: str
    components: list
    connections: list          # (start element, start connector, end element, end connector)
    step: float = 1e-3         # s, the OSP base step size
    stop: float = 30.0         # s


OBSERVED = COORDINATES + RATES + ("s3", "s4", "F_hyd1", "F_hyd2")


def shearer_with_cutting_load(params: ShearerParams = None, name="ShearerWithCuttingLoad") -> System:
    """params: bound as `shearer`'s parameters where they differ from the FMU's defaults."""
    components = [Component("cutting_load", "CuttingLoad"),
                  Component("shearer", "CoalShearer", changed_parameters(params), OBSERVED)]
    return System(name, components, [("cutting_load", f, "shearer", f) for f in LOAD_COLUMNS])


def changed_parameters(params: ShearerParams = None) -> dict:
    """The fields of params that differ from ShearerParams() (the FMU's start values)."""
    if params is None:
        return {}
    default = ShearerParams().as_dict()
    return {name: value for name, value in params.as_dict().items() if value != default[name]}


def shearer_with_hydraulics(pressure_dynamics=True, impedance=True, name="ShearerWithHydraulics") -> System:
    """cutting_load -> shearer <-> two HydraulicCylinder; impedance=False: F_cyl only (K = C = 0)."""
    params = ShearerParams()
    sides = (("cylinder_left", "3", "1", params.k3, params.c3),
             ("cylinder_right", "4", "2", params.k4, params.c4))
    components = [Component("cutting_load", "CuttingLoad"),
                  Component("shearer", "CoalShearer", {"external_hydraulics": True}, OBSERVED)]
    connections = [("cutting_load", f, "shearer", f) for f in LOAD_COLUMNS]
    for cylinder, j, side, k, c in sides:
        components.append(Component(cylinder, "HydraulicCylinder",
                                    {"pressure_dynamics": pressure_dynamics, "k": k, "c": c}, ("p",)))
        connections += hydraulic_port_connections(cylinder, j, side, impedance)
    return System(name, components, connections)


def hydraulic_port_connections(cylinder, j, side, impedance=True) -> list:
    """shearer.s<j>, s<j>_dot -> cylinder; cylinder.F_cyl (and K_cyl, C_cyl) -> shearer's port <side>."""
    out = [("shearer", f"s{j}", cylinder, "s"), ("shearer", f"s{j}_dot", cylinder, "s_dot"),
           (cylinder, "F_cyl", "shearer", f"F_cyl{side}")]
    if impedance:
        out += [(cylinder, "K_cyl", "shearer", f"K_cyl{side}"), (cylinder, "C_cyl", "shearer", f"C_cyl{side}")]
    return out


def shearer_with_spring_cylinders() -> System:
    """The hydraulic system with mode-1 cylinders bound to the paper's k3, c3, k4, c4: the
    CoalShearer with its internal cylinders, to round-off (docs/cosimulation.md)."""
    return shearer_with_hydraulics(pressure_dynamics=False, name="ShearerWithSpringCylinders")


def drum_cutting_picks(params: ShearerParams = None) -> PickLoads:
    """The pick model of ShearerWithDrumCutting: the machine's drums at params' rest positions
    (default the machine preset), on the DRUM_CUTTING_COAL coal."""
    return PickLoads.for_machine(params or ShearerParams.machine(), **MACHINE_DRUM,
                                 cutting_resistance=DRUM_CUTTING_COAL)


def shearer_with_drum_cutting(name="ShearerWithDrumCutting") -> System:
    """shearer (machine preset) -> drum displacements -> cutting_load (picks) -> f1..f4 and the
    arm torques -> shearer. The picks' fields bound where they differ from the FMU's defaults
    (PickLoads())."""
    default, picks = PickLoads(), drum_cutting_picks()
    changed = {f: getattr(picks, f) for f in pick_field_names() if getattr(picks, f) != getattr(default, f)}
    components = [Component("cutting_load", "CuttingLoad", {"load_model": "picks", **changed},
                            ("M_drum1", "M_drum2")),
                  Component("shearer", "CoalShearer", changed_parameters(ShearerParams.machine()), OBSERVED)]
    connections = [("shearer", d, "cutting_load", d) for d in DRUM_INPUTS]
    connections += [("cutting_load", f, "shearer", f) for f in LOAD_COLUMNS + ("tau_arm1", "tau_arm2")]
    return System(name, components, connections)


def ssd_xml(system: System) -> bytes:
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    root = _el("ssd:SystemStructureDescription", name=system.name, version="1.0")
    body = ET.SubElement(root, _q("ssd:System"), name=system.name)
    elements = ET.SubElement(body, _q("ssd:Elements"))
    for component in system.components:
        _component(elements, component, system.connections)
    connections = ET.SubElement(body, _q("ssd:Connections")) if system.connections else None
    for a, ao, b, bi in system.connections:   # (none: the schema wants no empty Connections)
        ET.SubElement(connections, _q("ssd:Connection"),
                      startElement=a, startConnector=ao, endElement=b, endConnector=bi)
    experiment = ET.SubElement(root, _q("ssd:DefaultExperiment"), startTime="0.0", stopTime=repr(system.stop))
    annotation = ET.SubElement(ET.SubElement(experiment, _q("ssd:Annotations")), _q("ssc:Annotation"),
                               type="com.opensimulationplatform")
    algorithm = ET.SubElement(annotation, _q("osp:Algorithm"))
    ET.SubElement(algorithm, _q("osp:FixedStepAlgorithm"), baseStepSize=repr(system.step))
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode").encode() + b"\n"


def _component(parent, component, connections):
    table = {v.name: v for v in VARIABLES[component.fmu]}
    node = ET.SubElement(parent, _q("ssd:Component"), name=component.name,
                         source=f"resources/{component.fmu}.fmu", type="application/x-fmu-sharedlibrary")
    used = [ao for a, ao, _, _ in connections if a == component.name]
    used += [bi for _, _, b, bi in connections if b == component.name]
    used += [n for n in component.observed if n not in used]
    connectors = ET.SubElement(node, _q("ssd:Connectors"))
    for name in used + [n for n in component.parameters if n not in used]:
        variable = table[name]      # a KeyError here is a typo in a system above
        connector = ET.SubElement(connectors, _q("ssd:Connector"), name=name, kind=variable.causality)
        ET.SubElement(connector, _q(f"ssc:{variable.type}"))
    if component.parameters:
        values = ET.SubElement(ET.SubElement(ET.SubElement(node, _q("ssd:ParameterBindings")),
                                             _q("ssd:ParameterBinding")), _q("ssd:ParameterValues"))
        pset = ET.SubElement(values, _q("ssv:ParameterSet"), version="1.0", name=PARAMETER_SET)
        parameters = ET.SubElement(pset, _q("ssv:Parameters"))
        for name, value in component.parameters.items():
            typed = ET.SubElement(ET.SubElement(parameters, _q("ssv:Parameter"), name=name),
                                  _q(f"ssv:{table[name].type}"))
            typed.set("value", _literal(value))


def _literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return value if isinstance(value, str) else repr(float(value))


def _q(tag):
    prefix, local = tag.split(":")
    return f"{{{NS[prefix]}}}{local}"


def _el(tag, **attributes):
    return ET.Element(_q(tag), attributes)


def write_ssp(system: System, path, fmu_dir=BUILD, fmus=None) -> Path:
    """Zip the SSD and each FMU the system uses (once) into path. fmus: FMU name ->
    file, for the FMUs not taken from fmu_dir (e.g. NATIVE)."""
    path = Path(path)
    sources = {fmu: Path((fmus or {}).get(fmu) or Path(fmu_dir) / f"{fmu}.fmu")
               for fmu in dict.fromkeys(c.fmu for c in system.components)}
    for fmu, source in sources.items():   # all found before anything is written: no half-written SSP
        if not source.exists():
            raise FileNotFoundError(f"{source} not found: build it with `shearer build fmu {fmu}`")
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", ssd_xml(system))
        for fmu, source in sources.items():
            archive.write(source, f"resources/{fmu}.fmu")
    return path


def build_all(out=BUILD, fmu_dir=BUILD, fmus=None) -> list:
    """Write every system of SYSTEMS and the FORCE_ONLY variants into out; returns their paths
    (SYSTEMS' first). fmus: as in write_ssp."""
    systems = (shearer_with_cutting_load(),
               shearer_with_cutting_load(ShearerParams.guided(), "ShearerWithCuttingLoadGuided"),
               shearer_with_hydraulics(), shearer_with_spring_cylinders(), shearer_with_drum_cutting())
    assert tuple(s.name for s in systems) == SYSTEMS
    systems += tuple(shearer_with_hydraulics(**options, name=name) for name, options in FORCE_ONLY.items())
    return [write_ssp(system, Path(out) / f"{system.name}.ssp", fmu_dir, fmus) for system in systems]


def main() -> int:
    for path in build_all():
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
