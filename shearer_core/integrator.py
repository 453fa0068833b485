"""Classical fixed-step fourth-order Runge-Kutta (the paper's method).

The state is x = (q, qd), 10 values. Loads are sampled at the RK4 stage times
t, t + dt/2 and t + dt; the caller passes them in, so the same step serves the
simulator (loads evaluated at stage times) and the FMU (inputs held over a
communication step). Written on plain indexable sequences with scalar loops so
that it runs as pure Python and compiles unchanged with numba.
"""
from __future__ import annotations

from ._kernel import accelerations_into

N_STATES = 10


def rk4_step(x, dt, f_start, f_mid, f_end, F_cyl, p, x_new, work):
    """One RK4 step of length dt from x into x_new.

    f_start, f_mid, f_end: drum loads (4,) at t, t + dt/2, t + dt; F_cyl (2,)
    external cylinder forces held over the step; p: parameter vector;
    work: scratch, 6 x 10 (stage derivatives k1..k4, a stage state, accelerations).
    """
    k1, k2, k3, k4, stage, acc = work[0], work[1], work[2], work[3], work[4], work[5]
    _derivative(x, f_start, F_cyl, p, k1, acc)
    for i in range(N_STATES):
        stage[i] = x[i] + 0.5 * dt * k1[i]
    _derivative(stage, f_mid, F_cyl, p, k2, acc)
    for i in range(N_STATES):
        stage[i] = x[i] + 0.5 * dt * k2[i]
    _derivative(stage, f_mid, F_cyl, p, k3, acc)
    for i in range(N_STATES):
        stage[i] = x[i] + dt * k3[i]
    _derivative(stage, f_end, F_cyl, p, k4, acc)
    for i in range(N_STATES):
        x_new[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def _derivative(x, f, F_cyl, p, dx, acc):
    """dx = (qd, qdd) at state x."""
    accelerations_into(x[0:5], x[5:10], f, F_cyl, p, acc)
    for i in range(5):
        dx[i] = x[5 + i]
        dx[5 + i] = acc[i]


def new_work():
    return [[0.0] * N_STATES for _ in range(6)]


def integrate(x0, dt, n_steps, stage_loads, F_cyl, p, every=1):
    """Run n_steps RK4 steps from x0; return the states at every `every`-th step.

    stage_loads: 2 n_steps + 1 rows of (f1..f4); row 2n is the load at t_n and
    row 2n + 1 at t_n + dt/2. Returns a list of state lists, x0 first.
    """
    work = new_work()
    x = list(x0)
    x_new = [0.0] * N_STATES
    states = [list(x)]
    for n in range(n_steps):
        rk4_step(x, dt, stage_loads[2 * n], stage_loads[2 * n + 1], stage_loads[2 * n + 2],
                 F_cyl, p, x_new, work)
        x, x_new = x_new, x
        if (n + 1) % every == 0:
            states.append(list(x))
    return states
