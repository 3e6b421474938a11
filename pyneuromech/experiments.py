"""Experiments over several trainings (paper "Simulating Button Presses", "Results"): each
case trained and tested as `protocol.train` does, then put side by side.

One-call functions:

- `table2(trials=60, seed=1, out=...)`: all four buttons, the paper's Table 2, judged
  against its findings (`SHAPE`); `table2_seeds` the same over several seeds.
- `compare(designs, ...)`: button designs (shipped buttons, measured force curves, button
  FMUs, press models of one's own) with the same budget and seed; `designs_of` reads them
  from text as the command line does (``compare(["linear", "tactile"])`` takes text too).
- `sweep(button, name, values, ...)`: one button for each value of one setting (e.g. ω).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from .fmi import FMUError
from .objective import OMEGA
from .protocol import (BUTTONS, COMPARE_METRICS, DEFAULT_TRIALS, MAX_OMEGA, MAX_SEED, METRICS,
                       TEST_PRESSES_CSV, Attempt,
                       Presser, ProtocolError, Settings, _events, _interrupt_as_flag, _kind, _preflight,
                       _set_aside,
                       _press_features, _train_all, _write_json, check_model_parameters, check_trials, metrics,
                       model_parameters,
                       simulate_press, test_press_rows, train, write_test_presses)

def _whole(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def check_arguments(trials=1, seed=1, jobs=1, omega=OMEGA, out=None, caller: str = "table2") -> None:
    """The arguments of the one-call function ``caller`` as Python gives them, each refused
    (ProtocolError, a ValueError) by its own name before anything is built or written: the
    command line checks its flags itself, with their own messages, before it calls in."""
    check_trials(trials, caller)
    if seed is not None and (not _whole(seed) or not 0 <= seed <= MAX_SEED):
        raise ProtocolError(f"seed={seed!r}: give a whole number in 0..{MAX_SEED} (2**32 - 1)")
    if not _whole(jobs) or jobs < 1:
        raise ProtocolError(f"jobs={jobs!r}: give a whole number of at least 1 (the cases trained at once)")
    try:
        w = float(omega)
    except (TypeError, ValueError):
        w = math.nan
    if isinstance(omega, (bool, str)) or not 0 <= w <= MAX_OMEGA:
        raise ProtocolError(f"omega={omega!r}: give a number in 0..{MAX_OMEGA:g} (0.33 is the paper's)")
    if out is not None:
        _check_out(out)


def _check_out(out) -> Path:
    """``out`` as a Path to write a table into: refused (naming ``out``) when it is empty or no
    folder can be written there (`paths.folder_problem`), before anything trains."""
    from .paths import folder_problem

    if not isinstance(out, (str, Path)) or not str(out).strip():
        raise ProtocolError(f"out={out!r}: give a folder to write to (e.g. 'runs/mine')")
    why = folder_problem(str(out))
    if why:
        raise ProtocolError(f"out={str(out)!r} {why}")
    return Path(out)


#: What a table, comparison or sweep writes at its top level (and its summary over seeds).
_TABLE_FILES = re.compile(r"((table2|compare|sweep)(_seeds)?\.(json|csv|md|png|gif)|(dv_curves|fd_curves|"
                          r"p_center_errors)\.png|test_presses\.csv)$")


#: The summary of an earlier table at the top of a folder, and where it names its cases.
_CASES_OF = {"table2.json": "buttons", "compare.json": "designs", "sweep.json": "rows",
             "table2_seeds.json": "seeds", "compare_seeds.json": "seeds", "sweep_seeds.json": "seeds"}


def _earlier_cases(outdir: Path) -> set[str] | None:
    """The case folders an earlier table in ``outdir`` names in its own JSON (a button,
    design or value per case; seed-S per seed of a summary), or None if no table is there."""
    from .protocol import _json_object

    found = None
    for name, key in _CASES_OF.items():
        f = outdir / name
        if not f.is_file():
            continue
        found = set() if found is None else found
        try:
            cases = _json_object(f).get(key) or []
            if not isinstance(cases, (list, dict)):
                raise TypeError
            cases = [str(c) for c in cases]
        except (OSError, ValueError, TypeError):
            continue  # a damaged summary: its files still go aside, its folders are not known
        found |= {f"seed-{c}" for c in cases} if key == "seeds" else set(cases)
    return found


def supersede_earlier_table(outdir: Path, progress: Callable[[str], None] | None) -> None:
    """A table, comparison or sweep started afresh (not --resume) into a folder that holds an
    earlier one (its table2/compare/sweep JSON at the top): the earlier table's files and the
    case folders it names go into outdir/superseded-N, with a line, so none of its results is
    lost and no case or figure of it (a design no longer compared, an animation a run without
    animations would not redraw) passes for the new one's. Nothing else moves: another run's
    folder, files of the user's."""
    if not outdir.is_dir():
        return
    cases = _earlier_cases(outdir)
    if cases is None:
        return
    names = sorted(n for n in cases if n not in ("", ".", "..") and "/" not in n and "\\" not in n
                   and not n.startswith("superseded-") and (outdir / n).is_dir())
    names += sorted(p.name for p in outdir.iterdir() if p.is_file() and _TABLE_FILES.match(p.name))
    dest = _set_aside(outdir, names)
    if progress and dest:
        progress(f"{outdir} held an earlier table: moved to {dest} (--resume would go on from it instead)")


#: Table 2 of the paper (reproduction target).
PAPER_TABLE2 = {
    "linear": dict(perceptual_error_ms=47, perceptual_error_sd_ms=31, activation_time_sd_ms=52,
                   activation_success=0.92, peak_muscle_force_n=1.65),
    "tactile": dict(perceptual_error_ms=40, perceptual_error_sd_ms=26, activation_time_sd_ms=43,
                    activation_success=0.82, peak_muscle_force_n=1.41),
    "touch": dict(perceptual_error_ms=34, perceptual_error_sd_ms=76, activation_time_sd_ms=90,
                  activation_success=0.94, peak_muscle_force_n=2.6),
    "midair": dict(perceptual_error_ms=178, perceptual_error_sd_ms=47, activation_time_sd_ms=51,
                   activation_success=0.54, peak_muscle_force_n=2.9),
}
#: Table 2's row labels
METRIC_LABELS = {"perceptual_error_ms": "Perceptual error", "perceptual_error_sd_ms": "SD of perc. error",
                 "activation_time_sd_ms": "SD of activation time", "activation_success": "Activation success",
                 "peak_muscle_force_n": "Peak muscle force"}


def _public(result: dict) -> dict:
    return {k: v for k, v in result.items() if not k.startswith("_")}


def table2(trials: int = DEFAULT_TRIALS, seed: int = 1, out: str | Path = "runs/table2", *,
           omega: float = OMEGA, buttons=BUTTONS, settings: Settings | None = None, jobs: int = 1,
           resume: bool = False, animations: bool = True,
           progress: Callable[[str], None] | None = print, supersede_in: Path | None = None) -> dict:
    """Train and test every button; write table2.json/.csv/.md and the figures to ``out``.

    ``buttons``: the shipped buttons to run, one name (``"touch"``) or several. ``jobs`` > 1
    trains that many buttons at once in worker processes (results are the same bit for bit:
    every press draws from its own seeded stream). ``resume``: each button as `train` resumes
    it from out/<button>/. A bad argument is a ProtocolError (a ValueError) naming it, before
    any folder is made.

    Returns (as table2.json holds it, plus ``interrupted``):

    - ``buttons``: {button: row}, each row `train`'s result without its per-trial and
      per-press arrays: the paper's Table 2 measures (Oulasvirta, Kim & Lee, CHI 2018,
      Table 2) ``perceptual_error_ms`` (mean |p-center error|, ms), ``perceptual_error_sd_ms``
      (its SD, ms), ``activation_time_sd_ms`` (SD of the activation time, ms),
      ``activation_success`` (fraction of test presses that activate, 0..1),
      ``peak_muscle_force_n`` (mean peak muscle force, N); also ``peak_velocity_m_s`` (m/s),
      ``test_score`` (Eq. 2's cost of the test presses, lower is better), ``command``,
      ``trials`` (trained), ``presses`` (tested), ``interrupted``, ``tests_interrupted``, ``seed``;
    - ``trials``, ``seed``: as asked; ``paper``: `PAPER_TABLE2`, the same measures;
    - ``shape``: `table2_shape`, the paper's findings each with ``holds`` (True/False/None);
    - ``interrupted``: True if a Ctrl-C stopped the table (a button cut short or not started).

    table2.csv: a row per measure, a column per button, then the rows `PROGRESS_COLUMNS`."""
    from . import plots

    check_arguments(trials, seed, jobs, omega, out, caller="table2")
    buttons = _buttons_of(buttons)
    from .paths import ensure_fmus

    ensure_fmus()  # build once here, not in every worker
    for b in buttons:  # a model parameter one button lacks stops the table before any button trains
        check_model_parameters(b, settings)
    outdir = Path(out)
    if not resume:  # the inputs are checked: an earlier table there goes aside
        supersede_earlier_table(supersede_in or outdir, progress)
    outdir.mkdir(parents=True, exist_ok=True)
    results, tests = {}, {}
    jobs_kw = {b: dict(button=b, trials=trials, omega=omega, seed=seed, out=outdir / b, settings=settings,
                       resume=resume, animations=animations, progress=progress) for b in buttons}

    def collect(b, r):
        tests[b] = r.pop("_tests")
        results[b] = r
        _write_table(outdir, {k: results[k] for k in buttons if k in results}, trials, seed)

    hit = _train_all(jobs_kw, jobs, collect)
    write_test_presses(outdir / TEST_PRESSES_CSV, {b: (results[b], tests[b]) for b in buttons if b in results},
                       column="button")
    done = {k: results[k] for k in buttons if k in results}
    drawn = _figures_wanted(done)
    with _interrupt_as_flag() as late:  # a Ctrl-C while the figures are drawn: after them, said
        if drawn:
            plots.dv_curves({b: [a.trajectory for a in t] for b, t in tests.items()}, outdir / "dv_curves.png",
                            features={b: _press_features(b, results[b], t)[0] for b, t in tests.items()})
            plots.fd_curves({b: [a.trajectory for a in t] for b, t in tests.items()}, outdir / "fd_curves.png")
        if drawn and done:
            head = f"{trials} trials per button, ω = {omega:g}, seed {seed}"
            plots.table2_figure(done, PAPER_TABLE2, outdir / "table2.png", title=f"Table 2: {head}")
            plots.error_distributions(done, outdir / "p_center_errors.png", paper=PAPER_TABLE2,
                                      title=f"Signed perceptual error of the test presses: {head}")
    table = _write_table(outdir, done, trials, seed, drawn,
                         missing=[b for b in buttons if b not in done] if hit or late["hit"] else ())
    table["interrupted"] = bool(hit or late["hit"])
    return table


def _buttons_of(buttons) -> tuple[str, ...]:
    """``buttons=`` as a tuple of shipped buttons: one name (``"touch"``) or several, each
    once; ProtocolError naming ``buttons`` otherwise."""
    given = (buttons,) if isinstance(buttons, str) else buttons
    try:
        names = tuple(given)
    except TypeError:
        names = None
    bad = [b for b in names if not isinstance(b, str) or b not in BUTTONS] if names is not None else []
    if not names or bad or len(set(names)) != len(names):
        why = f" ({bad[0]!r} is none)" if bad else " (each once)" if names else ""
        raise ProtocolError(f"buttons={buttons!r}: give a shipped button or a list of them, of "
                            f"{', '.join(BUTTONS)}{why}")
    return names


def table2_seeds(seeds, trials: int = DEFAULT_TRIALS, out: str | Path = "runs/table2", *,
                 omega: float = OMEGA, buttons=BUTTONS, settings: Settings | None = None, jobs: int = 1,
                 resume: bool = False, animations: bool = True,
                 progress: Callable[[str], None] | None = print) -> dict:
    """Table 2 for several seeds (out/seed-S/...) and their mean ± SD: how much of a cell is
    the learner's luck. Writes out/table2_seeds.json and out/table2_seeds.md. Returns what
    table2_seeds.json holds: ``seeds`` (those run), ``trials``, ``buttons`` ({button:
    {measure: {"mean", "sd", "values"}}}, Table 2's measures in its units: ms, 0..1, N),
    ``paired_vs_linear``, ``paper``, ``shape`` (per finding, the seeds where it holds),
    ``complete`` (False after a Ctrl-C) and then ``cut_short`` (`seeds_cut_short`: the seed
    cut short, its cases trained in part or not started, the seeds not run)."""
    from .seeds import _run, check_seeds

    seeds = check_seeds(seeds)
    check_arguments(trials, None, jobs, omega, out, caller="table2_seeds")
    buttons = _buttons_of(buttons)
    outdir = Path(out)

    def one(sd):
        t = table2(trials, sd, outdir / f"seed-{sd}", omega=omega, buttons=buttons, settings=settings, jobs=jobs,
                   resume=resume, animations=animations, progress=progress,
                   supersede_in=outdir if sd == seeds[0] else None)
        rows = t["buttons"]
        return rows, not t["interrupted"] and not any(r.get("interrupted") for r in rows.values())

    return _run(seeds, one, lambda per_seed, complete: _write_table_seeds(
        outdir, per_seed, complete, trials, buttons, cut=seeds_cut_short(per_seed, buttons, trials, seeds)
        if not complete else {}), progress)


def _write_table_seeds(outdir: Path, per_seed: dict, complete: bool, trials: int, buttons=BUTTONS,
                       cut: dict | None = None) -> dict:
    from . import plots
    from .seeds import MARKS, SHOWN, _cell, _paired_cell, adjust, figures_line, holm_summary, paired, summarise

    cols = tuple(buttons)
    full = summarise(per_seed, cols, COMPARE_METRICS)  # the table's measures, and the figure's
    ran = [b for b in cols if any(b in per_seed[sd] for sd in per_seed)]
    # Table 2's criteria compare buttons: each against linear, paired by seed (pyneuromech.seeds)
    pairs = {b: {m: paired(per_seed, b, "linear", m) for m in COMPARE_METRICS} for b in ran if b != "linear"} \
        if "linear" in ran else {}
    adjust(pairs)
    paper_diff = {b: {m: PAPER_TABLE2[b][m] - PAPER_TABLE2["linear"][m] for m in METRICS} for b in pairs}
    shapes = {sd: table2_shape(per_seed[sd]) for sd in per_seed}
    shape = [{"finding": name, "seeds_holding": [sd for sd in per_seed if shapes[sd][i]["holds"]],
              "seeds_judged": [sd for sd in per_seed if shapes[sd][i]["holds"] is not None]}
             for i, (name, _, _) in enumerate(SHAPE)]
    data = {"seeds": list(per_seed), "trials": trials,
            "buttons": {b: {m: full[b][m] for m in METRICS} for b in cols},
            "paired_vs_linear": {b: {m: pairs[b][m] for m in METRICS} for b in pairs},
            "paper": PAPER_TABLE2, "shape": shape, "complete": complete, **({"cut_short": cut} if cut else {})}
    _write_json(outdir / "table2_seeds.json", data)
    md = [f"Table 2 over seeds {list(per_seed)}: {trials} trials per button; mean ± SD (paper)."
          f"{seeds_cut_short_line(cut or {})}", "",
          "| | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for m in METRICS:  # an SD needs two seeds with the measure: without, the mean alone
        k, _, digits = SHOWN[m]
        md.append(f"| {METRIC_LABELS[m]} | " + " | ".join(
            f"{_cell(m, full[b][m])} ({PAPER_TABLE2[b][m] * k:.{digits}f})" for b in cols) + " |")
    if pairs and len(per_seed) > 1:  # one seed gives no interval: the table above says it all
        md += ["", f"Against linear, paired by seed: {MARKS} (seeds in which it is better):", "",
               "| | " + " | ".join(pairs) + " |", "|---|" + "---|" * len(pairs)]
        for m in METRICS:
            k, _, digits = SHOWN[m]
            md.append(f"| {METRIC_LABELS[m]} | " + " | ".join(
                f"{_paired_cell(m, pairs[b][m])} (paper {paper_diff[b][m] * k:+.{digits}f})" for b in pairs) + " |")
        if len(pairs) > 1:
            md += ["", holm_summary(pairs)]
    if any(c["seeds_judged"] for c in shape):
        md += ["", "The paper's findings (Table 2's shape): on how many seeds each is reproduced:", "",
               "| finding | seeds | which |", "|---|---|---|"]
        md += [f"| {c['finding']} | {len(c['seeds_holding'])} of {len(c['seeds_judged'])} | "
               f"{', '.join(map(str, c['seeds_holding'])) or '-'} |" for c in shape]
    md += ["", figures_line("table2_seeds", per_seed)]
    (outdir / "table2_seeds.md").write_text("\n".join(md) + "\n")
    plots.over_seeds({b: full[b] for b in ran}, outdir / "table2_seeds.png", paired=pairs or None, reference="linear",
                     title=f"Table 2: {trials} trials per button, seeds {list(per_seed)}", marks=paper_diff)
    return data


def _others(vals: dict, not_b: str, pick=max) -> tuple[str, float]:
    """The other button with the largest (``pick=min``: smallest) value (its name as the
    paper writes it), and the value."""
    b = pick((k for k in vals if k != not_b), key=lambda k: vals[k])
    return ("mid-air" if b == "midair" else b), vals[b]


def _midair_error(v):
    b, x = _others(v["perceptual_error_ms"], "midair")
    m = v["perceptual_error_ms"]["midair"]
    return m > 1.5 * x, f"mid-air {m:.0f} ms, {b} {x:.0f} ms"


def _midair_success(v):
    b, x = _others(v["activation_success"], "midair", min)
    m = v["activation_success"]["midair"]
    return m < x, f"mid-air {m:.0%}, {b} {x:.0%}"


def _touch_sd(v):
    b, x = _others(v["perceptual_error_sd_ms"], "touch")
    t = v["perceptual_error_sd_ms"]["touch"]
    return t > x, f"touch {t:.0f} ms, {b} {x:.0f} ms"


def _tactile_error(v):
    e = v["perceptual_error_ms"]
    return e["tactile"] < e["linear"], f"tactile {e['tactile']:.0f} ms, linear {e['linear']:.0f} ms"


def _force_range(v):
    f = v["peak_muscle_force_n"]
    return all(1.0 <= x <= 3.0 for x in f.values()), ", ".join(f"{x:.2f}" for x in f.values()) + " N"


def _force_order(v):
    f = v["peak_muscle_force_n"]
    return (min(f["touch"], f["midair"]) > max(f["linear"], f["tactile"]),
            f"touch {f['touch']:.2f}, mid-air {f['midair']:.2f} N; linear {f['linear']:.2f}, tactile {f['tactile']:.2f} N")


#: The paper's findings that shape its Table 2 (its "Simulations" section, the issue's list):
#: each a name, the measure it compares and a check of a whole table: (holds, the numbers).
SHAPE = (
    ("mid-air has by far the largest perceptual error (1.5x any other)", "perceptual_error_ms", _midair_error),
    ("mid-air has the lowest activation success", "activation_success", _midair_success),
    ("touch has the largest SD of perceptual error", "perceptual_error_sd_ms", _touch_sd),
    ("tactile's perceptual error is below linear's", "perceptual_error_ms", _tactile_error),
    ("every peak muscle force lies in 1-3 N (linear, tactile, touch, mid-air)", "peak_muscle_force_n", _force_range),
    ("touch and mid-air need more force than linear and tactile", "peak_muscle_force_n", _force_order),
)


def table2_shape(rows: Mapping[str, Mapping]) -> list[dict]:
    """Which of the paper's Table 2 findings (`SHAPE`) a table's rows reproduce: for each,
    ``holds`` and our numbers beside the paper's; ``holds`` is None unless all four buttons
    have the measure it compares (a table of some buttons, a button without a p-center)."""
    values = {m: {b: rows.get(b, {}).get(m) for b in BUTTONS} for m in METRICS}
    paper_values = {m: {b: PAPER_TABLE2[b][m] for b in BUTTONS} for m in METRICS}
    out = []
    for name, metric, check in SHAPE:
        full = all(isinstance(x, (int, float)) and math.isfinite(x) for x in values[metric].values())
        holds, ours = check(values) if full else (None, "")
        paper = check(paper_values)[1]
        out.append({"finding": name, "holds": None if holds is None else bool(holds), "ours": ours, "paper": paper})
    return out


def _shape_lines(shape: list[dict]) -> list[str]:
    mark = {True: "yes", False: "**no**", None: "n/a"}
    return (["", "The paper's findings (Table 2's shape): reproduced here?", "",
             "| finding | here | ours | paper |", "|---|---|---|---|"]
            + [f"| {c['finding']} | {mark[c['holds']]} | {c['ours']} | {c['paper']} |" for c in shape])


def _trained_short(r: dict, trials: int) -> bool:
    """A case that trained fewer trials than asked (a Ctrl-C during its test presses alone
    leaves its training whole: that is "fewer test presses")."""
    n = r.get("trials")
    return (isinstance(n, int) and n < trials) or (bool(r.get("interrupted")) and not r.get("tests_interrupted"))


def _cut_short(results: dict, trials: int, missing=()) -> str:
    """' Cut short by Ctrl-C: ...' naming each case that trained fewer trials than asked
    (or tested fewer presses) and the ``missing`` ones (not started), for a table's caption;
    '' if there are none."""
    short = [f"{n} {r.get('trials')} of {trials} trials" for n, r in results.items() if _trained_short(r, trials)]
    untested = [n for n, r in results.items() if r.get("tests_interrupted")]
    if not short and not untested and not missing:
        return ""
    parts = short + [f"{n} fewer test presses" for n in untested] + [f"{n} not started" for n in missing]
    return f" Cut short by Ctrl-C: {', '.join(parts)}; the same command with --resume goes on."


def seeds_cut_short(per_seed: Mapping, cases, trials: int, seeds, labels: Mapping[str, str] | None = None) -> dict:
    """What a Ctrl-C left out of a summary over seeds: per seed run, the cases it cut short
    (fewer trials than asked, or fewer test presses) or never started (`_cut_short`'s words),
    and the seeds not run; {} when nothing is missing."""
    labels = labels or {}
    out: dict = {}
    for sd, rows in per_seed.items():
        parts = [f"{labels.get(c, c)} {r.get('trials')} of {trials} trials" for c, r in rows.items()
                 if _trained_short(r, trials)]
        parts += [f"{labels.get(c, c)} fewer test presses" for c, r in rows.items() if r.get("tests_interrupted")]
        parts += [f"{labels.get(c, c)} not started" for c in cases if c not in rows]
        if parts:
            out.setdefault("seeds", {})[sd] = parts
    rest = [sd for sd in seeds if sd not in per_seed]
    if rest and (out or per_seed):
        out["not_run"] = rest
    return out


def seeds_cut_short_line(cut: dict) -> str:
    """' Cut short by Ctrl-C: seed 2 (linear 2 of 5 trials, tactile not started); seed 3 not
    run; ...' for a summary's caption, '' if `seeds_cut_short` found nothing."""
    if not cut:
        return ""
    parts = [f"seed {sd} ({', '.join(p)}; its rows count in the means as far as they ran)"
             for sd, p in cut.get("seeds", {}).items()]
    if cut.get("not_run"):
        rest = cut["not_run"]
        parts.append(f"seed{'s' * (len(rest) > 1)} {', '.join(map(str, rest))} not run")
    return f" Cut short by Ctrl-C: {'; '.join(parts)}; the same command with --resume goes on."


def _write_table(outdir: Path, results: dict, trials: int, seed: int, drawn: bool = True, missing=()) -> dict:
    omegas = sorted({float(r["omega"]) for r in results.values() if "omega" in r})
    table = {"buttons": {b: _row(r) for b, r in results.items()},
             "trials": trials, "seed": seed, "paper": PAPER_TABLE2, "shape": table2_shape(results)}
    if omegas:
        table["omega"] = omegas[0] if len(omegas) == 1 else omegas
    _write_json(outdir / "table2.json", table)
    cols = list(results)
    _write_csv(outdir / "table2.csv", ["metric", *cols], [[m, *(results[b][m] for b in cols)] for m in METRICS]
               + [[k, *(_progress_cells(results[b])[i] for b in cols)] for i, k in enumerate(PROGRESS_COLUMNS)])
    fmt = {"perceptual_error_ms": "{:.0f} ms", "perceptual_error_sd_ms": "{:.0f} ms",
           "activation_time_sd_ms": "{:.0f} ms", "activation_success": "{:.0%}",
           "peak_muscle_force_n": "{:.2f} N"}
    label = METRIC_LABELS
    attempts, presses = _protocol_sizes(results)
    weight = f"ω = {', '.join(f'{w:g}' for w in omegas)}, " if omegas else ""
    md = [f"Table 2 reproduced: {trials} trials x {attempts} attempts per button, {presses} test presses, "
          f"{weight}seed {seed}.{_cut_short(results, trials, missing)}",
          "Each cell: pyneuromech (paper).", "",
          "| | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for m in METRICS:
        cells = []
        for b in cols:
            v = results[b][m]
            ours = "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt[m].format(v)
            cells.append(f"{ours} ({fmt[m].format(PAPER_TABLE2[b][m])})")
        md.append(f"| {label[m]} | " + " | ".join(cells) + " |")
    if set(BUTTONS) <= set(cols):
        md += _shape_lines(table["shape"])
    md += ["", _figure_links(["table2.png", "p_center_errors.png", "dv_curves.png", "fd_curves.png"],
                             "each button's folder has its own", drawn)]
    (outdir / "table2.md").write_text("\n".join(md) + "\n")
    return table


def _figure_links(names: list[str], more: str, drawn: bool = True) -> str:
    """A line of links to a table's figures (they open from the .md in a Markdown viewer);
    ``drawn=False``: why there are none (`_figures_wanted`)."""
    if not drawn:
        return (f"Figures: not drawn, since a case's test presses were cut short by Ctrl-C (the same command "
                f"with --resume tests it again and draws them); {more}, but the one cut short.")
    return "Figures: " + ", ".join(f"[{n}]({n})" for n in names) + f"; {more}."


def _figures_wanted(results: dict) -> bool:
    """Whether a table's own figures are drawn: not when a case's test presses were cut short
    (a Ctrl-C during them, or a second one), which means "stop now", as in `train`; the
    tables and test_presses.csv are written all the same."""
    return not any(r.get("tests_interrupted") for r in results.values())


def check_design_name(name: str) -> None:
    """ProtocolError unless ``name`` can be a design's folder of a comparison: a plain folder
    name that is none of the comparison's own files or folders (a name comes from a file's
    stem, so a curve saved as ``..csv`` or ``compare.json.csv`` would write elsewhere)."""
    if (not name.strip() or name in (".", "..") or "/" in name or "\\" in name or "\0" in name
            or _TABLE_FILES.match(name) or re.fullmatch(r"(superseded|seed)-\d+", name)):
        raise ProtocolError(f"design name {name!r} cannot be a folder of the comparison (the table's own files, "
                            f"seed-N and superseded-N folders, '.', '..' and paths are taken); rename the file "
                            f"it comes from")


@dataclass(frozen=True)
class Design:
    """One button design of a comparison: a shipped button kind, optionally with a measured
    FD curve on its table (`button_parameters`, with the data's `credit`) or replaced by a
    third-party button FMU (`button_fmu`, coupled path; `button` then names the start-height
    convention: on the cap for linear/tactile, hovering for touch/midair) or by a press model
    of the user's own (`press_fmu`, fused path, the same conventions)."""

    name: str
    #: the shipped button the design is pressed on (a force curve's table button, an FMU's
    #: start-height convention); None: the name's button when the name is a shipped button
    #: (``Design("tactile")`` is the tactile button), else linear
    button: str | None = None
    button_fmu: str | None = None
    #: a whole press model of the user's own as one FMU (fused path; `button` names its
    #: start-height and make/break conventions), e.g. from `pyneuromech build-press`
    press_fmu: str | None = None
    button_parameters: dict | None = None
    credit: str | None = None
    #: the design's own parameters of the press model, (name, value) pairs as in Settings.model,
    #: on top of the comparison's settings (e.g. a shallower make point: (("x_make", 0.0015),))
    model: tuple[tuple[str, float], ...] = ()
    #: a measured curve's make/break and where they come from (forcecurves.SwitchPoints.as_json)
    switch_points: dict | None = None

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise ProtocolError(f"Design(name={self.name!r}): a design's name is text (a shipped button, or a folder "
                                f"name of your own)")
        if self.button is None:
            object.__setattr__(self, "button", self.name if self.name in BUTTONS else "linear")
        elif (self.name in BUTTONS and self.button != self.name and self.button_fmu is None and self.press_fmu is None
              and self.button_parameters is None and not self.model):
            # nothing of its own: its row would read as the shipped button it is named after
            raise ProtocolError(f"Design({self.name!r}, button={self.button!r}): named after the shipped button "
                                f"{self.name} but pressed on {self.button}, with nothing of its own; give "
                                f"Design({self.name!r}) for the {self.name} button, or another name for a "
                                f"{self.button} design")

    def settings(self, base: Settings | None) -> Settings:
        """``base`` with this design's model parameters added (ProtocolError if both set one)."""
        base = base or Settings()
        both = sorted(set(dict(base.model)) & set(dict(self.model)))
        if both:
            raise ProtocolError(f"design {self.name}: model.{both[0]} is set for it and by --set too; set it in one place")
        return base.with_(model=tuple(base.model) + tuple(self.model)) if self.model else base


#: The table buttons a force curve can drive, with their datasheet make/break (m) for a curve
#: whose switch has no datasheet entry (press --force-curve and compare alike)
TABLE_BUTTONS = {"linear": (2.0e-3, 1.9e-3), "tactile": (2.2e-3, 1.5e-3)}


def designs_of(specs, *, table_button: str = "linear", kind: str = "linear", make_mm: float | None = None,
               break_mm: float | None = None, datasheets=None,
               progress: Callable[[str], None] | None = print) -> list[Design]:
    """Designs as the command line reads its DESIGN arguments (``pyneuromech compare
    DESIGN...``): each a `Design` (kept as it is) or text: a shipped button (``"tactile"``),
    a force-curve .csv (on ``table_button``'s FD table, at the switch's datasheet make/break,
    or ``make_mm``/``break_mm``, or those of the ``datasheets`` CSV of your own), a button or
    press-model .fmu (``kind``'s start heights; the press contract tells them apart), a folder
    of curves and FMUs (its other CSVs skipped, each with a line to ``progress``), any of them
    with model parameters of its own, ``DESIGN:NAME=VALUE[:NAME=VALUE...]``. One design (a
    `Design` or text) is a list of one. Every spec is read before the error, which names each
    one that cannot be (ProtocolError, ForceCurveError or FMUError)."""
    designs, problems = _read_designs(specs, table_button, kind, make_mm, break_mm, datasheets, progress)
    _raise_all(problems, "designs cannot be read")
    return designs


def _read_designs(specs, table_button: str = "linear", kind: str = "linear", make_mm: float | None = None,
                  break_mm: float | None = None, datasheets=None,
                  progress: Callable[[str], None] | None = print) -> tuple[list[Design], list[Exception]]:
    """`designs_of`'s designs, and the problem of each spec it could not read."""
    from . import forcecurves

    say = progress or (lambda msg: None)
    if isinstance(specs, (str, Path, Design)):
        specs = [specs]
    try:
        specs = list(specs)
    except TypeError:
        raise ProtocolError(f"designs={specs!r}: give a design or a list of them (Design objects, shipped buttons, "
                            f"force-curve .csv or button .fmu paths)") from None
    if not specs:
        raise ProtocolError("compare needs one or more designs with distinct names (got [])")
    if all(isinstance(x, Design) for x in specs):
        return specs, []
    if table_button not in TABLE_BUTTONS:
        raise ProtocolError(f"table_button={table_button!r}: force curves drive the table button, linear or tactile")
    _kind(kind)
    given = {"make": None if make_mm is None else make_mm * 1e-3, "brk": None if break_mm is None else break_mm * 1e-3}
    table = forcecurves.read_datasheets(datasheets) if datasheets else None
    default = TABLE_BUTTONS[table_button]
    problems: list[Exception] = []
    items: list = []
    for item in specs:  # a folder stands for the force curves and button FMUs in it
        if isinstance(item, Design):
            items.append(item)
            continue
        if not isinstance(item, (str, Path)) or not str(item).strip():
            problems.append(ProtocolError(f"design {item!r}: give a Design, a shipped button ({', '.join(BUTTONS)}), "
                                          f"a force-curve .csv, a button .fmu or a folder of them"))
            continue
        path = Path(item)
        if path.is_dir():
            csvs = sorted(path.glob("*.csv"))
            curves = [p for p in csvs if forcecurves.is_force_curve(p)]
            for p in csvs:
                if p not in curves:
                    say(f"{p}: skipped, not a force curve (no force and displacement columns)")
            fmus = sorted(p for p in path.glob("*.fmu") if p.is_file())
            if not curves and not fmus:
                problems.append(ProtocolError(f"{item}: a folder with no force-curve CSV (columns force, displacement) "
                                              f"and no button .fmu in it; name the files or the buttons to compare"))
            items += [str(p) for p in curves + fmus]
        else:
            items.append(str(item))
    designs, seen = [], {}
    for item in items:
        try:
            d = item if isinstance(item, Design) else _design_of(item, table_button, kind, given, default, table)
        except (ProtocolError, forcecurves.ForceCurveError, FMUError) as exc:
            problems.append(exc)
            continue
        n = seen[d.name] = seen.get(d.name, 0) + 1
        if n > 1 and not isinstance(item, Design):
            from dataclasses import replace

            d = replace(d, name=f"{d.name}-{n}")
        designs.append(d)
    if not problems and not any(d.switch_points for d in designs) and any(
            v is not None for v in (make_mm, break_mm, datasheets)):
        problems.append(ProtocolError("make_mm/break_mm/datasheets set the points of force-curve designs, and none "
                                      "is compared; name a force-curve .csv (or a folder of them) among the designs"))
    return designs, problems


def _design_of(item: str, table_button: str, kind: str, given: dict, default, table) -> Design:
    """One design of text (`designs_of`): a button, a .csv, a .fmu, with :NAME=VALUE parameters."""
    from . import forcecurves

    head, *assigns = item.split(":")
    if assigns and not Path(item).exists() and (head in BUTTONS or Path(head).exists()):
        bare = [a for a in assigns if "=" not in a]
        if bare:
            raise ProtocolError(f"design {item}: '{bare[0]}' is no NAME=VALUE; give the design's own model "
                                f"parameters as {head}:NAME=VALUE[:NAME=VALUE ...]")
        try:
            model = Settings.from_assignments([f"model.{a}" for a in assigns]).model
        except ProtocolError as exc:  # worded for --set: say it is the design's
            raise ProtocolError(f"design {item}: " + re.sub(r"^--set(: | '[^']*': )", "", str(exc))) from None
        item = head
    else:
        assigns, model = [], ()
    path = Path(item)
    if item in BUTTONS:
        d = dict(name=item, button=item)
    elif path.suffix.lower() == ".csv":
        _, params, points = forcecurves.load_switch(path, **given, default=default, table=table)
        d = dict(name=path.stem, button=table_button, credit=forcecurves.credit_for(path), button_parameters=params,
                 switch_points=points.as_json())
    elif path.suffix.lower() == ".fmu":
        if not path.is_file():
            raise ProtocolError(f"{item}: no such button FMU; check the path")
        # a whole press model (build-press) runs on the fused path, a button FMU on the coupled one
        role = "press_fmu" if _is_press_fmu(path) else "button_fmu"
        d = dict(name=path.stem, button=kind, **{role: str(path)})
    else:
        raise ProtocolError(f"design {item!r} is neither a button ({', '.join(BUTTONS)}) nor a force-curve "
                            f".csv nor a button .fmu")
    if assigns:
        d["name"] = ":".join([d["name"], *(a.replace(" ", "") for a in assigns)])
        d["model"] = model
    return Design(**d)


def _is_press_fmu(path: Path) -> bool:
    """True for an FMU that meets the press contract (contract.PRESS_REQUIRED); anything else,
    unreadable files too, is taken for a button FMU, whose checks then name its problems."""
    from .contract import press_problems
    from .fmi import describe

    try:
        return not press_problems(describe(path))
    except FMUError:
        return False


def _design_problems(d: Design, settings: Settings | None) -> Exception | None:
    """What keeps design ``d`` from training (its model parameters, its button FMU's exercise
    press, its press FMU's contract), as the exception its check raised, or None."""
    if d.button_fmu is not None and d.press_fmu is not None:
        return ProtocolError(f"design {d.name}: a button FMU or a press FMU, not both")
    try:
        check_model_parameters(d.button, d.settings(settings), button_fmu=d.button_fmu, press_fmu=d.press_fmu)
    except ProtocolError as exc:
        return ProtocolError(str(exc) if str(exc).startswith("design ") else f"design {d.name}: {exc}")
    except FMUError as exc:
        return exc
    try:
        if d.button_fmu is not None:
            _preflight(d.button_fmu, lambda msg: None, d.name, d.settings(settings))
        if d.press_fmu is not None:
            from .contract import check_press

            check_press(d.press_fmu, d.button)
    except (FMUError, ProtocolError) as exc:
        return exc
    return None


def _raise_all(problems, what: str = "designs cannot be compared") -> None:
    """Raise the one problem of ``problems`` (exceptions or None) as it is; several as one
    error naming how many and each on a line of its own (of their type if they share one,
    else a ProtocolError; the command line joins the lines into one); nothing when all are None."""
    found = [p for p in problems if p is not None]
    if len(found) == 1:
        raise found[0]
    if found:
        kind = type(found[0]) if len({type(p) for p in found}) == 1 else ProtocolError
        lines = "".join(f"\n  {i}. {p}" for i, p in enumerate(found, 1))
        raise kind(f"{len(found)} {what} (each below; nothing was trained):{lines}") from None


def compare(designs: list[Design], trials: int = DEFAULT_TRIALS, seed: int = 1, out: str | Path = "runs/compare",
            *, omega: float = OMEGA, settings: Settings | None = None, jobs: int = 1, resume: bool = False,
            animations: bool = True, progress: Callable[[str], None] | None = print,
            supersede_in: Path | None = None) -> dict:
    """Train and test each design with the same budget, seed and settings (paper "Training
    and testing"), side by side: out/<name>/ as `train` writes it, plus compare.json/.csv/.md
    and compare.png (perceptual error ± SD, success, force, test score per design),
    dv_curves.png and fd_curves.png. Same seed streams as `train`: a design's row equals
    `train` of that design with that seed, bit for bit.

    ``designs``: `Design` objects, or text as the command line reads it (`designs_of`:
    ``"tactile"``, a force-curve .csv, a button .fmu, a folder of them, ``"linear:x_make=0.0015"``),
    or one of either. Every design is read and checked before any trains; an error names each
    one that fails. A bad argument is a ProtocolError (a ValueError) naming it, before any folder.

    Returns (as compare.json holds it, plus ``interrupted``):

    - ``designs``: {design name: row}, each row `train`'s result without its per-trial and
      per-press arrays: ``button`` (the shipped button it is pressed on; of an FMU design its
      start-height convention), the paper's Table 2 measures (Oulasvirta, Kim & Lee, CHI
      2018, Table 2) ``perceptual_error_ms`` (ms), ``perceptual_error_sd_ms`` (ms),
      ``activation_time_sd_ms`` (ms), ``activation_success`` (0..1), ``peak_muscle_force_n``
      (N); also ``peak_velocity_m_s`` (m/s), ``peak_contact_force_n`` (N), ``test_score``
      (Eq. 2's cost, lower is better), ``command``, ``trials`` (trained), ``presses`` (tested),
      ``interrupted``, ``tests_interrupted``;
    - ``trials``, ``seed``: as asked; ``credit``: the force-curve data's credits;
      ``switch_points``: each measured curve's make/break (mm) and their source, if any;
    - ``interrupted``: True if a Ctrl-C stopped the comparison.

    compare.csv: a row per design: ``design``, ``button``, `COMPARE_METRICS`, `PROGRESS_COLUMNS`."""
    from . import plots

    check_arguments(trials, seed, jobs, omega, out, caller="compare")
    designs, problems = _read_designs(designs, progress=progress)
    names = [d.name for d in designs]
    if len(set(names)) != len(names):
        raise ProtocolError(f"compare needs one or more designs with distinct names (got {names})")
    for d in designs:
        check_design_name(d.name)
    for d in designs:
        _kind(d.button)
    from .paths import ensure_fmus

    ensure_fmus()
    # every button FMU is checked and pressed once before any design is trained: a bad one
    # stops the comparison now, not after the designs before it (train presses it again);
    # all of them are read and checked, and the error names every one that fails (a folder batch)
    _raise_all(problems + [_design_problems(d, settings) for d in designs])
    outdir = Path(out)
    if not resume:  # every design is checked: an earlier comparison there goes aside
        supersede_earlier_table(supersede_in or outdir, progress)
    outdir.mkdir(parents=True, exist_ok=True)
    jobs_kw = {d.name: dict(button=d.button, trials=trials, omega=omega, seed=seed, out=outdir / d.name,
                            settings=d.settings(settings) if d.model else settings,
                            progress=_named(progress, d.name) if d.name != d.button else progress,
                            button_fmu=d.button_fmu, press_fmu=d.press_fmu, button_parameters=d.button_parameters,
                            credit=d.credit, resume=resume, animations=animations,
                            switch_points=d.switch_points)
               for d in designs}
    credits = sorted({d.credit for d in designs if d.credit})
    points = switch_points_of(designs)
    done, rows, tests, hit = _train_cases(jobs_kw, jobs, lambda d: _write_comparison(
        outdir, d, trials, seed, credits, animations, points=points))
    write_test_presses(outdir / TEST_PRESSES_CSV, rows, column="design")
    note = "; ".join(credits) or None
    drawn = _figures_wanted(done)
    with _interrupt_as_flag() as late:
        if drawn:
            plots.design_comparison(done, outdir / "compare.png", note=note)
            _curve_figures(outdir, tests, note, results=done, kinds={d.name: d.button for d in designs},
                           stem="compare", animations=animations)
    data = _write_comparison(outdir, done, trials, seed, credits, animations, drawn, points=points,
                             missing=[n for n in names if n not in done] if hit or late["hit"] else ())
    data["interrupted"] = bool(hit or late["hit"])
    return data


def _train_cases(jobs_kw: dict[str, dict], jobs: int,
                 write: Callable[[dict], object]) -> tuple[dict, dict, dict, bool]:
    """`train` per named case (`_train_all`), `write(results so far)` after each one ends;
    the results of the cases done (in the order of ``jobs_kw``), their `test_press_rows`,
    the test presses of the first `MAX_PANELS` cases (what the figures draw: a case's
    trajectories take about 17 MB of the process, so a batch of hundreds keeps only those),
    and whether a Ctrl-C came."""
    results, rows, tests = {}, {}, {}
    first = list(jobs_kw)[:MAX_PANELS]

    def done() -> dict:
        return {k: results[k] for k in jobs_kw if k in results}

    def collect(name, r):
        t = r.pop("_tests")
        rows[name] = test_press_rows(r, t)
        if name in first:
            tests[name] = t
        results[name] = r
        write(done())

    try:
        hit = _train_all(jobs_kw, jobs, collect)
    except (FMUError, ProtocolError) as exc:  # say what the table holds, not only what failed
        if not results:
            raise
        kept = ", ".join(done())
        raise type(exc)(f"{exc} (the table holds the cases finished before: {kept})") from None
    return done(), {k: rows[k] for k in jobs_kw if k in rows}, {k: tests[k] for k in first if k in tests}, hit


#: At most this many cases go side by side into one animation (compare.gif, sweep.gif).
MAX_SIDE_BY_SIDE = 6
#: At most this many cases get a panel in dv_curves.png and fd_curves.png (six rows of six);
#: every case's folder has its own dv.png and fd.png.
MAX_PANELS = 36


def _curve_figures(outdir: Path, tests: dict, note: str | None = None, *, results: dict, kinds: dict,
                   stem: str, animations: bool = True) -> None:
    """dv_curves.png and fd_curves.png of the test presses, one panel per case (the first
    `MAX_PANELS`), and ``stem``.gif: each case's first test press side by side on one clock
    (the first `MAX_SIDE_BY_SIDE` cases)."""
    from . import animation, plots

    per_case = {n: [a.trajectory for a in t] for n, t in tests.items()}  # `_train_cases` kept MAX_PANELS
    if len(results) > len(per_case):  # a batch: its first cases, the others in their folders
        more = f"the first {len(per_case)} of {len(results)} cases (each case's folder has its own)"
        note = f"{note}; {more}" if note else more
    plots.dv_curves(per_case, outdir / "dv_curves.png", note=note,
                    features={n: _press_features(kinds[n], results[n], tests[n])[0] for n in per_case})
    plots.fd_curves(per_case, outdir / "fd_curves.png", note=note)
    shown = [n for n in tests if tests[n] and n in results][:MAX_SIDE_BY_SIDE]
    if shown and animations:
        more = f", the first {len(shown)} of {len(results)}" if len(results) > len(shown) else ""
        animation.compare_animation([(n, tests[n][0].trajectory, kinds[n], _events(tests[n], results[n], 0))
                                     for n in shown], outdir / f"{stem}.gif",
                                    title=f"test press 1 of each case{more}")


@dataclass(frozen=True)
class _Prefixed:
    """A design's progress lines prefixed with its name (train prefixes its button kind);
    a plain class, so it pickles into --jobs workers."""

    progress: Callable[[str], None]
    name: str

    def __call__(self, msg: str) -> None:
        self.progress(f"{self.name}: {msg}")


def _named(progress, name: str):
    return None if progress is None else _Prefixed(progress, name)


def _protocol_sizes(results: dict) -> tuple[str, str]:
    """Attempts per trial and test presses of the results, for a table's caption."""
    st = [r.get("settings", {}) for r in results.values()]
    attempts = sorted({str(x.get("attempts", "?")) for x in st}) or ["?"]
    presses = sorted({str(r.get("presses", "?")) for r in results.values()}) or ["?"]
    return "/".join(attempts), "/".join(presses)


def _row(r: dict) -> dict:
    """A result as a row of a table's JSON: without its per-trial and per-press arrays."""
    return {k: v for k, v in _public(r).items() if k not in ("history", "p_centers", "pc_o")}


#: The columns of a table's CSV after its measures: trials trained, test presses made, and 1
#: for a case a Ctrl-C cut short (its training or its test presses), else 0
PROGRESS_COLUMNS = ("trials", "presses", "interrupted")


def _progress_cells(r: dict) -> list:
    return [r.get("trials"), r.get("presses"), int(bool(r.get("interrupted") or r.get("tests_interrupted")))]


def _write_cases(outdir: Path, stem: str, column: str, rows: dict[str, dict], caption: str,
                 tail: list[str] | None = None, button_column: bool = False) -> None:
    """<stem>.csv and <stem>.md: one line per case (its label in ``column``; ``button_column``:
    then the button it is pressed on), COMPARE_METRICS, and in the CSV `PROGRESS_COLUMNS`;
    ``tail``: lines after the table (e.g. the data credits)."""
    button = ["button"] if button_column else []
    _write_csv(outdir / f"{stem}.csv", [column, *button, *COMPARE_METRICS, *PROGRESS_COLUMNS],
               [[n, *([r.get("button")] if button_column else []), *(r[m] for m in COMPARE_METRICS),
                 *_progress_cells(r)] for n, r in rows.items()])
    md = [caption, "",
          f"| {column} | {'button | ' * bool(button)}perceptual error | SD | SD of activation time | success "
          "| peak force | peak velocity | test score |", "|---|" * (1 + len(button)) + "---|" * 7]
    for n, r in rows.items():
        b = f" {r.get('button')} |" if button_column else ""
        md.append(f"| {n} |{b} {_ms(r['perceptual_error_ms'])} | {_ms(r['perceptual_error_sd_ms'])} | "
                  f"{_ms(r['activation_time_sd_ms'])} | {r['activation_success']:.0%} | "
                  f"{r['peak_muscle_force_n']:.2f} N | {r['peak_velocity_m_s']:.2f} m/s | {r['test_score']:.3f} |")
    if tail is not None:
        md += [""] + list(tail)
    (outdir / f"{stem}.md").write_text("\n".join(md) + "\n")


def _write_csv(path: Path, header: list, rows: list[list]) -> None:
    """A CSV table (quoted where a name needs it); a number to 6 significant digits, a measure
    there is none of (NaN) as an empty cell, which spreadsheets, R and pandas read as missing."""
    import csv
    import io

    def cell(v):
        if isinstance(v, (float, np.floating)):
            return f"{v:.6g}" if math.isfinite(v) else ""
        return v

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([cell(v) for v in row] for row in rows)
    path.write_text(buf.getvalue())


def _ms(v: float) -> str:
    return f"{v:.0f} ms" if math.isfinite(v) else "n/a"


def switch_points_of(designs: list[Design]) -> dict[str, dict]:
    """The measured-curve designs' make/break points and their origins, by design."""
    return {d.name: d.switch_points for d in designs if d.switch_points}


def switch_points_lines(points: dict[str, dict]) -> list[str]:
    """compare.md's account of where each measured curve's button makes and breaks."""
    if not points:
        return []
    rows = [f"| {n} | {p['make_mm']:g} mm | {p['break_mm']:g} mm | {p['how']} | {p['source']} |"
            for n, p in points.items()]
    return ["Make/break points of the measured curves (a curve holds no electrical actuation; "
            "pyneuromech/switch_datasheets.csv):", "", "| design | make | break | from | source |",
            "|---|---|---|---|---|", *rows, ""]


def _write_comparison(outdir: Path, results: dict, trials: int, seed: int, credits: list[str],
                      animations: bool = True, drawn: bool = True, points: dict | None = None, missing=()) -> dict:
    data = {"designs": {n: _row(r) for n, r in results.items()}, "trials": trials, "seed": seed, "credit": credits,
            **({"switch_points": points} if points else {})}
    _write_json(outdir / "compare.json", data)
    attempts, presses = _protocol_sizes(results)
    _write_cases(outdir, "compare", "design", results, button_column=True, caption=
                 f"Button designs compared: {trials} trials x {attempts} attempts each, {presses} test presses, "
                 f"seed {seed}.{_cut_short(results, trials, missing)}", tail=[*credits, *switch_points_lines(points or {}), _figure_links(["compare.png", "dv_curves.png", "fd_curves.png"]
                                                                + ["compare.gif"] * animations,
                                                                "each design's folder has its own", drawn)])
    return data


def _sweep_values(name: str, values, settings: Settings | None, omega: float) -> list[tuple[str, Settings, float]]:
    """(label, settings, ω) per value of the swept setting, each validated before anything runs."""
    base = settings or Settings()
    if not isinstance(name, str) or not name.strip():
        raise ProtocolError(f"name={name!r}: give the setting to sweep, 'omega' or a name --set takes "
                            f"(e.g. 'noise.sigma_v', 'model.x_make')")
    if isinstance(values, (str, int, float, np.number)):  # one value: a sweep of one
        values = [values]
    try:
        values = list(values)
    except TypeError:
        raise ProtocolError(f"values={values!r}: give the values of {name} to sweep, a list (or one value)") from None
    vals = [v if isinstance(v, str) else repr(v) for v in values]
    if not vals or len({v.strip() for v in vals}) != len(vals):
        raise ProtocolError(f"a sweep needs one or more distinct values of {name} (got {list(values)})")
    runs = []
    for text in vals:
        text = text.strip()
        if name == "omega":
            try:
                w = float(text)
            except ValueError:
                w = math.nan
            if not (math.isfinite(w) and 0 <= w <= MAX_OMEGA):
                raise ProtocolError(f"sweep omega={text!r}: ω must be a number in 0..{MAX_OMEGA:g}")
            runs.append((f"omega={text}", base, w))
        else:
            # (the command line refuses --set NAME beside a sweep of NAME itself, in its own words)
            both = f"sweep {name}: settings= sets {name} too; sweep it or set it, not both"
            if name.startswith("model.") and name[len("model."):] in dict(base.model):
                raise ProtocolError(both)
            group, _, key = name.rpartition(".")
            here, default = (getattr(base, group, None), getattr(Settings(), group, None)) if group else (base, Settings())
            if not name.startswith("model.") and hasattr(default, key) and getattr(here, key) != getattr(default, key):
                raise ProtocolError(both)
            try:
                st = Settings.from_assignments([f"{name}={text}"], base=base)
            except ProtocolError as exc:  # worded for --set: say it is the sweep's (omega sweeps too)
                msg = re.sub(r"^--set(: | '[^']*': )", "", str(exc)).replace("(known: ", "(known: omega, ", 1)
                raise ProtocolError(f"sweep {name}={text}: {msg}") from None
            runs.append((f"{name}={text}", st, omega))
    return runs


def _setting_value(name: str, st: Settings, omega: float):
    """The value a sweep's case gives the swept setting, as the settings hold it (a number for
    a numeric setting, text for one like rest_pose, True/False for a switch)."""
    if name == "omega":
        return omega
    if name.startswith("model."):
        return dict(st.model)[name[len("model."):]]
    group, _, key = name.rpartition(".")
    return getattr(getattr(st, group) if group else st, key)


def sweep(button: str, name: str, values, trials: int = DEFAULT_TRIALS, seed: int = 1,
          out: str | Path = "runs/sweep", *, omega: float = OMEGA, settings: Settings | None = None,
          jobs: int = 1, button_fmu=None, press_fmu=None, resume: bool = False, animations: bool = True,
          progress: Callable[[str], None] | None = print, supersede_in: Path | None = None) -> dict:
    """Train and test ``button`` once per value of one setting, same budget and seed: ω (the
    paper's "Adapting use of force to the task" and Fig. 9) or any field ``--set`` takes
    (e.g. ``noise.sigma_v``, ``device.latency``, ``rest_pose``). Writes out/<name>=<value>/ as
    `train` writes it, sweep.json/.csv/.md, sweep.png (perceptual error ± SD, success, peak
    force and peak velocity against the value), dv_curves.png and fd_curves.png. A row equals
    `train` with that value and seed, bit for bit. With ``button_fmu`` the button is that FMU
    (coupled path; ``button`` names its start-height convention), checked and pressed once
    before the first value trains.

    ``values``: a list of values (numbers or text, as ``--set`` reads them), or one value. A
    bad argument is a ProtocolError (a ValueError) naming it, before any folder is made.

    Returns (as sweep.json holds it, but ``values`` as the settings hold them):

    - ``button``: the button (or the FMU's name); ``setting``: ``name``;
    - ``values``: each finished value as the setting takes it (a number for ω or any numeric
      setting: ``[0.0, 0.33]``; text for e.g. ``rest_pose``; True/False for a switch), in the
      order of ``rows``; ``labels``: the same as given, text (``["0", "0.33"]``), which
      sweep.json keeps as its ``values`` and the rows' keys use;
    - ``rows``: {"<name>=<label>": row} (e.g. ``rows["omega=0.33"]``), each row `train`'s
      result without its per-trial and per-press arrays: the paper's Table 2 measures
      (Oulasvirta, Kim & Lee, CHI 2018, Table 2) ``perceptual_error_ms`` (ms),
      ``perceptual_error_sd_ms`` (ms), ``activation_time_sd_ms`` (ms), ``activation_success``
      (0..1), ``peak_muscle_force_n`` (N); also ``peak_velocity_m_s`` (m/s), ``test_score``
      (Eq. 2's cost), ``settings`` (with the value), ``trials``, ``presses``, ``interrupted``;
    - ``trials``, ``seed``: as asked; ``interrupted``: True if a Ctrl-C stopped the sweep.

    sweep.csv: a row per value: the label under ``name``, `COMPARE_METRICS`, `PROGRESS_COLUMNS`."""
    from . import plots

    _kind(button)
    check_arguments(trials, seed, jobs, omega, out, caller="sweep")
    runs = _sweep_values(name, values, settings, omega)
    from .paths import ensure_fmus

    ensure_fmus()
    for _, st, _ in runs:
        check_model_parameters(button, st, button_fmu=button_fmu, press_fmu=press_fmu)
    if button_fmu is not None:  # at the smallest RK4 step the sweep gives a Model Exchange button
        _preflight(button_fmu, lambda msg: None, button, min((st for _, st, _ in runs), key=lambda st: st.me_step))
    if press_fmu is not None:
        from .contract import check_press

        check_press(press_fmu, button)
    own = button_fmu if button_fmu is not None else press_fmu
    label_of = Path(own).stem if own is not None else button
    outdir = Path(out)
    if not resume:  # every value is checked: an earlier sweep there goes aside
        supersede_earlier_table(supersede_in or outdir, progress)
    outdir.mkdir(parents=True, exist_ok=True)
    jobs_kw = {label: dict(button=button, trials=trials, omega=w, seed=seed, out=outdir / label, settings=st,
                           progress=_named(progress, label), button_fmu=button_fmu, press_fmu=press_fmu,
                           resume=resume, animations=animations)
               for label, st, w in runs}
    done, rows, tests, hit = _train_cases(jobs_kw, jobs,
                                          lambda d: _write_sweep(outdir, label_of, name, d, trials, seed, animations))
    write_test_presses(outdir / TEST_PRESSES_CSV, {n.partition("=")[2]: r for n, r in rows.items()}, column=name)
    drawn = _figures_wanted(done)
    with _interrupt_as_flag() as late:
        if drawn:
            plots.sweep_figure(done, [k.partition("=")[2] for k in done], name, outdir / "sweep.png",
                               title=f"{label_of}: {trials} trials per value, seed {seed}")
            _curve_figures(outdir, tests, results=done, kinds={n: button for n in tests}, stem="sweep",
                           animations=animations)
    data = _write_sweep(outdir, label_of, name, done, trials, seed, animations, drawn,
                        missing=[n.partition("=")[2] for n in jobs_kw if n not in done] if hit or late["hit"] else ())
    typed = {label: _setting_value(name, st, w) for label, st, w in runs}
    # sweep.json keeps each value as given (the rows' labels); the caller gets them as numbers
    data = {**data, "values": [typed[n] for n in data["rows"]], "labels": list(data["values"])}
    data["interrupted"] = bool(hit or late["hit"])
    return data


def _write_sweep(outdir: Path, button: str, name: str, results: dict, trials: int, seed: int,
                 animations: bool = True, drawn: bool = True, missing=()) -> dict:
    rows = {n: _row(r) for n, r in results.items()}
    data = {"button": button, "setting": name, "values": [n.partition("=")[2] for n in rows], "rows": rows,
            "trials": trials, "seed": seed}
    _write_json(outdir / "sweep.json", data)
    attempts, presses = _protocol_sizes(results)
    by_value = {n.partition("=")[2]: r for n, r in results.items()}
    _write_cases(outdir, "sweep", name, by_value,
                 f"{button} for each value of {name}: {trials} trials x {attempts} attempts, {presses} test presses, "
                 f"seed {seed}.{_cut_short(by_value, trials, missing)}",
                 tail=[_figure_links(["sweep.png", "dv_curves.png", "fd_curves.png"] + ["sweep.gif"] * animations,
                                                      "each value's folder has its own", drawn)])
    return data


__all__ = ["simulate_press", "train", "table2", "table2_seeds", "compare", "sweep", "model_parameters", "Design",
           "designs_of", "check_arguments",
           "Settings", "Presser", "Attempt", "metrics", "ProtocolError", "BUTTONS", "PAPER_TABLE2"]
