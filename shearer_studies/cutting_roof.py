"""Cutting into the roof (issue 28, item 6; the cutting spec; docs/cutting.md, "Studies"): the
machine preset in the closed cutting loop (shearer_core.simulate with a PickLoads) while the roof
dips a few centimetres (a seam_profile) and the leading drum's top picks cut rock; the body's and
rockers' response and its spectrum, the signature coal-rock recognition looks for.

The operating point must be stable, or the response is the regeneration's growth, not the rock's:
with the spec's default coal (A = 200 N/mm) the machine preset's rocker vibration grows (see
docs/cutting.md), so this study cuts a soft coal, A = 20 N/mm (`SOFT_COAL`), and says so.
The run starts at the loaded equilibrium (`stability.loaded_equilibrium`: the pass-mean loads and
arm torques, the static equilibrium under them, a fixed point), and the drives' reaction torques act
on the arms throughout: the rocker modes are damped at 0.8 % of critical, and a start from rest would
ring for longer than the study runs.
Units: SI inside; the table and figure say mm, mrad, kN, kN m, Hz (and rad/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shearer_core.cutting import PickLoads
from shearer_core.params import ShearerParams
from shearer_core.cutting_loop import simulate_cutting

from .cutting_speeds import PASS_SAMPLES, drum_columns, machine_picks, pick_passing_frequency
from .stability import loaded_equilibrium

SOFT_COAL = 2e4            # A (N/m): 20 N/mm, a tenth of the spec's medium-hard 200 N/mm
ROOF_DIP = 0.05            # m: the roof's drop below the leading drum's top at rest
DIP_FROM, DIP_TO = 0.14, 0.17        # m of face (s = v_h t): the roof ramps down between them
BEFORE, AFTER = (0.0, 2.0), (3.5, 5.5)   # s: windows in coal and after the dip (2 s: 0.5 Hz lines)
T_END = 5.5                # s
# RK4 steps per pick passing (1 / 504 s at the defaults; the machine's fastest mode, 181 rad/s, is
# resolved 17 times a period): a whole number, so each pick's jump into rock (kappa steps from 1 to
# rock_factor) falls at the same phase of the step grid every time and the jumps' harmonics above
# the sampling's Nyquist fold onto the pick-passing lines instead of a comb between them; and
# T / dt = 12 x 28 is whole, so t - T falls on a stored step.
STEPS_PER_PICK = 28


def roof_picks(params: ShearerParams = None, dip=ROOF_DIP, **changes) -> PickLoads:
    """The machine's drums cutting SOFT_COAL, the roof dipping by `dip` (m) between face positions
    DIP_FROM and DIP_TO (held before and after)."""
    profile = ((DIP_FROM, 0.0, 0.0), (DIP_TO, -dip, 0.0))
    return machine_picks(params, **{"cutting_resistance": SOFT_COAL, "seam_profile": profile, **changes})


def in_window(t, window) -> np.ndarray:
    """The samples of the uniform times t in [window[0], window[1]) (s), half a step's slack on
    each end for round-off."""
    half = 0.5 * (t[1] - t[0])
    return (t >= window[0] - half) & (t < window[1] - half)


def amplitude_spectrum(t, y, window) -> tuple:
    """(frequencies in Hz, single-sided amplitude in y's unit) of y over t in [window): linear trend
    removed, Hann-weighted, scaled so a sinusoid on a line reads its amplitude."""
    mask = in_window(t, window)
    ts, ys = t[mask], y[mask]
    ys = ys - np.polyval(np.polyfit(ts, ys, 1), ts)
    hann = np.hanning(ys.size + 2)[1:-1]
    amplitude = 2.0 * np.abs(np.fft.rfft(ys * hann)) / hann.sum()
    return np.fft.rfftfreq(ys.size, ts[1] - ts[0]), amplitude


@dataclass
class RoofRun:
    """The closed-loop run (a CuttingResult), its PickLoads and ShearerParams, and the time the
    roof starts and ends dipping (s)."""

    result: object
    picks: PickLoads
    params: ShearerParams
    dip_times: tuple

    def series(self) -> dict:
        """name -> (values in unit, unit) of what the study shows, per kept step."""
        r, lead = self.result, drum_columns(self.picks)[0]
        return {"f_x lead": (r.loads[:, lead[0]] * 1e-3, "kN"), "f_y lead": (r.loads[:, lead[1]] * 1e-3, "kN"),
                "M lead": (r.torques[:, lead[2] - 4] * 1e-3, "kN m"),
                "u": (r.q[:, 0] * 1e3, "mm"), "w": (r.q[:, 1] * 1e3, "mm"), "theta": (r.q[:, 2] * 1e3, "mrad"),
                "phi1": (r.q[:, 3] * 1e3, "mrad"), "phi2": (r.q[:, 4] * 1e3, "mrad"),
                "d_y lead": (r.observables[f"drum{self.picks.leading_drum}_y"] * 1e3, "mm")}


def roof_run(params: ShearerParams = None, picks: PickLoads = None, t_end=T_END, dt=None) -> RoofRun:
    """The machine (default ShearerParams.machine()) cutting under the dipping roof (default
    roof_picks()), from its loaded equilibrium in coal; dt (s) default 1 / (STEPS_PER_PICK x the
    pick-passing frequency)."""
    params = ShearerParams.machine() if params is None else params
    picks = roof_picks(params) if picks is None else picks
    dt = 1.0 / (STEPS_PER_PICK * pick_passing_frequency(picks)) if dt is None else dt
    in_coal = picks.replace(seam_profile=None)
    q0 = loaded_equilibrium(params, in_coal, samples=PASS_SAMPLES)[0]     # the arm torques' mean held too
    result = simulate_cutting(params, picks, t_end, dt, x0=np.concatenate([q0, np.zeros(5)]))
    rows = picks.seam_profile
    times = tuple((row[0] - picks.face_start) / picks.haulage_speed for row in (rows[0], rows[-1])) \
        if rows and picks.haulage_speed > 0 else ()
    return RoofRun(result, picks, params, times)


def rock_torque_ratio(picks: PickLoads, drum_drop: float) -> float:
    """The spec's mean torque under the dipped roof over that in coal, for the rigid leading drum
    lowered by drum_drop (m, >= 0) under the profile's last dip: picks with sin phi > 1 - delta / r,
    delta = dip - drum_drop, cut rock rock_factor times harder, and over the front half the chip
    f_z |cos phi| integrates to 2 f_z in all, to f_z delta / r over that arc."""
    r = picks.r_drum1 if picks.leading_drum == 1 else picks.r_drum2
    dip = -picks.seam_profile[-1][1]
    delta = max(dip - drum_drop, 0.0)
    return 1.0 + (picks.rock_factor - 1.0) * delta / (2.0 * r)


@dataclass(frozen=True)
class Window:
    """Means and pick-passing lines over one window: mean (name -> value), line (name -> the
    amplitude spectrum at the pick-passing frequency), peak (name -> the frequency of the
    largest line above 1 Hz, Hz)."""

    span: tuple
    mean: dict
    line: dict
    peak: dict


def window_summary(run: RoofRun, span) -> Window:
    t, series = run.result.t, run.series()
    f_pick = pick_passing_frequency(run.picks)
    mask = in_window(t, span)
    means, lines, peaks = {}, {}, {}
    for name, (values, _) in series.items():
        means[name] = float(values[mask].mean())
        freq, amplitude = amplitude_spectrum(t, values, span)
        lines[name] = float(amplitude[np.argmin(np.abs(freq - f_pick))])
        above = freq > 1.0
        peaks[name] = float(freq[above][np.argmax(amplitude[above])])
    return Window(span, means, lines, peaks)


ROOF_TABLE_ROWS = ("f_x lead", "f_y lead", "M lead", "d_y lead", "u", "w", "theta", "phi1", "phi2")


def roof_table(run: RoofRun, before=BEFORE, after=AFTER) -> str:
    """A markdown table: each quantity's mean, its line at the pick-passing frequency and its
    largest line above 1 Hz, in coal (before) and after the dip."""
    series, b, a = run.series(), window_summary(run, before), window_summary(run, after)
    f_pick = pick_passing_frequency(run.picks)
    line = f"{f_pick:.1f} Hz ({2 * math.pi * f_pick:.0f} rad/s)"
    head = (f"| quantity | unit | mean, coal | mean, rock | line at {line}, coal | rock "
            "| largest line > 1 Hz, coal (Hz) | rock (Hz) |")
    lines = [head, "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name in ROOF_TABLE_ROWS:
        unit = series[name][1]
        lines.append(f"| {name} | {unit} | {b.mean[name]:.4g} | {a.mean[name]:.4g} | {b.line[name]:.3g} "
                     f"| {a.line[name]:.3g} | {b.peak[name]:.1f} | {a.peak[name]:.1f} |")
    return "\n".join(lines)


def roof_report(run: RoofRun, before=BEFORE, after=AFTER) -> str:
    """The operating point, roof_table, and the leading drum's mean torque in rock over coal beside
    rock_torque_ratio's prediction at the drum's mean drop after the dip."""
    picks, t = run.picks, run.result.t
    b, a = window_summary(run, before), window_summary(run, after)
    drop = -a.mean["d_y lead"] * 1e-3
    dip = -picks.seam_profile[-1][1]
    start, end = (f"{value:.2f}" for value in run.dip_times)
    point = (f"The machine preset, A = {picks.cutting_resistance:g} N/m ({picks.cutting_resistance * 1e-3:g} N/mm), "
             f"v_h = {picks.haulage_speed * 60:g} m/min, Omega = {picks.drum_speed * 30 / math.pi:g} rpm; "
             f"the roof dips {dip * 1e3:g} mm between s = {picks.seam_profile[0][0]:g} and "
             f"{picks.seam_profile[-1][0]:g} m of face (t = {start}-{end} s); RK4, dt = 1/{1 / (t[1] - t[0]):.0f} s, "
             f"from the loaded equilibrium; windows: coal {before[0]:g}-{before[1]:g} s, rock "
             f"{after[0]:g}-{after[1]:g} s.")
    ratio = (f"The leading drum's mean torque, rock over coal: {a.mean['M lead'] / b.mean['M lead']:.4f}; the spec's "
             f"rock_factor predicts {rock_torque_ratio(picks, drop):.4f} for the rigid drum {drop * 1e3:.3f} mm "
             "below rest (its mean drop after the dip).")
    return "\n\n".join([point, roof_table(run, before, after), ratio])


def plot_roof(run: RoofRun, path, before=BEFORE, after=AFTER,
              title="Cutting into the roof: the machine preset, soft coal, the roof dipping 5 cm"):
    """Left: the leading drum's load (kN), the body's u, w (mm) and theta (mrad), the rockers'
    phi1, phi2 (mrad) against time, the dip shaded. Right: their amplitude spectra (Hz below,
    rad/s above) after the dip (solid) and in coal (thin), the pick-passing frequency marked."""
    from .plots import _pyplot
    plt = _pyplot()
    t, series = run.result.t, run.series()
    panels = ((("f_x lead", "f_y lead"), "leading drum load (kN)"), (("u", "w"), "body u, w (mm)"),
              (("theta",), "body θ (mrad)"), (("phi1", "phi2"), "rockers φ1, φ2 (mrad)"))
    f_pick = pick_passing_frequency(run.picks)
    fig, axes = plt.subplots(len(panels), 2, figsize=(12, 10), gridspec_kw={"width_ratios": (1.3, 1)})
    for (names, label), (ax_t, ax_f) in zip(panels, axes):
        for colour, name in zip(("C0", "C1"), names):
            values, unit = series[name]
            ax_t.plot(t, values, lw=0.7, color=colour, label=name)
            for span, style in ((after, dict(lw=0.9)), (before, dict(lw=0.6, alpha=0.5, ls="--"))):
                freq, amplitude = amplitude_spectrum(t, values, span)
                ax_f.semilogy(freq[1:], amplitude[1:], color=colour, **style,
                              label=f"{name}, {'rock' if span is after else 'coal'}")
        if run.dip_times:
            ax_t.axvspan(*run.dip_times, color="0.85", label="roof dipping")
        ax_t.set_ylabel(label)
        ax_f.set_ylabel(f"amplitude ({series[names[0]][1]})")
        ax_f.axvline(f_pick, color="k", lw=0.6, ls=":")
        ax_f.set_xlim(0.0, 3.2 * f_pick)
        for ax in (ax_t, ax_f):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, loc="upper left" if ax is ax_t else "upper right")
    for ax in axes[:, 1]:
        ax.annotate(f"pick passing z Ω / 2π = {f_pick:.1f} Hz", (f_pick, 0.0), xycoords=("data", "axes fraction"),
                    xytext=(3, 4), textcoords="offset points", fontsize=7)
    top = axes[0, 1].secondary_xaxis("top", functions=(lambda f: 2 * np.pi * f, lambda w: w / (2 * np.pi)))
    top.set_xlabel("ω (rad/s)")
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("f (Hz)")
    for ax in axes[:-1, 0]:
        ax.set_xlabel("t (s)")
    for ax in axes[:-1, 1]:
        ax.set_xlabel("f (Hz)")
    fig.suptitle(f"{title}\nspectra: after the dip {after[0]:g}-{after[1]:g} s (rock, solid), "
                 f"before it {before[0]:g}-{before[1]:g} s (coal, dashed)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
