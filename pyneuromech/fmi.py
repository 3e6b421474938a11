"""A thin, typed layer over fmpy's FMI 2.0 and FMI 3.0 calls.

`Slave` opens one FMU instance (any FMI 2.0 or 3.0 CS FMU, ours or a third party's; an FMI
3.0 one is a `Slave3`, a Model Exchange one without a co-simulation interface a `SlaveME` or
`SlaveME3`, which `Slave(path)` returns by the FMU's fmiVersion and interfaces), maps
variable names to value references, and offers `Port`s: preallocated ctypes arrays for the
set/get batches of a co-simulation loop (about 4 us per call instead of 7 us through fmpy's
list-based helpers). Every failure is raised as `FMUError` with a one-line message naming
the FMU and what to do; the FMU's own log lines are kept in `Slave.log`.

FMI 3.0's types are read under their FMI 2.0 names (`describe`): Float64 is Real and Int32 is
Integer, so the contract and the parameter tables speak one language; the other FMI 3.0
types (Float32, Int8 .. UInt64, Binary, Clock) keep their names and are refused where a
value has to pass (`fmi_type` gives a variable's name as its FMU declares it).
"""
from __future__ import annotations

import ctypes
import math
import os
import platform
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.model_description import ValidationError
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy import calloc, free

from .paths import TMP_ENV

#: FMI 3.0 types read under their FMI 2.0 names (describe)
_AS_FMI2 = {"Float64": "Real", "Int32": "Integer"}
_AS_FMI3 = {v: k for k, v in _AS_FMI2.items()}
_EXPORT = "re-export it as FMI 2.0 or 3.0 (co-simulation or model exchange)"

__all__ = ["FMUError", "Slave", "Slave3", "SlaveME", "SlaveME3", "Port", "model_exchange_only", "binary_problem", "describe", "fmi2_names", "fmi_version", "fmi_type",
           "fmi_type_names", "unlisted_states_problem"]


class FMUError(RuntimeError):
    """An FMU could not be opened, does not conform, or failed during a simulation.

    `problems` holds the individual problems when there are several (e.g. every schema
    violation of a modelDescription.xml); `str()` is always one line.
    """

    def __init__(self, message: str, problems: list[str] | None = None):
        super().__init__(_one_line(message))
        self.problems = list(problems or [])


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


_EXTRACTED: dict[tuple[str, float], str] = {}
#: Where FMUs are extracted, one folder per process (a forked worker makes its own).
_TMP_ROOTS: dict[int, str] = {}


def _cleanup(pid: int) -> None:
    """Remove the extraction folder of process `pid`, only from that process (a forked child
    inherits the registrations, and the parent's folder outlives it)."""
    if os.getpid() == pid and pid in _TMP_ROOTS:
        shutil.rmtree(_TMP_ROOTS.pop(pid), ignore_errors=True)


def _tmp_root() -> str:
    pid = os.getpid()
    if pid not in _TMP_ROOTS:
        given = os.environ.get(TMP_ENV)
        if given and os.path.isdir(given):
            _TMP_ROOTS[pid] = tempfile.mkdtemp(prefix=f"{pid}-", dir=given)
        else:
            _TMP_ROOTS[pid] = tempfile.mkdtemp(prefix="pyneuromech-fmus-")
        # multiprocessing's finalizers run at a normal interpreter exit (it registers them with
        # atexit) and in a worker, which ends in os._exit where atexit never runs
        import multiprocessing.util

        multiprocessing.util.Finalize(None, _cleanup, args=(pid,), exitpriority=0)
    return _TMP_ROOTS[pid]


def _unzipped(path: Path, private: bool = False) -> str:
    """Extract an FMU once per process (keyed by path and mtime; a forked worker reuses what
    its parent extracted, which stays until the parent ends); ``private``: a new extraction
    of its own (for an FMU that can be instantiated only once per process: each instance then
    loads its own copy of the library, with its own global state)."""
    if private:
        target = tempfile.mkdtemp(dir=_tmp_root())
        try:
            return extract(str(path), unzipdir=target)
        except Exception as exc:
            raise FMUError(f"{path}: cannot extract the FMU ({_one_line(exc)}); re-export it") from None
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _EXTRACTED or not os.path.isdir(_EXTRACTED[key]):
        target = tempfile.mkdtemp(dir=_tmp_root())
        try:
            _EXTRACTED[key] = extract(str(path), unzipdir=target)
        except Exception as exc:
            raise FMUError(f"{path}: cannot extract the FMU ({_one_line(exc)}); re-export it") from None
    return _EXTRACTED[key]


def _raw_root(path: Path) -> ET.Element:
    """The root element of modelDescription.xml, after the checks no schema can make."""
    if path.is_dir():
        raise FMUError(f"{path}: a directory, not an .fmu file; pass the zipped .fmu")
    if not path.is_file():
        raise FMUError(f"{path}: no such FMU file; run 'pyneuromech build-fmus' or check the path")
    if not zipfile.is_zipfile(path):
        raise FMUError(f"{path}: not an FMU (not a zip archive); pass a .fmu exported as FMI 2.0 or 3.0 "
                       f"co-simulation")
    try:
        with zipfile.ZipFile(path) as zf:
            if "modelDescription.xml" not in zf.namelist():
                raise FMUError(f"{path}: not an FMU (the archive has no modelDescription.xml at its top level); "
                               f"{_EXPORT}")
            data = zf.read("modelDescription.xml")
    except (zipfile.BadZipFile, OSError, RuntimeError) as exc:
        if isinstance(exc, FMUError):
            raise
        raise FMUError(f"{path}: the FMU archive is damaged ({_one_line(exc)}); re-export it") from None
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise FMUError(f"{path}: modelDescription.xml is not well-formed XML ({exc}); re-export the FMU") from None
    if root.tag != "fmiModelDescription":
        raise FMUError(f"{path}: modelDescription.xml has the root element <{root.tag}>, not "
                       f"<fmiModelDescription>; re-export the FMU")
    version = root.get("fmiVersion")
    if version not in ("2.0", "3.0"):
        raise FMUError(f"{path}: FMI version {version or '(none)'}, pyneuromech takes FMI 2.0 and 3.0; {_EXPORT}")
    written = _written_as(root)
    if written not in (None, version):  # else the other version's schema gives a dozen lines for one mistake
        raise FMUError(f"{path}: modelDescription.xml says fmiVersion=\"{version}\" but is written in FMI "
                       f"{written}'s form ({_FORMS[written]}); re-export the FMU as FMI 2.0 or as FMI 3.0 co-simulation, "
                       f"not a mix of the two")
    return root


#: What an FMI 2.0 and an FMI 3.0 modelDescription.xml are told apart by
_FORMS = {"2.0": "a guid, ScalarVariable elements", "3.0": "an instantiationToken, Float64/Int32/... elements"}
_FMI3_VARIABLES = {"Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
                   "Boolean", "String", "Binary", "Enumeration", "Clock"}


def _written_as(root: ET.Element) -> str | None:
    """'2.0' or '3.0' by the form of the description (its GUID attribute and variable
    elements), whatever its fmiVersion says; None if it shows neither."""
    mv = root.find("ModelVariables")
    tags = {c.tag for c in mv} if mv is not None else set()
    two = root.get("guid") is not None or "ScalarVariable" in tags
    three = root.get("instantiationToken") is not None or bool(tags & _FMI3_VARIABLES)
    return "2.0" if two and not three else "3.0" if three and not two else None


def fmi_version(path: str | os.PathLike) -> str:
    """'2.0' or '3.0', from the FMU's modelDescription.xml (FMUError if it is neither)."""
    return _raw_root(Path(path)).get("fmiVersion")


def fmi_type(md, v) -> str:
    """A variable's type as its FMU declares it (Float64 for an FMI 3.0 Real, see `describe`)."""
    return fmi_type_names(md, [v.type])[0]


def fmi_type_names(md, types) -> list[str]:
    """FMI type names as `describe` reads them ('Real', 'Integer', ...) in the words of ``md``'s
    FMI version (FMI 3.0: 'Float64', 'Int32')."""
    if str(getattr(md, "fmiVersion", "")).startswith("3"):
        return [_AS_FMI3.get(t, t) for t in types]
    return list(types)


def _check_dimensions(path: Path, root: ET.Element) -> None:
    """An FMI 3.0 array whose <Dimension valueReference=...> names no variable, or one without a
    whole-number start (which fmpy reads as the array's size), in one line (fmpy fails on it
    with a bare KeyError or TypeError)."""
    variables = root.find("ModelVariables")
    if root.get("fmiVersion") != "3.0" or variables is None:
        return
    by_vr = {(v.get("valueReference") or "").strip(): v for v in variables}
    for v in variables:
        for d in v.findall("Dimension"):
            ref = d.get("valueReference")
            if d.get("start") is not None or ref is None:
                continue
            target = by_vr.get(ref.strip())
            start = None if target is None else (target.get("start") or "").strip()
            if target is None:
                why, fix = "which names no variable of the FMU", "declare the structural parameter it refers to"
            elif not start.isdigit():
                why = (f"but '{target.get('name')}' has " + (f"the start value '{start}', not a whole number"
                                                             if start else "no start value"))
                fix = f"give '{target.get('name')}' a whole-number start value"
            else:
                continue
            raise FMUError(f"{path}: invalid modelDescription.xml: the array '{v.get('name')}' takes its size from "
                           f"<Dimension valueReference=\"{ref}\">, {why}; {fix} (or give the Dimension a start) "
                           f"and re-export the FMU")


_UNDEFINED_UNIT = re.compile(r'The unit "([^"]*)" of variable "([^"]*)" \(line \d+\) is not defined\.?')


def undefined_units_in_one(problems: list[str]) -> list[str]:
    """fmpy's problems with its one line per variable whose unit the UnitDefinitions lack
    (an FMU exported without them has one for nearly every variable) as one line first."""
    units: dict[str, list[str]] = {}
    rest = []
    for p in problems:
        m = _UNDEFINED_UNIT.fullmatch(p.strip())
        if m:
            units.setdefault(m.group(1), []).append(m.group(2))
        else:
            rest.append(p)
    if not units:
        return problems
    n = sum(map(len, units.values()))

    def named(unit: str, names: list[str]) -> str:
        more = f" and {len(names) - 3} more" if len(names) > 3 else ""
        return f"'{unit}' ({', '.join(names[:3])}{more})"

    return [f"{n} variable{'s' if n > 1 else ''} name{'' if n > 1 else 's'} a unit the FMU's UnitDefinitions do "
            f"not define: {'; '.join(named(u, v) for u, v in units.items())}; FMI requires every unit a variable "
            f"names to be defined there: export the FMU with its unit definitions (or add a <Unit> for each to "
            f"modelDescription.xml's UnitDefinitions)"] + rest


def describe(path: str | os.PathLike, *, need_cosimulation: bool = True):
    """Read and check an FMU's modelDescription; raise `FMUError` if it is unusable.

    A Slave runs a co-simulation FMU, or a Model Exchange one (`SlaveME`, `SlaveME3`); with
    ``need_cosimulation=False`` an FMU with neither (scheduled execution only, or no
    interface) is read too (for checkers that report every problem at once).
    """
    path = Path(path)
    root = _raw_root(path)
    _check_dimensions(path, root)
    runnable = root.find("CoSimulation") is not None or root.find("ModelExchange") is not None
    if need_cosimulation and not runnable:
        kinds = " and ".join(k for k in ("ScheduledExecution",) if root.find(k) is not None)
        raise FMUError(f"{path}: no CoSimulation or ModelExchange interface "
                       f"({f'{kinds} interface only' if kinds else 'no interface'}); "
                       f"export it as an FMI {root.get('fmiVersion')} co-simulation or model exchange FMU")
    try:
        md = read_model_description(str(path))
    except ValidationError as exc:
        probs = undefined_units_in_one([_one_line(p) for p in exc.problems]) or ["schema validation failed"]
        more = f" and {len(probs) - 1} more" if len(probs) > 1 else ""
        raise FMUError(f"{path}: invalid modelDescription.xml ({probs[0]}{more}); re-export the FMU",
                       problems=probs) from None
    except Exception as exc:  # fmpy raises plain Exceptions for other problems
        first = _one_line(exc) or type(exc).__name__
        raise FMUError(f"{path}: invalid modelDescription.xml ({first}); re-export the FMU",
                       problems=[first]) from None
    return fmi2_names(md)


def fmi2_names(md):
    """``md`` (an fmpy ModelDescription) with FMI 3.0's Float64 and Int32 variables typed
    Real and Integer, as `describe` reads them; an FMI 2.0 one as it is."""
    if str(md.fmiVersion).startswith("3"):
        for v in md.modelVariables:
            v.type = _AS_FMI2.get(v.type, v.type)
    return md


def _library(version: str, identifier: str) -> tuple[str, str]:
    """(the archive member of an FMI ``version`` binary for this platform, the platform name)."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    plat = platform_tuple if str(version).startswith("3") else platform  # FMI 3.0: <arch>-<os>
    return f"binaries/{plat}/{identifier}{sharedLibraryExtension}", plat


def _functions(version: str, model_exchange: bool = False) -> list[str]:
    """The fmi2* / fmi3* functions fmpy binds when it loads a binary (every one must be there):
    a Model Exchange binary's (``model_exchange``) or a co-simulation one's."""
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    three = str(version).startswith("3")
    cls = (FMU3Model if model_exchange else FMU3Slave) if three else (FMU2Model if model_exchange else FMU2Slave)
    prefix = "fmi3" if three else "fmi2"
    return sorted(n for n in dir(cls) if n.startswith(prefix))


def model_exchange_only(md) -> bool:
    """An FMU (its model description) with a ModelExchange interface and no CoSimulation one:
    what `SlaveME` (FMI 2.0) and `SlaveME3` (FMI 3.0) run, integrating it themselves."""
    return md.coSimulation is None and md.modelExchange is not None


def unlisted_states_problem(md) -> str | None:
    """Why the master would integrate nothing of a Model Exchange FMU (``md``, run by `SlaveME` /
    `SlaveME3`), one line that says what to do, or None: its ModelStructure lists no state
    derivative (FMI 2.0 <Derivatives>, FMI 3.0 <ContinuousStateDerivative>), while its
    variables declare some, continuous variables with a ``derivative`` attribute naming a
    continuous local or output variable (a state). The master integrates as many states as
    are listed there (fmpy's numberOfContinuousStates), so none: the FMU never moves from its
    start values, without an error.

    Only a listing of none is refused. A partial one is left to the FMU: exporters may mark
    variables with a ``derivative`` attribute that are no states, and a runtime that counts
    its states refuses the wrong number itself (fmi2GetContinuousStates' nx)."""
    if not model_exchange_only(md) or md.derivatives:
        return None
    real = ("Real", "Float64", "Float32")  # describe() reads FMI 3.0's Float64 as Real

    def continuous(v) -> bool:
        return v is not None and v.type in real and v.variability == "continuous" and not getattr(v, "dimensions", None)

    marked = [d for d in md.modelVariables if continuous(d) and d.causality in ("local", "output")
              and continuous(d.derivative) and d.derivative.causality in ("local", "output")]
    if not marked:
        return None

    def names(vs) -> str:
        shown = ", ".join(v.name for v in vs[:3])
        return shown + (f" and {len(vs) - 3} more" if len(vs) > 3 else "")

    three = str(md.fmiVersion).startswith("3")
    where = "ModelStructure/ContinuousStateDerivative" if three else "ModelStructure/Derivatives"
    n = len(marked)
    return (f"it is a Model Exchange FMU whose {where} lists no state derivative, although {n} variable"
            f"{'s' if n > 1 else ''} ({names(marked)}) {'are derivatives' if n > 1 else 'is the derivative'} of "
            f"{names([d.derivative for d in marked])}: the master integrates only the states listed there, so "
            f"it would integrate none and they would keep their start values (a cap that never moves); list every "
            f"state derivative in {where} (a complete model structure in the exporter's settings) and re-export")


#: ELF e_machine codes of the processors an FMU binary is commonly built for
_ELF_MACHINES = {3: "x86 (i386)", 40: "ARM", 62: "x86_64", 183: "ARM aarch64", 243: "RISC-V", 8: "MIPS",
                 20: "PowerPC", 21: "PowerPC 64", 22: "IBM S/390"}


def _foreign_binary(lib_file: str) -> str | None:
    """What a binary that would not load is, when its ELF header says it is for another
    processor or word size than this machine's ("built for ARM aarch64 (64-bit); this machine
    is x86_64"), or not a shared library at all; None when the header is this machine's (the
    loader's own reason then says more)."""
    try:
        with open(lib_file, "rb") as fh:
            head = fh.read(20)
    except OSError:
        return None
    if head[:4] != b"\x7fELF":
        if head[:2] == b"MZ" or head[:4] in (b"\xcf\xfa\xed\xfe", b"\xce\xfa\xed\xfe"):  # PE, Mach-O
            return "a Windows or macOS binary, not a Linux shared library"
        return "not a shared library (no ELF header)"
    if len(head) < 20 or head[4] not in (1, 2) or head[5] not in (1, 2):
        return "not a shared library (a damaged ELF header)"
    machine = int.from_bytes(head[18:20], "little" if head[5] == 1 else "big")
    bits = 32 if head[4] == 1 else 64
    here = platform.machine() or "unknown"
    mine = {"x86_64": 62, "amd64": 62, "aarch64": 183, "arm64": 183, "i686": 3, "i386": 3}.get(here.lower())
    my_bits = 64 if sys.maxsize > 2 ** 32 else 32
    if (mine is not None and machine != mine) or bits != my_bits:
        arch = _ELF_MACHINES.get(machine, f"ELF machine {machine}")
        return f"built for {arch} ({bits}-bit); this machine is {here} ({my_bits}-bit)"
    return None


def binary_problem(path: str | os.PathLike, md, unzipdir: str | None = None) -> str | None:
    """Why the binary (co-simulation, else model exchange) of the FMU ``path`` (its model description ``md``) cannot
    be loaded here, one line that says what to do, or None: absent for this platform (FMI 3.0's
    folder is binaries/x86_64-linux, FMI 2.0's binaries/linux64), not loadable, a binary of the
    other FMI version, or lacking a function of its version (fmpy binds them all at load)."""
    path = Path(path)
    version = "3" if str(md.fmiVersion).startswith("3") else "2"
    me = model_exchange_only(md)  # the interface a Slave runs: co-simulation, else model exchange (SlaveME/3)
    interface = md.modelExchange if me else md.coSimulation
    if interface is None:
        return None
    member, plat = _library(version, interface.modelIdentifier)
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    sources = any(n.startswith("sources/") and n.endswith(".c") for n in names)
    rebuild = f"'fmpy compile {path.name}' rebuilds it from its sources" if sources else f"re-export it for {plat}"
    if member not in names:
        other_member, _ = _library(str(5 - int(version)), interface.modelIdentifier)
        there = (f"; {other_member} is there, in FMI {5 - int(version)}.0's folder: an FMI {version}.0 FMU "
                 f"keeps its binary in binaries/{plat}/" if other_member in names else "")
        if sources:
            return f"it has no binary for {plat} ({member}{there}): build it with 'fmpy compile {path.name}'"
        return f"it has no binary for {plat} ({member}{there}) and no C sources: re-export it for {plat}"
    lib_file = os.path.join(unzipdir if unzipdir is not None else _unzipped(path), *member.split("/"))
    try:
        lib = ctypes.CDLL(lib_file)
    except OSError as exc:
        other = _foreign_binary(lib_file)
        if other:
            return f"its binary {member} is {other}: {rebuild}"
        why = _one_line(exc).replace(lib_file + ": ", "").replace(lib_file, member)
        return f"its binary {member} cannot be loaded here ({why}): {rebuild}"
    try:
        missing = [n for n in _functions(version, me) if not hasattr(lib, n)]
        own, other = f"fmi{version}GetVersion", f"fmi{5 - int(version)}GetVersion"
        if own in missing and hasattr(lib, other):
            return (f"its binary {member} is an FMI {5 - int(version)}.0 binary (it exports {other}, not {own}), but "
                    f"its modelDescription.xml says fmiVersion=\"{version}.0\": re-export the FMU so that the two "
                    f"agree (as FMI 2.0 or 3.0 co-simulation)")
        if missing:
            more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
            return (f"its binary {member} does not export {', '.join(missing[:3])}{more}: an FMI {version}.0 binary "
                    f"must export every fmi{version} function of the standard, even one it does not support (which "
                    f"may just return fmi{version}Error); re-export it with all of them"
                    + (f", or {rebuild}" if sources else ""))
    finally:
        try:
            from fmpy import freeLibrary

            freeLibrary(lib._handle)
        except Exception:
            pass
    return None


def bound(var, attr: str) -> float | None:
    """A variable's declared min or max (fmpy keeps them as text), None if absent or not a number."""
    v = getattr(var, attr, None)
    try:
        return None if v is None else float(v)
    except (TypeError, ValueError):
        return None


def enumeration_items(var) -> dict[int, str]:
    """An Enumeration variable's items by value ({1: 'linear', 2: 'stiffening'}), from its
    declared type (FMI 2.0 Enumeration / FMI 3.0 EnumerationType); {} for any other."""
    items = getattr(getattr(var, "declaredType", None), "items", None) or []
    out = {}
    for it in items:
        try:
            out[int(it.value)] = it.name or str(it.value)
        except (TypeError, ValueError):
            continue
    return out


def refusal(value: float, typ: str, lo: float | None, hi: float | None, items: dict[int, str] | None = None) -> str:
    """Why ``value`` will not do for a parameter of FMI type ``typ`` declared within [lo, hi]
    ('is not a whole number', 'lies below its minimum 0', ...) or, for an Enumeration, with
    the ``items`` {value: name}, else ''."""
    if typ in ("Integer", "Enumeration") and not float(value).is_integer():
        return "is not a whole number"
    if typ == "Enumeration" and items and int(value) not in items:
        return "is no item of its enumeration (" + ", ".join(f"{k} = {n}" for k, n in sorted(items.items())) + ")"
    if typ == "Boolean" and value not in (0, 1):
        return "is not 0 or 1 (false or true)"
    if lo is not None and value < lo:
        return f"lies below its minimum {lo:g}"
    if hi is not None and value > hi:
        return f"lies above its maximum {hi:g}"
    return ""


@dataclass
class Port:
    """Preallocated value references and values for a batch of `fmi2SetReal`/`fmi2GetReal`.

    `Slave.get` returns a numpy view of the port's buffer: the next `get` on the same port
    overwrites it, so copy it to keep it.
    """

    names: tuple[str, ...]
    _vr: ctypes.Array
    _val: ctypes.Array
    _n: int
    _view: np.ndarray

    @classmethod
    def make(cls, names: list[str], vrs: list[int], extra: int = 0) -> "Port":
        """``extra``: room after the values for as many more, which another call fills in
        (a button's Integer or Boolean x_b after its Real outputs, `TypedPort`)."""
        n = len(names)
        val = (fmi2Real * (n + extra))()
        view = np.ctypeslib.as_array(val) if n + extra else np.zeros(0)
        return cls(tuple(names), (fmi2ValueReference * n)(*vrs), val, n, view)


@dataclass
class TypedPort:
    """Value references and values for a batch of `fmi2GetInteger` or `fmi2GetBoolean`
    (outputs of one type; both are C ints)."""

    names: tuple[str, ...]
    type: str  # "Integer" or "Boolean"
    _vr: ctypes.Array
    _val: ctypes.Array
    _n: int

    def values(self) -> list[float]:
        """The values the last get left, as numbers (a Boolean as 1.0 or 0.0)."""
        if self.type == "Boolean":
            return [1.0 if self._val[i] else 0.0 for i in range(self._n)]
        return [float(self._val[i]) for i in range(self._n)]


@dataclass
class DerivativePort:
    """Preallocated value references, orders and values for a batch of
    `fmi2SetRealInputDerivatives` (input interpolation, FMI 2.0 co-simulation section 4.2.1):
    ``names[i]``'s derivative of order ``orders[i]`` (a name may appear once per order)."""

    names: tuple[str, ...]
    orders: tuple[int, ...]
    _vr: ctypes.Array
    _order: ctypes.Array
    _val: ctypes.Array
    _n: int


_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class RawCalls(NamedTuple):
    """Bare ctypes calls of one FMU instance (`Slave.raw_calls`); each returns an fmi2Status."""

    component: object
    set_real: Callable
    do_step: Callable
    get_real: Callable


class Slave:
    """One instance of an FMI 2.0 co-simulation FMU, reused across runs: call `start()` again.

    ``Slave(path)`` of an FMI 3.0 FMU is a `Slave3`: the same methods over the FMI 3.0 calls.
    Each Slave owns its callbacks (logger, memory functions) and keeps them alive for the
    life of the instance; fmpy's logger proxy is not used because it keeps one logger per
    process (every instance would log into the last one created, and into freed memory once
    that one is gone). Messages are the ones the FMU passes to the logger: FMUs that send
    printf-style templates with arguments are logged as templates.
    """

    #: the FMI functions by role, as errors name them
    FN = {"instantiate": "fmi2Instantiate", "set": "fmi2SetReal", "get": "fmi2GetReal", "step": "fmi2DoStep",
          "reset": "fmi2Reset", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean",
          "enter": "fmi2EnterInitializationMode", "exit": "fmi2ExitInitializationMode",
          "derivatives": "fmi2SetRealInputDerivatives"}
    REAL = "Real"
    TOKEN = "GUID"  # the modelDescription attribute the binary checks at instantiation

    def __new__(cls, path: str | os.PathLike, *args, **kwargs):
        if cls is Slave:
            root = _raw_root(Path(path))
            me = root.find("CoSimulation") is None and root.find("ModelExchange") is not None
            if root.get("fmiVersion") == "3.0":
                cls = SlaveME3 if me else Slave3
            elif me:
                cls = SlaveME
        return super().__new__(cls)

    def __init__(self, path: str | os.PathLike, instance_name: str | None = None, *, logging_on: bool = False):
        self.path = Path(path)
        self.md = self._describe()
        self.name = instance_name or self._interface().modelIdentifier
        self.records: list[tuple[int, str, str]] = []  # (status, category, message)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self._vr = {v.name: v.valueReference for v in self.md.modelVariables if v.type == "Real"}
        #: parameters of the other FMI types, set with fmi2SetInteger / fmi2SetBoolean (name -> (type, vr))
        self._typed = {v.name: (v.type, v.valueReference) for v in self.md.modelVariables
                       if v.type in ("Integer", "Enumeration", "Boolean") and v.causality == "parameter"}
        self._fmu = None
        self._dirty = False
        self._logging_on = logging_on
        #: why fmi2Reset failed, if it did: the instance is then created again before each run
        #: (FMI 2.0 requires fmi2Reset; some exporters' FMUs fail it)
        self.reset_failure: str | None = None
        # canBeInstantiatedOnlyOncePerProcess (e.g. an exporter's solver in global variables):
        # a master that runs a second instance, or re-creates one while another lives (the
        # check press beside the training's), gives each its own copy of the binary
        once = bool(getattr(self._interface(), "canBeInstantiatedOnlyOncePerProcess", False))
        unzipdir = _unzipped(self.path, private=once)
        self._private_dir = unzipdir if once else None
        cwd = os.getcwd()
        try:
            self._fmu = self._load(unzipdir)
        except Exception as exc:
            os.chdir(cwd)  # fmpy changes into the binary's folder and stays there if loading fails
            try:
                why = binary_problem(self.path, self.md, unzipdir)
            except Exception:
                why = None
            self._free_library()  # its private extraction, if any
            if why:
                raise FMUError(f"{self.path}: {why}") from None
            raise FMUError(f"{self.path}: cannot load its binary for {self._platform()} "
                           f"({_one_line(str(exc).replace(unzipdir + os.sep, ''))}); rebuild it for this platform "
                           f"('fmpy compile {self.path.name}' if it ships sources)") from None
        self._callbacks = self._make_callbacks()
        try:
            self._call(self.FN["instantiate"], self._instantiate,
                       hint=f"check that the FMU is intact (its {self.TOKEN} must match its binary's) and re-export it")
        except FMUError:
            self._free_library()
            raise

    # -- what differs between FMI 2.0 and 3.0 (Slave3 overrides these) ----------------------
    def _describe(self):
        return describe(self.path)

    def _interface(self):
        """The modelDescription's interface element this Slave runs (CoSimulation)."""
        return self.md.coSimulation

    def _platform(self) -> str:
        """The platform folder of this FMU's FMI version (binaries/<it>/)."""
        return _library(self.md.fmiVersion, "")[1]

    def _load(self, unzipdir: str):
        return FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _instantiate(self) -> None:
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=self._logging_on)

    def _free_instance(self) -> None:
        self._fmu.fmi2FreeInstance(self._fmu.component)

    def _terminate(self) -> None:
        self._fmu.fmi2Terminate(self._fmu.component)

    def _setup(self, start_time: float) -> None:
        """Up to initialization mode: fmi2SetupExperiment (parameters are set after it)."""
        self._call("fmi2SetupExperiment", lambda: self._fmu.setupExperiment(startTime=start_time))

    def _enter(self, start_time: float) -> None:  # noqa: ARG002 (FMI 3.0 takes it here)
        self._call(self.FN["enter"], self._fmu.enterInitializationMode, hint="check the parameter values")

    def _set_typed(self, typ: str, vrs: list[int], values: list[int]) -> None:
        if typ in ("Integer", "Enumeration"):
            self._fmu.setInteger(vrs, values)
        else:
            self._fmu.setBoolean(vrs, [bool(x) for x in values])

    def _set_real(self, port: "Port") -> int:
        return self._fmu.fmi2SetReal(self._fmu.component, port._vr, port._n, port._val)

    def _get_real(self, port: "Port") -> int:
        return self._fmu.fmi2GetReal(self._fmu.component, port._vr, port._n, port._val)

    def _get_typed(self, port: "TypedPort") -> int:
        return getattr(self._fmu, f"fmi2Get{port.type}")(self._fmu.component, port._vr, port._n, port._val)

    def _step(self, t: float, h: float) -> None:
        self._fmu.fmi2DoStep(self._fmu.component, t, h, 1)

    @property
    def log(self) -> list[str]:
        """The FMU's log messages, oldest first (the last few hundred)."""
        return [m for _, _, m in self.records]

    def _record(self, status, category, message) -> None:
        """Keep one message the FMU logged; never raises into C (not even a second Ctrl-C)."""
        try:
            text = message.decode("utf-8", "replace") if message else ""
            # FMI 2.0 messages reach the logger as format strings: our runtime escapes '%'
            self.records.append((int(status), category.decode("utf-8", "replace") if category else "",
                                 _one_line(text.replace("%%", "%"))))
            if len(self.records) > 400:
                del self.records[:200]
        except BaseException:
            pass

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        record = self._record

        def logger(env, instance, status, category, message):  # noqa: ARG001
            record(status, category, message)

        # every ctypes object the FMU may call back into is kept on the instance
        self._logger_fn = fmi2CallbackLoggerTYPE(logger)
        self._alloc_fn = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._free_fn = fmi2CallbackFreeMemoryTYPE(free)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger_fn
        cb.allocateMemory = self._alloc_fn
        cb.freeMemory = self._free_fn
        return cb

    def _why(self, n_before: int, exc: BaseException | None, status_code: int | None = None) -> str:
        """' with status 3 (error): <the FMU's last message since n_before>' for a failed call."""
        new = self.records[n_before:] if n_before <= len(self.records) else self.records
        said = [m for s, _, m in new if s >= 2 and m] or [m for _, _, m in new if m]
        status = ""
        if isinstance(exc, FMICallException):
            status_code = exc.status
        if status_code is not None:
            status = f" with status {status_code} ({_STATUS[status_code] if 0 <= status_code < 6 else 'illegal'})"
        elif exc is not None:
            status = f" ({_one_line(exc)})"
        return status + (f": {said[-1].rstrip('.')}" if said else " (the FMU logged no message)")

    def _failure(self, what: str, n_before: int, exc: BaseException | None, hint: str,
                 status_code: int | None = None) -> FMUError:
        return FMUError(f"{self.name} ({self.path.name}): {what} failed{self._why(n_before, exc, status_code)}; {hint}")

    def _closed(self, what: str) -> FMUError:
        return FMUError(f"{self.name} ({self.path.name}): {what} on a closed instance; create a new Slave")

    def _call(self, what: str, fn, hint: str = "check the inputs and parameters, then start() again"):
        if self._fmu is None or (self._fmu.component is None and what != self.FN["instantiate"]):
            raise self._closed(what)
        n = len(self.records)
        try:
            return fn()
        except FMUError:
            raise
        except Exception as exc:
            raise self._failure(what, n, exc, hint) from None

    # -- the bare calls of a master's inner loop ----------------------------------------------
    def raw_calls(self) -> RawCalls:
        """This instance's fmi2SetReal, fmi2DoStep and fmi2GetReal as bare ctypes functions.

        Each returns the fmi2Status as an int (0 ok, 1 warning, 2 or more a failure) instead
        of raising; a loop that gets a failure raises `failed(...)`, the error `set`,
        `do_step` and `get` would have raised. Measured: 1.15-1.2x faster fused presses and
        1.8-2.6x faster coupled ones than through those methods (bench/lean_loops.py), bit
        for bit the same results.
        """
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_calls()")
        return RawCalls(self._fmu.component, self._raw("fmi2SetReal"), self._raw("fmi2DoStep"),
                        self._raw("fmi2GetReal"))

    def use_adapters(self, lib) -> None:
        """FMI 3.0 only (`Slave3.use_adapters`): nothing to adapt for FMI 2.0."""

    @property
    def interpolates_inputs(self) -> bool:
        """The FMU takes the time derivatives of its inputs for a step (FMI 2.0 co-simulation's
        canInterpolateInputs, fmi2SetRealInputDerivatives); FMI 3.0 has no such call and a Model
        Exchange FMU is given its inputs at each time by its importer."""
        return bool(getattr(self._interface(), "canInterpolateInputs", False))

    def derivative_port(self, names: list[str], orders: list[int]) -> DerivativePort:
        """A batch of input derivatives, set with `raw_set_input_derivatives` (inputs only)."""
        bad = [n for n in names if n not in self.variables or self.variables[n].causality != "input"]
        if bad or len(names) != len(orders) or not all(int(k) >= 1 for k in orders):
            raise FMUError(f"{self.name} ({self.path.name}): derivatives of {bad or list(names)} at orders "
                           f"{list(orders)}: only inputs, at orders 1 and above")
        n = len(names)
        return DerivativePort(tuple(names), tuple(int(k) for k in orders),
                              (fmi2ValueReference * n)(*[self.vr(x) for x in names]),
                              (ctypes.c_int * n)(*[int(k) for k in orders]), (fmi2Real * n)(), n)

    def raw_set_input_derivatives(self) -> Callable:
        """This instance's bare fmi2SetRealInputDerivatives (see `raw_calls`); only of an FMU
        that `interpolates_inputs`."""
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_set_input_derivatives()")
        if not self.interpolates_inputs:
            raise FMUError(f"{self.name} ({self.path.name}): does not interpolate its inputs "
                           f"(canInterpolateInputs is not true)")
        return self._raw(self.FN["derivatives"])

    def _raw(self, name: str) -> Callable:
        """The ctypes function fmpy loaded for ``name``, with its argtypes and restype."""
        fns = getattr(self._fmu, "_functions", None) or {}
        return fns.get(name) or getattr(self._fmu.dll, name)

    def failed(self, call: str, status: int | None, n_before: int, *, port: Port | None = None,
               t: float = 0.0, h: float = 0.0, exc: BaseException | None = None) -> FMUError:
        """The FMUError of a failed `call` ('set', 'step' or 'get'): one wording for the Slave
        methods (which pass the exception fmpy raised) and for bare calls (which pass the
        returned `status`); n_before = len(records) before the call or loop (the FMU's
        messages since then are searched)."""
        if call == "set":
            return self._failure(f"{self.FN['set']} of {', '.join(port.names)}", n_before, exc,
                                 "set only inputs, or parameters before start()", status)
        if call == "derivatives":
            return self._failure(f"{self.FN['derivatives']} of {', '.join(port.names)}", n_before, exc,
                                 "'--set interpolate_inputs=false' holds the inputs over each step instead "
                                 "(no derivatives)", status)
        if call == "get":
            which = self.FN[port.type] if isinstance(port, TypedPort) else self.FN["get"]
            return self._failure(f"{which} of {', '.join(port.names)}", n_before, exc,
                                 "call start() before reading values", status)
        return self._failure(f"{self.FN['step']} from t = {t:.6g} s (h = {h:.3g} s)", n_before, exc,
                             "lower the inputs or the step, or check the parameters", status)

    # -- variables -------------------------------------------------------------------------
    def has(self, name: str) -> bool:
        return name in self._vr

    def vr(self, name: str) -> int:
        try:
            return self._vr[name]
        except KeyError:
            raise FMUError(f"{self.name} ({self.path.name}): has no {self.REAL} variable '{name}'; check the name "
                           f"against the FMU's modelDescription.xml (buttons: the contract in fmus/README.md)") from None

    def start_value(self, name: str) -> float | None:
        v = self.variables.get(name)
        return None if v is None or v.start is None else float(v.start)

    def port(self, names: list[str], extra: int = 0) -> Port:
        return Port.make(list(names), [self.vr(n) for n in names], extra)

    def typed_port(self, names: list[str]) -> TypedPort:
        """A port for Integer or Boolean variables (all of one type), read with `get_typed`."""
        vs = [self.variables.get(n) for n in names]
        types = {v.type for v in vs if v is not None}
        if any(v is None for v in vs) or len(types) != 1 or not types <= {"Integer", "Boolean"}:
            raise FMUError(f"{self.name} ({self.path.name}): {list(names)} are not Integer or Boolean variables "
                           f"of one type; check the names against the FMU's modelDescription.xml")
        n = len(names)
        return TypedPort(tuple(names), types.pop(), (fmi2ValueReference * n)(*[v.valueReference for v in vs]),
                         (ctypes.c_int * n)(), n)

    def raw_typed_get(self, port: TypedPort) -> Callable:
        """The bare ctypes fmi2GetInteger or fmi2GetBoolean of this instance (see `raw_calls`)."""
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_typed_get()")
        return self._raw(f"fmi2Get{port.type}")

    def get_typed(self, port: TypedPort) -> list[float]:
        if self._fmu is None or self._fmu.component is None:
            raise self._closed(self.FN[port.type])
        n = len(self.records)
        try:
            self._get_typed(port)
        except Exception as exc:
            raise self.failed("get", None, n, port=port, exc=exc) from None
        return port.values()

    def set(self, port: Port, values) -> None:
        try:
            port._view[:] = values
        except (ValueError, TypeError) as exc:
            raise FMUError(f"{self.name} ({self.path.name}): cannot set {list(port.names)} to {values!r} "
                           f"({_one_line(exc)}); pass {port._n} numbers") from None
        if self._fmu is None or self._fmu.component is None:
            raise self._closed(self.FN["set"])
        n = len(self.records)
        try:
            self._set_real(port)
        except Exception as exc:
            raise self.failed("set", None, n, port=port, exc=exc) from None

    def get(self, port: Port) -> np.ndarray:
        if self._fmu is None or self._fmu.component is None:
            raise self._closed(self.FN["get"])
        n = len(self.records)
        try:
            self._get_real(port)
        except Exception as exc:
            raise self.failed("get", None, n, port=port, exc=exc) from None
        return port._view

    def set_values(self, values: dict[str, float]) -> None:
        if values:
            p = self.port(list(values))
            self.set(p, list(values.values()))

    # -- life cycle --------------------------------------------------------------------------
    def start(self, parameters: dict[str, float] | None = None, start_time: float = 0.0) -> None:
        """(Re)initialise: reset if used before, set parameters, enter and exit initialisation."""
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("start()")
        parameters = dict(parameters or {})
        typed: dict[str, list] = {}  # FMI type -> (vr, value) of the non-Real parameters
        for name, value in list(parameters.items()):
            typ, vr = self._typed.get(name, ("Real", None))
            if vr is None:
                self.vr(name)  # a Real variable of this FMU, or a named error
            try:
                v = float(value)
            except (TypeError, ValueError):
                v = math.nan
            if not math.isfinite(v):
                raise FMUError(f"{self.name} ({self.path.name}): parameter '{name}' = {value!r} is not a "
                               f"finite number; pass a finite float")
            var = self.variables.get(name)
            why = refusal(v, typ, bound(var, "min"), bound(var, "max"), enumeration_items(var))
            if why:
                raise FMUError(f"{self.name} ({self.path.name}): parameter '{name}' = {value!r} {why} "
                               f"('{name}' is {fmi_type(self.md, var)}, as declared in its modelDescription.xml); "
                               f"pass a value it takes")
            if vr is not None:
                typed.setdefault(typ, []).append((vr, int(v)))
                del parameters[name]
        if self._dirty:
            self._reset()
        self._dirty = True
        self._setup(start_time)
        if parameters:
            p = self.port(list(parameters))
            p._view[:] = [float(v) for v in parameters.values()]
            self._call(f"setting the parameters {', '.join(parameters)}", lambda: self._set_real(p),
                       hint="pass only parameters and inputs of this FMU, with valid values")
        for typ, pairs in typed.items():
            vrs, vals = [v for v, _ in pairs], [x for _, x in pairs]
            self._call(f"setting the {typ} parameters", lambda: self._set_typed(typ, vrs, vals),
                       hint="pass only parameters of this FMU, with valid values")
        self._enter(start_time)
        self._call(self.FN["exit"], self._fmu.exitInitializationMode, hint="check the parameter values")

    def do_step(self, t: float, h: float) -> None:
        fmu = self._fmu
        if fmu is None or fmu.component is None:
            raise self._closed(self.FN["step"])
        n = len(self.records)
        try:
            self._step(t, h)
        except FMUError:
            raise
        except Exception as exc:
            raise self.failed("step", None, n, t=t, h=h, exc=exc) from None

    def _reset(self) -> None:
        """fmi2Reset; if the FMU fails it, free the instance and instantiate it again (the same
        callbacks and name), and from then on only that: a master that reuses instances must
        still run an FMU whose reset is broken. `reset_failure` says why."""
        fmu = self._fmu
        if self.reset_failure is None:
            n = len(self.records)
            try:
                fmu.reset()
                return
            except Exception as exc:
                self.reset_failure = f"it returns{self._why(n, exc)}"
        try:
            self._free_instance()
        except Exception:
            pass
        fmu.component = None
        self._call(self.FN["instantiate"], self._instantiate,
                   hint=f"its {self.FN['reset']} failed and a new instance could not be created; check that the "
                        f"FMU is intact")
        self._instance_changed()

    def _instance_changed(self) -> None:
        """After a new instance replaced the old one (`Slave3` re-points its adapter)."""

    def _free_library(self) -> None:
        if self._fmu is not None:
            try:
                self._fmu.freeLibrary()
            except Exception:
                pass
            self._fmu = None
        if getattr(self, "_private_dir", None):
            shutil.rmtree(self._private_dir, ignore_errors=True)
            self._private_dir = None

    def close(self) -> None:
        """Terminate and free the instance and unload its library; safe to call twice."""
        fmu = self._fmu
        if fmu is None:
            return
        if fmu.component is not None:
            try:
                self._terminate()
            except Exception:
                pass
            try:
                self._free_instance()
            except Exception:
                pass
            fmu.component = None
        self._free_library()

    def __enter__(self) -> "Slave":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def address(f) -> int | None:
    """The address of a ctypes function, array or pointer (None for NULL), as the masters'
    structs of function pointers and buffers hold it."""
    return ctypes.cast(f, ctypes.c_void_p).value


class _Adapter(ctypes.Structure):
    """pnm_master.c's pnm_fmi3: an FMI 3.0 instance and its functions behind the FMI 2.0
    signatures of the master's loop (the pnm3_* adapters)."""

    _fields_ = [("instance", ctypes.c_void_p), ("set", ctypes.c_void_p), ("step", ctypes.c_void_p),
                ("get", ctypes.c_void_p), ("get_int", ctypes.c_void_p), ("get_bool", ctypes.c_void_p),
                ("terminated", ctypes.c_int), ("last_time", ctypes.c_double)]


def adapters(lib):
    """``lib`` (pnm_master.so, a ctypes.CDLL) with the argtypes of its pnm3_* adapters set."""
    for name, args in (("pnm3_set_real", [ctypes.POINTER(ctypes.c_double)]),
                       ("pnm3_get_real", [ctypes.POINTER(ctypes.c_double)]),
                       ("pnm3_get_integer", [ctypes.POINTER(ctypes.c_int)]),
                       ("pnm3_get_boolean", [ctypes.POINTER(ctypes.c_int)])):
        fn = getattr(lib, name)
        fn.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, *args]
        fn.restype = ctypes.c_int
    lib.pnm3_do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    lib.pnm3_do_step.restype = ctypes.c_int
    return lib


class Slave3(Slave):
    """One instance of an FMI 3.0 co-simulation FMU (fmpy's FMU3Slave), with `Slave`'s methods.

    Instantiated without event mode and without early return, so fmi3DoStep is a plain step;
    an FMU that still asks to end the simulation (terminateSimulation) fails that step.
    `raw_calls` gives functions with the FMI 2.0 signatures of the masters' loops: the
    pnm3_* adapters of pnm_master.so after `use_adapters` (what the C loop calls), else
    Python wrappers around the bare fmi3 calls (same values, slower).
    """

    FN = {"instantiate": "fmi3InstantiateCoSimulation", "set": "fmi3SetFloat64", "get": "fmi3GetFloat64",
          "step": "fmi3DoStep", "reset": "fmi3Reset", "Integer": "fmi3GetInt32", "Boolean": "fmi3GetBoolean",
          "enter": "fmi3EnterInitializationMode", "exit": "fmi3ExitInitializationMode"}
    REAL = "Float64"
    interpolates_inputs = False  # FMI 3.0 has no fmi2SetRealInputDerivatives
    TOKEN = "instantiationToken"

    def __init__(self, *args, **kwargs):
        self._adapter: _Adapter | None = None
        self._lib = None
        self._ended = ctypes.c_int(0)  # the Python wrappers' terminateSimulation / earlyReturn
        super().__init__(*args, **kwargs)

    def _load(self, unzipdir: str):
        from fmpy.fmi3 import FMU3Slave

        return FMU3Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)

    def _make_callbacks(self):
        record = self._record

        def log_message(env, status, category, message):  # noqa: ARG001
            record(status, category, (message or b"").replace(b"%", b"%%"))  # plain text, not a template

        return log_message

    def _instantiate(self) -> None:
        # fmpy keeps the ctypes callback on the FMU3Slave, one per instance
        self._fmu.instantiate(loggingOn=self._logging_on, logMessage=self._callbacks)

    def _free_instance(self) -> None:
        self._fmu.fmi3FreeInstance(self._fmu.component)

    def _terminate(self) -> None:
        self._fmu.fmi3Terminate(self._fmu.component)

    def _setup(self, start_time: float) -> None:
        """FMI 3.0 takes the experiment with fmi3EnterInitializationMode (`_enter`)."""

    def _enter(self, start_time: float) -> None:
        self._call(self.FN["enter"], lambda: self._fmu.enterInitializationMode(startTime=start_time),
                   hint="check the parameter values")

    def _set_typed(self, typ: str, vrs: list[int], values: list[int]) -> None:
        if typ == "Integer":
            self._fmu.setInt32(vrs, values)
        elif typ == "Enumeration":
            self._fmu.setInt64(vrs, values)
        else:
            self._fmu.setBoolean(vrs, [bool(x) for x in values])

    def _set_real(self, port: Port) -> int:
        return self._fmu.fmi3SetFloat64(self._fmu.component, port._vr, port._n, port._val, port._n)

    def _get_real(self, port: Port) -> int:
        return self._fmu.fmi3GetFloat64(self._fmu.component, port._vr, port._n, port._val, port._n)

    def _get_typed(self, port: TypedPort) -> int:
        if port.type == "Integer":
            return self._fmu.fmi3GetInt32(self._fmu.component, port._vr, port._n, port._val, port._n)
        b = (ctypes.c_bool * port._n)()
        st = self._fmu.fmi3GetBoolean(self._fmu.component, port._vr, port._n, b, port._n)
        for i in range(port._n):
            port._val[i] = 1 if b[i] else 0
        return st

    def _step(self, t: float, h: float) -> None:
        ev, term, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double(t)
        n = len(self.records)
        self._fmu.fmi3DoStep(self._fmu.component, t, h, True, ctypes.byref(ev), ctypes.byref(term),
                             ctypes.byref(early), ctypes.byref(last))
        if term.value or early.value:
            self._ended.value = 1 if term.value else 2
            raise self.failed("step", 3, n, t=t, h=h)

    def failed(self, call: str, status: int | None, n_before: int, *, port: Port | None = None,
               t: float = 0.0, h: float = 0.0, exc: BaseException | None = None) -> FMUError:
        ended = self._ended.value or (self._adapter.terminated if self._adapter is not None else 0)
        if call == "step" and ended:
            self._ended.value = 0
            if self._adapter is not None:
                self._adapter.terminated = 0
            what = ("asked to end the simulation (terminateSimulation)" if ended == 1 else
                    "returned early (earlyReturn), which the master did not allow")
            new = self.records[n_before:] if n_before <= len(self.records) else self.records
            said = [m for _, _, m in new if m]
            return FMUError(f"{self.name} ({self.path.name}): {self.FN['step']} from t = {t:.6g} s (h = {h:.3g} s) "
                            f"{what}" + (f": {said[-1].rstrip('.')}" if said else "")
                            + "; the master needs every step of the press window: check the FMU's parameters or "
                              "its model's terminate() conditions")
        return super().failed(call, status, n_before, port=port, t=t, h=h, exc=exc)

    # -- the masters' calls, with FMI 2.0 signatures ---------------------------------------------
    def use_adapters(self, lib) -> None:
        """Give `raw_calls` / `raw_typed_get` the pnm3_* adapters of ``lib`` (pnm_master.so)."""
        if lib is None:
            return
        self._lib = adapters(lib)
        self._instance_changed()

    def _instance_changed(self) -> None:
        if self._lib is None or self._fmu is None or self._fmu.component is None:
            self._adapter = None
            return
        comp = self._fmu.component
        self._adapter = _Adapter(comp.value if hasattr(comp, "value") else comp,
                                 address(self._raw("fmi3SetFloat64")), address(self._raw("fmi3DoStep")),
                                 address(self._raw("fmi3GetFloat64")), address(self._raw("fmi3GetInt32")),
                                 address(self._raw("fmi3GetBoolean")), 0, 0.0)

    def raw_calls(self) -> RawCalls:
        """fmi3SetFloat64, fmi3DoStep and fmi3GetFloat64 with the signatures of fmi2SetReal,
        fmi2DoStep and fmi2GetReal (see `Slave.raw_calls`)."""
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_calls()")
        if self._adapter is not None:
            lib = self._lib
            return RawCalls(ctypes.c_void_p(ctypes.addressof(self._adapter)), lib.pnm3_set_real,
                            lib.pnm3_do_step, lib.pnm3_get_real)
        set3, step3, get3 = self._raw("fmi3SetFloat64"), self._raw("fmi3DoStep"), self._raw("fmi3GetFloat64")
        ev, term, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        refs = tuple(ctypes.byref(x) for x in (ev, term, early, last))
        ended = self._ended

        def set_real(comp, vr, n, val):
            return set3(comp, vr, n, val, n)

        def do_step(comp, t, h, no_set_prior):
            st = step3(comp, t, h, bool(no_set_prior), *refs)
            if st <= 1 and (term.value or early.value):
                ended.value = 1 if term.value else 2
                return 3
            return st

        def get_real(comp, vr, n, val):
            return get3(comp, vr, n, val, n)

        return RawCalls(self._fmu.component, set_real, do_step, get_real)

    def raw_typed_get(self, port: TypedPort) -> Callable:
        """fmi3GetInt32 or fmi3GetBoolean with the signature of fmi2GetInteger / -Boolean (an
        FMI 3.0 Boolean is one byte: widened to the port's int)."""
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_typed_get()")
        if self._adapter is not None:
            return self._lib.pnm3_get_integer if port.type == "Integer" else self._lib.pnm3_get_boolean
        if port.type == "Integer":
            get3 = self._raw("fmi3GetInt32")
            return lambda comp, vr, n, val: get3(comp, vr, n, val, n)
        getb, b = self._raw("fmi3GetBoolean"), (ctypes.c_bool * port._n)()

        def get_boolean(comp, vr, n, val):
            st = getb(comp, vr, n, b, n)
            for i in range(n):
                val[i] = 1 if b[i] else 0
            return st

        return get_boolean


class _MEAdapter(ctypes.Structure):
    """pnm_master.c's pnm_me: a Model Exchange instance (FMI 2.0, or 3.0 with ``fmi3`` set), its
    functions, the RK4 step and the buffers the pnm_me_* adapters integrate it with."""

    _fields_ = [(n, ctypes.c_void_p) for n in ("instance", "set", "get", "get_int", "get_bool", "set_time", "get_x",
                                               "get_dx", "get_z", "set_x", "completed", "enter_event", "enter_cont",
                                               "new_discrete")] + [
        ("nx", ctypes.c_size_t), ("nz", ctypes.c_size_t), ("h_int", ctypes.c_double), ("work", ctypes.c_void_p),
        ("z", ctypes.c_void_p), ("z_prev", ctypes.c_void_p), ("time", ctypes.c_double), ("time_event", ctypes.c_int),
        ("next_time", ctypes.c_double), ("events", ctypes.c_long), ("failed_call", ctypes.c_int),
        ("failed_time", ctypes.c_double), ("fmi3", ctypes.c_int), ("locate", ctypes.c_int),
        ("nu", ctypes.c_size_t), ("u_vr", ctypes.c_void_p), ("u_set", ctypes.c_void_p), ("du", ctypes.c_void_p),
        ("u_stage", ctypes.c_void_p), ("interpolating", ctypes.c_int), ("t_c", ctypes.c_double),
        ("tau0", ctypes.c_double), ("extrapolated", ctypes.c_int)]


#: pnm_master.c's PNM_ME_* codes 1-9: the call that failed in a Model Exchange step, by its role
#: (each class's ME_CALLS names it in its FMI version's words)
_ME_ROLES = ("set_time", "get_x", "set_x", "get_dx", "completed", "get_z", "enter_event", "new_discrete", "enter_cont")
_ME_ENDS = {  # code: (what happened, what to do)
    10: ("a continuous state became NaN or infinite", "the RK4 step ({step}) may be too large for this model's stiffness: "
         "make it smaller (--set me_step=1e-6; check-button --me-step 1e-6), export the button for co-simulation "
         "with an implicit solver, or check its parameters"),
    11: ("the FMU asked to end the simulation (terminateSimulation)", "the master needs every step of the press "
         "window: check the FMU's parameters or its model's terminate() conditions"),
    12: ("its event iteration did not settle in 100 calls of {new_discrete}",
         "check the model's discrete equations (an event that triggers itself)"),
    13: ("it set its next time event at or before the current time", "check the model's time events"),
    14: ("the step size is not a positive number of RK4 steps", "pass a positive communication step"),
    15: ("more than 1000 state events within one RK4 step (an event indicator that chatters)",
         "check the model's event indicators and the discrete equations they switch"),
    16: ("a derivative was given for a variable that is not one of its Real inputs",
         "give the derivatives of inputs only"),
    17: ("a derivative of an order other than 1 was given (the master's RK4 interpolates inputs linearly)",
         "give first derivatives only, or '--set interpolate_inputs=false'"),
    18: ("a derivative of an input is not finite", "check what the input is computed from"),
}
#: codes 19, 20: setting the interpolated inputs, reading their values
_ME_IO = {19: "set", 20: "get"}

#: the RK4 step the master integrates a Model Exchange FMU with (s): the shipped buttons'
#: internal step, so a button exported both ways presses alike
ME_STEP = 1e-4


def _me_adapters(lib):
    """``lib`` (pnm_master.so) with the argtypes of its pnm_me_* adapters set, or None when it
    is a build without them."""
    try:
        step, init = lib.pnm_me_do_step, lib.pnm_me_initialize
    except AttributeError:
        return None
    try:
        der = lib.pnm_me_set_input_derivatives
    except AttributeError:
        return None
    der.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.POINTER(ctypes.c_int),
                    ctypes.POINTER(ctypes.c_double)]
    der.restype = ctypes.c_int
    for name, arg in (("pnm_me_set_real", ctypes.POINTER(ctypes.c_double)),
                      ("pnm_me_get_real", ctypes.POINTER(ctypes.c_double)),
                      ("pnm_me_get_integer", ctypes.POINTER(ctypes.c_int)),
                      ("pnm_me_get_boolean", ctypes.POINTER(ctypes.c_int))):
        fn = getattr(lib, name)
        fn.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, arg]
        fn.restype = ctypes.c_int
    step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    step.restype = ctypes.c_int
    init.argtypes = [ctypes.c_void_p, ctypes.c_double]
    init.restype = ctypes.c_int
    return lib


class SlaveME(Slave):
    """One instance of an FMI 2.0 Model Exchange FMU (fmpy's FMU2Model) as a co-simulation
    slave: `do_step` integrates it with the fixed-step RK4 of pnm_master.so's pnm_me_*
    adapters (the co-simulation runtime's method and arithmetic, at ``ME_STEP``; events by
    event indicators, located within the step (`locate_events`), time events and step events,
    FMI 2.0 section 3.2). `Slave(path)` of an
    FMI 2.0 FMU with a ModelExchange interface and no CoSimulation one is a SlaveME (FMI 3.0:
    `SlaveME3`); an FMU with both
    runs its own co-simulation solver. The C loop and the Python loop call the same adapters.
    """

    FN = {**Slave.FN, "step": "the master's RK4 step of the Model Exchange FMU"}
    #: the FMI functions of the pnm_me struct, by role, in its field order
    ME_CALLS = {"set": "fmi2SetReal", "get": "fmi2GetReal", "get_int": "fmi2GetInteger", "get_bool": "fmi2GetBoolean",
                "set_time": "fmi2SetTime", "get_x": "fmi2GetContinuousStates", "get_dx": "fmi2GetDerivatives",
                "get_z": "fmi2GetEventIndicators", "set_x": "fmi2SetContinuousStates",
                "completed": "fmi2CompletedIntegratorStep", "enter_event": "fmi2EnterEventMode",
                "enter_cont": "fmi2EnterContinuousTimeMode", "new_discrete": "fmi2NewDiscreteStates"}
    FMI3 = 0  # pnm_me.fmi3: the ME_CALLS have FMI 3.0 signatures

    def __init__(self, path: str | os.PathLike, instance_name: str | None = None, *, logging_on: bool = False):
        self._h_int = ME_STEP  # `set_step` changes it
        self._locate = True  # `locate_events`
        self._adapter: _MEAdapter | None = None
        self._lib = None
        self._buffers = ()
        super().__init__(path, instance_name, logging_on=logging_on)
        from .cosim import _load_native  # the coupled loop's library, loaded once per process
        from .paths import fmu_dir

        self.use_adapters(_load_native(fmu_dir())[1])

    def _describe(self):
        md = super()._describe()
        why = unlisted_states_problem(md)
        if why:  # the master would integrate nothing, silently
            raise FMUError(f"{self.path}: {why}")
        return md

    def _interface(self):
        return self.md.modelExchange

    def _load(self, unzipdir: str):
        from fmpy.fmi2 import FMU2Model

        return FMU2Model(guid=self.md.guid, unzipDirectory=unzipdir,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)

    def use_adapters(self, lib) -> None:
        """Integrate with the pnm_me_* adapters of ``lib`` (pnm_master.so); FMUError if it has
        none (the FMUs were built before Model Exchange support: rebuild them)."""
        if lib is None:
            return
        me = _me_adapters(lib)
        if me is None:
            raise FMUError(f"{self.name} ({self.path.name}): a Model Exchange FMU is integrated by pnm_master.so, "
                           f"and the one built with the FMUs predates it; run 'pyneuromech build-fmus'")
        self._lib = me
        self._instance_changed()

    def _instance_changed(self) -> None:
        if self._lib is None or self._fmu is None or self._fmu.component is None:
            self._adapter = None
            return
        nx = int(self.md.numberOfContinuousStates or 0)
        nz = int(self.md.numberOfEventIndicators or 0)
        work, z, z_prev = ((ctypes.c_double * max(1, k))() for k in (7 * nx, nz, nz))
        # the Real inputs the adapters interpolate when given their derivatives
        u_vr = [v.valueReference for v in self.md.modelVariables if v.causality == "input" and v.name in self._vr]
        nu = len(u_vr)
        vrs = (ctypes.c_uint * max(1, nu))(*u_vr)
        u_set, du, u_stage = ((ctypes.c_double * max(1, nu))() for _ in range(3))
        self._buffers = (work, z, z_prev, vrs, u_set, du, u_stage)  # kept alive with the adapter
        comp = self._fmu.component
        fns = [address(self._raw(self.ME_CALLS[f])) for f, _ in _MEAdapter._fields_[1:14]]
        self._adapter = _MEAdapter(comp.value if hasattr(comp, "value") else comp, *fns, nx, nz, self._h_int,
                                   address(work), address(z), address(z_prev), 0.0, 0, 0.0, 0, 0, 0.0, self.FMI3,
                                   int(self._locate), nu, address(vrs), address(u_set), address(du), address(u_stage),
                                   0, 0.0, 0.0, 0)

    @property
    def locate_events(self) -> bool:
        """Locate a state event within its RK4 step (bisection to 1e-12 s, the step accepted
        there and the rest integrated after the event; default), or take it at the step's end
        (False: up to one RK4 step late, as a fixed-step integrator without root finding)."""
        return self._locate

    @locate_events.setter
    def locate_events(self, on: bool) -> None:
        self._locate = bool(on)
        if self._adapter is not None:
            self._adapter.locate = int(self._locate)

    def set_step(self, h_int: float) -> None:
        """Integrate with RK4 steps of ``h_int`` seconds from the next `start()` on."""
        if not (isinstance(h_int, (int, float)) and math.isfinite(h_int) and h_int > 0):
            raise FMUError(f"the Model Exchange RK4 step must be a positive number of seconds (got {h_int!r})")
        self._h_int = float(h_int)
        if self._adapter is not None:
            self._adapter.h_int = self._h_int

    def _ptr(self):
        if self._adapter is None:
            raise FMUError(f"{self.name} ({self.path.name}): a Model Exchange FMU needs pnm_master.so beside the "
                           f"FMUs to integrate it; run 'pyneuromech build-fmus'")
        return ctypes.c_void_p(ctypes.addressof(self._adapter))

    def start(self, parameters: dict[str, float] | None = None, start_time: float = 0.0) -> None:
        """`Slave.start`, then the event iteration that ends initialization and continuous-time mode."""
        super().start(parameters, start_time)
        n = len(self.records)
        st = self._lib.pnm_me_initialize(self._ptr(), float(start_time))
        if st > 1:
            raise self._me_failure("the event iteration after initialization", n, st,
                                   "check the parameter values")

    @property
    def events(self) -> int:
        """Events handled since `start()` (state, time and step events)."""
        return int(self._adapter.events) if self._adapter is not None else 0

    def _step(self, t: float, h: float) -> None:
        n = len(self.records)
        st = self._lib.pnm_me_do_step(self._ptr(), t, h, 1)
        if st > 1:
            raise self.failed("step", st, n, t=t, h=h)

    def _me_failure(self, what: str, n_before: int, status: int, hint: str) -> FMUError:
        a = self._adapter
        code = int(a.failed_call) if a is not None else 0
        when = f" at t = {a.failed_time:.6g} s" if a is not None else ""
        if code in _ME_ENDS:
            new = self.records[n_before:] if n_before <= len(self.records) else self.records
            said = [m for _, _, m in new if m]
            reason, fix = _ME_ENDS[code]
            return FMUError(f"{self.name} ({self.path.name}): {what}{when}: "
                            f"{reason.format(new_discrete=self.ME_CALLS['new_discrete'])}"
                            + (f": {said[-1].rstrip('.')}" if said else "")
                            + f"; {fix.format(step=f'{self._h_int * 1e3:g} ms')}")
        call = (self.ME_CALLS[_ME_ROLES[code - 1]] if 1 <= code <= len(_ME_ROLES) else
                self.ME_CALLS[_ME_IO[code]] if code in _ME_IO else "a call")
        return self._failure(f"{what}: {call}{when}", n_before, None, hint, status)

    def failed(self, call: str, status: int | None, n_before: int, *, port: Port | None = None,
               t: float = 0.0, h: float = 0.0, exc: BaseException | None = None) -> FMUError:
        if call == "step" and exc is None:
            return self._me_failure(f"{self.FN['step']} from t = {t:.6g} s (h = {h:.3g} s)", n_before, status or 3,
                                    "lower the inputs or the step, or check the parameters")
        if call == "derivatives" and exc is None:
            return self._me_failure(f"the master's input interpolation ({', '.join(port.names)})", n_before,
                                    status or 3, "'--set interpolate_inputs=false' holds the inputs instead")
        return Slave.failed(self, call, status, n_before, port=port, t=t, h=h, exc=exc)

    def raw_calls(self) -> RawCalls:
        """The pnm_me_* adapters with the signatures of fmi2SetReal, fmi2DoStep and fmi2GetReal."""
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_calls()")
        lib = self._lib
        return RawCalls(self._ptr(), lib.pnm_me_set_real, lib.pnm_me_do_step, lib.pnm_me_get_real)

    def raw_typed_get(self, port: TypedPort) -> Callable:
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_typed_get()")
        self._ptr()
        return self._lib.pnm_me_get_integer if port.type == "Integer" else self._lib.pnm_me_get_boolean

    def _set_real(self, port: Port) -> int:
        """Through pnm_me_set_real, which passes the values on and keeps the inputs' values the
        adapters interpolate from (`raw_set_input_derivatives`)."""
        if self._adapter is None:
            return super()._set_real(port)
        st = self._lib.pnm_me_set_real(self._ptr(), port._vr, port._n, port._val)
        if st > 1:
            raise RuntimeError(f"{self.ME_CALLS['set']} returned status {st} ({_STATUS[min(st, 5)]})")
        return st

    @property
    def interpolates_inputs(self) -> bool:
        """The master integrates a Model Exchange FMU, so it interpolates the inputs itself when
        given their first derivatives (`raw_set_input_derivatives`), as the co-simulation
        runtime's fmi2SetRealInputDerivatives does: bit for bit the same presses."""
        return True

    def raw_set_input_derivatives(self) -> Callable:
        """pnm_me_set_input_derivatives, with fmi2SetRealInputDerivatives' signature (first order)."""
        if self._fmu is None or self._fmu.component is None:
            raise self._closed("raw_set_input_derivatives()")
        self._ptr()
        return self._lib.pnm_me_set_input_derivatives


class SlaveME3(SlaveME, Slave3):
    """One instance of an FMI 3.0 Model Exchange FMU (fmpy's FMU3Model) as a co-simulation
    slave: `SlaveME`'s integration (the same pnm_me_* adapters, RK4 and event handling, with
    the FMI 3.0 functions: fmi3UpdateDiscreteStates for fmi2NewDiscreteStates, one-byte
    Booleans), over `Slave3`'s instantiation, initialization and typed values. `Slave(path)`
    of an FMI 3.0 FMU with a ModelExchange interface and no CoSimulation one is a SlaveME3.
    """

    FN = {**Slave3.FN, "instantiate": "fmi3InstantiateModelExchange", "step": SlaveME.FN["step"]}
    ME_CALLS = {"set": "fmi3SetFloat64", "get": "fmi3GetFloat64", "get_int": "fmi3GetInt32",
                "get_bool": "fmi3GetBoolean", "set_time": "fmi3SetTime", "get_x": "fmi3GetContinuousStates",
                "get_dx": "fmi3GetContinuousStateDerivatives", "get_z": "fmi3GetEventIndicators",
                "set_x": "fmi3SetContinuousStates", "completed": "fmi3CompletedIntegratorStep",
                "enter_event": "fmi3EnterEventMode", "enter_cont": "fmi3EnterContinuousTimeMode",
                "new_discrete": "fmi3UpdateDiscreteStates"}
    FMI3 = 1

    def _load(self, unzipdir: str):
        from fmpy.fmi3 import FMU3Model

        return FMU3Model(guid=self.md.guid, unzipDirectory=unzipdir,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)
