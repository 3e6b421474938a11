"""Reference results of FMUs: simulate under a deterministic input, write/read CSV, compare.

A reference is two CSV files (fmpy / FMI cross-check format):

    <ref>.csv            time + every output (what the FMU produced when the reference was made)
    <ref>.input.csv      time + every input (the input that produced it), next to it

so a check re-simulates the FMU with exactly the stored input and start values, and
compares with ``fmpy.util.validate_result`` (a band around the reference signal).
Where the references live is the lead's decision: every function takes the path.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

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
                        amplitudes: dict[str, float] | None = None, n: int = 201) -> np.ndarray | None:
    """A smooth deterministic input for every input of ``fmu`` (None if it has none).

    u(t) = start + A * (1 - cos(2 pi t / stop_time)) / 2, A = ``amplitudes[name]`` (default 1),
    sampled at ``n`` points (fmpy interpolates linearly between them).
    """
    md = read_model_description(str(fmu))
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    if not inputs:
        return None
    amplitudes = amplitudes or {}
    t = np.linspace(0.0, stop_time, n)
    cols = [("time", np.float64)] + [(v.name, np.float64) for v in inputs]
    sig = np.zeros(n, dtype=np.dtype(cols))
    sig["time"] = t
    for v in inputs:
        start = float(v.start) if v.start is not None else 0.0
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
                    start_values: dict[str, float] | None = None) -> Path:
    """Simulate ``fmu`` (default input: :func:`deterministic_input`) and write the reference files."""
    ref_csv = Path(ref_csv)
    ref_csv.parent.mkdir(parents=True, exist_ok=True)
    if input is None:
        input = deterministic_input(fmu, stop_time, amplitudes=amplitudes)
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


__all__ = ["deterministic_input", "simulate", "write_reference", "read_reference", "check_against_reference",
           "input_path", "params_path"]
