"""The `pyneuromech` command line: build-fmus, press, train, table2, compare, sweep,
build-button, build-press, build-model, parameters, check-button, animate, run."""
from __future__ import annotations

import argparse
import math
import re
import os
import sys
import time
from pathlib import Path

from . import _line_buffered

EXIT_USER = 2
#: The simulation process died in native code (a segfault inside an FMU's binary, say).
EXIT_CRASH = 3
EXIT_INTERRUPT = 130
#: Set in the supervised child process (see `entry`).
_CHILD_ENV = "PYNEUROMECH_SUPERVISED"
#: The child's end of the pipe it says "ready for SIGINT" through (see `entry`).
_READY_ENV = "PYNEUROMECH_READY_FD"
#: s: a child still running this long after a second Ctrl-C gets a line (a third one kills it).
HINT_AFTER = 3.0
#: s: two SIGINTs closer than this are one interrupt delivered twice (to this process and its group).
SAME_INTERRUPT = 0.02
#: Output folder of each command when --out is not given (for the crash message).
_DEFAULT_OUT = {"press": "runs/press", "table2": "runs/table2", "compare": "runs/compare", "sweep": "runs/sweep",
                "run": "runs"}
#: Units of the command parameters, for messages.
_UNITS = {"mu": " s", "tau": "", "sigma": " s"}


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error: ``pyneuromech: error: ... (see '... --help')``."""

    def error(self, message):
        self.exit(EXIT_USER, f"pyneuromech: error: {' '.join(message.split())} (see '{self.prog} --help')\n")


class _Stop(Exception):
    """A user-facing failure already worded for the command line (message, exit code)."""

    def __init__(self, message: str, code: int = EXIT_USER):
        super().__init__(message)
        self.code = code


class _Given(argparse.Action):
    """Store the value and remember that the option was given (``<dest>_given``), so that a
    command can refuse it beside what it contradicts (sweep omega=... with --omega)."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        setattr(namespace, f"{self.dest}_given", True)


def _button_list(text: str) -> tuple[str, ...]:
    """--buttons touch,midair: shipped buttons, each once, in Table 2's order."""
    from .protocol import BUTTONS

    names = [t.strip() for t in text.split(",")]
    if "" in names:
        raise argparse.ArgumentTypeError(f"{text!r}: an empty entry; give shipped buttons separated by commas, "
                                         f"of {', '.join(BUTTONS)}")
    bad = [n for n in names if n not in BUTTONS]
    if not names or bad:
        raise argparse.ArgumentTypeError(f"{text!r}: give shipped buttons separated by commas, of "
                                         f"{', '.join(BUTTONS)}" + (f" ({bad[0]!r} is none)" if bad else ""))
    return tuple(b for b in BUTTONS if b in names)


def _command(text: str):
    from .neural import COMMAND_BOUNDS

    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not MU,TAU,SIGMA (three numbers, e.g. 0.1,0.35,0.12)")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"'{text}' has {len(parts)} numbers; give MU,TAU,SIGMA (e.g. 0.1,0.35,0.12)")
    for name, v in zip(("mu", "tau", "sigma"), parts):
        lo, hi = COMMAND_BOUNDS[name]
        if not lo <= v <= hi:
            u = _UNITS[name]
            raise argparse.ArgumentTypeError(
                f"{name.upper()} = {v:g}{u} is outside its bounds {lo:g}..{hi:g}{u}; "
                f"give MU in {COMMAND_BOUNDS['mu'][0]:g}..{COMMAND_BOUNDS['mu'][1]:g} s, "
                f"TAU in {COMMAND_BOUNDS['tau'][0]:g}..{COMMAND_BOUNDS['tau'][1]:g}, "
                f"SIGMA in {COMMAND_BOUNDS['sigma'][0]:g}..{COMMAND_BOUNDS['sigma'][1]:g} s")
    return tuple(parts)


def _int_at_least(lo: int, what: str, hi: int | None = None):
    """An argparse type: a whole number >= lo (and <= hi)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a whole number")
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be {what} (got {v})")
        return v
    return parse


_positive_int = _int_at_least(1, "at least 1")
# 2**32 - 1 and 10 000: protocol.MAX_SEED and MAX_TRIALS (not imported here: the CLI starts fast)
_trials = _int_at_least(1, "in 1..10000: the learner's cost grows with the cube of its trials", 10_000)


def _seed_list(text: str) -> list[int]:
    parts = [p.strip() for p in text.split(",")]
    if not parts or any(not p for p in parts):  # "1,,2" or "1,": a seed is missing, not skipped
        raise argparse.ArgumentTypeError(f"'{text}' is not a list of distinct seeds like 1,2,3 (an empty entry)")
    seeds = [_seed(p) for p in parts]
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"'{text}' is not a list of distinct seeds like 1,2,3")
    return seeds


_seed = _int_at_least(0, "a whole number in 0..4294967295 (2**32 - 1)", 2**32 - 1)


def _nonempty(refusal: str):
    """An argparse type that takes any text but an empty (or blank) one, refused as ``refusal``."""
    def check(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(refusal)
        return text
    return check


_fmu_file = _nonempty("an empty path; give the button's .fmu file")
_csv_file = _nonempty("an empty path; give the .csv file")
_design = _nonempty("an empty design; give a button, a force-curve .csv, a button .fmu or a folder of them")


def _folder(text: str) -> str:
    from .paths import folder_problem

    if not text.strip():
        raise argparse.ArgumentTypeError("an empty folder name; give a folder to write to (e.g. runs/mine)")
    why = folder_problem(text)
    if why:
        raise argparse.ArgumentTypeError(f"'{text}' {why}")
    return text


def _run_folder(text: str) -> str:
    """A finished run's folder to read (animate)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty folder name; give a run's folder (e.g. runs/table2/touch)")
    if os.path.exists(text) and not os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"'{text}' is a file, not a folder; give the folder of a finished run "
                                         f"(train's --out, or one button's folder of table2)")
    return text


def _nonneg_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number")
    if not (v >= 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0 (got {text})")
    return v


def _finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number")
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number (got {text})")
    return v


def cmd_build(args) -> int:
    from .build.all import build_all
    from .paths import fmu_dir, sources_digest
    from .protocol import ProtocolError

    if (args.fmi_version != "2.0" or args.fmi_type != "cs") and not args.out:
        what = " ".join(([f"--fmi-version {args.fmi_version}"] if args.fmi_version != "2.0" else [])
                        + ([f"--fmi-type {args.fmi_type}"] if args.fmi_type != "cs" else []))
        raise ProtocolError(f"{what} builds the set beside the project's: give --out DIR (fmus/ keeps the FMI 2.0 "
                            f"co-simulation set the commands use; PYNEUROMECH_FMU_DIR=DIR runs on yours)")
    out = Path(args.out) if args.out else fmu_dir()
    build_all(out, args.only or None, fmi_version=args.fmi_version, fmi_type=args.fmi_type)
    if not args.only and not args.out:
        (out / ".stamp").write_text(sources_digest() + "\n")
    return 0


def cmd_build_button(args) -> int:
    """A button of the user's own in Modelica -> an FMU of it, then check-button on it."""
    import types

    from .build.all import build_button

    path = build_button(args.files, args.cls, args.out, fmi_version=args.fmi_version, fmi_type=args.fmi_type,
                        progress=lambda m: print(m, flush=True))
    return cmd_check(types.SimpleNamespace(fmu=str(path), no_press=args.no_press, push=args.push, me_step=None))


def cmd_build_press(args) -> int:
    """A press model of the user's own in Modelica -> an FMU of it, then one press with it."""
    from .build.all import build_model
    from .contract import check_press
    from .protocol import simulate_press

    path = build_model(args.files, args.cls, args.out, fmi_version=args.fmi_version, fmi_type=args.fmi_type,
                       progress=lambda m: print(m, flush=True))
    check_press(path, args.button)
    a = simulate_press(args.button, seed=1, press_fmu=path)
    act = "not activated" if a.activation_time is None else f"activates at {a.activation_time:.3f} s"
    print(f"{path}: a press model; one {args.button} press with the default command: {act}, peak agonist "
          f"active force {a.trajectory.muscle_force.max():.2f} N, finger travel "
          f"{(a.trajectory.s_finger[0] - a.trajectory.s_finger.min()) * 1e3:.1f} mm")
    print(f"{path}: train on it with 'pyneuromech train --press-fmu {path} --button {args.button}'")
    return 0


def cmd_build_model(args) -> int:
    """Any Modelica model (of the package, e.g. an Example, or of the user's files) -> an FMU,
    no contract assumed; with --simulate, its DefaultExperiment run with fmpy, as CSV and plot."""
    from .build.all import build_model

    path = build_model(args.files, args.cls, args.out, fmi_version=args.fmi_version, fmi_type=args.fmi_type,
                       progress=lambda m: print(m, flush=True))
    if not args.simulate:
        print(f"{path}: simulate it with 'pyneuromech build-model ... --simulate', fmpy ('fmpy simulate {path} "
              f"--show-plot') or any FMI importer")
        return 0
    import fmpy
    from fmpy.util import write_csv

    from .fmi import FMUError
    from .plots import model_timeseries

    md = fmpy.read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    shown = ""
    names = args.plot
    if not names:  # its outputs, else its states, else its other variables: at most 8 panels
        for what, found in (("outputs", [v.name for v in md.modelVariables if v.causality == "output"]),
                            ("states", [d.variable.derivative.name for d in md.derivatives]),
                            ("variables", [v.name for v in md.modelVariables if v.causality == "local"
                                           and v.type == "Real" and not v.name.startswith("der(")])):
            if found:
                names = found[:8]
                shown = f" (the first 8 of its {len(found)} {what}; --plot names others)" if len(found) > 8 else ""
                break
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise FMUError(f"--plot {' '.join(unknown)}: no such variable in {path.name}; give names of its "
                       f"modelDescription.xml (e.g. {', '.join(list(by_name)[1:4])})")
    de = md.defaultExperiment
    try:
        # at the experiment annotation's Interval (fmpy would otherwise coarsen it to <= 1000 points)
        step = float(de.stepSize) if de is not None and de.stepSize is not None else None
        res = fmpy.simulate_fmu(str(path), output=names, output_interval=step)
    except Exception as exc:  # the FMU's own failure, in fmpy's words
        raise FMUError(f"{path.name}: the simulation failed ({' '.join(str(exc).split())}); check its parameters "
                       f"and experiment annotation") from None
    csv, png = path.with_suffix(".csv"), path.with_suffix(".png")
    write_csv(str(csv), res)
    stop = f"{float(de.stopTime):g} s" if de is not None and de.stopTime is not None else "fmpy's default 1 s"
    model_timeseries(res["time"], {n: res[n] for n in names}, {n: by_name[n].unit or "" for n in names}, png,
                     title=f"{md.modelName}: {stop}")
    print(f"{path}: simulated to {stop}; {len(names)} variables in {csv}, plotted in {png}{shown}")
    return 0


def _curve_parameters(args) -> tuple[dict | None, str | None, dict | None]:
    """(button_parameters, credit, switch points as JSON) for --force-curve FILE [--make MM
    --break MM --datasheets FILE], or (None, None, None)."""
    from .protocol import ProtocolError

    if args.force_curve is None:
        if args.make is not None or args.break_ is not None or args.datasheets is not None:
            raise ProtocolError("--make/--break/--datasheets need --force-curve FILE")
        return None, None, None
    from . import forcecurves

    from .experiments import TABLE_BUTTONS

    if args.button not in TABLE_BUTTONS:
        raise ProtocolError(f"--force-curve drives the table button; use --button linear or tactile "
                            f"(got {args.button})")
    if args.button_fmu:
        raise ProtocolError("--force-curve sets the shipped table button's parameters; "
                            "it cannot be combined with --button-fmu")
    curve, params, points = forcecurves.load_switch(args.force_curve, **_given_points(args),
                                                    default=TABLE_BUTTONS[args.button], table=_user_datasheets(args))
    print(f"button: {args.button} table button with the measured curve of {curve.name} ({points.describe()})")
    credit = forcecurves.credit_for(args.force_curve)
    if credit:
        print(credit)
    return params, credit, points.as_json()


def _user_datasheets(args) -> dict | None:
    """--datasheets FILE: the user's own make points by switch (forcecurves.read_datasheets)."""
    from . import forcecurves

    return forcecurves.read_datasheets(args.datasheets) if getattr(args, "datasheets", None) else None


def _given_points(args) -> dict:
    """--make/--break (mm) as switch_points' make/brk (m), None where not given."""
    return {"make": None if args.make is None else args.make * 1e-3,
            "brk": None if args.break_ is None else args.break_ * 1e-3}


def _check_path(args) -> None:
    """A --path that the FMU given contradicts: a button FMU runs on the coupled path, a press
    FMU on the fused one."""
    given = getattr(args, "path_given", False)
    if given and getattr(args, "button_fmu", None) and args.path == "fused":
        raise _Stop("--path fused: a button FMU runs on the coupled path (the separate finger, muscles and button); "
                    "leave out --path", EXIT_USER)
    if given and getattr(args, "press_fmu", None) and args.path == "coupled":
        raise _Stop("--path coupled: a press FMU is the whole model on the fused path; leave out --path", EXIT_USER)
    if getattr(args, "button_fmu", None) and getattr(args, "press_fmu", None):
        raise _Stop("--button-fmu and --press-fmu: a button FMU or a whole press model, not both", EXIT_USER)


def cmd_press(args) -> int:
    from . import animation, plots
    from .protocol import simulate_press

    from .protocol import pc_e_problem

    _check_path(args)
    why = pc_e_problem(args.pc_e, _settings(args))  # before any folder is made
    if why:
        raise _Stop(why, EXIT_USER)
    params, credit, _ = _curve_parameters(args)
    out = Path(args.out)  # a bad --out failed when parsed (_folder); a bad press makes no folder
    a = simulate_press(args.button, args.command, args.pc_e, args.seed, path=args.path, button_fmu=args.button_fmu,
                       button_parameters=params, settings=_settings(args), press_fmu=args.press_fmu, warn=print)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"press_{args.button}"
    # what was pressed: a button or press FMU of the user's, a measured curve on the table button
    label = (Path(args.button_fmu or args.press_fmu).name if args.button_fmu or args.press_fmu else
             f"{Path(args.force_curve).name} on the {args.button} table button" if args.force_curve else args.button)
    a.trajectory.to_csv(out / f"{stem}.csv")
    c = a.command
    theta = f"θ: μ {c.mu * 1e3:.0f} ms, τ {c.tau:.3g}, σ {c.sigma * 1e3:.0f} ms"
    title = f"{label}: {theta}" + (f"\n{credit}" if credit else "")
    plots.press_timeseries(a.trajectory, out / f"{stem}.png", title=title, events=animation.Events.of(a))
    if args.animations:
        animation.animate_press(a, out / f"{stem}.gif", args.button, title=f"{label}: {theta}")
    act = "not activated" if a.activation_time is None else f"activated at {a.activation_time * 1e3:.1f} ms"
    err = ("no p-center" if math.isnan(a.perceptual_error) else
           f"perceptual error {a.perceptual_error * 1e3:.1f} ms (pc_o {a.percept.pc_o * 1e3:.1f} ms, "
           f"pc_e {a.pc_e * 1e3:.1f} ms{'' if args.pc_e is not None else ': the commanded μ + 0.1 s; --pc-e sets it'})")
    print(f"{label}: onset {a.onset * 1e3:.0f} ms, {act}, peak agonist active force "
          f"{a.trajectory.muscle_force.max():.2f} N, {err}")
    print(f"trajectory: {out / (stem + '.csv')}  plot: {out / (stem + '.png')}"
          + (f"  animation: {out / (stem + '.gif')}" if args.animations else ""))
    return 0


def cmd_animate(args) -> int:
    from . import animation, plots
    from .protocol import recorded_press

    r = recorded_press(args.run, args.press, failed=args.failed)
    out = Path(args.out) if args.out else Path(args.run) / f"test_press_{r.k:03d}.gif"
    if out.suffix.lower() != ".gif":
        raise _Stop(f"--out {out}: the animation is a GIF; give a file name ending in .gif", EXIT_USER)
    try:
        _folder(str(out.parent))  # the folder it goes into: a file in the way, a dangling link, no permission
    except argparse.ArgumentTypeError as exc:
        raise _Stop(f"--out {out}: {exc}", EXIT_USER) from None
    title = f"{r.label}: test press {r.k} of {r.presses}"
    plots.press_timeseries(r.trajectory, out.with_suffix(".png"), title=title, events=r.events)
    animation.press_animation(r.trajectory, out, r.button, r.events, title=title)
    act = "not activated" if r.activation_time is None else f"activated at {r.activation_time * 1e3:.1f} ms"
    err = "no p-center" if math.isnan(r.perceptual_error) else f"perceptual error {r.perceptual_error * 1e3:.1f} ms"
    print(f"{title}: {act}, {err} (pc_o {r.pc_o * 1e3:.1f} ms, pc_e {r.pc_e * 1e3:.1f} ms)")
    print(f"animation: {out}  plot: {out.with_suffix('.png')}")
    return 0


def cmd_parameters(args) -> int:
    from .protocol import model_parameters

    _check_path(args)
    if args.button_fmu:
        from .contract import check_button

        check_button(args.button_fmu, args.button_fmu)
    if args.press_fmu:
        from .contract import check_press

        check_press(args.press_fmu, args.button)
    for own in (args.button_fmu, args.press_fmu):  # a listing of an FMU that cannot run helps nobody
        if own:
            from .fmi import FMUError, binary_problem, describe

            why = binary_problem(own, describe(own))
            if why:
                raise FMUError(f"{Path(own).name}: {why}")
    path = "coupled" if args.button_fmu else args.path
    params = model_parameters(args.button, path=path, button_fmu=args.button_fmu, press_fmu=args.press_fmu)
    shown = [p for p in params.values() if args.grep is None or args.grep in p.name]
    own = args.button_fmu or args.press_fmu
    what = Path(own).name if own else f"{args.button} ({path} path)"
    print(f"parameters of the press model, {what}: set one with --set model.NAME=VALUE "
          f"(train, table2, compare, sweep, press)")
    rows = []  # an array's elements (button.x_tab[1] ... [24]) on one row
    for p in shown:
        m = re.fullmatch(r"(.+)\[(\d+)\]", p.name)
        value = ("-" if p.value is None else ("true" if p.value else "false") if p.type == "Boolean"
                 else f"{p.value:.6g}")
        if m and rows and rows[-1][0] == m.group(1) and rows[-1][5][-1] + 1 == int(m.group(2)):
            rows[-1][1].append(value)
            rows[-1][5].append(int(m.group(2)))
            continue
        rng = (" ".join(f"{k}={n}" for k, n in p.items) if p.items else
               f"{p.min:g}..{p.max:g}" if p.min is not None and p.max is not None else
               f">= {p.min:g}" if p.min is not None else f"<= {p.max:g}" if p.max is not None else "")
        unit = p.unit if p.type == "Real" else p.type_name
        rows.append((m.group(1) if m else p.name, [value], f"{unit:<7} {rng:<6}", p.description, bool(m),
                     [int(m.group(2))] if m else [0]))
    width = max([len(r[0]) + (8 if r[4] else 0) for r in rows] + [4])
    for base, values, unit, descr, is_array, idx in rows:
        name = (f"{base}[{idx[0]}]" if len(idx) == 1 else f"{base}[{idx[0]}..{idx[-1]}]") if is_array else base
        value = f"{values[0]} .. {values[-1]}" if is_array and len(values) > 1 else values[0]
        print(f"  {name:<{width}}  {value:>14} {unit} {descr}")
    if any(r[4] for r in rows):
        print("  (an array's elements are set one by one: --set model.NAME[3]=VALUE)")
    if not shown:
        print(f"  (none matches '{args.grep}')")
    if own:  # parameters it declares that --set cannot reach (an FMI 3.0 Int64 or array, ...)
        from .cosim import unsettable
        from .fmi import describe, fmi_type

        md = describe(own)
        def kind(v):
            return ("structural" if v.causality == "structuralParameter" else
                    "array" if getattr(v, "dimensions", None) else fmi_type(md, v))

        skipped = [f"{v.name} ({kind(v)})" for v in md.modelVariables if v.name not in params
                   and unsettable(md, v.name) and (args.grep is None or args.grep in v.name)]
        if skipped:
            print(f"  (not settable with --set, the master passes no such parameter: {', '.join(skipped)})")
    return 0


def _trials_kept(out: Path, since: float) -> str:
    """'the N trials done are kept in OUT/history.json' if this run wrote it, else ''."""
    h = out / "history.json"
    try:
        if h.stat().st_mtime < since:
            return ""
        from .protocol import _json_object

        n = len(_json_object(h)["trials"])
    except (OSError, ValueError, KeyError, TypeError):
        return ""
    return f"the {n} trial{'s' if n != 1 else ''} done {'are' if n != 1 else 'is'} kept in {h}"


def cmd_train(args) -> int:
    from .build.errors import BuildError
    from .fmi import FMUError
    from .protocol import ProtocolError, to_json, train

    _check_path(args)
    params, credit, points = _curve_parameters(args)
    out = Path(args.out)
    t0 = time.time() - 1.0  # file times may be coarser than time.time()
    try:
        r = train(args.button, trials=args.trials, omega=args.omega, seed=args.seed, out=out,
                  antagonist=args.antagonist, path=args.path, button_fmu=args.button_fmu,
                  button_parameters=params, credit=credit, settings=_settings(args), press_fmu=args.press_fmu,
                  resume=args.resume, animations=args.animations, switch_points=points)
    except KeyboardInterrupt:
        res = out / "result.json"
        if res.is_file() and res.stat().st_mtime >= t0:  # while the figures were drawn
            raise _Stop(f"interrupted while drawing the figures; {res} is written (the same command with --resume "
                        f"keeps it and draws the figures)", EXIT_INTERRUPT) from None
        kept = _trials_kept(out, t0)
        raise _Stop("interrupted before the test presses were done, so no result.json was written "
                    "(the same command with --resume goes on from the trials done)"
                    + (f"; {kept}" if kept else ""), EXIT_INTERRUPT) from None
    except (BuildError, FMUError, ProtocolError) as exc:
        kept = _trials_kept(out, t0)
        raise _Stop(f"{exc}" + (f" ({kept})" if kept else "")) from None
    r.pop("_tests", None)
    late = r.pop("_late_interrupt", False)
    keys = ("perceptual_error_ms", "perceptual_error_sd_ms", "activation_time_sd_ms",
            "activation_success", "peak_muscle_force_n", "command")
    print(to_json({k: r[k] for k in keys}, indent=2))
    print(f"result: {(out / 'result.json').resolve()}")
    drawn = not (r.get("tests_interrupted") or late == "saving")
    print(f"result, trajectories and figures: {out.resolve()}" if drawn else
          f"result and trajectories (no figures: interrupted): {out.resolve()}")
    if credit:
        (out / "CREDIT.txt").write_text(
            f"The results and figures in this folder use a measured force curve.\n{credit}\n")
        print(credit)
    if r["interrupted"]:
        tested = (f"testing of the best command so far stopped after {len(r['pc_o'])} presses, written "
                  f"without figures"
                  if r.get("tests_interrupted") else "the best command so far was tested and written")
        print(f"pyneuromech: interrupted after {r['trials']} of {r['trials_requested']} trials; {tested} "
              f"to {out / 'result.json'} (the same command with --resume "
              + (f"goes on from trial {r['trials'] + 1})" if r["trials"] < r["trials_requested"]
                 else "tests its command again)"),
              file=sys.stderr)
        return EXIT_INTERRUPT
    if late == "saving":
        print(f"pyneuromech: interrupted while the test presses were written; they were finished, and "
              f"{out / 'result.json'} is the finished run, written without figures (the same command with "
              f"--resume keeps it and draws them)", file=sys.stderr)
        return EXIT_INTERRUPT
    if late:
        print(f"pyneuromech: interrupted while the figures were drawn; they were finished, and "
              f"{out / 'result.json'} is the finished run", file=sys.stderr)
        return EXIT_INTERRUPT
    return 0


def cmd_table2(args) -> int:
    from .experiments import table2

    if args.seeds:
        from .experiments import table2_seeds

        t = table2_seeds(args.seeds, trials=args.trials, out=args.out, omega=args.omega, buttons=args.buttons,
                         jobs=args.jobs, settings=_settings(args), resume=args.resume, animations=args.animations)
        print((Path(args.out) / "table2_seeds.md").read_text())
        print(f"per-seed tables and figures: {Path(args.out).resolve()}/seed-*")
        return _seeds_interrupted(t, Path(args.out) / "table2_seeds.json")
    t = table2(trials=args.trials, seed=args.seed, out=args.out, omega=args.omega, buttons=args.buttons,
               jobs=args.jobs, settings=_settings(args), resume=args.resume, animations=args.animations)
    print((Path(args.out) / "table2.md").read_text())
    print(f"table and figures: {Path(args.out).resolve()}")
    return _table_interrupted(t, Path(args.out))


def _settings(args):
    """protocol.Settings with the command line's --set NAME=VALUE overrides (None: defaults)."""
    from .protocol import Settings

    return Settings.from_assignments(args.settings) if args.settings else None


def _designs(args) -> list:
    """Designs named on the command line (`experiments.designs_of`): a button kind, a
    force-curve .csv (on the linear or --table-button's FD table, --make/--break in mm), a
    folder of them (its other CSVs are skipped, each with a line) or a button or press-model
    .fmu (--kind's start heights); any of them with parameters of the press model of its own,
    DESIGN:NAME=VALUE[:NAME=VALUE...] (linear:x_make=0.0015:button.m_cap=0.004)."""
    from . import forcecurves
    from .experiments import designs_of
    from .protocol import ProtocolError

    try:
        designs = designs_of(args.designs, table_button=args.table_button, kind=args.kind, make_mm=args.make,
                             break_mm=args.break_, datasheets=args.datasheets)
    except ProtocolError as exc:  # worded for Python: say the command line's options
        text = str(exc).replace("make_mm/break_mm/datasheets set", "--make/--break/--datasheets set")
        if text == str(exc):
            raise
        raise ProtocolError(text) from None
    curves = [d for d in designs if d.switch_points]
    if curves:
        credited = [d.name for d in curves if d.credit]
        print(f"force curves on the {args.table_button} table button"
              + (f"; {forcecurves.CREDIT}" + (f" ({', '.join(credited)})" if len(credited) < len(curves) else "")
                 if credited else ""))
        for d in curves:
            p = d.switch_points
            print(f"  {d.name}: make {p['make_mm']:g} mm, break {p['break_mm']:g} mm ({p['how']})")
    return designs


def cmd_compare(args) -> int:
    from .experiments import compare

    designs = _designs(args)
    if args.seeds:
        from .seeds import compare_seeds

        t = compare_seeds(designs, args.seeds, trials=args.trials, out=args.out, omega=args.omega, jobs=args.jobs,
                          settings=_settings(args), resume=args.resume, animations=args.animations)
        return _report_seeds(Path(args.out), "compare", t, "design")
    t = compare(designs, trials=args.trials, seed=args.seed, out=args.out, omega=args.omega, jobs=args.jobs,
                settings=_settings(args), resume=args.resume, animations=args.animations)
    return _report_cases(Path(args.out), "compare", t, "designs", len(designs), "design", args.animations)


def _seeds_interrupted(t: dict, where: Path) -> int:
    """EXIT_INTERRUPT (with a line) when a multi-seed run stopped before its last seed ended;
    0 otherwise."""
    if t["complete"]:
        return 0
    print(f"pyneuromech: interrupted; {where} summarises the seeds run ({', '.join(map(str, t['seeds']))}; "
          f"a seed the interrupt cut short is in it in part; the same command with --resume goes on)",
          file=sys.stderr)
    return EXIT_INTERRUPT


def _report_seeds(out: Path, stem: str, t: dict, case: str) -> int:
    print((out / f"{stem}_seeds.md").read_text())
    print(f"summary and figure: {out.resolve()} ({stem}_seeds.md/.json/.png); per seed: seed-*/ "
          f"({stem}.md, one folder per {case})")
    return _seeds_interrupted(t, out / f"{stem}_seeds.json")


def _report_cases(out: Path, stem: str, t: dict, key: str, expected: int, case: str, animations: bool = True) -> int:
    """Print <stem>.md and where the figures went; EXIT_INTERRUPT if a Ctrl-C came, or a
    case was interrupted or never started."""
    rows = t[key]
    print((out / f"{stem}.md").read_text())
    gif = f", {stem}.gif" if animations else ""
    print(f"table and figures: {out.resolve()} ({stem}.png, dv_curves.png, fd_curves.png{gif}; one folder per {case})")
    if t.get("interrupted") or any(r.get("interrupted") for r in rows.values()) or len(rows) < expected:
        print(f"pyneuromech: interrupted; {out / f'{stem}.json'} holds the {case}s finished (the same command "
              f"with --resume keeps them and goes on)", file=sys.stderr)
        return EXIT_INTERRUPT
    return 0


def _in_range(hi: float, what: str):
    """An argparse type: a number above 0 and at most ``hi``, else one line asking for ``what``."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (0 < v <= hi):
            raise argparse.ArgumentTypeError(f"{text!r}: give {what}")
        return v
    return parse


_excitation = _in_range(1.0, "an excitation above 0 and at most 1")
_me_step = _in_range(1e-4, "the RK4 step in seconds, above 0 and at most the exercise's 1e-4 s communication step")


def _sweep_spec(text: str) -> tuple[str, list[str]]:
    name, sep, values = text.partition("=")
    vals = [v.strip() for v in values.split(",")]
    if not sep or not name.strip() or not all(vals):
        raise argparse.ArgumentTypeError(f"{text!r}: give NAME=V1,V2,... (e.g. omega=0,0.1,0.2,0.33 or "
                                         f"noise.sigma_v=0.01,0.02)")
    return name.strip(), vals


def cmd_sweep(args) -> int:
    from .experiments import sweep

    name, values = args.spec
    if name == "omega" and getattr(args, "omega_given", False):
        raise _Stop("sweep omega: --omega gives it too; sweep it or set it, not both", EXIT_USER)
    if any(a.partition("=")[0].strip() == name for a in args.settings):  # also when it sets the default
        raise _Stop(f"sweep {name}: --set {name} gives it too; sweep it or set it, not both", EXIT_USER)
    if args.button_fmu is not None and not Path(args.button_fmu).is_file():
        raise _Stop(f"{args.button_fmu}: no such button FMU; check the path")
    if args.seeds:
        from .seeds import sweep_seeds

        t = sweep_seeds(args.button, name, values, args.seeds, trials=args.trials, out=args.out, omega=args.omega,
                        settings=_settings(args), jobs=args.jobs, button_fmu=args.button_fmu,
                        press_fmu=args.press_fmu, resume=args.resume, animations=args.animations)
        return _report_seeds(Path(args.out), "sweep", t, "value")
    t = sweep(args.button, name, values, trials=args.trials, seed=args.seed, out=args.out, omega=args.omega,
              settings=_settings(args), jobs=args.jobs, button_fmu=args.button_fmu, press_fmu=args.press_fmu,
              resume=args.resume, animations=args.animations)
    return _report_cases(Path(args.out), "sweep", t, "rows", len(values), "value", args.animations)


def _table_interrupted(t: dict, out: Path) -> int:
    done = [b for b, r in t["buttons"].items() if not r.get("interrupted")]
    cut = [b for b, r in t["buttons"].items() if r.get("interrupted")]
    if t.get("interrupted") or cut:
        print(f"pyneuromech: interrupted; {out / 'table2.json'} holds the buttons finished "
              f"({', '.join(done) or 'none'}) and those cut short ({', '.join(cut) or 'none'}); "
              f"the same command with --resume goes on", file=sys.stderr)
        return EXIT_INTERRUPT
    return 0


def cmd_check(args) -> int:
    from .contract import EXERCISE_WINDOW, check_button_file, exercise_button
    from .fmi import describe, FMUError

    try:
        describe(args.fmu, need_cosimulation=False)
    except FMUError as exc:
        if not exc.problems:  # not readable as an FMU at all: a bad path or file, not a contract matter
            raise
    problems = check_button_file(args.fmu)
    pressed = None
    if not problems:  # what it is taken as: unit conversions, a contact's own thresholds
        from .contract import button_notes
        from .fmi import describe

        for note in button_notes(describe(args.fmu)):
            print(f"{args.fmu}: note: {note}")
    if not problems and not args.no_press:  # a conforming table: press it (contract.exercise_button)
        md = describe(args.fmu)
        kind = "co-simulation" if md.coSimulation is not None else "model exchange"
        print(f"{args.fmu}: meets the contract's table (FMI {md.fmiVersion} {kind}); pressing it with the shipped "
              f"finger and muscles (one {EXERCISE_WINDOW:g} s press window)", flush=True)
        pressed = exercise_button(args.fmu, push=args.push, me_step=args.me_step)
        problems = pressed.problems
    if problems:
        for p in problems:
            print(p if p.startswith(f"{args.fmu}:") else f"{args.fmu}: {p}")
        from .contract import _press_hint

        try:
            hint = _press_hint(describe(args.fmu))
        except FMUError:
            hint = ""
        raise _Stop(f"{args.fmu} does not meet the button contract{hint}: {len(problems)} problem"
                    f"{'s' if len(problems) != 1 else ''} (listed above); fix them and re-export "
                    f"(see fmus/README.md)", 1)
    if pressed is not None:
        print(f"{args.fmu}: {pressed.summary()}")
        if pressed.step_advice():
            print(f"{args.fmu}: {pressed.step_advice()}")
    print(f"{args.fmu}: meets the button contract (fmus/README.md)")
    return 0


def cmd_run(args) -> int:
    from . import animation, plots
    from .paths import ensure_fmus
    from .protocol import BUTTONS, DEFAULT_TRIALS, simulate_press
    from .experiments import table2

    d = ensure_fmus()
    print(f"FMUs: {d}")
    out = Path(args.out)
    (out / "press").mkdir(parents=True, exist_ok=True)
    for b in BUTTONS:
        a = simulate_press(b, seed=args.seed)
        csv = out / "press" / f"{b}.csv"
        a.trajectory.to_csv(csv)
        plots.press_timeseries(a.trajectory, csv.with_suffix(".png"), title=f"{b}: one press")
        if args.animations:
            animation.animate_press(a, csv.with_suffix(".gif"), b, title=f"{b}: one press")
        act = "not activated" if a.activation_time is None else f"activated at {a.activation_time * 1e3:.0f} ms"
        made = "trajectory, plot and animation" if args.animations else "trajectory and plot"
        print(f"one press, {b}: {act}; {made}: {csv.with_suffix('.*')}")
    t = table2(trials=args.trials, seed=args.seed, out=out / "table2", jobs=min(2, os.cpu_count() or 1),
               animations=args.animations)
    print((out / "table2" / "table2.md").read_text())
    print(f"table and figures: {(out / 'table2').resolve()}")
    if args.trials < DEFAULT_TRIALS:
        print(f"({args.trials} trials per button is a reduced budget: the learner may not have converged, "
              f"and a cell can be far off; 'pyneuromech table2 --jobs 2' runs the default {DEFAULT_TRIALS}, "
              f"about 1 minute on 2 cores)")
    return _table_interrupted(t, out / "table2")


def parser() -> argparse.ArgumentParser:
    from .build import FMI_TYPES
    from .protocol import BUTTONS, DEFAULT_TRIALS

    type_help = ('"cs" co-simulation (RK4 inside fmi2DoStep / fmi3DoStep; default), "me" model exchange (the '
                 'importer integrates it), "me_cs" both, as OpenModelica\'s fmuType; in either FMI version')
    p = _Parser(prog="pyneuromech", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    b = sub.add_parser("build-fmus", help="build the FMUs from the Modelica sources")
    b.add_argument("--out", type=_folder, help="output folder (default: fmus/)")
    b.add_argument("--only", nargs="*", metavar="CLASS",
                   help="full Modelica class names to build (e.g. NeuroMechanic.FMUs.Finger)")
    b.add_argument("--fmi-version", choices=("2.0", "3.0"), default="2.0",
                   help="the FMI version of the FMUs (default 2.0; 3.0 needs --out)")
    b.add_argument("--fmi-type", choices=FMI_TYPES, default="cs",
                   help=type_help + " (not cs: needs --out)")
    b.set_defaults(fn=cmd_build)

    def curve_options(sp):
        sp.add_argument("--force-curve", metavar="FILE", type=_csv_file,
                        help="a measured force curve (ThereminGoat CSV: force gf, displacement mm) "
                             "as the FD table of the linear/tactile button")
        sp.add_argument("--make", type=_nonneg_float, metavar="MM",
                        help="make (activation) travel, mm, with --force-curve (default: the switch's datasheet value, "
                             "pyneuromech/switch_datasheets.csv, else the table button's)")
        sp.add_argument("--break", dest="break_", type=_nonneg_float, metavar="MM",
                        help="break (release) travel, mm, with --force-curve (default: 0.1 mm above a datasheet's or "
                             "--make's make point, else the table button's)")
        sp.add_argument("--datasheets", metavar="FILE", type=_csv_file, default=None,
                        help="a CSV of your own switches' make points (columns switch, make_mm[, travel_mm, "
                             "reset_mm, basis, source]), looked up before the shipped table")

    def no_animations(sp, resume=True):
        sp.add_argument("--no-animations", dest="animations", action="store_false",
                        help="draw no GIF animations (1-3 s each), only the PNG figures; no number changes"
                             + (", and a later --resume without this option adds them" if resume else ""))

    def common(sp, trials=True):
        sp.add_argument("--seed", type=_seed, default=None,
                        help="the learner's and the noise's seed (default 1)" if trials else
                             "the seed of the press's noise: start height, neural and sensory noise (default 1)")
        if trials:
            sp.add_argument("--trials", type=_trials, default=DEFAULT_TRIALS,
                            help=f"learning trials per button or case (default {DEFAULT_TRIALS})")
            sp.add_argument("--omega", type=_nonneg_float, default=0.33, action=_Given,
                            help="ergonomics weight ω (Eq. 2; default 0.33)")
        if trials:
            sp.add_argument("--resume", action="store_true",
                            help="use what --out holds from a run with the same inputs: a finished result is "
                                 "kept, an interrupted one goes on from its history.json (same result as an "
                                 "uninterrupted run); a larger --trials extends it")
        no_animations(sp, resume=trials)
        sp.add_argument("--set", dest="settings", action="append", default=[], metavar="NAME=VALUE",
                        help="a protocol setting (protocol.Settings), e.g. midair_plane=start, best=uci, "
                             "test_presses=200, noise.sigma_a=0.01, or a parameter of the press model, "
                             "e.g. model.finger.c_f=3 ('pyneuromech parameters' lists them); repeatable")

    pr = sub.add_parser("press", help="simulate one press")
    pr.add_argument("--button", choices=BUTTONS, default="linear")
    pr.add_argument("--command", type=_command, default=None,
                    help="MU,TAU,SIGMA (s, 0..1, s); default: a moderate press for the button")
    pr.add_argument("--pc-e", type=_finite_float, default=None, help="expected p-center, s")
    pr.add_argument("--path", choices=("fused", "coupled"), default="fused", action=_Given,
                    help="the composite press FMU (fused, default) or the separate FMUs (coupled)")
    pr.add_argument("--button-fmu", type=_fmu_file, help="a third-party button FMU (implies --path coupled)")
    pr.add_argument("--press-fmu", type=_fmu_file, default=None,
                    help="a whole press model of your own as one FMU (fused path; --button gives its start heights), e.g. from build-press")
    pr.add_argument("--out", type=_folder, default="runs/press", help="output folder (default: runs/press)")
    curve_options(pr)
    common(pr, trials=False)
    pr.set_defaults(fn=cmd_press)

    tr = sub.add_parser("train", help="learn a command for one button and test it")
    tr.add_argument("--button", choices=BUTTONS, default="linear")
    tr.add_argument("--out", type=_folder, default=None, help="output folder (default: runs/train-BUTTON)")
    tr.add_argument("--antagonist", action="store_true", help="also learn an active antagonist command")
    tr.add_argument("--path", choices=("fused", "coupled"), default="fused", action=_Given,
                    help="the composite press FMU (fused, default) or the separate FMUs (coupled)")
    tr.add_argument("--button-fmu", type=_fmu_file, help="a third-party button FMU (implies --path coupled)")
    tr.add_argument("--press-fmu", type=_fmu_file, default=None,
                    help="a whole press model of your own as one FMU (fused path; --button gives its start heights), e.g. from build-press")
    curve_options(tr)
    common(tr)
    tr.set_defaults(fn=cmd_train)

    t2 = sub.add_parser("table2", help="all four buttons: the paper's Table 2")
    t2.add_argument("--out", type=_folder, default="runs/table2", help="output folder (default: runs/table2)")
    t2.add_argument("--jobs", type=_positive_int, default=1,
                    help="buttons trained at once in worker processes (same results; 2 on 2 cores)")
    t2.add_argument("--seeds", type=_seed_list, default=None,
                    help="several seeds, e.g. 1,2,3: one table each and their mean ± SD")
    t2.add_argument("--buttons", type=_button_list, default=BUTTONS,
                    help=f"the buttons of the table, e.g. touch,midair (default: all, {','.join(BUTTONS)})")
    common(t2)
    t2.set_defaults(fn=cmd_table2)

    cp = sub.add_parser("compare", help="button designs side by side: shipped buttons, force curves, button FMUs")
    cp.add_argument("designs", nargs="+", metavar="DESIGN", type=_design,
                    help="a button (linear, tactile, touch, midair), a measured force-curve .csv, a button "
                         ".fmu or a press-model .fmu (build-press), or a folder of them; DESIGN:NAME=VALUE[:...] gives it "
                         "parameters of the press model of its own (linear:x_make=0.0015:x_break=0.0012)")
    cp.add_argument("--out", type=_folder, default="runs/compare", help="output folder (default: runs/compare)")
    cp.add_argument("--jobs", type=_positive_int, default=1, help="designs trained at once in worker processes")
    cp.add_argument("--seeds", type=_seed_list, default=None,
                    help="several seeds, e.g. 1,2,3: one comparison each, their mean ± SD and each design's "
                         "difference from the first, paired by seed, with a 95%% CI")
    cp.add_argument("--table-button", choices=("linear", "tactile"), default="linear",
                    help="the table button a force curve is put on (default linear)")
    cp.add_argument("--make", type=_nonneg_float, metavar="MM", default=None,
                    help="make (activation) travel of every force-curve design, mm (default: each switch's datasheet "
                         "value, pyneuromech/switch_datasheets.csv, else the table button's)")
    cp.add_argument("--break", dest="break_", type=_nonneg_float, metavar="MM", default=None,
                    help="break (release) travel of every force-curve design, mm (default: 0.1 mm above a datasheet's "
                         "or --make's make point, else the table button's)")
    cp.add_argument("--datasheets", metavar="FILE", type=_csv_file, default=None,
                    help="a CSV of your own switches' make points (columns switch, make_mm[, travel_mm, reset_mm, "
                         "basis, source]), looked up before the shipped table")
    cp.add_argument("--kind", choices=BUTTONS, default="linear",
                    help="start-height convention of the .fmu designs: on the cap (linear, tactile) or "
                         "3 cm above (touch, midair)")
    common(cp)
    cp.set_defaults(fn=cmd_compare)

    sw = sub.add_parser("sweep", help="one button for each value of one setting (e.g. ω): same budget and seed")
    sw.add_argument("spec", type=_sweep_spec, metavar="NAME=V1,V2,...",
                    help="omega, or any NAME that --set takes, with its values, e.g. omega=0,0.1,0.2,0.33")
    sw.add_argument("--button", choices=BUTTONS, default="tactile",
                    help="the button, or with --button-fmu its start-height convention (default tactile)")
    sw.add_argument("--button-fmu", type=_fmu_file, default=None, help="a third-party button FMU to sweep (coupled path)")
    sw.add_argument("--press-fmu", type=_fmu_file, default=None,
                    help="a whole press model of your own as one FMU (fused path; --button gives its start heights), e.g. from build-press")
    sw.add_argument("--out", type=_folder, default="runs/sweep", help="output folder (default: runs/sweep)")
    sw.add_argument("--jobs", type=_positive_int, default=1, help="values trained at once in worker processes")
    sw.add_argument("--seeds", type=_seed_list, default=None,
                    help="several seeds, e.g. 1,2,3: one sweep each, their mean ± SD and each value's "
                         "difference from the first, paired by seed, with a 95%% CI")
    common(sw)
    sw.set_defaults(fn=cmd_sweep)

    bb = sub.add_parser("build-button", help="build a button of your own, written in Modelica, into an FMU and "
                                              "check it against the contract")
    bb.add_argument("files", nargs="+", metavar="FILE.mo",
                    help="the Modelica file(s) of the button; they may use the NeuroMechanic package's classes "
                         "(extend NeuroMechanic.FMUs.BaseClasses.PartialButton)")
    bb.add_argument("--class", dest="cls", default=None, metavar="NAME",
                    help="the button's class (default: the one non-partial model the files define)")
    bb.add_argument("--out", type=_folder, default=None, help="folder for the FMU (default: the first file's folder)")
    bb.add_argument("--no-press", action="store_true", help="check the declarations only, no exercise press")
    bb.add_argument("--push", type=_excitation, default=None, metavar="LEVEL",
                    help="agonist excitation of the exercise press (default 0.5)")
    bb.add_argument("--fmi-version", choices=("2.0", "3.0"), default="2.0",
                    help="the FMI version of the FMU (default 2.0; 3.0 for tools that want it)")
    bb.add_argument("--fmi-type", choices=FMI_TYPES, default="cs", help=type_help)
    bb.set_defaults(fn=cmd_build_button)

    bp = sub.add_parser("build-press", help="build a whole press model of your own (finger, muscles and button, "
                                             "e.g. extending NeuroMechanic.Examples.LinearPress) into an FMU")
    bp.add_argument("files", nargs="+", metavar="FILE.mo", help="the Modelica file(s) of the press model")
    bp.add_argument("--class", dest="cls", default=None, metavar="NAME",
                    help="the model's class (default: the one non-partial model the files define)")
    bp.add_argument("--out", type=_folder, default=None, help="folder for the FMU (default: the first file's folder)")
    bp.add_argument("--button", choices=BUTTONS, default="linear",
                    help="whose start heights its check press uses (default linear)")
    bp.add_argument("--fmi-version", choices=("2.0", "3.0"), default="2.0",
                    help="the FMI version of the FMU (default 2.0)")
    bp.add_argument("--fmi-type", choices=FMI_TYPES, default="cs", help=type_help)
    bp.set_defaults(fn=cmd_build_press)

    bm = sub.add_parser("build-model", help="build any Modelica model into an FMU: an Example of the package "
                                             "(--class NeuroMechanic.Examples.PressLinearSwitch) or one of your files")
    bm.add_argument("files", nargs="*", metavar="FILE.mo",
                    help="the Modelica file(s) of the model (none: --class names a class of the NeuroMechanic package)")
    bm.add_argument("--class", dest="cls", default=None, metavar="NAME",
                    help="the model's class (default: the one non-partial model the files define)")
    bm.add_argument("--out", type=_folder, default=None,
                    help="folder for the FMU (default: the first file's folder, or the current one)")
    bm.add_argument("--simulate", action="store_true",
                    help="then simulate it over its experiment annotation (DefaultExperiment) with fmpy: CSV and plot")
    bm.add_argument("--plot", nargs="+", default=None, metavar="VAR",
                    help="variables to record and plot with --simulate (default: its outputs, else its states)")
    bm.add_argument("--fmi-version", choices=("2.0", "3.0"), default="2.0",
                    help="the FMI version of the FMU (default 2.0)")
    bm.add_argument("--fmi-type", choices=FMI_TYPES, default="cs", help=type_help)
    bm.set_defaults(fn=cmd_build_model)

    pa = sub.add_parser("parameters", help="the press model's parameters that --set model.NAME=VALUE sets")
    pa.add_argument("--button", choices=BUTTONS, default="linear")
    pa.add_argument("--path", choices=("fused", "coupled"), default="fused", action=_Given,
                    help="the composite press FMU (fused, default) or the separate FMUs (coupled)")
    pa.add_argument("--button-fmu", type=_fmu_file, help="a third-party button FMU (its parameters, with the separate finger and muscles)")
    pa.add_argument("--press-fmu", type=_fmu_file, default=None,
                    help="a whole press model of your own as one FMU (fused path; --button gives its start heights), e.g. from build-press")
    pa.add_argument("--grep", metavar="TEXT", default=None, help="only the parameters whose name contains TEXT")
    pa.set_defaults(fn=cmd_parameters)

    ck = sub.add_parser("check-button", help="check a button FMU against the contract")
    ck.add_argument("fmu", help="the button FMU to check (FMI 2.0 or 3.0, co-simulation or model exchange)")
    ck.add_argument("--no-press", action="store_true",
                    help="check the model description and binary only, without the exercise press")
    ck.add_argument("--push", type=_excitation, default=None, metavar="LEVEL",
                    help="agonist excitation of the exercise press, above 0 and at most 1 (default 0.5, about "
                         "5.4 N against a key switch, 3.6 N through air): more for a heavier button")
    ck.add_argument("--me-step", type=_me_step, default=None, metavar="S",
                    help="a Model Exchange FMU's RK4 step in s (default 1e-4; smaller for a stiff button, as "
                         "--set me_step=S of train)")
    ck.set_defaults(fn=cmd_check)

    an = sub.add_parser("animate", help="animate a test press of a finished run (train, or one button of "
                                        "table2, compare or sweep), e.g. one that failed")
    an.add_argument("run", type=_run_folder, help="the run's folder (train's --out, or e.g. runs/table2/touch)")
    which = an.add_mutually_exclusive_group()
    which.add_argument("--press", type=_positive_int, default=1, metavar="K", help="test press K (default 1)")
    which.add_argument("--failed", action="store_true", help="the first test press that did not activate")
    an.add_argument("--out", default=None, help="the GIF to write (default RUN/test_press_KKK.gif, K zero-padded "
                                                "to three digits; a PNG of its time series beside it)")
    an.set_defaults(fn=cmd_animate)

    rn = sub.add_parser("run", help="the main job: build, one press per button, a reduced Table 2")
    rn.add_argument("--out", type=_folder, default="runs", help="output folder (default: runs)")
    rn.add_argument("--trials", type=_trials, default=20, help="learning trials per button (default 20)")
    rn.add_argument("--seed", type=_seed, default=1, help="the learner's and the noise's seed (default 1)")
    no_animations(rn, resume=False)
    rn.set_defaults(fn=cmd_run)
    return p


#: Options whose value may start with '-' (a negative number first): argparse would take
#: "--command -0.1,0.3,0.1" for two options; they are joined as "--command=-0.1,0.3,0.1".
_SIGNED_VALUES = ("--command", "--pc-e", "--seed", "--seeds")


def _joined_values(argv: list[str]) -> list[str]:
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if a in _SIGNED_VALUES and len(nxt) > 1 and nxt[0] == "-" and nxt[1] in "0123456789.":
            out.append(f"{a}={nxt}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _oserror(exc: OSError) -> str:
    import errno

    where = exc.filename or ""
    if exc.filename2:
        where = f"{where} -> {exc.filename2}"
    what = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", -1)):  # the disk (or quota) is full
        fix = ("free some space (or pick another --out), then run the same command with --resume: what was "
               "written before is kept")
        return f"{where}: {what}; {fix}" if where else f"{what}; {fix}"
    return (f"{where}: {what}; check the path and its permissions (--out picks the output folder)"
            if where else f"{what}; check the paths and their permissions")


#: Set by `_sigint` (the supervised child's SIGINT handler) at the first Ctrl-C.
_SIGINT_SEEN = False


def _sigint(signum, frame) -> None:  # noqa: ARG001
    """SIGINT as Python's default handler takes it (KeyboardInterrupt), remembered: a C
    extension's initialisation turns the KeyboardInterrupt into an ImportError (numpy's:
    "PyCapsule_Import could not import module datetime"), which `main` then knows for one."""
    global _SIGINT_SEEN
    _SIGINT_SEEN = True
    raise KeyboardInterrupt


def main(argv=None) -> int:
    _line_buffered()  # progress shows at once through a pipe or into a log file
    try:
        return _main(argv)
    except KeyboardInterrupt:  # outside a command (e.g. while importing): nothing computed yet
        print("pyneuromech: interrupted", file=sys.stderr)
        return EXIT_INTERRUPT
    except ImportError:
        if not _SIGINT_SEEN:  # a broken installation: its traceback is the report
            raise
        print("pyneuromech: interrupted; results written so far are kept", file=sys.stderr)
        return EXIT_INTERRUPT


def _main(argv=None) -> int:
    from concurrent.futures.process import BrokenProcessPool

    from .build.errors import BuildError
    from .fmi import FMUError
    from .forcecurves import ForceCurveError
    from .protocol import ProtocolError

    ap = parser()
    args = ap.parse_args(_joined_values(sys.argv[1:] if argv is None else list(argv)))
    if hasattr(args, "seed"):
        if getattr(args, "seeds", None) and args.seed is not None:
            print(f"pyneuromech: error: --seed and --seeds: give one of them (--seeds runs each seed in turn) "
                  f"(see 'pyneuromech {args.cmd} --help')", file=sys.stderr)
            return EXIT_USER
        args.seed = 1 if args.seed is None else args.seed
    if getattr(args, "cmd", None) == "train" and args.out is None:
        args.out = f"runs/train-{args.button}"
    try:
        return args.fn(args)
    except _Stop as exc:
        label = "" if exc.code == EXIT_INTERRUPT else "error: "  # an interrupt is no error
        print(f"pyneuromech: {label}{' '.join(str(exc).split())}", file=sys.stderr)
        return exc.code
    except (BuildError, FMUError, ProtocolError, ForceCurveError) as exc:
        print(f"pyneuromech: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USER
    except KeyboardInterrupt:
        print("pyneuromech: interrupted; results written so far are kept", file=sys.stderr)
        return EXIT_INTERRUPT
    except MemoryError:
        print("pyneuromech: error: out of memory; files written so far are kept; lower --set test_presses, "
              "attempts or the press window's samples (window / h), or free memory", file=sys.stderr)
        return EXIT_USER
    except BrokenProcessPool:  # a --jobs worker died: its native code crashed
        print("pyneuromech: error: a parallel worker process died (a crash inside an FMU's native code?); "
              "files written so far are kept; run the buttons or designs one at a time (table2 or compare "
              "with --jobs 1, or train) to see which one", file=sys.stderr)
        return EXIT_CRASH
    except BrokenPipeError:  # e.g. `pyneuromech train | head`: stop quietly
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except OSError:
            pass
        return EXIT_USER
    except OSError as exc:
        print(f"pyneuromech: error: {_oserror(exc)}", file=sys.stderr)
        return EXIT_USER


def _child(argv: list[str], signal) -> int:
    """The supervised child: take SIGINT (it started ignored; `_sigint`), tell the parent,
    run `main`."""
    signal.signal(signal.SIGINT, _sigint)
    fd = os.environ.pop(_READY_ENV, None)
    try:
        if fd is not None:
            try:
                os.write(int(fd), b"1")
                os.close(int(fd))
            except (OSError, ValueError):
                pass
        rc = main(argv)
    except KeyboardInterrupt:  # between taking SIGINT and main's own handler: nothing has run
        print("pyneuromech: interrupted", file=sys.stderr)
        rc = EXIT_INTERRUPT
    # the command is over: a Ctrl-C while the exit handlers clean up (matplotlib's figures, the
    # FMU extractions) would only print "Exception ignored in atexit callback" and a traceback;
    # a hung clean-up still ends at the supervisor's third Ctrl-C
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if rc == EXIT_INTERRUPT:
        # CPython ends a process by SIGINT when a KeyboardInterrupt escaped a nested eval (an
        # import's, say) even if this code caught it later; the supervisor would then add its
        # own line. Run the exit handlers (the FMU extractions' cleanup) and leave with our code.
        import atexit

        try:
            atexit._run_exitfuncs()
        finally:
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            os._exit(rc)
    return rc


def _out_folder(argv: list[str]) -> str | None:
    """The output folder a command line writes to (its --out, else the command's default)."""
    def option(name):
        for i, a in enumerate(argv):
            if a == name and i + 1 < len(argv):
                return argv[i + 1]
            if a.startswith(name + "="):
                return a.split("=", 1)[1]
        return None

    out = option("--out")
    if out is not None:
        return out
    cmd = next((a for a in argv if not a.startswith("-")), None)
    if cmd == "train":
        return f"runs/train-{option('--button') or 'linear'}"
    return _DEFAULT_OUT.get(cmd)


def entry(argv: list[str] | None = None) -> int:
    """The console command: runs `main` in a child process and supervises it.

    A fault in native code (a segfault in a third-party FMU's binary, say) kills the process
    it happens in, with no Python exception to catch; in the child it ends in a one-line error
    here and exit code EXIT_CRASH, and everything the child wrote before (history.json after
    every trial, results of finished buttons) stays. The child leads its own process group
    (with its --jobs workers): a Ctrl-C at the terminal reaches this process only, which
    forwards it to that whole group, as the terminal would have (the CLI's interrupt
    semantics count the interrupts). The child starts with SIGINT ignored and takes it up
    once its handlers are in place (it says so through a pipe): an interrupt that comes while
    it is still starting is held until then, so it never ends in a traceback from an import.
    A second Ctrl-C stops the child at once; if it is still running HINT_AFTER seconds later
    (a simulation hung in an FMU's native code, where Python cannot take a signal), a line
    says so, and a third Ctrl-C kills the group.
    SIGTERM, SIGHUP and SIGQUIT are forwarded the same way; Ctrl-Z stops the group and this
    process, and a continue resumes both.
    """
    try:
        import shutil
        import signal
        import subprocess
        import tempfile
        import threading

        from .paths import TMP_ENV
    except KeyboardInterrupt:  # a Ctrl-C while this process starts: nothing has run yet
        print("pyneuromech: interrupted", file=sys.stderr)
        return EXIT_INTERRUPT

    argv = sys.argv[1:] if argv is None else list(argv)
    if os.environ.get(_CHILD_ENV) == "1":
        return _child(argv, signal)
    state: dict = {"child": None, "pending": [], "ready": False, "interrupts": 0, "killed": False,
                   "last_sigint": -math.inf}
    lock = threading.RLock()  # re-entrant: a signal handler may interrupt the main thread holding it

    def to_group(signum):
        with lock:
            child = state["child"]
            if child is None or not state["ready"]:  # deliver it once the child can take it
                state["pending"].append(signum)
                return
        try:
            os.killpg(child.pid, signum)
        except (ProcessLookupError, PermissionError):
            pass

    def alive():
        child = state["child"]
        return child is not None and child.poll() is None

    def hint_if_alive():
        if alive() and state["interrupts"] == 2:
            print(f"pyneuromech: still running {HINT_AFTER:g} s after the second Ctrl-C (hung in an FMU's native "
                  f"code?); press Ctrl-C once more to kill it", file=sys.stderr)

    def forward(signum, frame):  # noqa: ARG001
        if signum == signal.SIGINT:
            # one interrupt delivered twice within microseconds (`timeout -s INT` signals this
            # process and then its process group; a shell's kill of the job does the same) is one
            now = time.monotonic()
            if now - state["last_sigint"] < SAME_INTERRUPT:
                return
            state["last_sigint"] = now
            state["interrupts"] += 1
            if state["interrupts"] == 2:
                timer = threading.Timer(HINT_AFTER, hint_if_alive)
                timer.daemon = True
                timer.start()
            elif state["interrupts"] >= 3 and alive():
                state["killed"] = True
                try:
                    os.killpg(state["child"].pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
                return
        to_group(signum)

    def suspend(signum, frame):  # noqa: ARG001  Ctrl-Z: stop the group, then this process
        to_group(signal.SIGTSTP)
        os.kill(os.getpid(), signal.SIGSTOP)

    def resume(signum, frame):  # noqa: ARG001
        to_group(signal.SIGCONT)

    def await_ready(fd):  # the child writes one byte once it takes SIGINT (or exits: EOF)
        try:
            os.read(fd, 1)
        except OSError:
            pass
        finally:
            os.close(fd)
        with lock:
            state["ready"] = True
            pending, state["pending"] = state["pending"], []
        for signum in pending:
            to_group(signum)

    forwarded = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
    handlers = {**{sig: forward for sig in forwarded}, signal.SIGTSTP: suspend, signal.SIGCONT: resume}
    old = {sig: signal.signal(sig, h) for sig, h in handlers.items()}
    # the child's FMU extractions go here and are removed below, even if it dies in native code
    scratch = tempfile.mkdtemp(prefix="pyneuromech-")
    try:
        ready_r, ready_w = os.pipe()
        env = {**os.environ, _CHILD_ENV: "1", TMP_ENV: scratch, _READY_ENV: str(ready_w)}
        try:
            child = subprocess.Popen([sys.executable, "-m", "pyneuromech.cli", *argv], env=env,
                                     process_group=0, pass_fds=(ready_w,),
                                     preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
        except OSError:  # no child process possible here: run unguarded rather than not at all
            os.close(ready_r)
            os.close(ready_w)
            for sig, handler in old.items():
                signal.signal(sig, handler)
            return main(argv)
        os.close(ready_w)
        with lock:
            state["child"] = child
        threading.Thread(target=await_ready, args=(ready_r,), daemon=True).start()
        rc = child.wait()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        for sig, handler in old.items():
            # a late Ctrl-C (the child already gone) must not end this process with a traceback
            signal.signal(sig, signal.SIG_IGN if sig == signal.SIGINT else handler)
    if state["killed"]:
        print("pyneuromech: killed at the third Ctrl-C; results written so far are kept", file=sys.stderr)
        return EXIT_INTERRUPT
    if rc >= 0:
        return rc
    try:
        sig_name = signal.Signals(-rc).name
    except ValueError:
        sig_name = f"signal {-rc}"
    if -rc == signal.SIGINT:
        print("pyneuromech: interrupted; results written so far are kept", file=sys.stderr)
        return EXIT_INTERRUPT
    if -rc in forwarded:
        print(f"pyneuromech: stopped by {sig_name}; results written so far are kept", file=sys.stderr)
        return 128 - rc
    out = _out_folder(argv)
    kept = f"files written before it are kept in {out}" if out else "files written before it are kept"
    if -rc == signal.SIGKILL:
        print(f"pyneuromech: error: the simulation process was killed (SIGKILL: 'kill -9' or the system's "
              f"out-of-memory killer); {kept}; check the memory free and run it again", file=sys.stderr)
        return EXIT_CRASH
    if argv[:1] == ["check-button"]:
        print(f"pyneuromech: error: the FMU crashed ({sig_name}) in its native code while being checked: it "
              "does not run as an FMI FMU here; see its exporter's log or rebuild it", file=sys.stderr)
        return EXIT_CRASH
    press = any(a == "--press-fmu" or a.startswith("--press-fmu=") for a in argv)
    given = _option_value(argv, "--button-fmu")
    theirs = [given] if given else [a for a in argv if a.endswith(".fmu")]
    hint = ("check the press FMU's binary (rebuild it with 'pyneuromech build-press', or see its exporter's log)"
            if press else "check " + " and ".join(f"'pyneuromech check-button {f}'" for f in theirs[:3])
            + (" (and the other FMUs)" if len(theirs) > 3 else "") + " and the exporter's log"
            if theirs else "rebuild the FMUs with 'pyneuromech build-fmus' and report it if it recurs")
    writes = argv[:1] not in (["parameters"], ["check-button"])
    print(f"pyneuromech: error: the simulation crashed ({sig_name}) in native code, most likely inside an "
          f"FMU's binary; " + (f"{kept}; " if writes else "") + hint, file=sys.stderr)
    return EXIT_CRASH


def _option_value(argv: list[str], name: str) -> str | None:
    """The value of ``name`` on a command line (``--name V`` or ``--name=V``), or None."""
    for i, a in enumerate(argv):
        if a == name and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith(name + "="):
            return a[len(name) + 1:]
    return None


if __name__ == "__main__":
    sys.exit(entry())
