"""Figures a researcher expects (paper Figs. 6, 8-10): press time series, DV and FD curves,
p-center distributions, optimiser convergence. All PNG, written with matplotlib's Agg."""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .trajectory import DV_FEATURE_LABELS  # noqa: E402

CUE_LABELS = {
    "mech_indent": "mechanoreception (indentation)",
    "mech_retract": "mechanoreception (retraction)",
    "proprio": "proprioception",
    "audio": "audition",
    "visual": "vision",
}


def _g(tr, key):
    return tr[key] if isinstance(tr, Mapping) else getattr(tr, key)


def _save(fig, path: Path, rect=None) -> Path:
    """``rect``: the part of the figure tight_layout fills (room left for a figure legend)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _heading(fig, parts: Sequence[str | None], width: int, fontsize: float = 7) -> float:
    """The non-empty ``parts`` (title, credit note) as the figure's heading, wrapped at
    ``width`` characters; the top of the room left for the panels (figure fraction)."""
    import textwrap

    lines = [line for part in parts if part for line in textwrap.wrap(part, width)]
    if not lines:
        return 1.0
    fig.suptitle("\n".join(lines), fontsize=fontsize)
    return 1 - 0.12 * len(lines) / fig.get_figheight()


def press_timeseries(tr, path: Path, title: str = "", events=None) -> Path:
    """Displacement, velocity, pulp compression, muscle and contact forces over time; with
    ``events`` (an `animation.Events`), the press's onset, contact, activation, feedback,
    pc_o and pc_e as vertical lines on every panel (the title says when it did not activate)."""
    t = _g(tr, "t") * 1e3
    fig, axes = plt.subplots(5, 1, figsize=(7, 9), sharex=True)
    axes[0].plot(t, _g(tr, "s_finger") * 1e3, label="finger")
    axes[0].plot(t, _g(tr, "s_cap") * 1e3, label="cap / surface")
    axes[0].set_ylabel("position, up + (mm)")
    axes[1].plot(t, _g(tr, "v_finger"))
    axes[1].set_ylabel("velocity, up + (m/s)")
    axes[2].plot(t, _g(tr, "delta") * 1e3)
    axes[2].set_ylabel("pulp compr. (mm)")
    axes[3].plot(t, _g(tr, "f_ag"), label="agonist tension")
    axes[3].plot(t, _g(tr, "f_an"), label="antagonist tension")
    fc = _g(tr, "fc_ag") if (isinstance(tr, Mapping) and "fc_ag" in tr) or getattr(tr, "fc_ag", None) is not None else None
    if fc is not None:
        axes[3].plot(t, fc, "--", label="agonist active force")
    axes[3].set_ylabel("muscle force (N)")
    axes[3].legend(fontsize=8)
    axes[4].plot(t, _g(tr, "f_contact"))
    axes[4].set_ylabel("contact force (N)")
    axes[4].set_xlabel("time (ms)")
    if events is not None:
        from .animation import _MARKS

        for key, name, colour in _MARKS:
            when = getattr(events, key, None)
            if when is None:
                continue
            for i, ax in enumerate(axes):
                ax.axvline(when * 1e3, color=colour, lw=0.9, ls=":" if key in ("pc_o", "pc_e") else "--",
                           label=f"{name} {when * 1e3:.0f} ms" if i == 0 else None)
        if events.activation is None:
            title = f"{title} (not activated)" if title else "not activated"
    axes[0].legend(fontsize=7, ncol=3, loc="best")
    if title:
        axes[0].set_title(title)
    return _save(fig, path)


def model_timeseries(t: np.ndarray, series: Mapping[str, np.ndarray], units: Mapping[str, str], path: Path,
                     title: str = "") -> Path:
    """One panel per variable of a simulated model (build-model --simulate), over time."""
    n = max(1, len(series))
    fig, axes = plt.subplots(n, 1, figsize=(7, 1.2 + 1.5 * n), sharex=True, squeeze=False)
    for ax, (name, y) in zip(axes[:, 0], series.items()):
        ax.plot(t, y)
        ax.set_ylabel(f"{name}\n({units.get(name) or '1'})", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    if title:
        axes[0, 0].set_title(title, fontsize=9)
    return _save(fig, path)


#: Panels per row of a per-case figure (DV, FD curves): more cases wrap onto further rows.
PANELS_PER_ROW = 6


def _panel_grid(n: int, size: float = 3.2):
    """A figure of ``n`` square panels, at most `PANELS_PER_ROW` to a row, and its axes in
    reading order (panels past ``n`` are hidden)."""
    cols = max(1, min(n, PANELS_PER_ROW))
    rows = -(-max(n, 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(size * cols, size * rows), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n], cols


def _per_button_panels(per_button: Mapping[str, Sequence], path: Path, xy, xlabel: str,
                       ylabel: str, zero_line: bool = False, empty=None, note: str | None = None,
                       features: Mapping[str, Sequence[Mapping[str, int]]] | None = None) -> Path:
    """One panel per case, `PANELS_PER_ROW` to a row; ``features``: per case, each press's
    `trajectory.dv_features`, marked on its curve (a figure legend names them)."""
    names = list(per_button)
    fig, axes, cols = _panel_grid(len(names))
    shown: dict[str, object] = {}
    for i, (ax, name) in enumerate(zip(axes, names)):
        ax.set_title(name, fontsize=9)
        if i % cols == 0:
            ax.set_ylabel(ylabel)
        if empty is not None and empty(per_button[name]):
            ax.text(0.5, 0.5, "no contact:\nno force curve", ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        for tr in per_button[name]:
            ax.plot(*xy(tr), lw=0.6, alpha=0.5)
        shown.update(_mark_features(ax, per_button[name], (features or {}).get(name, ()), xy, size=8))
        ax.set_xlabel(xlabel)
        if zero_line:
            ax.axhline(0, color="k", lw=0.5)
    height = fig.get_figheight()
    rect = [0, 0, 1, 1]
    if shown:
        order = [k for k in _FEATURE_STYLE if k in shown]
        fig.legend([shown[k] for k in order], [DV_FEATURE_LABELS[k] for k in order], loc="lower center",
                   ncol=len(shown), fontsize=7, frameon=False)
        rect[1] = 0.25 / height
    rect[3] = _heading(fig, [note], 45 * cols)
    return _save(fig, path, rect=tuple(rect))


#: Marker and colour of each DV feature (paper Fig. 10's labels)
_FEATURE_STYLE = {"TBC": ("v", "tab:red"), "TBR": ("^", "tab:purple"), "G": ("s", "k"), "make": ("o", "tab:green")}


def _mark_features(ax, trajs: Sequence, features: Sequence[Mapping[str, int]], xy, size: float,
                   labels: Mapping[str, str] | None = None) -> dict[str, object]:
    """Each press's Fig. 10 features (`trajectory.dv_features`) as markers on its curve
    ``xy(tr)``; the scatter of each feature present, by name (``labels``: legend entries,
    with how many presses show it)."""
    out = {}
    for feat, (marker, color) in _FEATURE_STYLE.items():
        pts = [(x[i], y[i]) for tr, f in zip(trajs, features) if (i := f.get(feat)) is not None
               for x, y in [xy(tr)]]
        if pts:
            label = None if labels is None else f"{labels.get(feat, feat)} ({len(pts)} of {len(trajs)} presses)"
            out[feat] = ax.scatter(*zip(*pts), s=size, marker=marker, color=color, zorder=3, label=label)
    return out


def _dv_xy(tr):
    """A press's DV curve: finger displacement from its start (mm), velocity down + (m/s)."""
    s = _g(tr, "s_finger")
    return (s[0] - s) * 1e3, -_g(tr, "v_finger")


def dv_curves(per_button: Mapping[str, Sequence], path: Path, note: str | None = None,
              features: Mapping[str, Sequence[Mapping[str, int]]] | None = None) -> Path:
    """Displacement–velocity curves of the test presses, one panel per button (Fig. 8), with
    Fig. 10's features (``features``: per button, `trajectory.dv_features` of each press)."""
    return _per_button_panels(per_button, path, _dv_xy, "finger displacement from its start (mm)",
                              "finger velocity, down + (m/s)",
                              zero_line=True, note=note, features=features)


def dv_feature_curves(trajs: Sequence, features: Sequence[Mapping[str, int]], path: Path,
                      labels: Mapping[str, str], title: str = "", note: str | None = None) -> Path:
    """The test presses' DV curves with the paper's Fig. 10 features marked on each press
    (`trajectory.dv_features`: tactile bump in compress and release, button ground,
    activation); ``labels`` names each feature in the legend."""
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    for tr in trajs:
        ax.plot(*_dv_xy(tr), lw=0.6, alpha=0.4, color="tab:blue")
    _mark_features(ax, trajs, features, _dv_xy, size=14, labels=labels)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("finger displacement from its start (mm)")
    ax.set_ylabel("finger velocity, down + (m/s)")
    if ax.get_legend_handles_labels()[0]:  # below the axes: the curves fill every corner
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=1, frameon=False)
    head = "\n".join(x for x in (title, note) if x)
    if head:
        import textwrap

        ax.set_title("\n".join(textwrap.fill(line, 80) for line in head.split("\n")), fontsize=8)
    return _save(fig, path)


def fd_curves(per_button: Mapping[str, Sequence], path: Path, note: str | None = None) -> Path:
    """Force–displacement curves traced by the test presses: contact force vs cap travel."""
    return _per_button_panels(per_button, path, lambda tr: (-_g(tr, "s_cap") * 1e3, _g(tr, "f_contact")),
                              "button travel (mm)", "contact force (N)",
                              empty=lambda trs: all(np.max(_g(tr, "f_contact")) <= 0 for tr in trs), note=note)


def pcenter_distributions(pcs: Iterable[Mapping[str, float]], pc_o: Sequence[float], path: Path,
                          title: str = "", pc_e: float | None = None) -> Path:
    """Per-modality and integrated p-center distributions over the test presses (Fig. 6),
    with the learned expected p-center pc_e (the perceptual error is |pc_e − pc_o|)."""
    pcs = list(pcs)
    keys = [k for k in CUE_LABELS if any(np.isfinite(p.get(k, np.nan)) for p in pcs)]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    all_vals = [np.array([p.get(k, np.nan) for p in pcs]) for k in keys] + [np.asarray(pc_o, float)]
    finite = np.concatenate([v[np.isfinite(v)] for v in all_vals]) if all_vals else np.zeros(1)
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    bins = np.linspace(lo * 1e3 - 5, hi * 1e3 + 5, 60)
    for k, vals in zip(keys, all_vals):
        vals = vals[np.isfinite(vals)] * 1e3
        color = f"C{list(CUE_LABELS).index(k)}"  # one colour per modality in every figure
        ax.hist(vals, bins=bins, alpha=0.45, color=color, label=f"{CUE_LABELS[k]} (n={vals.size})")
    v = np.asarray(pc_o, float)
    v = v[np.isfinite(v)] * 1e3
    ax.hist(v, bins=bins, histtype="step", color="k", lw=1.6, label=f"integrated pc_o (n={v.size})")
    if pc_e is not None and np.isfinite(pc_e):
        ax.axvline(pc_e * 1e3, color="k", ls="--", lw=1.2, label=f"expected pc_e = {pc_e * 1e3:.0f} ms")
    ax.set_xlabel("p-center (ms from command)")
    ax.set_ylabel("presses")
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def convergence(scores: Sequence[float], path: Path, title: str = "",
                hindsight: Sequence[float | None] | None = None) -> Path:
    """Objective score per trial and the best so far; with `hindsight`, also each trial's θ
    scored at the pc_e its own p-centers favour (the points the tested command is chosen from)."""
    s = np.asarray(scores, float)
    trials = np.arange(1, s.size + 1)
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(trials, s, ".", label="trial score")
    ax.plot(trials, np.minimum.accumulate(s), "-", label="best so far")
    if hindsight is not None:
        hs = np.array([np.nan if v is None else float(v) for v in hindsight])
        if hs.size == s.size and np.isfinite(hs).any():
            ax.plot(trials, hs, "x", ms=4, color="C2", label="same θ at its p-centers' pc_e")
            best = np.minimum.accumulate(np.where(np.isfinite(hs), hs, np.inf))
            ax.plot(trials, np.where(np.isfinite(best), best, np.nan), "--", color="C2",
                    label="best of those so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective (Eq. 2, lower is better)")
    ax.legend(fontsize=8)
    if title:  # wrapped: a force curve's credit line would run off the figure
        import textwrap

        ax.set_title("\n".join(textwrap.fill(line, 70) for line in title.split("\n")), fontsize=9)
    return _save(fig, path)


def _case_rows(n: int, panels: int, rows: int = 1):
    """A figure of ``rows`` x ``panels`` axes for ``n`` cases drawn as horizontal bars, one
    case to a line (readable names, however many cases), the first at the top."""
    line = 0.26  # inches per case
    fig, axes = plt.subplots(rows, panels, figsize=(1.6 + 3.0 * panels, rows * (1.3 + line * max(n, 2))),
                             squeeze=False)
    for ax in axes.ravel():
        ax.set_ylim(n - 0.5, -0.5)
    return fig, axes


def _case_ticks(ax, labels: Sequence[str], first: bool) -> None:
    """The case names on a row of horizontal bars, on the row's first panel only."""
    ax.set_yticks(np.arange(len(labels)), labels if first else [], fontsize=7)
    ax.grid(axis="x", alpha=0.3)


def design_comparison(results: Mapping[str, Mapping], path: Path, note: str | None = None) -> Path:
    """Button designs side by side, one design to a line: perceptual error (mean, SD bar),
    activation success, peak muscle force and the realised objective of the test presses."""
    names = list(results)
    y = np.arange(len(names))
    panels = [("perceptual error (ms)", "perceptual_error_ms", "perceptual_error_sd_ms", 1.0),
              ("activation success (%)", "activation_success", None, 100.0),
              ("peak muscle force (N)", "peak_muscle_force_n", None, 1.0),
              ("test score (Eq. 2)", "test_score", None, 1.0)]
    fig, axes = _case_rows(len(names), len(panels))
    for i, (ax, (label, key, err, k)) in enumerate(zip(axes[0], panels)):
        vals = [results[n][key] * k for n in names]
        xerr = [results[n][err] * k for n in names] if err else None
        ax.barh(y, vals, xerr=xerr, capsize=2, color=[f"C{j % 10}" for j in range(len(names))], height=0.7)
        _case_ticks(ax, names, i == 0)
        ax.set_title(label, fontsize=9)
    return _save(fig, path, rect=(0, 0, 1, _heading(fig, [note], 120)))


def sweep_figure(results: Mapping[str, Mapping], values: Sequence[str], name: str, path: Path,
                 title: str = "") -> Path:
    """One button against the values of one setting (e.g. ω, the paper's "Adapting use of
    force to the task"): perceptual error (± SD), activation success, peak muscle force and
    peak velocity. Numeric values are placed on a numeric axis, others side by side."""
    rows = list(results.values())
    try:
        x = np.array([float(v) for v in values])
        ticks = None
    except ValueError:
        x = np.arange(len(values), dtype=float)
        ticks = list(values)
    order = np.argsort(x, kind="stable")
    panels = [("perceptual error (ms)\n(± SD over the test presses)", "perceptual_error_ms",
               "perceptual_error_sd_ms", 1.0),
              ("activation success (%)", "activation_success", None, 100.0),
              ("peak muscle force (N)", "peak_muscle_force_n", None, 1.0),
              ("peak velocity (m/s)", "peak_velocity_m_s", None, 1.0)]
    # the realised objective, where every value is scored alike (not across ω or F_M's scale)
    if name not in ("omega", "f_ref") and all(r.get("test_score") is not None for r in rows):
        panels.append(("test score (Eq. 2)\nlower is better", "test_score", None, 1.0))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.0 * len(panels), 3.4))
    for ax, (label, key, err, k) in zip(axes, panels):
        y = np.array([r[key] * k for r in rows], dtype=float)[order]
        yerr = np.array([r[err] * k for r in rows], dtype=float)[order] if err else None
        ax.errorbar(x[order], y, yerr=yerr, marker="o", capsize=3)
        if ticks is not None:
            ax.set_xticks(x, ticks, rotation=25, ha="right", fontsize=7)
        else:  # at most 4 numeric ticks, so long values (0.0015 ...) do not run together
            ax.xaxis.set_major_locator(plt.MaxNLocator(4))
            ax.tick_params(axis="x", labelsize=8)
        ax.set_xlabel(name)
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def over_seeds(summary: Mapping[str, Mapping], path: Path, labels: Mapping[str, str] | None = None,
               paired: Mapping[str, Mapping] | None = None, reference: str | None = None,
               title: str = "", note: str | None = None, marks: Mapping[str, Mapping[str, float]] | None = None,
               marks_label: str = "paper") -> Path:
    """Cases (designs or sweep values) over several seeds (`pyneuromech.seeds`), for
    perceptual error, success, peak muscle force and the realised objective. Top row: each
    seed's value as a dot, the mean over the seeds as a bar with ± 1 SD (clipped to the
    measure's range). Bottom row, with ``paired``: each case's difference from ``reference``,
    paired by seed, with its 95 % confidence interval, the dot filled where the difference
    holds after Holm's correction over the cases (`pyneuromech.seeds.holm`; the column's only
    comparison by its own p, `seeds.holds_familywise`); ``marks`` (case
    -> measure -> a difference, e.g. the paper's Table 2) drawn there as crosses."""
    from .seeds import holds_familywise

    names = list(summary)
    labels = labels or {n: n for n in names}
    y = np.arange(len(names))
    panels = [("perceptual error (ms)", "perceptual_error_ms", 1.0, (0, None)),
              ("activation success (%)", "activation_success", 100.0, (0, 100)),
              ("peak muscle force (N)", "peak_muscle_force_n", 1.0, (0, None)),
              ("test score (Eq. 2, lower better)", "test_score", 1.0, (0, None))]
    others = [n for n in names if paired and n in paired]
    rows = 2 if others else 1
    fig, axes = _case_rows(len(names), len(panels), rows)
    for i, (ax, (label, key, k, (lo, hi))) in enumerate(zip(axes[0], panels)):
        mean = np.array([summary[n][key]["mean"] for n in names], dtype=float) * k
        sd = np.nan_to_num(np.array([summary[n][key]["sd"] for n in names], dtype=float) * k)
        below = np.minimum(sd, mean - lo) if lo is not None else sd
        above = np.minimum(sd, hi - mean) if hi is not None else sd
        ax.barh(y, np.nan_to_num(mean), xerr=np.nan_to_num([below, above]).clip(0), capsize=2, alpha=0.45,
                height=0.7, color=[f"C{j % 10}" for j in range(len(names))])
        for j, n in enumerate(names):
            v = np.array(summary[n][key]["values"], dtype=float) * k
            jitter = np.linspace(-0.18, 0.18, v.size) if v.size > 1 else np.zeros(v.size)
            ax.plot(v, j + jitter, "k.", ms=4)
        _case_ticks(ax, [labels[n] for n in names], i == 0)
        ax.set_title(label + (" over seeds" if rows == 2 else ""), fontsize=9)
        if i == 0:
            ax.set_xlabel("dots: each seed; bar: their mean ± 1 SD", fontsize=8)
    if others:
        yo = np.arange(len(others))
        for i, (ax, (label, key, k, _)) in enumerate(zip(axes[1], panels)):
            mean = np.array([paired[n][key]["mean"] for n in others], dtype=float) * k
            ci = np.array([paired[n][key]["ci95"] for n in others], dtype=float) * k
            err = np.nan_to_num(np.abs(ci.T - mean))
            ax.axvline(0, color="0.4", lw=0.8)
            ax.errorbar(mean, yo, xerr=err, fmt="none", capsize=3, ecolor="C3")
            # filled: the difference holds after Holm's correction over the column (seeds.holm),
            # or, the column's only comparison, by its own p
            held = np.array([holds_familywise(paired[n][key]) for n in others], dtype=bool)
            ax.plot(mean[~held], yo[~held], "o", color="C3", mfc="white")
            ax.plot(mean[held], yo[held], "o", color="C3")
            if marks:
                pts = [(marks[n][key] * k, j) for j, n in enumerate(others) if key in marks.get(n, {})]
                if pts:
                    ax.plot(*zip(*pts), "kx", ms=8, mew=2, label=marks_label)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7, loc="best")
            ax.set_ylim(len(others) - 0.5, -0.5)
            _case_ticks(ax, [labels[n] for n in others], i == 0)
            ax.set_title(f"Δ {label}\nfrom {labels.get(reference, reference)}", fontsize=9)
            if i == 0:
                ax.set_xlabel("paired by seed, 95 % CI\n(filled: holds after Holm's correction;\n"
                              "alone in its column, by its own p)", fontsize=8)
    return _save(fig, path, rect=(0, 0, 1, _heading(fig, [title, note], 120, fontsize=8)))


#: Table 2's measures, as the table figure draws them: label, key, scale.
TABLE2_PANELS = (("perceptual error (ms)", "perceptual_error_ms", 1.0),
                 ("SD of perceptual error (ms)", "perceptual_error_sd_ms", 1.0),
                 ("SD of activation time (ms)", "activation_time_sd_ms", 1.0),
                 ("activation success (%)", "activation_success", 100.0),
                 ("peak muscle force (N)", "peak_muscle_force_n", 1.0))


def table2_figure(results: Mapping[str, Mapping], paper: Mapping[str, Mapping], path: Path,
                  title: str = "") -> Path:
    """Table 2 as bars: each measure, each button, ours beside the paper's."""
    names = list(results)
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, len(TABLE2_PANELS), figsize=(14.0, 3.4))
    for ax, (label, key, k) in zip(axes, TABLE2_PANELS):
        ours = np.array([np.nan if results[n][key] is None else results[n][key] for n in names], dtype=float) * k
        theirs = np.array([paper.get(n, {}).get(key, np.nan) for n in names], dtype=float) * k
        for xs, vals, style in ((x - 0.2, ours, dict(color="C0", label="pyneuromech")),
                                (x + 0.2, theirs, dict(color="0.75", hatch="//", edgecolor="0.4", label="paper"))):
            ok = np.isfinite(vals)
            ax.bar(xs[ok], vals[ok], 0.4, **style)
            for xi in xs[~ok]:  # a measure there is none of (an SD of fewer than two presses): no bar
                ax.text(xi, 0, "n/a", rotation=90, ha="center", va="bottom", fontsize=7)
        ax.set_xticks(x, names, fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def signed_errors_ms(result: Mapping) -> np.ndarray:
    """pc_o − pc_e of each test press with a p-center, in ms: the perceptual error of Eq. 3
    with its sign (Table 2's perceptual error is the mean of its absolute value)."""
    pc_o = np.array([np.nan if v is None else v for v in result["pc_o"]], dtype=float)
    e = (pc_o - float(result["command"]["pc_e"])) * 1e3
    return e[np.isfinite(e)]


def error_distributions(results: Mapping[str, Mapping], path: Path,
                        paper: Mapping[str, Mapping] | None = None, title: str = "") -> Path:
    """Each button's signed perceptual error pc_o − pc_e over the test presses, one panel per
    button on a common axis: the spread of the integrated p-centers and where the learned
    pc_e sits in it (an offset raises the mean error without widening the spread, docs/DESIGN.md
    §7). The paper's mean error is marked at ± its value (its sign is not reported)."""
    names = list(results)
    errs = {n: signed_errors_ms(results[n]) for n in names}
    allv = np.concatenate([e for e in errs.values() if e.size] or [np.zeros(1)])
    lim = max(200.0, float(np.max(np.abs(allv))) + 10.0)
    if paper:
        lim = max(lim, max(paper.get(n, {}).get("perceptual_error_ms", 0.0) for n in names) + 20.0)
    bins = np.linspace(-lim, lim, 61)
    fig, axes = plt.subplots(1, len(names), figsize=(3.3 * len(names), 3.2), sharey=True, squeeze=False)
    for i, (ax, n) in enumerate(zip(axes[0], names)):
        e = errs[n]
        ax.hist(e, bins=bins, color=f"C{i % 10}", alpha=0.6)
        ax.axvline(0, color="k", lw=1.2)
        if e.size:
            ax.axvline(float(np.mean(e)), color="k", ls=":", lw=1.2)
        text = (f"|e| {np.mean(np.abs(e)):.0f} ± {np.std(np.abs(e), ddof=1):.0f} ms\nSD of pc_o {np.std(e, ddof=1):.0f} ms"
                if e.size > 1 else f"|e| {abs(e[0]):.0f} ms (one press)" if e.size else "no p-center")
        p = (paper or {}).get(n, {})
        if "perceptual_error_ms" in p:
            for sgn in (-1, 1):
                ax.axvline(sgn * p["perceptual_error_ms"], color="0.5", ls="--", lw=1)
            text += f"\npaper |e| {p['perceptual_error_ms']:.0f} ± {p['perceptual_error_sd_ms']:.0f} ms"
        ax.text(0.02, 0.97, text, transform=ax.transAxes, va="top", fontsize=7)
        ax.set_title(f"{n} (n={e.size})", fontsize=9)
        ax.set_xlabel("pc_o − pc_e (ms)")
        if i == 0:
            ax.set_ylabel("test presses")
    from matplotlib.lines import Line2D

    keys = [Line2D([], [], color="k", lw=1.2), Line2D([], [], color="k", ls=":", lw=1.2)]
    labels = ["pc_e (the learned expected p-center)", "mean pc_o"]
    if paper:
        keys.append(Line2D([], [], color="0.5", ls="--", lw=1))
        labels.append("± the paper's mean error")
    fig.legend(keys, labels, loc="lower center", ncol=len(keys), fontsize=7, frameon=False)
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, path, rect=(0, 0.07, 1, 1))
