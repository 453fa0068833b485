"""The figure check of the other tests (tests/figure_tools.py) can fail: it counts
axes panels and refuses panels without data."""
from __future__ import annotations

import numpy as np
import pytest

from figure_tools import assert_plotted, panels
from shearer_studies.plots import _pyplot


def _figure(path, n_axes, drawn):
    plt = _pyplot()
    fig, axes = plt.subplots(n_axes, 1, squeeze=False)
    for k, ax in enumerate(axes[:, 0]):
        if k in drawn:
            ax.plot(np.linspace(0, 1, 50), np.sin(6 * np.linspace(0, 1, 50)), lw=0.8)
        ax.set_title("a title long enough to span a good part of the figure's width")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def test_panels_and_their_data_are_counted(tmp_path):
    path = _figure(tmp_path / "three.png", 3, drawn={0, 2})
    shares = panels(path)
    assert len(shares) == 3
    assert shares[0] > 1e-3 and shares[1] == 0.0 and shares[2] > 1e-3
    with pytest.raises(AssertionError, match="panel 2 shows no data"):
        assert_plotted(path, 3)
    with pytest.raises(AssertionError, match="3 axes, expected 5"):
        assert_plotted(path, 5)
    assert_plotted(_figure(tmp_path / "full.png", 3, drawn={0, 1, 2}), 3)


def test_a_blank_image_has_no_panels(tmp_path):
    plt = _pyplot()
    fig = plt.figure()
    fig.savefig(tmp_path / "blank.png")
    plt.close(fig)
    with pytest.raises(AssertionError, match="0 axes"):
        assert_plotted(tmp_path / "blank.png", 1)
