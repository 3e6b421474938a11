"""Figures that compare many cases stay readable: their size follows the number of cases
in one direction only (a batch of 31 measured switches is one command)."""
from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

from pyneuromech import plots, protocol


def _size(path) -> tuple[int, int]:
    """(width, height) of a PNG in pixels."""
    h, w = mpimg.imread(path).shape[:2]
    return w, h


def _result(i: int) -> dict:
    return {"perceptual_error_ms": 40.0 + i, "perceptual_error_sd_ms": 30.0, "activation_success": 0.9,
            "peak_muscle_force_n": 1.5 + 0.01 * i, "test_score": 0.6}


def _press(i: int) -> dict:
    t = np.linspace(0.0, 0.5, 200)
    s = -0.004 * np.sin(np.pi * t / 0.5) ** 2
    return {"t": t, "s_finger": s, "v_finger": np.gradient(s, t), "s_cap": s, "f_contact": -100.0 * s}


@pytest.mark.parametrize("n", [4, 31])
def test_design_comparison_gives_each_design_a_line_of_constant_width(tmp_path, n):
    few = plots.design_comparison({f"design {i}": _result(i) for i in range(2)}, tmp_path / "few.png")
    many = plots.design_comparison({f"a long design name {i}": _result(i) for i in range(n)},
                                   tmp_path / "many.png")
    (w0, h0), (w1, h1) = _size(few), _size(many)
    assert abs(w1 - w0) <= 0.1 * w0  # the names, not the count, set the width
    # one line per design: the height grows by the same amount for each design added
    assert h1 - h0 == pytest.approx((n - 2) * 0.26 * 110, rel=0.15)


def test_per_case_curves_wrap_onto_rows_of_six(tmp_path):
    six = plots.dv_curves({f"case {i}": [_press(i)] for i in range(6)}, tmp_path / "six.png")
    many = plots.dv_curves({f"case {i}": [_press(i)] for i in range(31)}, tmp_path / "many.png")
    fd = plots.fd_curves({f"case {i}": [_press(i)] for i in range(13)}, tmp_path / "fd.png")
    (w6, h6), (w31, h31), (wfd, hfd) = _size(six), _size(many), _size(fd)
    assert w31 == w6 == wfd == round(plots.PANELS_PER_ROW * 3.2 * 110)
    assert h31 == 6 * h6 and hfd == 3 * h6  # ceil(31 / 6) and ceil(13 / 6) rows


def test_a_comparison_over_seeds_keeps_its_width_for_many_designs(tmp_path):
    def summary(i):
        return {k: {"mean": v, "sd": 0.1 * v, "values": [0.9 * v, v, 1.1 * v]} for k, v in _result(i).items()}

    def paired(i):
        return {k: {"mean": 0.1 * v, "ci95": [0.0, 0.2 * v]} for k, v in _result(i).items()}

    paths = []
    for n in (3, 25):
        names = [f"design {i}" for i in range(n)]
        paths.append(plots.over_seeds({m: summary(i) for i, m in enumerate(names)}, tmp_path / f"{n}.png",
                                      paired={m: paired(i) for i, m in enumerate(names[1:])},
                                      reference=names[0]))
    (w3, h3), (w25, h25) = (_size(p) for p in paths)
    assert w25 == w3
    assert h25 - h3 == pytest.approx(2 * (25 - 3) * 0.26 * 110, rel=0.15)  # two rows, a line per design


def test_the_drawing_modules_do_not_invalidate_a_finished_result(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    for name in ("neural.py", "plots.py", "animation.py"):
        (pkg / name).write_text(f"# {name}\n")
    before = protocol._code_digest(pkg)
    (pkg / "plots.py").write_text("# a figure drawn otherwise\n")
    (pkg / "animation.py").write_text("# another frame rate\n")
    assert protocol._code_digest(pkg) == before
    (pkg / "neural.py").write_text("# another noise model\n")
    assert protocol._code_digest(pkg) != before


def test_a_press_figure_marks_its_events_where_they_happened(tmp_path, monkeypatch):
    """press_timeseries with a press's events: each event a vertical line at its time on
    every panel, named with its time in the legend; a press that did not activate says so in
    its title and draws no activation line."""
    from pyneuromech.animation import Events

    kept = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, rect=None: kept.append(fig) or path)
    t = np.linspace(0.0, 0.5, 501)
    s = -0.004 * np.sin(np.pi * t / 0.5) ** 2
    tr = {"t": t, "s_finger": s, "v_finger": np.gradient(s, t), "s_cap": s, "delta": 0 * t,
          "f_ag": 0 * t, "f_an": 0 * t, "f_contact": 0 * t}

    def vlines(ax):
        return sorted(round(float(line.get_xdata()[0]), 6) for line in ax.get_lines()
                      if len(set(line.get_xdata())) == 1)

    plots.press_timeseries(tr, tmp_path / "p.png", title="linear", events=Events(onset=0.07, activation=0.123,
                                                                                 pc_o=0.2, pc_e=0.25))
    fig = kept.pop()
    for ax in fig.axes:
        assert vlines(ax) == [70.0, 123.0, 200.0, 250.0]
    legend = [x.get_text() for x in fig.axes[0].get_legend().get_texts()]
    assert "activation 123 ms" in legend and "pc_e 250 ms" in legend
    assert fig.axes[0].get_title() == "linear"
    plots.press_timeseries(tr, tmp_path / "q.png", title="linear", events=Events(onset=0.07, pc_o=0.2))
    fig = kept.pop()
    assert vlines(fig.axes[2]) == [70.0, 200.0] and fig.axes[0].get_title() == "linear (not activated)"
