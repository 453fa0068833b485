"""Matplotlib figures of shearer results (matplotlib is imported on use)."""
from __future__ import annotations

from .model import COORDINATES

AXIS_LABELS = {
    "u": "u (m)", "w": "w (m)", "theta": "θ (rad)", "phi1": "φ1 (rad)", "phi2": "φ2 (rad)",
}


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_coordinates(columns, path, title="Displacement responses"):
    """Five stacked time histories u, w, theta, phi1, phi2 (columns: name -> array,
    including 'time'; an fmpy result or SimulationResult.columns() both work)."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(COORDINATES), 1, figsize=(8, 10), sharex=True)
    for ax, name in zip(axes, COORDINATES):
        ax.plot(columns["time"], columns[name], lw=0.8)
        ax.set_ylabel(AXIS_LABELS[name])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
