"""Classical fixed-step fourth-order Runge-Kutta (the paper's method).

The state is x = (q, qd), 10 values. Loads are sampled at the RK4 stage times
t, t + dt/2 and t + dt; the caller passes them in, so the same step serves the
simulator (loads evaluated at stage times) and the FMU (inputs held over a
communication step, or extrapolated from their time derivatives: FMI's
fmi2SetRealInputDerivatives). The port (`port`, N_PORT values, see
`_kernel.accelerations_into`: the hydraulic port, then the arm torques) is
passed per stage like the loads; its impedance acts about the strokes at the
start of the communication step, which `advance_held` takes from the state.

Every function here works on plain indexable containers with scalar loops:
Python lists for the pure-Python path, numpy arrays for the numba path
(`shearer_core.backend` compiles these very functions). Callers allocate all
buffers, so nothing here allocates per step. Every function is written in
the subset that shearer_codegen.subset_c translates to C (annotated; `rows`: a
2-D scratch, rows of dostep.WORK_COLS in C; `rows[N]`: rows of N): the
generated _dostep.c holds the RK4 translated, the benchmark C
(codegen_c.generate_c) the drivers too, the one source of the RK4 in Python,
numba and C. Define a callee before its callers.
"""
from __future__ import annotations

from ._kernel import OBSERVABLES, PORT, accelerations_into, observables_into, port_strokes_into

N_STATES = 10
N_OBSERVABLES = len(OBSERVABLES)
N_PORT = len(PORT)   # the hydraulic port's 10 values, then the arm torques tau_arm1, tau_arm2


def derivative_into(x: list, f: list, port: list, p: list, dx: list, acc: list) -> None:
    """dx = (qd, qdd) at state x."""
    accelerations_into(x, f, port, p, acc)
    for i in range(5):
        dx[i] = x[5 + i]
        dx[5 + i] = acc[i]


def rk4_step(x: list, dt: float, f_start: list, f_mid: list, f_end: list, port_start: list, port_mid: list,
             port_end: list, p: list, x_new: list, work: rows) -> None:
    """One RK4 step of length dt from x into x_new (x is not changed).

    f_start, f_mid, f_end: drum loads (4,) at t, t + dt/2, t + dt; port_start,
    port_mid, port_end (N_PORT,): the port at the same times (zeros: none);
    p: parameter vector; work: scratch, 6 x 10 (stage derivatives k1..k4, a
    stage state, accelerations).
    """
    # The four stages written out: numba reference-counts every array view it makes, and an
    # array chosen per stage in a loop cost about a sixth of a step (bench/README.md). numba
    # compiles this function once and calls it (backend.NumbaBackend), so its four copies of
    # the kernel are not repeated.
    stage: list = work[4]
    acc: list = work[5]
    k1: list = work[0]
    k2: list = work[1]
    k3: list = work[2]
    k4: list = work[3]
    derivative_into(x, f_start, port_start, p, k1, acc)
    h: float = 0.5 * dt
    for i in range(N_STATES):
        stage[i] = x[i] + h * k1[i]
    derivative_into(stage, f_mid, port_mid, p, k2, acc)
    for i in range(N_STATES):
        stage[i] = x[i] + h * k2[i]
    derivative_into(stage, f_mid, port_mid, p, k3, acc)
    for i in range(N_STATES):
        stage[i] = x[i] + dt * k3[i]
    derivative_into(stage, f_end, port_end, p, k4, acc)
    for i in range(N_STATES):
        x_new[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


N_LOADS = 4            # f[0..3]: the drum loads the kernel reads
N_RATED = N_LOADS + 2  # the loads and the port's F_cyl1, F_cyl2 (port[0..1]) can have derivatives
N_INPUTS = 12          # a row of rates: dostep.INPUTS (which checks it)
STAGE_ROWS = 6         # scratch of advance_held: loads then port at a substep's start, middle, end


def held_rows(x: list, f: list, port: list, p: list, work: rows, stages: int) -> None:
    """advance_held's start (and dostep.do_step_sourced's): port[6:10] = the strokes at x,
    and the stage rows stages..stages + 5 = the loads f[0..3] (c = 0, 1/2, 1), then the port,
    held."""
    strokes: list = work[4]
    port_strokes_into(x, p, strokes)
    for i in range(4):
        port[6 + i] = strokes[i]
    for k in range(3):   # rows stages..+2: the loads at c = 0, 1/2, 1; +3..+5: the port
        loads: list = work[stages + k]
        at: list = work[stages + 3 + k]
        for i in range(N_LOADS):
            loads[i] = f[i]
        for i in range(N_PORT):
            at[i] = port[i]


def advance_held(x: list, h: float, n: int, f: list, rates: list, n_rated: int, port: list, p: list, x_new: list,
                 work: rows, stages: int) -> None:
    """One communication step of n RK4 substeps of length h; the result replaces x.

    f: the loads (f[0..3], N) and port (N_PORT,) at the step's start t_k. n_rated = 0:
    both held over the step. n_rated = 4 (the loads) or 6 (the loads, then the
    port's F_cyl1, F_cyl2 = port[0], port[1]): each of these inputs u_i has its
    first and second time derivatives at t_k in rates[i] and rates[N_INPUTS + i]
    (one row per order), and an RK4 stage at
    t_k + tau sees u_i + tau (u_i' + 0.5 tau u_i''), with tau = (j + c) h in
    substep j and c = 0, 1/2, 1 the stage's: the same operations in the C.
    port[6:10] (s_k1, s_dot_k1, s_k2, s_dot_k2) is overwritten with the strokes
    at x, the start of the step, about which the port's impedance acts.
    work: rk4_step's 6 rows; stages: the first of STAGE_ROWS more rows of work."""
    held_rows(x, f, port, p, work, stages)
    for j in range(n):
        for k in range(3 if n_rated > 0 else 0):   # none rated: the rows keep the held values
            tau: float = (j + 0.5 * k) * h
            for i in range(n_rated):
                base: float = f[i] if i < N_LOADS else port[i - N_LOADS]
                value: float = base + tau * (rates[i] + 0.5 * tau * rates[N_INPUTS + i])
                if i < N_LOADS:
                    work[stages + k][i] = value
                else:
                    work[stages + 3 + k][i - N_LOADS] = value
        rk4_step(x, h, work[stages], work[stages + 1], work[stages + 2],
                 work[stages + 3], work[stages + 4], work[stages + 5], p, x_new, work)
        for i in range(N_STATES):
            x[i] = x_new[i]


def integrate_into(x: list, dt: float, n_steps: int, stage_loads: rows[N_LOADS], port: list, p: list, every: int,
                   out: rows[N_STATES], x_new: list, work: rows) -> None:
    """Run n_steps RK4 steps from x, writing x0 and every `every`-th state into out.

    port (N_PORT,) is held, as given, over the whole run (simulate: constant F_cyl and tau_arm).
    stage_loads: 2 n_steps + 1 rows of (f1..f4); row 2n is the load at t_n and
    row 2n + 1 at t_n + dt/2. out: at least n_steps // every + 1 rows of 10.
    """
    for i in range(N_STATES):
        out[0][i] = x[i]
    row: int = 1
    for n in range(n_steps):
        rk4_step(x, dt, stage_loads[2 * n], stage_loads[2 * n + 1], stage_loads[2 * n + 2],
                 port, port, port, p, x_new, work)
        for i in range(N_STATES):
            x[i] = x_new[i]
        if (n + 1) % every == 0:
            for i in range(N_STATES):
                out[row][i] = x[i]
            row += 1


def observe_into(states: rows[N_STATES], n: int, p: list, out: rows[N_OBSERVABLES]) -> None:
    """OBSERVABLES of each of the n states (rows of 10) into the matching row of out."""
    for k in range(n):
        x: list = states[k]
        observables_into(x, p, out[k])
