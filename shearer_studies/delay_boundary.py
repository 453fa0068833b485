"""The stability boundary of a linear system with one delay, in a gain g:

    x'(t) = A x(t) + g B (K_now C x(t) + K_delayed C x(t - T))

(A n x n, B n x p, C p x n, K_now and K_delayed p x p; regeneration: K_now = H, K_delayed = -H).
Two methods, each usable on its own (tests/studies/test_delay_boundary.py holds both to the 1-DOF
turning lobes' closed form):

- `first_crossing`, D-subdivision: a root lambda = i omega of det(lambda I - A - g B (K_now +
  K_delayed e^(-lambda T)) C) = 0 needs 1/g to be a real eigenvalue of
  M(omega) = (K_now + K_delayed e^(-i omega T)) C (i omega I - A)^-1 B. With x' = A x stable, the
  roots move continuously with g from the left half plane, so the smallest positive such g over
  omega is where the first root crosses: the critical gain, and omega its (chatter) frequency.
  Exact for a single constant delay (a frequency grid, each crossing refined by Brent's method).
- `spectral_radius`, semi-discretization (Insperger & Stepan, first order: the delayed term linear
  between the steps t - T falls between, the rest integrated exactly): the discrete map over k
  steps of dt = T / k, the largest |multiplier| (< 1: stable). A may be time-periodic with period T
  (and B: lists of k matrices, one per step); used here as the check of `first_crossing`.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq, linear_sum_assignment


def frequency_matrices(A, B, C, K_now, K_delayed, period, omegas) -> np.ndarray:
    """M(omega) (len(omegas) x p x p), see the module (one batched solve over the omegas)."""
    omegas = np.asarray(omegas, dtype=float)
    resolvent_B = np.linalg.solve(1j * omegas[:, None, None] * np.eye(A.shape[0]) - A,
                                  np.broadcast_to(B, (omegas.size,) + B.shape))
    gain = K_now + K_delayed * np.exp(-1j * omegas * period)[:, None, None]
    return gain @ C @ resolvent_B


def first_crossing(A, B, C, K_now, K_delayed, period, omega_max, omega_step) -> tuple:
    """(g_critical, omega_c): the smallest g > 0 at which a root reaches the imaginary axis, and its
    frequency (rad/s), over the grid omega_step .. omega_max; (inf, nan) if none does there."""
    omegas = np.arange(omega_step, omega_max, omega_step)
    values = np.linalg.eigvals(frequency_matrices(A, B, C, K_now, K_delayed, period, omegas))
    _follow(values)
    best, best_omega = 0.0, math.nan
    im = values.imag
    for k, j in zip(*np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) <= 0)):
        if max(values[k, j].real, values[k + 1, j].real) <= 0.5 * best:
            continue                                  # cannot beat the best: skip the refinement
        crossing, omega = _refined(A, B, C, K_now, K_delayed, period, omegas[k], omegas[k + 1],
                                   values[k, j], values[k + 1, j])
        if crossing > best:
            best, best_omega = crossing, omega
    return (1.0 / best, best_omega) if best > 0 else (math.inf, math.nan)


def _follow(values) -> None:
    """Reorder each row of values (omegas x p) in place so that each column follows one eigenvalue:
    the ordering nearest the row before (all p! orderings for p <= 5, else the assignment problem)."""
    p = values.shape[1]
    orders = np.array(list(itertools.permutations(range(p)))) if p <= 5 else None
    for k in range(1, len(values)):
        if orders is None:
            _, order = linear_sum_assignment(np.abs(values[k - 1][:, None] - values[k][None, :]))
        else:
            order = orders[np.argmin(np.abs(values[k - 1][None, :] - values[k][orders]).sum(axis=1))]
        values[k] = values[k][order]


def _refined(A, B, C, K_now, K_delayed, period, w0, w1, v0, v1) -> tuple:
    """(Re lambda, omega) where the eigenvalue that goes from v0 at w0 to v1 at w1 crosses the real
    axis, by Brent's method on its imaginary part (followed as the eigenvalue nearest the chord)."""
    def value(w):
        chord = v0 + (v1 - v0) * (w - w0) / (w1 - w0)
        candidates = np.linalg.eigvals(frequency_matrices(A, B, C, K_now, K_delayed, period, [w])[0])
        return candidates[np.argmin(np.abs(candidates - chord))]
    if v0.imag == 0.0 or v1.imag == 0.0:
        w = w0 if v0.imag == 0.0 else w1
        return value(w).real, w
    w = brentq(lambda s: value(s).imag, w0, w1, xtol=1e-12 * w1, rtol=1e-14)
    return value(w).real, w


def _step_maps(A, Bg, dt):
    """(Phi, R0, R1): x(t + dt) = Phi x(t) + R0 u0 + R1 u1 for x' = A x + Bg u, u linear from u0 to
    u1 over the step (the exponential of the augmented matrix: exact for that input)."""
    n, p = Bg.shape
    aug = np.zeros((n + 2 * p, n + 2 * p))
    aug[:n, :n], aug[:n, n:n + p], aug[n:n + p, n + p:] = A * dt, Bg * dt, np.eye(p)
    E = expm(aug)
    Phi, E_u, E_slope = E[:n, :n], E[:n, n:n + p], E[:n, n + p:]
    return Phi, E_u - E_slope, E_slope     # u(s) = u0 + (u1 - u0) s / dt


def monodromy(A, B, C, K_now, K_delayed, g, period, steps) -> np.ndarray:
    """The semi-discretization's map over one period T = steps dt, on z = (x_i, y_(i-1) .. y_(i-steps)),
    y = C x. A, B, K_now, K_delayed: one matrix each, or lists of `steps` (time-periodic, per step)."""
    periodic = any(np.ndim(m) == 3 for m in (A, B, K_now, K_delayed))
    A_k, B_k, now_k, delayed_k = (list(m) if np.ndim(m) == 3 else [np.asarray(m)] * steps
                                  for m in (A, B, K_now, K_delayed))
    n, p = B_k[0].shape
    size = n + p * steps
    Z = np.eye(size)
    maps = None
    for i in range(steps):
        if periodic or maps is None:     # a constant system has one step map
            maps = _step_maps(A_k[i] + g * B_k[i] @ now_k[i] @ C, g * B_k[i] @ delayed_k[i], period / steps)
        Phi, R0, R1 = maps
        # delayed input over [t_i, t_i+1]: from y_(i-steps) (the last slot) to y_(i-steps+1) (the one before)
        x_new = Phi @ Z[:n] + R0 @ Z[size - p:] + R1 @ Z[size - 2 * p:size - p]
        history = np.vstack([C @ Z[:n], Z[n:size - p]])
        Z = np.vstack([x_new, history])
    return Z


def spectral_radius(A, B, C, K_now, K_delayed, g, period, steps) -> float:
    """max |multiplier| of `monodromy` (< 1: x decays)."""
    return float(np.max(np.abs(np.linalg.eigvals(monodromy(A, B, C, K_now, K_delayed, g, period, steps)))))


def critical_gain_sd(A, B, C, K_now, K_delayed, period, steps, low, high, rel_tol=1e-4) -> float:
    """The g in [low, high] (stable at low, unstable at high) where `spectral_radius` reaches 1, by
    bisection."""
    def radius(g):
        return spectral_radius(A, B, C, K_now, K_delayed, g, period, steps)
    if not (radius(low) < 1.0 < radius(high)):
        raise ValueError(f"the semi-discretization does not bracket the boundary in [{low:g}, {high:g}]")
    while high - low > rel_tol * high:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if radius(mid) < 1.0 else (low, mid)
    return 0.5 * (low + high)
