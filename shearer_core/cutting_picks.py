"""The drums' loads from their picks (the cutting spec, /work/shared/cutting-spec.md; docs/cutting.md):
the one source of the pick model, in the subset that shearer_codegen.libm translates to C
(scalar floats and ints, arrays passed in, while/for loops; see libm_source.py), so a C doStep
can print it instead of keeping a second copy. shearer_core.cutting.PickLoads is its numpy face.

Units: m, s, rad, N, N m, Pa. Drum i = 1 (left), 2 (right); d = (d1x, d1y, d2x, d2y) the drums'
displacements from rest, d_delayed the same one pass period T = 2 pi / (Omega m) earlier.
sin and cos are the kernel's own (the same bits in Python, numba and C).
"""
from ._kernel import shearer_cos, shearer_sin

CUTTING_TWO_PI = 6.283185307179586
CUTTING_DBL_MAX = 1.7976931348623157e308


def cutting_finite(x: float) -> int:
    """1 if x is finite, else 0 (NaN tested by equality first: no FP exception)."""
    if x != x:
        return 0
    if abs(x) > CUTTING_DBL_MAX:
        return 0
    return 1


def cutting_pass_period(drum_speed: float, vanes: int) -> float:
    """T = 2 pi / (Omega m) (s): the time between two picks of one line at the same angle."""
    return CUTTING_TWO_PI / (drum_speed * float(vanes))


def cutting_seam_offset(s: float, profile: list, n_profile: int, column: int) -> float:
    """The seam profile's offset (column 1: roof, 2: floor; m, world y) at face position s:
    profile holds n_profile rows (s, roof, floor) with s strictly increasing, linearly
    interpolated, held at its ends; no rows: 0."""
    if n_profile == 0:
        return 0.0
    if s <= profile[0]:
        return profile[column]
    last: int = 3 * (n_profile - 1)
    if s >= profile[last]:
        return profile[last + column]
    i: int = 3
    while profile[i] < s:
        i = i + 3
    s0: float = profile[i - 3]
    v0: float = profile[i - 3 + column]
    return v0 + (profile[i + column] - v0) * ((s - s0) / (profile[i] - s0))


def cutting_seam_into(s: float, leading_drum: int, drum1_rest_y: float, drum2_rest_y: float, r_drum1: float,
                      r_drum2: float, roof_clearance: float, floor_clearance: float, profile: list, n_profile: int,
                      out: list) -> None:
    """(y_floor, y_roof, y_top) into out (world y, m) at face position s: the roof above the leading
    drum's nominal circle, the floor below the trailing drum's, both moved by the profile; y_top the
    leading drum's lowest nominal point (the trailing drum cuts only below it)."""
    y_lead: float = drum1_rest_y
    r_lead: float = r_drum1
    y_trail: float = drum2_rest_y
    r_trail: float = r_drum2
    if leading_drum == 2:
        y_lead = drum2_rest_y
        r_lead = r_drum2
        y_trail = drum1_rest_y
        r_trail = r_drum1
    out[0] = y_trail - r_trail - floor_clearance + cutting_seam_offset(s, profile, n_profile, 2)
    out[1] = y_lead + r_lead + roof_clearance + cutting_seam_offset(s, profile, n_profile, 1)
    out[2] = y_lead - r_lead


def cutting_strength(y_tip: float, y_floor: float, y_roof: float, band_bottom: float, band_top: float,
                     rock_factor: float, band_factor: float) -> float:
    """kappa(y_tip): kappa_rock outside [y_floor, y_roof], kappa_band in [band_bottom, band_top]
    (a band only when band_bottom < band_top), else 1 (coal)."""
    if y_tip < y_floor or y_tip > y_roof:
        return rock_factor
    if band_bottom < band_top and band_bottom <= y_tip and y_tip <= band_top:
        return band_factor
    return 1.0


def cutting_drum_into(t: float, dx: float, dy: float, dx_delayed: float, dy_delayed: float,
                      vx_delayed: float, vy_delayed: float, rates: int,
                      y_centre: float, r: float, sense: int, phase: float, capped: int, y_top: float,
                      e_hx: float, feed: float, drum_speed: float, vanes: int, lines: int, lacing: float,
                      cutting_resistance: float, normal_ratio: float, evans: int, evans_coefficient: float,
                      y_floor: float, y_roof: float, band_bottom: float, band_top: float,
                      rock_factor: float, band_factor: float, out: list, at: int) -> None:
    """One drum's reaction f = -sum (F_c t + F_n n) over its cutting picks into out[at], out[at + 1]
    (N, world x, y), and sum F_c into out[at + 2] (N). feed = v_h T (m per pass); e_h = (e_hx, 0);
    capped: the pick must be at or below y_top (the trailing drum).
    rates = 1: also their first and second time derivatives into out[at + 3 .. at + 5] and
    out[at + 6 .. at + 8] (N/s, N/s^2), the drum's displacement held, the delayed one moving at
    (vx_delayed, vy_delayed) (m/s, no second derivative: a linear interpolant), the same picks
    cutting (between the instants where a pick enters or leaves the cut or kappa jumps):
    n' = Omega t, t' = -Omega n, h' = -v_delayed . n + Omega regen . t,
    h'' = -2 Omega v_delayed . t - Omega^2 h,
    f' = -sum [(F_c' + Omega F_n) t + (F_n' - Omega F_c) n],
    f'' = -sum [(F_c'' - Omega^2 F_c + 2 Omega F_n') t + (F_n'' - Omega^2 F_n - 2 Omega F_c') n]."""
    sigma: float = float(sense)
    delta: float = lacing * CUTTING_TWO_PI / float(vanes * lines)
    rotation: float = phase + sigma * drum_speed * t
    regen_x: float = e_hx * feed + (dx - dx_delayed)
    regen_y: float = dy - dy_delayed
    fx: float = 0.0
    fy: float = 0.0
    cutting: float = 0.0
    l: int = 0
    k: int = 0
    phi: float = 0.0
    nx: float = 0.0
    ny: float = 0.0
    h: float = 0.0
    y_tip: float = 0.0
    kappa: float = 0.0
    f_c: float = 0.0
    f_n: float = 0.0
    tx: float = 0.0
    ty: float = 0.0
    h1: float = 0.0
    h2: float = 0.0
    fc1: float = 0.0
    fc2: float = 0.0
    a1: float = 0.0
    b1: float = 0.0
    a2: float = 0.0
    b2: float = 0.0
    fx1: float = 0.0
    fy1: float = 0.0
    cutting1: float = 0.0
    fx2: float = 0.0
    fy2: float = 0.0
    cutting2: float = 0.0
    omega2: float = drum_speed * drum_speed
    for l in range(lines):
        for k in range(vanes):
            phi = rotation + CUTTING_TWO_PI * float(k) / float(vanes) + float(l) * delta
            nx = shearer_cos(phi)
            ny = shearer_sin(phi)
            h = regen_x * nx + regen_y * ny
            y_tip = y_centre + dy + r * ny
            if e_hx * nx > 0.0 and h > 0.0 and (capped == 0 or y_tip <= y_top):
                kappa = cutting_strength(y_tip, y_floor, y_roof, band_bottom, band_top, rock_factor, band_factor)
                if evans == 0:
                    f_c = kappa * cutting_resistance * h
                else:
                    f_c = kappa * evans_coefficient * h * h
                f_n = normal_ratio * f_c
                # t = sigma (-sin phi, cos phi), n = (cos phi, sin phi)
                fx = fx - (f_c * (sigma * (-ny)) + f_n * nx)
                fy = fy - (f_c * (sigma * nx) + f_n * ny)
                cutting = cutting + f_c
                if rates == 1:
                    tx = sigma * (-ny)
                    ty = sigma * nx
                    h1 = drum_speed * (regen_x * tx + regen_y * ty) - (vx_delayed * nx + vy_delayed * ny)
                    h2 = -(2.0 * drum_speed * (vx_delayed * tx + vy_delayed * ty)) - omega2 * h
                    if evans == 0:
                        fc1 = kappa * cutting_resistance * h1
                        fc2 = kappa * cutting_resistance * h2
                    else:
                        fc1 = kappa * evans_coefficient * 2.0 * h * h1
                        fc2 = kappa * evans_coefficient * 2.0 * (h1 * h1 + h * h2)
                    a1 = fc1 + drum_speed * f_n
                    b1 = normal_ratio * fc1 - drum_speed * f_c
                    a2 = fc2 - omega2 * f_c + 2.0 * drum_speed * (normal_ratio * fc1)
                    b2 = normal_ratio * fc2 - omega2 * f_n - 2.0 * drum_speed * fc1
                    fx1 = fx1 - (a1 * tx + b1 * nx)
                    fy1 = fy1 - (a1 * ty + b1 * ny)
                    cutting1 = cutting1 + fc1
                    fx2 = fx2 - (a2 * tx + b2 * nx)
                    fy2 = fy2 - (a2 * ty + b2 * ny)
                    cutting2 = cutting2 + fc2
    out[at] = fx
    out[at + 1] = fy
    out[at + 2] = cutting
    if rates == 1:
        out[at + 3] = fx1
        out[at + 4] = fy1
        out[at + 5] = cutting1
        out[at + 6] = fx2
        out[at + 7] = fy2
        out[at + 8] = cutting2


def cutting_loads_rates_into(t: float, d: list, d_delayed: list, v_delayed: list, rates: int,
                             haulage_speed: float, drum_speed: float, vanes: int, lines: int, lacing: float,
                             drum_phase1: float, drum_phase2: float, r_drum1: float, r_drum2: float,
                             sense1: int, sense2: int, leading_drum: int,
                             cutting_resistance: float, normal_ratio: float, evans: int,
                             tensile_strength: float, compressive_strength: float, tip_angle: float,
                             rock_factor: float, band_factor: float, roof_clearance: float,
                             floor_clearance: float, profile: list, n_profile: int, face_start: float,
                             band_bottom: float, band_top: float, drum1_rest_y: float, drum2_rest_y: float,
                             out: list) -> int:
    """cutting_loads_into's outputs into out[0..7]; rates = 1: also their first and second time
    derivatives into out[8..15] and out[16..23] (per s, per s^2) with d held and d_delayed moving
    at v_delayed (m/s; cutting_drum_into). v_delayed is not checked (rates = 0 ignores it)."""

    if cutting_finite(t) == 0:
        return 1
    j: int = 0
    for j in range(4):
        if cutting_finite(d[j]) == 0:
            return 2 + j
    for j in range(4):
        if cutting_finite(d_delayed[j]) == 0:
            return 6 + j
    drums: list = [0.0] * 18
    feed: float = haulage_speed * cutting_pass_period(drum_speed, vanes)
    e_hx: float = 1.0 if leading_drum == 2 else -1.0
    seam: list = [0.0] * 3
    cutting_seam_into(face_start + haulage_speed * t, leading_drum, drum1_rest_y, drum2_rest_y,
                      r_drum1, r_drum2, roof_clearance, floor_clearance, profile, n_profile, seam)
    half: float = 0.5 * tip_angle
    cos_half: float = shearer_cos(half)
    evans_coefficient: float = 8.0 * CUTTING_TWO_PI * tensile_strength * tensile_strength / (
        compressive_strength * cos_half * cos_half)
    cutting_drum_into(t, d[0], d[1], d_delayed[0], d_delayed[1], v_delayed[0], v_delayed[1], rates,
                               drum1_rest_y, r_drum1, sense1,
                               drum_phase1, 1 if leading_drum == 2 else 0, seam[2], e_hx, feed, drum_speed,
                               vanes, lines, lacing, cutting_resistance, normal_ratio, evans,
                               evans_coefficient, seam[0], seam[1], band_bottom, band_top,
                               rock_factor, band_factor, drums, 0)
    cutting_drum_into(t, d[2], d[3], d_delayed[2], d_delayed[3], v_delayed[2], v_delayed[3], rates,
                               drum2_rest_y, r_drum2, sense2,
                               drum_phase2, 1 if leading_drum == 1 else 0, seam[2], e_hx, feed, drum_speed,
                               vanes, lines, lacing, cutting_resistance, normal_ratio, evans,
                               evans_coefficient, seam[0], seam[1], band_bottom, band_top,
                               rock_factor, band_factor, drums, 9)
    order: int = 0
    for order in range(1 + 2 * rates):
        # drum 1's value and derivatives at drums[3 order ..], drum 2's at drums[9 + 3 order ..]
        out[8 * order] = drums[3 * order]
        out[8 * order + 1] = drums[3 * order + 1]
        out[8 * order + 2] = drums[9 + 3 * order]
        out[8 * order + 3] = drums[10 + 3 * order]
        out[8 * order + 4] = r_drum1 * drums[3 * order + 2]
        out[8 * order + 5] = r_drum2 * drums[11 + 3 * order]
        out[8 * order + 6] = -(float(sense1) * out[8 * order + 4])
        out[8 * order + 7] = -(float(sense2) * out[8 * order + 5])
    return 0


def cutting_loads_into(t: float, d: list, d_delayed: list,
                       haulage_speed: float, drum_speed: float, vanes: int, lines: int, lacing: float,
                       drum_phase1: float, drum_phase2: float, r_drum1: float, r_drum2: float,
                       sense1: int, sense2: int, leading_drum: int,
                       cutting_resistance: float, normal_ratio: float, evans: int,
                       tensile_strength: float, compressive_strength: float, tip_angle: float,
                       rock_factor: float, band_factor: float, roof_clearance: float, floor_clearance: float,
                       profile: list, n_profile: int, face_start: float, band_bottom: float, band_top: float,
                       drum1_rest_y: float, drum2_rest_y: float, out: list) -> int:
    """out = (f1, f2, f3, f4, M_drum1, M_drum2, tau_arm1, tau_arm2) at time t (N, N m), from the drums'
    displacements d (now) and d_delayed (at t - T). Returns 0, or 1 + the index of the first input
    that is not finite (0: t, 1..4: d, 5..8: d_delayed); out is then untouched.
    evans: 0 the linear law F_c = kappa A h, 1 Evans' F_c = kappa 16 pi sigma_t^2 h^2 / (sigma_c cos^2(theta/2))."""
    still: list = [0.0] * 4
    return cutting_loads_rates_into(t, d, d_delayed, still, 0, haulage_speed, drum_speed, vanes, lines, lacing,
                                    drum_phase1, drum_phase2, r_drum1, r_drum2, sense1, sense2, leading_drum,
                                    cutting_resistance, normal_ratio, evans, tensile_strength,
                                    compressive_strength, tip_angle, rock_factor, band_factor, roof_clearance,
                                    floor_clearance, profile, n_profile, face_start, band_bottom, band_top,
                                    drum1_rest_y, drum2_rest_y, out)
