"""Reference results of FMUs: simulate under a deterministic input, write/read CSV, compare.

A reference is two CSV files (fmpy / FMI cross-check format):

    <ref>.csv            time + every output (what the FMU produced when the reference was made)
    <ref>.input.csv      time + every input (the input that produced it), next to it

so a check re-simulates the FMU with exactly the stored input and start values, and
compares with ``fmpy.util.validate_result`` (a band around the reference signal).
Every function takes the path; the project's references are ``fmus/reference/<Identifier>.csv``
(:data:`REFERENCE_DIR`), one per FMU of ``models.FMU_MODELS``, each under the scenario of
:data:`SCENARIOS`. Regenerate them after an intended physics change:

    python -m pyneuromech.build.reference --write [--out fmus/reference] [--fmu-dir DIR]
    python -m pyneuromech.build.reference --check [--out fmus/reference] [--fmu-dir DIR]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Callable

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.util import read_csv, validate_result, validate_signal, write_csv

DEFAULT_STOP_TIME = 0.5
DEFAULT_OUTPUT_INTERVAL = 1e-3


def input_path(ref_csv: str | Path) -> Path:
    ref_csv = Path(ref_csv)
    return ref_csv.with_name(ref_csv.stem + ".input.csv")


def params_path(ref_csv: str | Path) -> Path:
    ref_csv = Path(ref_csv)
    return ref_csv.with_name(ref_csv.stem + ".start.json")


def deterministic_input(fmu: str | Path, stop_time: float = DEFAULT_STOP_TIME, *,
                        amplitudes: dict[str, float] | None = None, n: int = 201,
                        offsets: dict[str, float] | None = None,
                        signals: dict[str, Callable[[np.ndarray, float], np.ndarray]] | None = None
                        ) -> np.ndarray | None:
    """A smooth deterministic input for every input of ``fmu`` (None if it has none).

    u(t) = u0 + A * (1 - cos(2 pi t / stop_time)) / 2, A = ``amplitudes[name]`` (default 1),
    u0 = ``offsets[name]`` (default: the input's start value), sampled at ``n`` points (fmpy
    interpolates linearly between them). ``signals[name](t, stop_time)`` replaces that formula
    for one input (e.g. a velocity consistent with a position input).
    """
    md = read_model_description(str(fmu))
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    if not inputs:
        return None
    amplitudes = amplitudes or {}
    offsets = offsets or {}
    signals = signals or {}
    t = np.linspace(0.0, stop_time, n)
    cols = [("time", np.float64)] + [(v.name, np.float64) for v in inputs]
    sig = np.zeros(n, dtype=np.dtype(cols))
    sig["time"] = t
    for v in inputs:
        if v.name in signals:
            sig[v.name] = signals[v.name](t, stop_time)
            continue
        start = float(v.start) if v.start is not None else 0.0
        start = float(offsets.get(v.name, start))
        sig[v.name] = start + amplitudes.get(v.name, 1.0) * 0.5 * (1.0 - np.cos(2.0 * math.pi * t / stop_time))
    return sig


def simulate(fmu: str | Path, *, stop_time: float = DEFAULT_STOP_TIME,
             output_interval: float = DEFAULT_OUTPUT_INTERVAL, input: np.ndarray | None = None,
             start_values: dict[str, float] | None = None) -> np.ndarray:
    """Co-simulate ``fmu`` with fmpy and return the structured result (time + outputs)."""
    return simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=stop_time, output_interval=output_interval,
                        input=input, start_values=dict(start_values or {}))


def write_reference(fmu: str | Path, ref_csv: str | Path, *, stop_time: float = DEFAULT_STOP_TIME,
                    output_interval: float = DEFAULT_OUTPUT_INTERVAL, input: np.ndarray | None = None,
                    amplitudes: dict[str, float] | None = None,
                    start_values: dict[str, float] | None = None,
                    offsets: dict[str, float] | None = None,
                    signals: dict[str, Callable[[np.ndarray, float], np.ndarray]] | None = None) -> Path:
    """Simulate ``fmu`` (default input: :func:`deterministic_input`) and write the reference files."""
    ref_csv = Path(ref_csv)
    ref_csv.parent.mkdir(parents=True, exist_ok=True)
    if input is None:
        input = deterministic_input(fmu, stop_time, amplitudes=amplitudes, offsets=offsets, signals=signals)
    result = simulate(fmu, stop_time=stop_time, output_interval=output_interval, input=input,
                      start_values=start_values)
    write_csv(str(ref_csv), result)
    if input is not None:
        write_csv(str(input_path(ref_csv)), input)
    elif input_path(ref_csv).exists():
        input_path(ref_csv).unlink()
    params_path(ref_csv).write_text(json.dumps({"start_values": dict(start_values or {}),
                                                "stop_time": stop_time, "output_interval": output_interval},
                                               indent=1, sort_keys=True) + "\n")
    return ref_csv


def read_reference(ref_csv: str | Path) -> tuple[np.ndarray, np.ndarray | None, dict]:
    """(reference result, input or None, settings) as written by :func:`write_reference`."""
    ref = read_csv(str(ref_csv))
    inp = read_csv(str(input_path(ref_csv))) if input_path(ref_csv).exists() else None
    pp = params_path(ref_csv)
    settings = json.loads(pp.read_text()) if pp.exists() else {}
    return ref, inp, settings


def check_against_reference(fmu: str | Path, ref_csv: str | Path) -> list[str]:
    """Re-simulate ``fmu`` with the reference's input and settings; return the problems (empty: OK).

    Every output of the FMU must be in the reference and vice versa; each signal is
    compared with fmpy's band check (``validate_signal``); ``validate_result`` gives the
    overall fraction of outliers.
    """
    problems: list[str] = []
    try:
        ref, inp, settings = read_reference(ref_csv)
    except Exception as e:  # missing or malformed reference
        return [f"cannot read the reference {ref_csv}: {e}"]
    t_ref = ref["time"]
    stop_time = float(settings.get("stop_time", t_ref[-1]))
    output_interval = float(settings.get("output_interval", (t_ref[-1] - t_ref[0]) / max(1, len(t_ref) - 1)))
    try:
        res = simulate(fmu, stop_time=stop_time, output_interval=output_interval, input=inp,
                       start_values=settings.get("start_values"))
    except Exception as e:
        return [f"simulation of {fmu} failed: {e}"]

    res_names = set(res.dtype.names[1:])
    ref_names = set(ref.dtype.names[1:])
    for name in sorted(ref_names - res_names):
        problems.append(f"the reference has the signal {name!r} that the FMU does not output")
    for name in sorted(res_names - ref_names):
        problems.append(f"the FMU outputs {name!r}, which is not in the reference")
    if res["time"][-1] < stop_time - 1e-9 * max(1.0, abs(stop_time)):
        problems.append(f"the simulation stopped at t = {res['time'][-1]} before the stop time {stop_time}")
    for name in sorted(res_names & ref_names):
        y, y_ref = res[name], ref[name]
        if not np.all(np.isfinite(y)):
            problems.append(f"{name}: non-finite values in the result")
            continue
        _, _, _, outliers = validate_signal(t=res["time"], y=y, t_ref=t_ref, y_ref=y_ref)
        n_out = int(np.sum(outliers))
        if n_out:
            k = int(np.argmax(outliers))
            problems.append(f"{name}: {n_out} of {len(y)} samples outside the reference band "
                            f"(first at t = {res['time'][k]:.6g}: {y[k]:.6g})")
    rel_out = validate_result(res, ref, stop_time=stop_time)
    if rel_out > 0 and not problems:
        problems.append(f"validate_result: fraction of outliers {rel_out}")
    return problems


def deviations(fmu: str | Path, ref_csv: str | Path) -> dict[str, float]:
    """Re-simulate ``fmu`` like :func:`check_against_reference`; {signal: max |y - y_ref| / range(y_ref)}.

    A stricter companion of fmpy's band check (which allows 10 % of the range and a time window):
    the range is max - min of the reference signal, or 1 (an absolute deviation) for a constant
    signal. Signals missing on either side are left out (the band check reports them).
    """
    ref, inp, settings = read_reference(ref_csv)
    t_ref = ref["time"]
    res = simulate(fmu, stop_time=float(settings.get("stop_time", t_ref[-1])),
                   output_interval=float(settings.get("output_interval", t_ref[1] - t_ref[0])), input=inp,
                   start_values=settings.get("start_values"))
    out = {}
    for name in res.dtype.names[1:]:
        if name not in ref.dtype.names:
            continue
        y = np.interp(t_ref, res["time"], res[name])
        span = float(np.ptp(ref[name]))
        out[name] = float(np.max(np.abs(y - ref[name]))) / (span if span > 0 else 1.0)
    return out


# ----------------------------------------------------------------------------------------------
# The project's references: one scenario per FMU, each a short press-like excursion and back
# (the cosine of :func:`deterministic_input`), written every REFERENCE_OUTPUT_INTERVAL so that
# each CSV stays well under 100 kB.

REFERENCE_DIR = Path(__file__).resolve().parent.parent.parent / "fmus" / "reference"
REFERENCE_STOP_TIME = 0.5
REFERENCE_OUTPUT_INTERVAL = 2e-3
_MUSCLE_SHORTENING = 0.03  # m, the HillMuscle reference shortens by 3 cm (10 % strain) and back


def _muscle_length(t: np.ndarray, T: float) -> np.ndarray:
    return 0.3 - _MUSCLE_SHORTENING * 0.5 * (1.0 - np.cos(2.0 * math.pi * t / T))


def _muscle_rate(t: np.ndarray, T: float) -> np.ndarray:
    return -_MUSCLE_SHORTENING * math.pi / T * np.sin(2.0 * math.pi * t / T)


#: identifier -> keyword arguments of :func:`write_reference` (besides stop time and interval)
SCENARIOS: dict[str, dict] = {
    # finger resting on a fixed surface at s = 0, pushed into it with up to 2 N and released
    "Finger": dict(amplitudes={"f_drive": -2.0, "s_cap": 0.0, "v_cap": 0.0}),
    # full excitation pulse (0 -> 1 -> 0) while the muscle shortens by 3 cm and lengthens back
    "HillMuscle": dict(amplitudes={"u": 1.0}, signals={"l": _muscle_length, "ldot": _muscle_rate}),
    # pressed to the bottom stop (1.2 N > the 0.76 N / 0.64 N at 4 mm) and released
    "LinearButton": dict(amplitudes={"f_contact": 1.2, "s_finger": -0.004}),
    "TactileButton": dict(amplitudes={"f_contact": 1.2, "s_finger": -0.004}),
    # up to 3 N on the near-rigid surface, the finger 2 mm into it (contact area ~75 mm2)
    "TouchButton": dict(amplitudes={"f_contact": 3.0, "s_finger": -0.002}),
    # the finger from its start height 30 mm down to 10 mm below the surface plane and back
    "MidAirButton": dict(amplitudes={"f_contact": 0.0, "s_finger": -0.04}, offsets={"s_finger": 0.03}),
    # fused presses: agonist 0 -> 0.5 -> 0, antagonist at rest, default start heights
    "LinearPress": dict(amplitudes={"u_ag": 0.5, "u_an": 0.0}),
    "TactilePress": dict(amplitudes={"u_ag": 0.5, "u_an": 0.0}),
    "TouchPress": dict(amplitudes={"u_ag": 0.5, "u_an": 0.0}),
    "MidAirPress": dict(amplitudes={"u_ag": 0.5, "u_an": 0.0}),
}


def reference_path(identifier: str, ref_dir: str | Path = REFERENCE_DIR) -> Path:
    return Path(ref_dir) / f"{identifier}.csv"


def write_references(fmu_dir: str | Path, ref_dir: str | Path = REFERENCE_DIR,
                     identifiers: list[str] | None = None, progress=print) -> list[Path]:
    """Write the reference of every FMU (default: all of ``models.FMU_MODELS``) from ``fmu_dir``."""
    from .models import FMU_MODELS, identifier as ident

    out = []
    for name in identifiers or [ident(m) for m in FMU_MODELS]:
        if name not in SCENARIOS:
            raise KeyError(f"no reference scenario for the FMU {name!r}; add one to reference.SCENARIOS")
        ref = write_reference(Path(fmu_dir) / f"{name}.fmu", reference_path(name, ref_dir),
                              stop_time=REFERENCE_STOP_TIME, output_interval=REFERENCE_OUTPUT_INTERVAL,
                              **SCENARIOS[name])
        progress(f"  wrote {ref} ({ref.stat().st_size / 1e3:.0f} kB)")
        out.append(ref)
    return out


def check_references(fmu_dir: str | Path, ref_dir: str | Path = REFERENCE_DIR,
                     identifiers: list[str] | None = None) -> dict[str, list[str]]:
    """{identifier: problems} of every FMU against its reference (empty lists: all pass)."""
    from .models import FMU_MODELS, identifier as ident

    return {name: check_against_reference(Path(fmu_dir) / f"{name}.fmu", reference_path(name, ref_dir))
            for name in identifiers or [ident(m) for m in FMU_MODELS]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m pyneuromech.build.reference",
        description="Write or check the reference result of every FMU (fmus/reference/<Identifier>.csv). "
                    "Regenerate them after an intended change of the physics (Modelica or runtime).")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="simulate every FMU and (over)write its reference")
    mode.add_argument("--check", action="store_true", help="compare every FMU with its reference")
    ap.add_argument("--out", type=Path, default=REFERENCE_DIR, help=f"reference folder (default {REFERENCE_DIR})")
    ap.add_argument("--fmu-dir", type=Path, default=None,
                    help="take the FMUs from this folder as they are (default: $PYNEUROMECH_FMU_DIR or fmus/, "
                         "rebuilt first if the sources changed)")
    ap.add_argument("fmus", nargs="*", help="identifiers to do (default: every FMU)")
    a = ap.parse_args(argv)
    if a.fmu_dir is None:
        from ..paths import ensure_fmus

        fmu_dir = ensure_fmus()
    else:
        fmu_dir = a.fmu_dir
    if a.write:
        write_references(fmu_dir, a.out, a.fmus or None)
        return 0
    bad = 0
    for name, problems in check_references(fmu_dir, a.out, a.fmus or None).items():
        dev = deviations(Path(fmu_dir) / f"{name}.fmu", reference_path(name, a.out)) if not problems else {}
        worst = max(dev.items(), key=lambda kv: kv[1]) if dev else None
        more = f" (largest deviation {worst[1]:.2g} of the range, {worst[0]})" if worst else ""
        print(f"{name}: {'OK' + more if not problems else f'{len(problems)} problem(s)'}")
        for p in problems:
            print(f"    {p}")
        bad += bool(problems)
    return 1 if bad else 0


__all__ = ["deterministic_input", "simulate", "write_reference", "read_reference", "check_against_reference",
           "input_path", "params_path", "REFERENCE_DIR", "SCENARIOS", "reference_path", "write_references",
           "check_references", "deviations", "main"]

if __name__ == "__main__":
    sys.exit(main())
