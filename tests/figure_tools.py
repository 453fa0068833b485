"""What a written figure shows, read back from its pixels (matplotlib.image.imread):
the number of axes panels (their black left and right frames) and how much of each
panel is drawn in colour (the data: matplotlib's frames, ticks, text and grid are
grey or black, every plotted line, marker and bar here is coloured)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _runs(mask):
    """(start, stop) of every run of True in a 1-d boolean array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return list(zip(edges[0::2], edges[1::2]))


def panels(path: Path) -> list:
    """One entry per axes panel, top to bottom: the fraction of its inside drawn in colour."""
    from matplotlib.image import imread

    image = imread(str(path))[..., :3]
    height = image.shape[0]
    dark = np.all(image < 0.25, axis=-1)
    colour = image.max(axis=-1) - image.min(axis=-1) > 0.25
    # frame columns: unbroken dark runs over a tenth of the height (text and ticks are short)
    longest = [max((b - a for a, b in _runs(dark[:, j])), default=0) for j in range(image.shape[1])]
    frames = [j for j, n in enumerate(longest) if n > 0.1 * height]
    if not frames:
        return []
    left, right = frames[0], frames[-1]
    shares = []
    for top, bottom in _runs(dark[:, left]):
        if bottom - top > 0.05 * height:           # one panel's left spine
            inside = colour[top + 2:bottom - 2, left + 2:right - 1]
            shares.append(float(inside.mean()) if inside.size else 0.0)
    return shares


def assert_plotted(path: Path, n_axes: int, min_share: float = 1e-3):
    """The PNG at path has n_axes panels, each with data drawn (coloured pixels)."""
    path = Path(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is no PNG"
    shares = panels(path)
    assert len(shares) == n_axes, f"{path.name}: {len(shares)} axes, expected {n_axes}"
    for k, share in enumerate(shares):
        assert share >= min_share, f"{path.name}: panel {k + 1} shows no data ({share:.2g} coloured)"
