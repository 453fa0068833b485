"""Test helpers for figures: catch every matplotlib Figure as it is saved, so a test can check
what was drawn (axes, plotted data, scales), and check the PNG has ink in every panel."""
from __future__ import annotations

import numpy as np


def capture_figures(monkeypatch) -> list:
    """From now on, each Figure.savefig appends (path, figure) to the returned list (and saves)."""
    from matplotlib.figure import Figure

    saved, original = [], Figure.savefig

    def savefig(self, path, *args, **kwargs):
        saved.append((str(path), self))
        return original(self, path, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return saved


def figure_for(saved, name):
    """The figure saved last under a path ending in name."""
    matches = [figure for path, figure in saved if path.endswith(name)]
    assert matches, f"no figure saved as {name}: {[p for p, _ in saved]}"
    return matches[-1]


def data_axes(figure):
    """The axes that plot data (not colour bars)."""
    return [ax for ax in figure.axes if ax.get_label() != "<colorbar>"]


def inked_panels(path, figure) -> list:
    """For each data axes: the fraction of its area in the PNG drawn in colour. Data lines,
    bars and colour maps are coloured (C0, C1, ..., viridis); background, grid, spines and
    text are grey, so a panel whose data is missing or drawn blank scores 0."""
    from matplotlib.image import imread

    image = imread(path)[..., :3]
    height, width = image.shape[:2]
    ink = np.ptp(image, axis=-1) > 0.15
    fractions = []
    for ax in data_axes(figure):
        box = ax.get_position()        # figure fraction, origin bottom left
        rows = slice(int((1 - box.y1) * height) + 2, int((1 - box.y0) * height) - 2)
        cols = slice(int(box.x0 * width) + 2, int(box.x1 * width) - 2)
        fractions.append(float(ink[rows, cols].mean()))
    return fractions


def coloured_fraction(path) -> float:
    """The fraction of a whole PNG drawn in colour (see `inked_panels`), for figures drawn in
    another process."""
    from matplotlib.image import imread

    return float((np.ptp(imread(path)[..., :3], axis=-1) > 0.15).mean())
