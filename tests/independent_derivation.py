"""An independent derivation of the shearer model with sympy.physics.mechanics.

Test helper, deliberately sharing nothing with `shearer_codegen.derivation`: the
model is built from frames, points, a rigid body and two particles, and every
element acts through point forces (no potentials, no Rayleigh function), so
the generalized forces come from LagrangesMethod's partial velocities rather
than from dU/dq and dD/dqd. The hydraulic cylinders are real geometry (a
body-fixed base point and a rocker point), not the spec's s3/s4 formula; the
traction element is a horizontal spring-damper from each walking unit's body
point A_i to a ground point that follows nothing (its deformation is the world
x of A_i minus its rest x, not the spec's s5/s6 formula).
Conventions: shared/model-spec.md ("the spec").
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.physics import mechanics as me

# The spec's parameter names; values are looked up by name, never by position.
PARAMETER_NAMES = ("H", "L", "L1", "L2", "R1", "R2", "h", "R", "alpha1", "alpha2", "b1", "b2",
                   "k1", "k2", "k3", "k4", "c1", "c2", "c3", "c4", "k5", "k6", "c5", "c6",
                   "m1", "m2", "rho", "g")


@dataclass
class Mechanics:
    """Symbols and expressions of the independent model, q and qd as plain symbols."""

    q: list
    qd: list
    f: list
    F_cyl: list
    params: list
    mass_matrix: sp.Matrix     # 5 x 5
    forcing: sp.Matrix         # 5 x 1: mass_matrix qdd = forcing
    deformations: list         # s1..s4, then traction s5, s6 (m)
    deformation_rates: list    # ds/dt (m/s), same order
    drum_positions: list       # world x1, y1, x2, y2 (m), absolute
    drum_velocities: list      # their rates (m/s)
    kinetic_energy: sp.Expr    # T (J)
    potential_energy: sp.Expr  # U (J), springs (traction too) plus gravity (reference: world y = 0)
    cylinder_base: list        # body-frame (x, y) of the cylinder base points (m)


def _spring_damper(end, anchor, k, c, free_length, N):
    """Point forces of a spring-damper between two points; force -(k s + c sdot) on `end`."""
    d = end.pos_from(anchor)
    # World components squared, not d.dot(d): that expands into terms ~ R^2 which
    # cancel to ~ h^2 and would cost three digits of s.
    length = sp.sqrt(d.dot(N.x) ** 2 + d.dot(N.y) ** 2)
    s = length - free_length
    s_dot = (end.vel(N) - anchor.vel(N)).dot(d) / length
    force = -(k * s + c * s_dot) * d / length
    return [(end, force), (anchor, -force)], s, s_dot, d / length


def derive() -> Mechanics:
    q = list(me.dynamicsymbols("u w theta phi1 phi2"))
    t = me.dynamicsymbols._t
    qd = [qi.diff(t) for qi in q]
    u, w, theta, phi1, phi2 = q
    f = list(sp.symbols("f1:5", real=True))
    F_cyl = list(sp.symbols("Fc1 Fc2", real=True))
    P = {name: sp.Symbol(name, real=True) for name in PARAMETER_NAMES}
    H, L, L1, L2, R1, R2 = (P[n] for n in ("H", "L", "L1", "L2", "R1", "R2"))
    h, R, a1, a2, b1, b2 = (P[n] for n in ("h", "R", "alpha1", "alpha2", "b1", "b2"))
    k = [P[f"k{j}"] for j in range(1, 7)]
    c = [P[f"c{j}"] for j in range(1, 7)]
    m1, m2, rho, g = P["m1"], P["m2"], P["rho"], P["g"]

    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (theta, N.z))
    # Rocker frames: their x axes are the spec's e1, e2.
    C1 = B.orientnew("C1", "Axis", (sp.pi - a1 - phi1, B.z))
    C2 = B.orientnew("C2", "Axis", (a2 + phi2, B.z))

    origin = me.Point("O")
    origin.set_vel(N, 0)
    centre = origin.locatenew("G", u * N.x + w * N.y)
    centre.set_vel(N, qd[0] * N.x + qd[1] * N.y)

    def body_point(name, x, y):
        point = centre.locatenew(name, x * B.x + y * B.y)
        point.v2pt_theory(centre, N, B)
        return point

    def rocker_point(name, hinge, frame, distance):
        point = hinge.locatenew(name, distance * frame.x)
        point.v2pt_theory(hinge, N, frame)
        return point

    def ground_point(name, x, y):
        point = origin.locatenew(name, x * N.x + y * N.y)
        point.set_vel(N, 0)
        return point

    hinge1, hinge2 = body_point("O1", -L / 2, 0), body_point("O2", L / 2, 0)
    drum1 = rocker_point("D1", hinge1, C1, L1)
    drum2 = rocker_point("D2", hinge2, C2, L2)

    # Cylinder bases: (rocker point at phi = 0) - b_i t_i, t_i = d e_i / d phi_i at 0.
    e1_0, t1 = (-sp.cos(a1), sp.sin(a1)), (sp.sin(a1), sp.cos(a1))
    e2_0, t2 = (sp.cos(a2), sp.sin(a2)), (-sp.sin(a2), sp.cos(a2))
    base1_xy = (-L / 2 + R1 * e1_0[0] - b1 * t1[0], R1 * e1_0[1] - b1 * t1[1])
    base2_xy = (L / 2 + R2 * e2_0[0] - b2 * t2[0], R2 * e2_0[1] - b2 * t2[1])
    base1, base2 = body_point("Bs1", *base1_xy), body_point("Bs2", *base2_xy)
    rod1 = rocker_point("P1", hinge1, C1, R1)
    rod2 = rocker_point("P2", hinge2, C2, R2)

    # Walking units: body points A_i, ground ends A_i - (0, h) with the world at rest.
    walk1, walk2 = body_point("A1", -R, -H / 2), body_point("A2", R, -H / 2)
    foot1, foot2 = ground_point("F1", -R, -H / 2 - h), ground_point("F2", R, -H / 2 - h)

    forces, s, s_dot = [], [], []
    elements = ((walk1, foot1, h), (walk2, foot2, h), (rod1, base1, b1), (rod2, base2, b2))
    axes = []
    for j, (end, anchor, free_length) in enumerate(elements):
        pair, s_j, s_dot_j, axis = _spring_damper(end, anchor, k[j], c[j], free_length, N)
        forces += pair
        s.append(s_j)
        s_dot.append(s_dot_j)
        axes.append(axis)
    # Traction: a horizontal spring-damper at A_i, force -(k s + c sdot) N.x on A_i with
    # s the world x of A_i from its rest x (-R or +R), held by the ground.
    for j, (point, rest_x) in enumerate(((walk1, -R), (walk2, R)), start=4):
        s_j = point.pos_from(origin).dot(N.x) - rest_x
        s_dot_j = point.vel(N).dot(N.x)
        forces.append((point, -(k[j] * s_j + c[j] * s_dot_j) * N.x))
        s.append(s_j)
        s_dot.append(s_dot_j)
    # External cylinder forces, pushing the cylinder longer: equal and opposite at its ends.
    for (end, anchor, _), axis, F in zip(elements[2:], axes[2:], F_cyl):
        forces += [(end, F * axis), (anchor, -F * axis)]

    M = rho * L * H
    J = M * (L ** 2 + H ** 2) / 12
    body = me.RigidBody("body", centre, B, M, (me.inertia(B, 0, 0, J), centre))
    drums = [me.Particle("drum1", drum1, m1), me.Particle("drum2", drum2, m2)]
    forces += [(drum1, f[0] * N.x + f[1] * N.y), (drum2, f[2] * N.x + f[3] * N.y)]
    forces += [(centre, -M * g * N.y), (drum1, -m1 * g * N.y), (drum2, -m2 * g * N.y)]

    method = me.LagrangesMethod(me.Lagrangian(N, body, *drums), q, forcelist=forces, frame=N)
    method.form_lagranges_equations()

    drum_xy = [drum1.pos_from(origin).dot(N.x), drum1.pos_from(origin).dot(N.y),
               drum2.pos_from(origin).dot(N.x), drum2.pos_from(origin).dot(N.y)]
    drum_v = [drum1.vel(N).dot(N.x), drum1.vel(N).dot(N.y),
              drum2.vel(N).dot(N.x), drum2.vel(N).dot(N.y)]
    T = body.kinetic_energy(N) + sum(p.kinetic_energy(N) for p in drums)
    U = (sum(k[j] * s[j] ** 2 / 2 for j in range(6))
         + g * (M * w + m1 * drum_xy[1] + m2 * drum_xy[3]))

    # Plain symbols for q and qd so that lambdify sees ordinary arguments.
    q_sym = list(sp.symbols("u w theta phi1 phi2", real=True))
    qd_sym = list(sp.symbols("ud wd thetad phi1d phi2d", real=True))
    qdd = [v.diff(t) for v in qd]
    plain = dict(zip(qd, qd_sym)), dict(zip(q, q_sym))

    def to_plain(expr):
        return me.msubs(expr, *plain)
    assert not any(to_plain(e).has(*qdd) for e in method.forcing)
    return Mechanics(
        q=q_sym, qd=qd_sym, f=f, F_cyl=F_cyl, params=[P[n] for n in PARAMETER_NAMES],
        mass_matrix=to_plain(method.mass_matrix), forcing=to_plain(method.forcing),
        deformations=[to_plain(e) for e in s], deformation_rates=[to_plain(e) for e in s_dot],
        drum_positions=[to_plain(e) for e in drum_xy], drum_velocities=[to_plain(e) for e in drum_v],
        kinetic_energy=to_plain(T), potential_energy=to_plain(U),
        cylinder_base=[base1_xy, base2_xy])


class NumericModel:
    """Lambdified evaluation of a derived model; parameters passed as a ShearerParams."""

    def __init__(self, mechanics: Mechanics):
        self.mechanics = mechanics
        m = mechanics
        self._args = m.q + m.qd + m.f + m.F_cyl + m.params
        self._dynamics = sp.lambdify(self._args, [m.mass_matrix, m.forcing], "numpy", cse=True)
        observed = (m.deformations + m.deformation_rates + m.drum_positions + m.drum_velocities
                    + [m.kinetic_energy, m.potential_energy])
        self._observed = sp.lambdify(self._args, observed, "numpy", cse=True)

    def _values(self, q, qd, f, params, F_cyl):
        named = params.as_dict()
        return [*map(float, q), *map(float, qd), *map(float, f), *map(float, F_cyl),
                *(named[name] for name in PARAMETER_NAMES)]

    def mass_matrix_and_forcing(self, q, qd, f, params, F_cyl=(0.0, 0.0)):
        mass, forcing = self._dynamics(*self._values(q, qd, f, params, F_cyl))
        return np.asarray(mass, dtype=float), np.asarray(forcing, dtype=float).reshape(5)

    def accelerations(self, q, qd, f, params, F_cyl=(0.0, 0.0)):
        return np.linalg.solve(*self.mass_matrix_and_forcing(q, qd, f, params, F_cyl))

    def observables(self, q, qd, params):
        """s (6: s1..s4, traction s5, s6), s_dot (6), absolute drum positions (4),
        drum velocities (4), T, U."""
        values = self._observed(*self._values(q, qd, (0.0,) * 4, params, (0.0, 0.0)))
        values = np.asarray(values, dtype=float)
        return {"s": values[0:6], "s_dot": values[6:12], "drum_xy": values[12:16],
                "drum_v": values[16:20], "T": values[20], "U": values[21]}


class CommittedDerivation:
    """shearer_codegen.derivation.derive(), freshly run and lambdified (mass matrix, rhs,
    the port forces substituted into rhs)."""

    def __init__(self):
        from shearer_codegen import derivation
        d = derivation.derive()
        self._names = [str(p) for p in d.params]
        strokes = dict(zip(d.stroke_symbols, d.strokes))
        rhs = d.rhs.subs({F: law.subs(strokes) for F, law in zip(d.F_port, d.port_forces)})
        args = d.q + d.qd + d.f + d.port + d.params
        self._dynamics = sp.lambdify(args, [d.mass_matrix, rhs], "numpy", cse=True)

    def accelerations(self, q, qd, f, params, port=(0.0, 0.0)):
        """port: 2 held cylinder forces, or the kernel's 10-value port."""
        named = params.as_dict()
        port = list(port) + [0.0] * (10 - len(port))
        mass, rhs = self._dynamics(*map(float, q), *map(float, qd), *map(float, f),
                                   *map(float, port), *(named[n] for n in self._names))
        return np.linalg.solve(np.asarray(mass, float), np.asarray(rhs, float).reshape(5))
