"""The button FMU contract (fmus/README.md) and its checker.

Any FMI 2.0 or 3.0 co-simulation or Model Exchange FMU (a Model Exchange one the master
integrates, `fmi.SlaveME`, `fmi.SlaveME3`), with these variables can replace a shipped button (FMI 3.0: Real
is Float64, Integer is Int32; every variable a scalar):

| name | causality | unit | meaning |
|---|---|---|---|
| f_contact | input | N | force of the finger pulp on the cap, >= 0, pushing down |
| s_finger | input | m | position of the finger's undeformed pulp surface (axis up) |
| s_cap | output | m | position of the cap top / surface (0 at rest, axis up) |
| v_cap | output | m/s | velocity of the cap |
| x_b | output | any | transducer signal: Real, Integer (a count) or Boolean (a switch contact) |
| x_make | parameter | as x_b | activation when x_b >= x_make (not for a Boolean x_b) |
| x_break | parameter | as x_b | release when x_b <= x_break (< x_make; not for a Boolean x_b) |
| s_finger_start | parameter (optional) | m | finger start height, set by the master per press |

A Boolean x_b is a contact: the button is active while it is true (x_make = 1, x_break = 0).
Another unit of a variable's quantity (mm for m) is converted by the FMU's UnitDefinitions
(`unit_conversions`).

`button_problems(md)` checks a model description, `check_button_file(path)` a candidate
file (archive, FMI version and interface, fmpy's validation, binary, contract),
`exercise_button(path)` presses a conforming one with the shipped finger and muscles for
what the table cannot show (rest at 0, sign, metres, make and release), and `check_button`
raises one `FMUError` for all contract problems. Every problem is one line that says what
to change.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from .build.units import DIMENSIONS, base_unit, conversion
from .cosim import SIGNALS
from .fmi import (FMUError, binary_problem, bound, describe, fmi2_names, fmi_type, fmi_type_names,
                  model_exchange_only, undefined_units_in_one, unlisted_states_problem)

_EXPORT = "export it as an FMI 2.0 or 3.0 co-simulation or model exchange FMU"


def _types(md, names) -> str:
    """'Real or Integer' in the FMU's own FMI version's words (FMI 3.0: 'Float64 or Int32')."""
    return " or ".join(fmi_type_names(md, names))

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
#: FMI types a contract variable may have (else Real): x_b may be a count or a switch contact
#: (Boolean: the button is active while it is true, and needs no x_make/x_break)
TYPES = {"x_b": ("Real", "Integer", "Boolean"), "x_make": ("Real", "Integer"), "x_break": ("Real", "Integer")}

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


def _base_unit(md, unit: str) -> dict | None:
    """The BaseUnit an FMU declares for ``unit`` (its UnitDefinitions), as units.base_unit gives it."""
    for u in getattr(md, "unitDefinitions", None) or []:
        if u.name == unit and u.baseUnit is not None:
            b = u.baseUnit
            return {**{k: getattr(b, k) for k in DIMENSIONS}, "factor": b.factor, "offset": b.offset}
    return None


def _unconvertible(md, unit: str, required: str) -> str | None:
    """Why a value in ``unit`` cannot be converted to ``required``, or None if it can."""
    theirs = _base_unit(md, unit)
    if theirs is None:
        return f"and its UnitDefinitions give '{unit}' no BaseUnit to convert it by"
    if conversion(theirs, base_unit(required)) is None:
        return f"'{unit}' is not of the same quantity"
    f, o = theirs["factor"], theirs["offset"]
    if not (isinstance(f, (int, float)) and math.isfinite(f) and 1e-12 <= f <= 1e12):
        return f"its BaseUnit's factor {f!r} is not a positive number between 1e-12 and 1e12"
    if not (isinstance(o, (int, float)) and math.isfinite(o)):
        return f"its BaseUnit's offset {o!r} is not a finite number"
    return None


def unit_conversions(md) -> dict[str, tuple[float, float]]:
    """The contract variables an FMU declares in another unit of the same quantity, by its
    UnitDefinitions (e.g. s_cap in mm with BaseUnit m=1 factor=0.001): name -> (factor,
    offset) with value_contract = factor * value_fmu + offset. Empty for an FMU in the
    contract's units; the master converts the others (FMI 2.0 section 2.2.2)."""
    variables = {v.name: v for v in md.modelVariables}
    out = {}
    for name, (_, unit) in {**REQUIRED, **OPTIONAL}.items():
        v = variables.get(name)
        vunit = _unit(v) if v is not None else None
        if unit is None or vunit in (None, unit) or v.type != "Real" or _unconvertible(md, vunit, unit):
            continue
        out[name] = conversion(_base_unit(md, vunit), base_unit(unit))
    return out


def _start(v) -> float | None:
    try:
        x = float(v.start)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _size(d) -> str:
    """An FMI 3.0 array dimension: its fixed size, or the structural parameter that holds it."""
    if d.start is not None:
        return str(d.start)
    var = getattr(d, "variable", None)
    return f"'{var.name}' = {var.start}" if var is not None else f"value reference {d.valueReference}"


def x_b_type(md) -> str | None:
    """The FMI type of an FMU's transducer x_b (a Boolean one is a switch contact), or None."""
    xb = next((v for v in md.modelVariables if v.name == "x_b"), None)
    return None if xb is None else xb.type


def button_notes(md) -> list[str]:
    """What a conforming button FMU is taken as, beyond the contract's table, one line each:
    the variables converted by its UnitDefinitions, an input the master does not drive, a
    contact's own x_make / x_break, a Model Exchange FMU's integration."""
    declared = {v.name: v for v in md.modelVariables}
    notes = []
    if model_exchange_only(md):
        from .fmi import ME_STEP

        nz = int(md.numberOfEventIndicators or 0)
        notes.append(f"Model Exchange only: the master integrates it with fixed-step RK4 at {ME_STEP * 1e3:g} ms "
                     f"(pnm_master.so; --set me_step=S changes it)"
                     + (f", its {nz} event indicator{'s' if nz != 1 else ''} checked after every step (a state "
                        f"event located within its step by bisection, to 1e-12 s)" if nz else ""))
    for name, (f, o) in unit_conversions(md).items():
        unit, want = _unit(declared[name]), {**REQUIRED, **OPTIONAL}[name][1]
        notes.append(f"{name} is in {unit}, converted to {want} as {f:g} {want} per {unit}"
                     + (f" + {o:g} {want}" if o else "") + " (its UnitDefinitions)")
    for v in md.modelVariables:  # an input the master never sets keeps its start value
        if v.causality == "input" and v.name not in REQUIRED and v.name not in OPTIONAL:
            start = f" ({v.start}{' ' + _unit(v) if _unit(v) else ''})" if v.start is not None else ""
            notes.append(f"its input '{v.name}' is not one the master drives: it keeps its start value{start} in "
                         f"every press; to vary it, make it a parameter and set it with --set model.{v.name}=VALUE")
    own = [n for n in ("x_make", "x_break") if n in declared]
    if x_b_type(md) == "Boolean" and own:
        notes.append(f"x_b is a contact (Boolean), made while true; its {' and '.join(own)} "
                     f"{'are' if len(own) > 1 else 'is'} no threshold of the display, and act only if the model "
                     f"itself uses {'them' if len(own) > 1 else 'it'}")
    return notes


def _range_problems(v) -> list[str]:
    """A contract variable's declared range that no value lies in (min above max), or its start
    value outside that range, one line each (the master refuses any value outside the range a
    parameter declares: with min above max, every value of `--set model.NAME=...`)."""
    lo, hi = bound(v, "min"), bound(v, "max")
    declared = " ".join(f'{a}="{getattr(v, a)}"' for a, x in (("min", lo), ("max", hi)) if x is not None)
    if lo is not None and hi is not None and lo > hi:
        return [f"'{v.name}' declares {declared}, a minimum above its maximum, so no value lies in its range "
                f"(every value set for it would be refused): declare min <= max (or neither) in the model and "
                f"re-export"]
    x = _start(v)
    if x is not None and ((lo is not None and x < lo) or (hi is not None and x > hi)):
        return [f"'{v.name}' has the start value {x:g}, outside its declared range ({declared}): correct the "
                f"default or the range in the model and re-export"]
    return []


def button_problems(md) -> list[str]:
    """Everything that keeps an FMU (its model description) from being a button, one line each."""
    problems: list[str] = []
    if md.coSimulation is None and not model_exchange_only(md):
        problems.append(f"it has no CoSimulation or ModelExchange interface: {_EXPORT}")
    variables = {v.name: v for v in md.modelVariables}
    xb, xb_type = variables.get("x_b"), x_b_type(md)
    # thresholds belong to a Real or Integer x_b: a contact (Boolean) has none, and of an x_b of
    # another type only its type is said (a contact, the likely fix, needs none)
    no_thresholds = xb_type is not None and xb_type not in ("Real", "Integer")
    for name, (causality, unit) in {**REQUIRED, **OPTIONAL}.items():
        if no_thresholds and name in ("x_make", "x_break"):  # a contact's own parameters, if it has them
            continue
        v = variables.get(name)
        decl = _DECL[causality].format(name).replace("Real", v.type) if (
            name == "x_b" and v is not None and v.type in TYPES["x_b"]) else _DECL[causality].format(name)
        if v is None:
            if name in REQUIRED:
                problems.append(f"it lacks the {causality} '{name}' ({_MEANING[name]}): declare "
                                f"'{_DECL[causality].format(name)}' in the model and re-export ({_SEE})")
            continue
        if getattr(v, "dimensions", None):  # an FMI 3.0 array
            problems.append(f"'{name}' is an array ({' x '.join(_size(d) for d in v.dimensions)}), "
                            f"the contract needs a scalar: declare it as '{_DECL[causality].format(name)}' and re-export")
        if v.type not in TYPES.get(name, ("Real",)):
            problems.append(f"'{name}' is {fmi_type(md, v)}, the contract needs {_types(md, TYPES.get(name, ('Real',)))}: "
                            f"declare it as '{_DECL[causality].format(name)}' and re-export"
                            + (" (or as 'output Boolean x_b', a contact that needs no thresholds)" if name == "x_b" else ""))
        if v.causality != causality:
            problems.append(f"'{name}' has causality '{v.causality}', the contract needs '{causality}': "
                            f"declare it as '{decl}' and re-export")
        vunit = _unit(v)
        if unit is not None and vunit not in (None, unit) and v.type == "Real":
            why = _unconvertible(md, vunit, unit)
            if why:
                problems.append(f"'{name}' is in '{vunit}', the contract needs '{unit}' ({why}): convert it in "
                                f"the model (unit=\"{unit}\") and re-export, or declare {vunit}'s BaseUnit in "
                                f"the FMU's UnitDefinitions")
        if causality == "parameter" and v.causality == "parameter" and _start(v) is None:
            problems.append(f"parameter '{name}' has no finite start value: give it a default and re-export")
        problems += _range_problems(v)
    unlisted = unlisted_states_problem(md)
    if unlisted:
        problems.append(unlisted)
    make, brk = variables.get("x_make"), variables.get("x_break")
    if no_thresholds:  # true / false are make / break; thresholds it declares would not be used
        return problems
    if xb is not None and xb.type == "Real" and _unit(xb) is not None:
        for v in (make, brk):
            if v is not None and _unit(v) not in (None, _unit(xb)):
                problems.append(f"'{v.name}' is in '{_unit(v)}' but x_b is in '{_unit(xb)}': the thresholds "
                                f"must be in the unit of x_b; convert them and re-export")
    if make is not None and brk is not None and _start(make) is not None and _start(brk) is not None:
        if not _start(brk) < _start(make):
            problems.append(f"x_break ({_start(brk):g}) must lie below x_make ({_start(make):g}) for make/break "
                            f"hysteresis: lower x_break's default or raise x_make's and re-export")
    return problems


def check_button_file(path) -> list[str]:
    """Every problem of a candidate button FMU file, one line each, each saying what to do.

    An empty list means the file can be passed as ``--button-fmu``. A file that cannot be
    read as an FMI 2.0 or 3.0 FMU at all (missing, not a zip, no modelDescription.xml, another FMI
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
            md = fmi2_names(read_model_description(str(path), validate=False))
        except Exception:
            md = None
    if found is None:
        try:
            found = validate_fmu(str(path))
        except Exception as exc:  # pragma: no cover - describe() has already opened the archive
            found = [f"the validation itself failed: {exc}"]
    problems = [f"fmpy validation: {p}" + ("" if "FMI requires every unit" in p else
                                            " (fix the model or the exporter settings and re-export)")
                for p in undefined_units_in_one([' '.join(str(p).split()) for p in found])]
    if md is None:
        return problems
    if md.coSimulation is None and not model_exchange_only(md):
        kinds = "scheduled execution only" if getattr(md, "scheduledExecution", None) is not None else "no interface"
        problems.append(f"it has no CoSimulation or ModelExchange interface ({kinds}): {_EXPORT}")
    try:
        binary = binary_problem(path, md)
    except FMUError as exc:
        binary = str(exc)
    if binary:
        problems.append(binary)
    problems += [p for p in button_problems(md) if not p.startswith("it has no CoSimulation or ModelExchange")]
    return problems


#: A whole press model as one FMU (the composite `Examples.<Kind>Press`, or a user's own that
#: extends or rewrites one): what the fused path reads and sets (fmus/README.md).
PRESS_REQUIRED = {"u_ag": "input", "u_an": "input", "s_start": "parameter", "x_make": "parameter",
                  "x_break": "parameter", **{name: "output" for name in SIGNALS}}


def press_problems(md) -> list[str]:
    """Everything that keeps an FMU (its model description) from being a press model, one line each."""
    problems = []
    if md.coSimulation is None and not model_exchange_only(md):
        problems.append(f"it has no CoSimulation or ModelExchange interface: {_EXPORT}")
    variables = {v.name: v for v in md.modelVariables}
    switch = x_b_type(md) == "Boolean"  # a contact, as a button's x_b may be
    for name, causality in PRESS_REQUIRED.items():
        if switch and name in ("x_make", "x_break"):
            continue
        v = variables.get(name)
        types = TYPES.get(name, ("Real",))
        if v is None:
            problems.append(f"it has no {causality} '{name}'")
        elif v.type not in types or v.causality != causality or getattr(v, "dimensions", None):
            problems.append(f"'{name}' is a{'n array of' if getattr(v, 'dimensions', None) else ''} {fmi_type(md, v)} "
                            f"{v.causality}, not a {_types(md, types)} {causality}")
    return problems


def check_press(path, kind: str = "press") -> None:
    """Raise `FMUError` with one line naming what keeps a press FMU from the fused path's contract."""
    md = describe(path)
    problems = press_problems(md)
    if problems:
        hint = (" (it looks like a button FMU: give it with --button-fmu)"
                if not button_problems(md) else "")
        raise FMUError(f"{Path(path).name} is not a press model{hint}: " + "; ".join(problems[:6])
                       + (f"; and {len(problems) - 6} more" if len(problems) > 6 else "")
                       + "; extend NeuroMechanic.Examples.BaseClasses.PartialPress (fmus/README.md)")
    variables = {v.name: v for v in md.modelVariables}
    ranges = [p for name in PRESS_REQUIRED if name in variables for p in _range_problems(variables[name])]
    if ranges:  # checked here, not in press_problems, which tells a press model from a button
        raise FMUError(f"{Path(path).name}: " + "; ".join(ranges))
    if kind == "midair" and "s_ref" not in {v.name for v in md.modelVariables}:
        raise FMUError(f"{Path(path).name}: a mid-air press model needs the parameter 's_ref' (the plane's "
                       f"reference height), as NeuroMechanic.Examples.MidAirPress has")


def check_button(md_or_path, label: str | None = None) -> None:
    """Raise `FMUError` with one line naming every contract problem of a button FMU."""
    md = describe(md_or_path) if isinstance(md_or_path, (str, bytes)) or hasattr(md_or_path, "__fspath__") else md_or_path
    problems = button_problems(md)
    if problems:
        where = label or getattr(md, "modelName", "button")
        hint = _press_hint(md)
        raise FMUError(f"{where} does not meet the button contract{hint}: " + one_line(problems))


def _press_hint(md) -> str:
    """' (it is a whole press model: ...)' for an FMU that meets the press contract, else ''."""
    return (" (it is a whole press model, finger and muscles included: give it with --press-fmu)"
            if not press_problems(md) else "")


def one_line(problems: list[str]) -> str:
    """`button_problems` for one line: the variables it lacks named together (the full
    sentences, with each variable's meaning, are `check-button`'s lines), the rest as they are."""
    lacks: dict[str, list[str]] = {}
    rest = []
    for p in problems:
        m = re.match(r"it lacks the (input|output|parameter) '([^']+)' ", p)
        if m:
            lacks.setdefault(m[1], []).append(m[2])
        else:
            rest.append(p)
    if sum(map(len, lacks.values())) < 2:
        return "; ".join(problems)
    groups = [f"the {kind}{'s' if len(names) > 1 else ''} {', '.join(names)}" for kind, names in lacks.items()]
    head = ("it lacks " + (", ".join(groups[:-1]) + " and " if len(groups) > 1 else "") + groups[-1]
            + " (declare each as the contract's table in fmus/README.md says and re-export)")
    return "; ".join([head, *rest])


# ------------------------------------------------------------------------------ the press test

#: The exercise press: agonist excitation (onset s, level, duration s) from rest, within one
#: press window. Its peak active force, ~5.4 N against a key switch and ~3.6 N through air,
#: bottoms out a key switch and carries the finger past a mid-air plane 3 cm below the start.
EXERCISE_PULSE = (0.1, 0.5, 0.3)
EXERCISE_WINDOW = 1.0  # s, the protocol's press window (neural.WINDOW)
_REST_TOL = 5e-4  # m, how far from 0 the cap top may rest (or rise while pressed)
_NO_SURFACE = -0.05  # m, a cap resting below this is a button without a surface
COARSE_STEP = 1e-3  # s, the longer communication step the exercise press is also made at
COARSE_TOL = 5e-5  # m, how close to the 0.1 ms press it must stay to be advised


@dataclass(frozen=True)
class PressCheck:
    """What one exercise press of a button FMU showed (`exercise_button`)."""

    problems: list[str]
    activated_at: float | None  # s, x_b first reaches x_make
    released_at: float | None  # s, x_b then falls to x_break
    x_b_rest: float
    x_b_peak: float
    cap_rest: float  # m, s_cap at t = 0
    cap_travel: float  # m, how far the cap went down from rest while pressed
    peak_contact_force: float  # N
    peak_muscle_force: float  # N, the agonist's peak active force
    #: the problems that make any trained result meaningless (the press failed, the cap rests
    #: away from 0 or rises when pushed, the button is active at rest); the others (no make,
    #: no release within the window) may be a button heavier or slower than the exercise
    blocking: list[str] = field(default_factory=list)
    #: m, how far the finger of the same press at COARSE_STEP strays from the press at the
    #: default 0.1 ms (inf: it failed or became unstable; nan: not measured)
    coarse_step_error: float = math.nan

    @property
    def coarse_step_ok(self) -> bool:
        """The button may be trained at COARSE_STEP (`--set h_coupled=0.001`): its press stays
        within COARSE_TOL of the 0.1 ms press (DESIGN.md §6: buttons without a light cap)."""
        return self.coarse_step_error <= COARSE_TOL

    def step_advice(self) -> str:
        """One line on the communication step this button needs."""
        if math.isnan(self.coarse_step_error):
            return ""
        if self.coarse_step_ok:
            return (f"communication step: at {COARSE_STEP * 1e3:g} ms the exercise press stays within "
                    f"{self.coarse_step_error * 1e3:.3f} mm of the 0.1 ms one, so '--set h_coupled={COARSE_STEP:g}' "
                    f"makes each press about twice as fast (1.6-2.4x for the shipped buttons, bench/bench_press.py)")
        off = ("fails" if math.isinf(self.coarse_step_error) else
               f"strays {self.coarse_step_error * 1e3:.2f} mm from the 0.1 ms one")
        return (f"communication step: keep the default 0.1 ms (at {COARSE_STEP * 1e3:g} ms the exercise press "
                f"{off}; a light cap on the pulp needs short steps)")

    def summary(self) -> str:
        """One line: the press as a user would describe it."""
        if self.activated_at is None:
            return "not activated by the exercise press"
        rel = (f"releases at {self.released_at:.3f} s" if self.released_at is not None
               else "does not release")
        surface = (f"cap travel {self.cap_travel * 1e3:.2f} mm, peak contact force {self.peak_contact_force:.2f} N"
                   if self.cap_rest > _NO_SURFACE else "no surface (no contact)")
        return (f"pressed by the shipped finger (agonist up to {self.peak_muscle_force:.1f} N): activates at "
                f"{self.activated_at:.3f} s, {rel}; {surface}")


def _rest_problem(path) -> str | None:
    """The cap's rest position (s_cap after initialization, in the contract's metres), if it is
    neither at 0 nor below a surface-less button's -5 cm: the exercise press, which starts the
    finger at 0, would strike or pull the cap, so the check says so before pressing."""
    from .fmi import Slave

    try:
        with Slave(path, "rest") as b:
            b.start()
            value = float(b.get(b.port(["s_cap"]))[0])
            factor, offset = unit_conversions(b.md).get("s_cap", (1.0, 0.0))
    except FMUError:
        return None  # the press below reports it, in its own words
    cap0 = factor * value + offset
    if cap0 > _NO_SURFACE and abs(cap0) > _REST_TOL:
        return (f"at rest s_cap = {cap0 * 1e3:.2f} mm: the contract puts the cap top at 0 at rest (or below "
                f"{-_NO_SURFACE * 100:.0f} cm for a button without a surface); shift s_cap")
    return None


def exercise_button(path, *, fmu_dir=None, push: float | None = None, me_step: float | None = None,
                    interpolate: bool = True, parameters: dict | None = None) -> PressCheck:
    """Press a button FMU that meets the contract's table with the shipped finger and muscles
    (the separate-FMU path, 0.1 ms steps, one whole 1 s press window, finger starting on the
    cap top) and list what the table cannot show: the cap at rest at 0 and moving down when
    pushed; x_b below x_make at rest, reaching it when pressed, back below x_break after the
    finger lets go; every step finite. A failing step is one problem line. The same press is
    then made at COARSE_STEP too, for `coarse_step_error`. ``me_step``: the RK4 step of a
    Model Exchange button (default fmi.ME_STEP); ``interpolate``: the finger's inputs
    interpolated within each step (`CoupledPress.run`; Settings.interpolate_inputs);
    ``parameters``: set before the press as a training sets them (`CoupledPress.run`: the
    composite model's names, e.g. x_make or finger.c_f), so the check presses what trains."""
    import numpy as np

    from .cosim import CoupledPress
    from .paths import ensure_fmus
    from .sensing import ActivationDetector

    d = Path(fmu_dir) if fmu_dir else ensure_fmus(progress=lambda s: None)
    n = int(round(EXERCISE_WINDOW / 1e-3))
    t_u = np.arange(n) * 1e-3
    onset, level, duration = EXERCISE_PULSE
    if push is not None:  # a heavier button: a stronger exercise (agonist excitation 0..1)
        if not (isinstance(push, (int, float)) and 0 < push <= 1):
            raise ValueError(f"push = {push!r}: give the agonist excitation, above 0 and at most 1")
        level = float(push)
    u_ag = np.where((t_u >= onset) & (t_u < onset + duration), level, 0.0)
    rest = _rest_problem(path)  # a cap far from 0 would throw the finger (and fail in the finger or muscles)
    if rest:
        return PressCheck([rest], None, None, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan,
                          blocking=[rest])
    sim = None
    try:
        sim = CoupledPress(d / "Finger.fmu", d / "HillMuscle.fmu", path, me_step=me_step)
        switch = sim.x_b_type == "Boolean"  # a contact: say closed / open, not thresholds
        # the master sets a button's s_finger_start to the start height, here 0 (on the cap)
        out = sim.run(0.0, u_ag, np.zeros(n), duration=EXERCISE_WINDOW, dt_neural=1e-3, h=1e-4, record_every=10,
                      interpolate=interpolate, parameters=parameters)
        try:
            coarse = sim.run(0.0, u_ag, np.zeros(n), duration=EXERCISE_WINDOW, dt_neural=1e-3, h=COARSE_STEP,
                             record_every=max(1, round(1e-3 / COARSE_STEP)), interpolate=interpolate,
                             parameters=parameters)
            m = min(len(coarse["t"]), len(out["t"]))
            coarse_error = float(np.max(np.abs(coarse["s_finger"][:m] - out["s_finger"][:m])))
        except FMUError:  # unstable at the longer step: not a contract problem
            coarse_error = math.inf
        reset_failure = sim.button.reset_failure  # the second press above reset the instance
        reset_call, fmi_version = sim.button.FN["reset"], sim.button.md.fmiVersion
    except FMUError as exc:
        text = str(exc)
        # before the press (the contract, the binary, the instantiation): the error says what to do
        blame = "" if sim is None or text.startswith(f"{sim.button.name} ") else (
            "; the shipped finger and muscles press every shipped button, so a failure in them points at what "
            "the button feeds them, s_cap and v_cap")
        failed = [text if sim is None else f"pressing it failed: {text} (fix the model: it must run a whole "
                                            f"press{blame})"]
        return PressCheck(failed, None, None, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan,
                          blocking=failed)
    finally:
        if sim is not None:
            sim.close()
    t, x_b, s_cap, f_c = out["t"], out["x_b"], out["s_cap"], out["f_contact"]
    x_make, x_break = out["x_make"], out["x_break"]
    cap0 = float(s_cap[0])
    surface = cap0 > _NO_SURFACE
    contact = f_c > 0
    travel = float(cap0 - s_cap[contact].min()) if surface and contact.any() else 0.0
    rise = float(s_cap[contact].max() - cap0) if surface and contact.any() else 0.0
    events = ActivationDetector(x_make, x_break).events(t, x_b)
    act, rel = (events[0] if events else (None, None))
    check = dict(activated_at=act, released_at=rel, x_b_rest=float(x_b[0]), x_b_peak=float(x_b.max()),
                 cap_rest=cap0, cap_travel=travel, peak_contact_force=float(f_c.max()),
                 peak_muscle_force=float(out["fc_ag"].max()), coarse_step_error=coarse_error)
    problems = []
    if surface and abs(cap0) > _REST_TOL:
        problems.append(f"at rest s_cap = {cap0 * 1e3:.2f} mm: the contract puts the cap top at 0 at rest "
                        f"(or below {-_NO_SURFACE * 100:.0f} cm for a button without a surface); shift s_cap")
    if x_b[0] >= x_make:
        problems.append("at rest the contact x_b is already closed (true): it would be active before any press; "
                        "check the contact's condition" if switch else
                        f"at rest x_b = {x_b[0]:.4g} already reaches x_make = {x_make:.4g}: it would be active "
                        f"before any press; check the sign and offset of x_b")
        return PressCheck(problems, **check, blocking=list(problems))
    if rise > _REST_TOL:
        problems.append(f"s_cap rises {rise * 1e3:.2f} mm while the finger pushes it: the axis is up, so a "
                        f"pressed cap must move to negative s_cap")
    blocking = list(problems)
    if reset_failure:  # FMI requires fmi2Reset / fmi3Reset; the master copes, at an instantiation a press
        problems.append(f"{reset_call} fails ({reset_failure}); FMI {fmi_version} requires it, so the master "
                        f"creates the button's instance again before every press instead (slower): fix the "
                        f"exporter's reset if you can")
    pushed = (f"pushed by the shipped finger (agonist up to {check['peak_muscle_force']:.1f} N, contact "
              f"force up to {check['peak_contact_force']:.1f} N, cap travel {travel * 1e3:.2f} mm)")
    if act is None and switch:
        problems.append(f"{pushed}, the contact x_b never closes: check the travel at which it closes and the "
                        f"sign of the travel it tests (or, for a heavier button, press harder with --push up to 1)")
    elif act is None:
        problems.append(f"{pushed}, x_b reaches only {x_b.max():.4g}, "
                        f"below x_make = {x_make:.4g}: check x_make and the sign and unit of x_b (or, for a "
                        f"heavier button, press harder with --push up to 1)")
    elif rel is None:
        problems.append(f"the contact x_b is still closed at {t[-1]:.1f} s" if switch else
                        f"x_b is still {x_b[-1]:.4g} at {t[-1]:.1f} s, above x_break = {x_break:.4g}")
        problems[-1] += (f", although the finger stopped pushing at {onset + duration:.1f} s: the button never "
                         f"releases; " + ("check the contact's condition" if switch else
                                          "check x_break and the release branch"))
    return PressCheck(problems, **check, blocking=blocking)


__all__ = ["REQUIRED", "OPTIONAL", "PRESS_REQUIRED", "PressCheck", "button_notes", "button_problems", "check_button",
           "check_button_file", "check_press", "exercise_button", "press_problems", "unit_conversions", "x_b_type"]
