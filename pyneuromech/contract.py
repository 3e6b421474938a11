"""The button FMU contract (fmus/README.md) and its checker.

Any FMI 2.0 co-simulation FMU with these variables can replace a shipped button:

| name | causality | unit | meaning |
|---|---|---|---|
| f_contact | input | N | force of the finger pulp on the cap, >= 0, pushing down |
| s_finger | input | m | position of the finger's undeformed pulp surface (axis up) |
| s_cap | output | m | position of the cap top / surface (0 at rest, axis up) |
| v_cap | output | m/s | velocity of the cap |
| x_b | output | any | transducer signal |
| x_make | parameter | as x_b | activation when x_b >= x_make |
| x_break | parameter | as x_b | release when x_b <= x_break (< x_make) |
| s_finger_start | parameter (optional) | m | finger start height, set by the master per press |

`button_problems(md)` checks a model description, `check_button_file(path)` a candidate
file (archive, FMI version and interface, fmpy's validation, binary, contract), and
`check_button` raises one `FMUError` for all contract problems. Every problem is one line
that says what to change.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path

from .fmi import FMUError, describe

REQUIRED = {
    "f_contact": ("input", "N"),
    "s_finger": ("input", "m"),
    "s_cap": ("output", "m"),
    "v_cap": ("output", "m/s"),
    "x_b": ("output", None),
    "x_make": ("parameter", None),
    "x_break": ("parameter", None),
}
OPTIONAL = {"s_finger_start": ("parameter", "m")}

_MEANING = {
    "f_contact": "the finger's contact force on the cap, N",
    "s_finger": "the finger pulp surface position, m",
    "s_cap": "the cap top position, m, 0 at rest, up positive",
    "v_cap": "the cap velocity, m/s",
    "x_b": "the transducer signal",
    "x_make": "the activation threshold, unit of x_b",
    "x_break": "the release threshold, unit of x_b, below x_make",
    "s_finger_start": "the finger start height, m",
}
_DECL = {"input": "input Real {}", "output": "output Real {}", "parameter": "parameter Real {} = <default>"}
_SEE = "see fmus/README.md"


def _unit(v) -> str | None:
    u = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
    return u or None


def _start(v) -> float | None:
    try:
        x = float(v.start)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def button_problems(md) -> list[str]:
    """Everything that keeps an FMU (its model description) from being a button, one line each."""
    problems: list[str] = []
    if md.coSimulation is None:
        problems.append("it has no CoSimulation interface: export it as an FMI 2.0 co-simulation FMU")
    variables = {v.name: v for v in md.modelVariables}
    for name, (causality, unit) in {**REQUIRED, **OPTIONAL}.items():
        v = variables.get(name)
        if v is None:
            if name in REQUIRED:
                problems.append(f"it lacks the {causality} '{name}' ({_MEANING[name]}): declare "
                                f"'{_DECL[causality].format(name)}' in the model and re-export ({_SEE})")
            continue
        if v.type != "Real":
            problems.append(f"'{name}' is {v.type}, the contract needs Real: declare it as "
                            f"'{_DECL[causality].format(name)}' and re-export")
        if v.causality != causality:
            problems.append(f"'{name}' has causality '{v.causality}', the contract needs '{causality}': "
                            f"declare it as '{_DECL[causality].format(name)}' and re-export")
        vunit = _unit(v)
        if unit is not None and vunit not in (None, unit):
            problems.append(f"'{name}' is in '{vunit}', the contract needs '{unit}': convert it in the model "
                            f"(unit=\"{unit}\") and re-export")
        if causality == "parameter" and v.causality == "parameter" and _start(v) is None:
            problems.append(f"parameter '{name}' has no finite start value: give it a default and re-export")
    xb, make, brk = variables.get("x_b"), variables.get("x_make"), variables.get("x_break")
    if xb is not None and _unit(xb) is not None:
        for v in (make, brk):
            if v is not None and _unit(v) not in (None, _unit(xb)):
                problems.append(f"'{v.name}' is in '{_unit(v)}' but x_b is in '{_unit(xb)}': the thresholds "
                                f"must be in the unit of x_b; convert them and re-export")
    if make is not None and brk is not None and _start(make) is not None and _start(brk) is not None:
        if not _start(brk) < _start(make):
            problems.append(f"x_break ({_start(brk):g}) must lie below x_make ({_start(make):g}) for make/break "
                            f"hysteresis: lower x_break's default or raise x_make's and re-export")
    return problems


def _binary_problem(path: Path, md) -> str | None:
    from fmpy import platform, sharedLibraryExtension

    if md.coSimulation is None:
        return None
    lib = f"binaries/{platform}/{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    if lib in names:
        return None
    if any(n.startswith("sources/") and n.endswith(".c") for n in names):
        return f"it has no binary for {platform} ({lib}): build it with 'fmpy compile {path.name}'"
    return f"it has no binary for {platform} ({lib}) and no C sources: re-export it for {platform}"


def check_button_file(path) -> list[str]:
    """Every problem of a candidate button FMU file, one line each, each saying what to do.

    An empty list means the file can be passed as ``--button-fmu``. A file that cannot be
    read as an FMI 2.0 FMU at all (missing, not a zip, no modelDescription.xml, another FMI
    version, invalid XML) gives only the problems that stop the reading.
    """
    from fmpy.validation import validate_fmu

    from fmpy import read_model_description

    path = Path(path)
    try:
        md = describe(path, need_cosimulation=False)
        found = None
    except FMUError as exc:
        if not exc.problems:  # not readable at all
            return [str(exc)]
        # schema problems: report each one, and the contract problems if the XML can be read unchecked
        found = exc.problems
        try:
            md = read_model_description(str(path), validate=False)
        except Exception:
            md = None
    if found is None:
        try:
            found = validate_fmu(str(path))
        except Exception as exc:  # pragma: no cover - describe() has already opened the archive
            found = [f"the validation itself failed: {exc}"]
    problems = [f"fmpy validation: {' '.join(str(p).split())} (fix the model or the exporter settings "
                f"and re-export)" for p in found]
    if md is None:
        return problems
    if md.coSimulation is None:
        kinds = "model exchange only" if md.modelExchange is not None else "no interface"
        problems.append(f"it has no CoSimulation interface ({kinds}): export it as an FMI 2.0 co-simulation FMU")
    binary = _binary_problem(path, md)
    if binary:
        problems.append(binary)
    problems += [p for p in button_problems(md) if not p.startswith("it has no CoSimulation")]
    return problems


def check_button(md_or_path, label: str | None = None) -> None:
    """Raise `FMUError` with one line naming every contract problem of a button FMU."""
    md = describe(md_or_path) if isinstance(md_or_path, (str, bytes)) or hasattr(md_or_path, "__fspath__") else md_or_path
    problems = button_problems(md)
    if problems:
        where = label or getattr(md, "modelName", "button")
        raise FMUError(f"{where} does not meet the button contract: " + "; ".join(problems))


__all__ = ["REQUIRED", "OPTIONAL", "button_problems", "check_button", "check_button_file"]
