"""The drawing points of the generated kernel are the model's geometry."""
import math

import numpy as np

from shearer_core import ShearerParams, deformations
from shearer_core.model import points
from shearer_studies.plots import plot_geometry


def test_drawing_points_reproduce_the_element_deformations_and_rocker_lengths():
    rng = np.random.default_rng(3)
    params = ShearerParams().replace(alpha1=0.9, alpha2=0.4, R1=0.45, b2=0.35)
    for _ in range(10):
        q = rng.uniform(-0.05, 0.05, 5) * [1, 1, 1, 4, 4]
        P = points(q, params)
        s = deformations(q, params)
        lengths = [math.dist(P["walking1_top"], P["walking1_ground"]) - params.h,
                   math.dist(P["walking2_top"], P["walking2_ground"]) - params.h,
                   math.dist(P["cylinder1_end"], P["cylinder1_base"]) - params.b1,
                   math.dist(P["cylinder2_end"], P["cylinder2_base"]) - params.b2]
        assert np.allclose(lengths, s, rtol=1e-9, atol=1e-13)
        assert abs(math.dist(P["hinge1"], P["drum1"]) - params.L1) < 1e-12
        assert abs(math.dist(P["hinge2"], P["drum2"]) - params.L2) < 1e-12
        assert abs(math.dist(P["corner1"], P["corner2"]) - params.L) < 1e-12


def test_geometry_figure_draws_the_machine_at_each_configuration(tmp_path, monkeypatch):
    from figure_tools import capture_figures, figure_for, inked_panels
    saved = capture_figures(monkeypatch)
    params, states = ShearerParams(), [[0.0] * 5, [0.01, 0, 0.01, 0.1, 0.1]]
    path = plot_geometry(params, states, tmp_path / "g.png")
    figure = figure_for(saved, "g.png")
    drawn = {(round(x, 9), round(y, 9)) for line in figure.axes[0].get_lines()
             for x, y in zip(line.get_xdata(), line.get_ydata())}
    for q in states:   # every drum, hinge and body corner of each configuration is drawn
        P = points(q, params)
        for name in ("drum1", "drum2", "hinge1", "hinge2", "corner1", "corner3"):
            assert (round(P[name][0], 9), round(P[name][1], 9)) in drawn, name
    assert inked_panels(str(path), figure)[0] > 0.005
