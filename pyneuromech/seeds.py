"""Replication over seeds: how much of a result is the learner's luck, and is one design
better than another beyond it.

A learned command depends on the learner's path, so one seed's table is one draw (the
paper reports one run per button). `compare_seeds` and `sweep_seeds` repeat `compare` /
`sweep` for several seeds and summarise each measure by its mean and SD over the seeds.

Designs of one comparison (and values of one sweep) share every seed's random streams:
attempt a of trial k draws from ``default_rng([seed, k, a])`` whatever the design, so the
start heights, neural noise and sensor noise are common random numbers. A design's
difference from the reference (the first design, or the first value) is therefore taken
*paired by seed*: the mean of the per-seed differences, its standard error, a 95 %
confidence interval from Student's t with n - 1 degrees of freedom, and in how many seeds
the design was better. Paired differences cancel what the designs share and are tighter
than the difference of two means over the same seeds.

A comparison of many designs against one reference asks many questions at once: thirty
designs at 95 % each give one or two intervals that exclude 0 by chance. Each difference
therefore also has its two-sided p-value (the paired t-test the interval inverts) and, per
measure, Holm's step-down adjustment over the designs compared (`holm`): a difference whose
adjusted p is below 5 % holds at a family-wise error of 5 % over that measure's column,
marked † beside the interval's *.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from .fmi import FMUError
from .experiments import (Design, compare, seeds_cut_short, seeds_cut_short_line, sweep, switch_points_lines,
                          switch_points_of)
from .protocol import (COMPARE_METRICS, DEFAULT_TRIALS, OMEGA, ProtocolError, Settings, _check_seed,
                       _interrupt_as_flag, _write_json)

#: +1: higher is better, -1: lower is better, 0: neither (a trade-off, e.g. force against success)
BETTER = {"perceptual_error_ms": -1, "perceptual_error_sd_ms": -1, "activation_time_sd_ms": -1,
          "activation_success": +1, "peak_muscle_force_n": 0, "peak_velocity_m_s": 0, "test_score": -1}

#: How each measure is shown: (scale, unit, digits)
SHOWN = {"perceptual_error_ms": (1.0, " ms", 0), "perceptual_error_sd_ms": (1.0, " ms", 0),
         "activation_time_sd_ms": (1.0, " ms", 0), "activation_success": (100.0, " %", 0),
         "peak_muscle_force_n": (1.0, " N", 2), "peak_velocity_m_s": (1.0, " m/s", 2),
         "test_score": (1.0, "", 3)}

#: Measures confined to a range (a fraction): their difference lies within ±(hi - lo), so a
#: t-interval wider than that is cut at it (`paired`'s "clipped")
BOUNDED = {"activation_success": (0.0, 1.0)}

#: The measures of the paired table (Δ against the reference)
PAIRED_METRICS = ("perceptual_error_ms", "perceptual_error_sd_ms", "activation_success", "peak_muscle_force_n",
                  "test_score")


def check_seeds(seeds) -> list[int]:
    """The seeds as ints: one or more, distinct, each a valid seed (ProtocolError otherwise)."""
    given = seeds  # (the command line reads --seeds itself, in its own words, before it calls in)
    try:
        seeds = [int(x) for x in ([seeds] if isinstance(seeds, (int, np.integer)) else seeds)]
    except (TypeError, ValueError):
        raise ProtocolError(f"seeds={given!r}: give one or more distinct whole-number seeds, e.g. [1, 2, 3]") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise ProtocolError(f"seeds={given!r}: give one or more distinct seeds, e.g. [1, 2, 3]")
    for sd in seeds:
        _check_seed(sd)
    return seeds


def summarise(per_seed: Mapping[int, Mapping[str, Mapping]], cases: Sequence[str],
              metrics: Sequence[str]) -> dict:
    """Per case and measure: {"mean", "sd", "values"} over the seeds where the case ran; mean
    and SD over the seeds where the measure exists (an SD of presses needs two of them); NaN
    where there are none (SD: fewer than two)."""
    out = {}
    for c in cases:
        rows = [per_seed[sd][c] for sd in per_seed if c in per_seed[sd]]
        out[c] = {}
        for m in metrics:
            v = np.array([r[m] for r in rows], dtype=float)
            ok = v[np.isfinite(v)]
            out[c][m] = {"mean": float(ok.mean()) if ok.size else math.nan,
                         "sd": float(ok.std(ddof=1)) if ok.size > 1 else math.nan,
                         "values": v.tolist()}
    return out


def paired(per_seed: Mapping[int, Mapping[str, Mapping]], case: str, reference: str,
           metric: str) -> dict:
    """``case`` minus ``reference`` in ``metric``, paired by seed (the seeds where both have
    the measure): n, the per-seed differences, their mean, SE, 95 % CI (Student's t, n - 1
    degrees of freedom; NaN below two seeds) and the seeds in which ``case`` is better (by
    BETTER; None for a measure with no better direction). For a measure of BOUNDED range the CI
    is cut at the largest possible difference (few seeds can give a t-interval past ±100 %
    for a success rate) and "clipped" says so."""
    from scipy import stats

    d, scale = [], []
    for sd in per_seed:
        if case in per_seed[sd] and reference in per_seed[sd]:
            a, b = float(per_seed[sd][case][metric]), float(per_seed[sd][reference][metric])
            if math.isfinite(a) and math.isfinite(b):
                d.append(a - b)
                scale.append(max(abs(a), abs(b)))
    d = np.array(d)
    # a difference within rounding of the values (two designs that differ in float noise
    # only) is no difference: it is not "better", and it does not make a CI exclude 0
    tol = 1e-9 * np.array(scale) if scale else np.zeros(0)
    n = d.size
    mean = float(d.mean()) if n else math.nan
    se = float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    half = float(stats.t.ppf(0.975, n - 1) * se) if n > 1 else math.nan
    sign = BETTER.get(metric, 0)
    lo, hi = mean - half, mean + half
    clipped = False
    if metric in BOUNDED and math.isfinite(half):
        span = BOUNDED[metric][1] - BOUNDED[metric][0]
        clipped = lo < -span or hi > span
        lo, hi = max(lo, -span), min(hi, span)
    return {"n": int(n), "differences": d.tolist(), "mean": mean, "se": se,
            "ci95": [lo, hi], "clipped": clipped, "tolerance": float(tol.max()) if n else 0.0,
            "better_in": int(np.sum(sign * d > tol)) if sign else None, "p": _p_value(d, tol, mean, se)}


def _p_value(d: np.ndarray, tol: np.ndarray, mean: float, se: float) -> float:
    """Two-sided p of the paired t-test of mean ``d`` = 0, from the ``mean`` and ``se`` that
    `paired` took of ``d`` (n - 1 degrees of freedom; NaN below two pairs). Differences all
    within rounding (``tol``) are none: p = 1; differences equal and beyond it have no
    spread: p = 0."""
    from scipy import stats

    if d.size < 2:
        return math.nan
    if np.all(np.abs(d) <= tol):
        return 1.0
    if se == 0.0:
        return 0.0
    return float(2.0 * stats.t.sf(abs(mean / se), d.size - 1))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (Holm 1979), in the order given: the k-th smallest
    of m p-values is multiplied by m - k + 1, kept from falling below the one before it, and
    capped at 1. Rejecting where the adjusted p < α holds the family-wise error at α. NaN
    (no test) stays NaN and does not count in m."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, math.nan)
    idx = np.flatnonzero(np.isfinite(p))
    order = idx[np.argsort(p[idx], kind="stable")]
    m, running = order.size, 0.0
    for k, i in enumerate(order):
        running = max(running, min(1.0, (m - k) * p[i]))
        out[i] = running
    return out.tolist()


def adjust(diffs: Mapping[str, Mapping[str, dict]]) -> None:
    """Give every paired difference of ``diffs`` (case -> measure -> `paired`'s dict) its
    Holm-adjusted p, "p_holm", over the cases, one family per measure, and "family", how many
    tests that family holds."""
    cases = list(diffs)
    for m in {m for c in cases for m in diffs[c]}:
        have = [c for c in cases if m in diffs[c]]
        adjusted = holm([diffs[c][m].get("p", math.nan) for c in have])
        family = sum(math.isfinite(diffs[c][m].get("p", math.nan)) for c in have)
        for c, q in zip(have, adjusted):
            diffs[c][m]["p_holm"], diffs[c][m]["family"] = q, family


#: The family-wise error rate that † marks
ALPHA = 0.05

#: What * and † mean, for a table's caption
MARKS = ("mean difference [95 % CI, Student's t; * where it excludes 0; † where it still does after Holm's "
         "correction over the column's comparisons, family-wise 5 %]")


def _fmt(m: str, v: float, signed: bool = False) -> str:
    k, u, digits = SHOWN[m]
    if not math.isfinite(v):
        return "n/a"
    v = v * k + 0.0  # no "-0"
    if round(v, digits) == 0:
        v = 0.0
    return f"{v:+.{digits}f}{u}" if signed else f"{v:.{digits}f}{u}"


def _cell(m: str, s: Mapping) -> str:
    """mean ± SD over the seeds (the mean alone where fewer than two seeds have it)."""
    k, u, digits = SHOWN[m]
    if not math.isfinite(s["mean"]):
        return "n/a"
    spread = f" ± {s['sd'] * k:.{digits}f}" if math.isfinite(s["sd"]) else ""
    return f"{s['mean'] * k:.{digits}f}{spread}{u}"


def _paired_cell(m: str, p: Mapping) -> str:
    """Δ [95 % CI] (better in k of n seeds); a CI that excludes 0 is marked with *."""
    if p["n"] == 0:
        return "n/a"
    k, u, digits = SHOWN[m]
    text = _fmt(m, p["mean"], signed=True)
    lo, hi = p["ci95"]
    if math.isfinite(lo):
        tol = p.get("tolerance", 0.0)
        text += (f" [{_fmt(m, lo, True).removesuffix(u)}, {_fmt(m, hi, True).removesuffix(u)}]"
                 + ("*" if lo > tol or hi < -tol else "") + ("†" if holds_after_holm(p) else ""))
    if p["better_in"] is not None:
        text += f" ({p['better_in']}/{p['n']})"
    return text


def holds_after_holm(p: Mapping) -> bool:
    """Does this paired difference hold after Holm's correction over its family (of more than
    one comparison: alone, † would say what * says)?"""
    q = p.get("p_holm", math.nan)
    return p.get("family", 0) > 1 and math.isfinite(q) and q < ALPHA


def holds_familywise(p: Mapping) -> bool:
    """Does this paired difference hold at a family-wise error of `ALPHA`: after Holm's
    correction over a family of several comparisons, or by its own p when it is the only one
    (Holm's correction of one test changes nothing)? What a figure's filled dot says."""
    if p.get("family", 0) > 1:
        return holds_after_holm(p)
    q = p.get("p", math.nan)
    return math.isfinite(q) and q < ALPHA


def holm_summary(diffs: Mapping[str, Mapping[str, Mapping]], labels: Mapping[str, str] | None = None) -> str:
    """One sentence naming every paired difference of ``diffs`` (after `adjust`) that holds
    after Holm's correction, with its adjusted p; or saying that none does."""
    labels = labels or {c: c for c in diffs}
    name = {**_LABEL, "perceptual_error_sd_ms": "SD of perceptual error"}
    held = [f"{labels[c]} {name[m]} {_fmt(m, diffs[c][m]['mean'], signed=True)} (adjusted p = "
            f"{diffs[c][m]['p_holm']:.2g})" for c in diffs for m in PAIRED_METRICS if holds_after_holm(diffs[c][m])]
    if not held:
        return (f"No difference holds after Holm's correction over the {len(diffs)} comparisons of a column "
                f"(family-wise 5 %).")
    return (f"Holding after Holm's correction over the {len(diffs)} comparisons of a column (family-wise 5 %): "
            + "; ".join(held) + ".")


_LABEL = {"perceptual_error_ms": "perceptual error", "perceptual_error_sd_ms": "SD",
          "activation_time_sd_ms": "SD of activation time", "activation_success": "success",
          "peak_muscle_force_n": "peak force", "peak_velocity_m_s": "peak velocity", "test_score": "test score"}


def figures_line(stem: str, seeds) -> str:
    """The line an over-seeds table ends with: its figure, and where each seed's are."""
    return (f"Figures: [{stem}.png]({stem}.png); each seed's table and figures in "
            + ", ".join(f"[seed-{sd}/](seed-{sd}/)" for sd in seeds) + ".")


def _write(outdir: Path, stem: str, column: str, per_seed: dict, cases: list[str], caption: str,
           labels: Mapping[str, str] | None = None, tail: Sequence[str] = (), extra: Mapping | None = None) -> dict:
    """<stem>.json and <stem>.md: the per-case summary over the seeds and the paired
    differences from the first case."""
    labels = labels or {c: c for c in cases}
    done = [c for c in cases if any(c in per_seed[sd] for sd in per_seed)]
    summary = summarise(per_seed, done, COMPARE_METRICS)
    ref = done[0] if done else None
    diffs = {c: {m: paired(per_seed, c, ref, m) for m in COMPARE_METRICS} for c in done[1:]}
    adjust(diffs)
    data = {"seeds": list(per_seed), "cases": summary, "reference": ref, "paired": diffs, **(extra or {})}
    outdir.mkdir(parents=True, exist_ok=True)
    _write_json(outdir / f"{stem}.json", data)
    md = [caption, "", "Mean ± SD over the seeds:", "",
          f"| {column} | " + " | ".join(_LABEL[m] for m in COMPARE_METRICS) + " |",
          "|---|" + "---|" * len(COMPARE_METRICS)]
    for c in done:
        md.append(f"| {labels[c]} | " + " | ".join(_cell(m, summary[c][m]) for m in COMPARE_METRICS) + " |")
    if diffs:
        md += ["", f"Against {labels[ref]}, paired by seed (every {column} draws the same noise in a seed): "
                   f"{MARKS} (seeds in which it is better):",
               "", f"| {column} | " + " | ".join(_LABEL[m] for m in PAIRED_METRICS) + " |",
               "|---|" + "---|" * len(PAIRED_METRICS)]
        for c in diffs:
            md.append(f"| {labels[c]} | " + " | ".join(_paired_cell(m, diffs[c][m]) for m in PAIRED_METRICS) + " |")
        md += ["", holm_summary(diffs, labels)] if len(diffs) > 1 else []
    md += ["", figures_line(stem, per_seed), *list(tail)]
    (outdir / f"{stem}.md").write_text("\n".join(md) + "\n")
    return data


def _run(seeds: list[int], one: Callable[[int], tuple[dict, bool]], write: Callable[[dict, bool], dict],
         progress) -> dict:
    """``one(seed)`` -> (rows, complete) for each seed in turn, ``write(rows per seed,
    complete)`` after each, so the summary on disk always holds the seeds run; stops after an
    incomplete (interrupted) seed. A seed that fails says what the summary holds."""
    say = progress or (lambda m: None)
    per_seed: dict[int, dict] = {}
    data = None
    for i, sd in enumerate(seeds):
        say(f"== seed {sd} ({i + 1} of {len(seeds)})")
        try:
            rows, complete = one(sd)
        except (FMUError, ProtocolError) as exc:
            if not per_seed:
                raise
            raise type(exc)(f"seed {sd}: {exc} (the summary holds seeds {', '.join(map(str, per_seed))})") from None
        per_seed[sd] = rows
        with _interrupt_as_flag() as late:  # a Ctrl-C while the summary is drawn ends the run after it
            data = write(per_seed, complete and i == len(seeds) - 1)
        if not complete or late["hit"]:  # (after the last seed's summary there is nothing left to stop:
            break                        # that summary is complete, as written)
    return data


def _complete(rows: Mapping[str, Mapping], expected: int) -> bool:
    return len(rows) == expected and not any(r.get("interrupted") for r in rows.values())


def compare_seeds(designs: list[Design], seeds, trials: int = DEFAULT_TRIALS, out: str | Path = "runs/compare",
                  *, omega: float = OMEGA, settings: Settings | None = None, jobs: int = 1,
                  resume: bool = False, animations: bool = True,
                  progress: Callable[[str], None] | None = print) -> dict:
    """`compare` for each seed (out/seed-S/, each as `compare` writes it), then
    out/compare_seeds.json/.md/.png: each design's measures as mean ± SD over the seeds and
    each design's paired difference from the first design (module docstring). After a
    Ctrl-C, ``complete`` is False and ``cut_short`` (and the .md's caption) names the seed cut
    short, its designs trained in part or not started, and the seeds not run."""
    from . import plots

    seeds = check_seeds(seeds)
    outdir = Path(out)
    names = [d.name for d in designs]

    def one(sd):
        t = compare(designs, trials, sd, outdir / f"seed-{sd}", omega=omega, settings=settings, jobs=jobs,
                    resume=resume, animations=animations, progress=progress,
                    supersede_in=outdir if sd == seeds[0] else None)
        return t["designs"], not t["interrupted"] and _complete(t["designs"], len(designs))

    credits = sorted({d.credit for d in designs if d.credit})
    points = switch_points_of(designs)

    def write(per_seed, complete):
        cut = {} if complete else seeds_cut_short(per_seed, names, trials, seeds)
        data = _write(outdir, "compare_seeds", "design", per_seed, names,
                      f"Button designs over seeds {list(per_seed)}: {trials} trials each.{seeds_cut_short_line(cut)}",
                      tail=[*credits, *switch_points_lines(points)],
                      extra={"trials": trials, "credit": credits, "complete": complete,
                             **({"switch_points": points} if points else {}), **({"cut_short": cut} if cut else {})})
        plots.over_seeds(data["cases"], outdir / "compare_seeds.png", paired=data["paired"], reference=data["reference"],
                         title=f"{trials} trials per design, seeds {list(per_seed)}", note="; ".join(credits) or None)
        return data

    return _run(seeds, one, write, progress)


def sweep_seeds(button: str, name: str, values, seeds, trials: int = DEFAULT_TRIALS,
                out: str | Path = "runs/sweep", *, omega: float = OMEGA, settings: Settings | None = None,
                jobs: int = 1, button_fmu=None, press_fmu=None, resume: bool = False, animations: bool = True,
                progress: Callable[[str], None] | None = print) -> dict:
    """`sweep` for each seed (out/seed-S/), then out/sweep_seeds.json/.md/.png: each value's
    measures as mean ± SD over the seeds and its paired difference from the first value."""
    from . import plots

    seeds = check_seeds(seeds)
    outdir = Path(out)
    values = [values] if isinstance(values, (str, int, float, np.number)) else values  # one value, as sweep takes it
    vals = [str(v).strip() for v in values]
    cases = [f"{name}={v}" for v in vals]

    def one(sd):
        t = sweep(button, name, values, trials, sd, outdir / f"seed-{sd}", omega=omega, settings=settings,
                  jobs=jobs, button_fmu=button_fmu, press_fmu=press_fmu, resume=resume, animations=animations,
                  progress=progress, supersede_in=outdir if sd == seeds[0] else None)
        return t["rows"], not t["interrupted"] and _complete(t["rows"], len(cases))

    own = button_fmu if button_fmu is not None else press_fmu
    label_of = Path(own).stem if own is not None else button
    labels = dict(zip(cases, vals))

    def write(per_seed, complete):
        cut = {} if complete else seeds_cut_short(per_seed, cases, trials, seeds, labels)
        data = _write(outdir, "sweep_seeds", name, per_seed, cases,
                      f"{label_of} for each value of {name} over seeds {list(per_seed)}: {trials} trials per value."
                      f"{seeds_cut_short_line(cut)}",
                      labels=labels, extra={"button": label_of, "setting": name, "values": vals, "trials": trials,
                                            "complete": complete, **({"cut_short": cut} if cut else {})})
        plots.over_seeds(data["cases"], outdir / "sweep_seeds.png", labels=labels, paired=data["paired"],
                         reference=data["reference"],
                         title=f"{label_of}, {name}: {trials} trials per value, seeds {list(per_seed)}")
        return data

    return _run(seeds, one, write, progress)


__all__ = ["compare_seeds", "sweep_seeds", "summarise", "paired", "holm", "adjust", "check_seeds", "BETTER"]
