"""The `pyneuromech` command line: build-fmus, press, train, table2, check-button, run."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_USER = 2
EXIT_INTERRUPT = 130
#: Buttons driven by the FD table, with their datasheet make/break (m) for --force-curve.
TABLE_BUTTONS = {"linear": (2.0e-3, 1.9e-3), "tactile": (2.2e-3, 1.5e-3)}


def _command(text: str):
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not MU,TAU,SIGMA (three numbers, e.g. 0.1,0.35,0.12)")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"'{text}' has {len(parts)} numbers; give MU,TAU,SIGMA")
    return tuple(parts)


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number")
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1 (got {v})")
    return v


def _nonneg_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number")
    if not v >= 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0 (got {text})")
    return v


def cmd_build(args) -> int:
    from .build.all import build_all
    from .paths import fmu_dir, sources_digest

    out = Path(args.out) if args.out else fmu_dir()
    build_all(out, args.only or None)
    if not args.only and not args.out:
        (out / ".stamp").write_text(sources_digest() + "\n")
    return 0


def _curve_parameters(args) -> tuple[dict | None, str | None]:
    """(button_parameters, credit) for --force-curve FILE [--make MM --break MM], or (None, None)."""
    from .protocol import ProtocolError

    if args.force_curve is None:
        if args.make is not None or args.break_ is not None:
            raise ProtocolError("--make/--break need --force-curve FILE")
        return None, None
    from . import forcecurves

    if args.button not in TABLE_BUTTONS:
        raise ProtocolError(f"--force-curve drives the table button; use --button linear or tactile "
                            f"(got {args.button})")
    if args.button_fmu:
        raise ProtocolError("--force-curve sets the shipped table button's parameters; "
                            "it cannot be combined with --button-fmu")
    make, brk = TABLE_BUTTONS[args.button]
    make = make if args.make is None else args.make * 1e-3
    brk = brk if args.break_ is None else args.break_ * 1e-3
    curve = forcecurves.load(args.force_curve, n=forcecurves.LOAD_POINTS)
    params = forcecurves.button_parameters(curve, x_make=make, x_break=brk)
    print(f"button: {args.button} table button with the measured curve of {curve.name} "
          f"(make {make * 1e3:g} mm, break {brk * 1e3:g} mm)")
    print(forcecurves.CREDIT)
    return params, forcecurves.CREDIT


def cmd_press(args) -> int:
    from . import plots
    from .protocol import simulate_press

    params, credit = _curve_parameters(args)
    a = simulate_press(args.button, args.command, args.pc_e, args.seed, path=args.path, button_fmu=args.button_fmu,
                       button_parameters=params)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"press_{args.button}"
    a.trajectory.to_csv(out / f"{stem}.csv")
    title = f"{args.button}: θ={args.command}" + (f"\n{credit}" if credit else "")
    plots.press_timeseries(a.trajectory, out / f"{stem}.png", title=title)
    act = "not activated" if a.activation_time is None else f"activated at {a.activation_time * 1e3:.1f} ms"
    print(f"{args.button}: onset {a.onset * 1e3:.0f} ms, {act}, peak agonist active force "
          f"{a.trajectory.muscle_force.max():.2f} N, pc_o {a.percept.pc_o * 1e3:.1f} ms")
    print(f"trajectory: {out / (stem + '.csv')}  plot: {out / (stem + '.png')}")
    return 0


def cmd_train(args) -> int:
    from .protocol import train

    params, credit = _curve_parameters(args)
    r = train(args.button, trials=args.trials, omega=args.omega, seed=args.seed, out=args.out,
              antagonist=args.antagonist, path=args.path, button_fmu=args.button_fmu,
              button_parameters=params, credit=credit)
    r.pop("_tests", None)
    keys = ("perceptual_error_ms", "perceptual_error_sd_ms", "activation_time_sd_ms",
            "activation_success", "peak_muscle_force_n", "command")
    print(json.dumps({k: r[k] for k in keys}, indent=2))
    print(f"result, trajectories and figures: {Path(args.out).resolve()}")
    if credit:
        (Path(args.out) / "CREDIT.txt").write_text(
            f"The results and figures in this folder use a measured force curve.\n{credit}\n")
        print(credit)
    return EXIT_INTERRUPT if r["interrupted"] else 0


def cmd_table2(args) -> int:
    from .protocol import table2

    t = table2(trials=args.trials, seed=args.seed, out=args.out, omega=args.omega)
    print((Path(args.out) / "table2.md").read_text())
    print(f"table and figures: {Path(args.out).resolve()}")
    return EXIT_INTERRUPT if any(b.get("interrupted") for b in t["buttons"].values()) else 0


def cmd_check(args) -> int:
    from .contract import check_button_file

    problems = check_button_file(args.fmu)
    if problems:
        for p in problems:
            print(f"{args.fmu}: {p}")
        return 1
    print(f"{args.fmu}: meets the button contract (fmus/README.md)")
    return 0


def cmd_run(args) -> int:
    from . import plots
    from .paths import ensure_fmus
    from .protocol import BUTTONS, simulate_press, table2

    d = ensure_fmus()
    print(f"FMUs: {d}")
    out = Path(args.out)
    (out / "press").mkdir(parents=True, exist_ok=True)
    for b in BUTTONS:
        a = simulate_press(b, seed=args.seed)
        csv = out / "press" / f"{b}.csv"
        a.trajectory.to_csv(csv)
        plots.press_timeseries(a.trajectory, csv.with_suffix(".png"), title=f"{b}: one press")
        act = "not activated" if a.activation_time is None else f"activated at {a.activation_time * 1e3:.0f} ms"
        print(f"one press, {b}: {act}; trajectory written to {csv}")
    t = table2(trials=args.trials, seed=args.seed, out=out / "table2")
    print((out / "table2" / "table2.md").read_text())
    print(f"table and figures: {(out / 'table2').resolve()}")
    return EXIT_INTERRUPT if any(b.get("interrupted") for b in t["buttons"].values()) else 0


def parser() -> argparse.ArgumentParser:
    from .protocol import BUTTONS, DEFAULT_COMMAND, DEFAULT_TRIALS

    p = argparse.ArgumentParser(prog="pyneuromech", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)

    b = sub.add_parser("build-fmus", help="build the FMUs from the Modelica sources")
    b.add_argument("--out", help="output folder (default: fmus/)")
    b.add_argument("--only", nargs="*", help="Modelica class names to build")
    b.set_defaults(fn=cmd_build)

    def curve_options(sp):
        sp.add_argument("--force-curve", metavar="FILE",
                        help="a measured force curve (ThereminGoat CSV: force gf, displacement mm) "
                             "as the FD table of the linear/tactile button")
        sp.add_argument("--make", type=_nonneg_float, metavar="MM",
                        help="make (activation) travel, mm, with --force-curve (default: the button's datasheet value)")
        sp.add_argument("--break", dest="break_", type=_nonneg_float, metavar="MM",
                        help="break (release) travel, mm, with --force-curve (default: the button's datasheet value)")

    def common(sp, trials=True):
        sp.add_argument("--seed", type=int, default=1)
        if trials:
            sp.add_argument("--trials", type=_positive_int, default=DEFAULT_TRIALS)
            sp.add_argument("--omega", type=_nonneg_float, default=0.33, help="ergonomics weight ω (Eq. 2)")

    pr = sub.add_parser("press", help="simulate one press")
    pr.add_argument("--button", choices=BUTTONS, default="linear")
    pr.add_argument("--command", type=_command, default=DEFAULT_COMMAND, help="MU,TAU,SIGMA (s, 0..1, s)")
    pr.add_argument("--pc-e", type=float, default=None, help="expected p-center, s")
    pr.add_argument("--path", choices=("fused", "coupled"), default="fused")
    pr.add_argument("--button-fmu", help="a third-party button FMU (implies --path coupled)")
    pr.add_argument("--out", default="runs/press")
    curve_options(pr)
    common(pr, trials=False)
    pr.set_defaults(fn=cmd_press)

    tr = sub.add_parser("train", help="learn a command for one button and test it")
    tr.add_argument("--button", choices=BUTTONS, default="linear")
    tr.add_argument("--out", default=None)
    tr.add_argument("--antagonist", action="store_true", help="also learn an active antagonist command")
    tr.add_argument("--path", choices=("fused", "coupled"), default="fused")
    tr.add_argument("--button-fmu", help="a third-party button FMU (implies --path coupled)")
    curve_options(tr)
    common(tr)
    tr.set_defaults(fn=cmd_train)

    t2 = sub.add_parser("table2", help="all four buttons: the paper's Table 2")
    t2.add_argument("--out", default="runs/table2")
    common(t2)
    t2.set_defaults(fn=cmd_table2)

    ck = sub.add_parser("check-button", help="check a button FMU against the contract")
    ck.add_argument("fmu")
    ck.set_defaults(fn=cmd_check)

    rn = sub.add_parser("run", help="the main job: build, one press per button, a reduced Table 2")
    rn.add_argument("--out", default="runs")
    rn.add_argument("--trials", type=_positive_int, default=20)
    rn.add_argument("--seed", type=int, default=1)
    rn.set_defaults(fn=cmd_run)
    return p


def main(argv=None) -> int:
    from .build.errors import BuildError
    from .fmi import FMUError
    from .forcecurves import ForceCurveError
    from .protocol import ProtocolError

    args = parser().parse_args(argv)
    if getattr(args, "cmd", None) == "train" and args.out is None:
        args.out = f"runs/train-{args.button}"
    try:
        return args.fn(args)
    except (BuildError, FMUError, ProtocolError, ForceCurveError) as exc:
        print(f"pyneuromech: error: {exc}", file=sys.stderr)
        return EXIT_USER
    except KeyboardInterrupt:
        print("pyneuromech: interrupted; results written so far are kept", file=sys.stderr)
        return EXIT_INTERRUPT
    except OSError as exc:
        print(f"pyneuromech: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return EXIT_USER


if __name__ == "__main__":
    sys.exit(main())
