"""ModelIR -> FMI 2.0 (default) or FMI 3.0 FMU, co-simulation (default), model exchange or both
(CasADi C code + the project's generic C runtime + gcc).

Layout of a built FMU::

    modelDescription.xml
    binaries/linux64/<id>.so                            FMI 2.0 (binaries/x86_64-linux/<id>.so for FMI 3.0)
    sources/pnm_runtime.h pnm_fmi2.c pnm_solver.c     generic runtime (runtime/ in this package)
    sources/pnm_fmi3.c                                  FMI 3.0 only: the FMI 3.0 API over pnm_fmi2.c
    sources/buildDescription.xml                        FMI 3.0 only: the source files to compile
    sources/pnm_model.h                                 one line: #include "model_<id>.h"
    sources/model_<id>.h model_<id>.c                   generated variable table and glue
    sources/<id>_casadi.h <id>_casadi.c                 CasADi Function.generate output

Value references (the ModelVariables list is in value-reference order, so a variable's
ModelVariables index is its value reference + 1; all variables are Real/Float64 except
Integer/Boolean parameters and outputs)::

    0                     time (causality="independent")
    1 .. nx               states, in ModelIR.states order
    nx+1 .. 2nx           der(<state>)
    then                  inputs, outputs, locals, parameters (each in ModelIR order)
    last                  _internalStep (parameter: RK4 step inside DoStep, s)

FMI 2.0: the source files are listed in the CoSimulation/SourceFiles element, so ``fmpy compile``
(fmpy.build.build_platform_binary, CMake) rebuilds the binary from ``sources/``.

FMI 3.0 (``fmi_version="3.0"``): the same variables and value references as Float64/Int32/Boolean
elements (``derivative`` and ModelStructure ``dependencies`` are value references in FMI 3.0,
indices in FMI 2.0), ``instantiationToken`` computed as the FMI 2.0 GUID (so the two builds of one
model have different tokens), sources listed in sources/buildDescription.xml. The binary is the
FMI 2.0 runtime behind runtime/pnm_fmi3.c (same numbers; only fmi3* symbols exported); see
runtime/README.md.
"""
from __future__ import annotations

import hashlib
import math
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import uuid
import xml.etree.ElementTree as ET
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from . import FMI_TYPES
from .errors import BuildError
from .ir import ModelIR, Variable
from .units import base_unit

RUNTIME_DIR = Path(__file__).parent / "runtime"
RUNTIME_FILES = ("pnm_runtime.h", "pnm_fmi2.c", "pnm_solver.c")
RUNTIME_FILES_FMI3 = ("pnm_fmi3.c",)  # added for FMI 3.0 (it includes pnm_fmi2.c)
FMI_VERSIONS = ("2.0", "3.0")
INTERNAL_STEP_NAME = "_internalStep"
GENERATION_TOOL = "pyneuromech"
PLATFORM = "linux64"  # FMI 2.0 binaries/ folder
PLATFORM_FMI3 = "x86_64-linux"  # FMI 3.0 platform tuple
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC", "-shared", "-fvisibility=hidden"]
# CasADi's generated C has unused parameters (iw, w, mem) in every function; this pragma is
# written at the top of <id>_casadi.c only, so the runtime and model glue keep -Wextra.
CASADI_PRAGMA = '#if defined(__GNUC__)\n#pragma GCC diagnostic ignored "-Wunused-parameter"\n#endif\n'

LOG_CATEGORIES = [
    ("logEvents", "Initialization, reset, termination"),
    ("logStatusError", "Errors: calling sequence, arguments, NaN/Inf, model evaluation failures"),
    ("logStatusWarning", "Warnings"),
    ("logAll", "Every FMI call"),
]

# CasADi code generation is not known to be thread-safe; gcc runs outside this lock.
_CASADI_LOCK = threading.Lock()
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def fmi_headers_dir() -> Path:
    """The FMI 2.0 headers shipped inside the fmpy wheel."""
    import fmpy

    d = Path(fmpy.__file__).parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise BuildError(f"FMI 2.0 headers not found in {d}")
    return d


# --------------------------------------------------------------------------- helpers


def _c_string(s: str) -> str:
    out = []
    for ch in s.encode("utf-8"):
        c = chr(ch)
        if c in '"\\':
            out.append("\\" + c)
        elif 32 <= ch < 127:
            out.append(c)
        else:
            out.append(f"\\{ch:03o}")
    return '"' + "".join(out) + '"'


def _c_double(v: float) -> str:
    if not math.isfinite(v):
        raise BuildError(f"non-finite value {v} cannot be a start value")
    r = repr(float(v))
    return r if any(c in r for c in ".eE") else r + ".0"


def _xml_double(v: float) -> str:
    if not math.isfinite(v):
        raise BuildError(f"non-finite value {v} cannot be a start value")
    return repr(float(v))


def _c_array(ctype: str, name: str, size_macro: str, values: list[str]) -> str:
    body = ", ".join(values) if values else "0"
    return f"const {ctype} {name}[PNM_ARR({size_macro})] = {{{body}}};\n"


@dataclass
class _Wrapped:
    ode: ca.Function
    out: ca.Function
    init: ca.Function
    rate: ca.Function  # the outputs' time derivatives (fmi2GetRealOutputDerivatives)


def _dense_call(f: ca.Function, args: list) -> ca.SX | ca.MX:
    res = f.call(args)
    parts = [ca.vec(ca.densify(r)) for r in res]
    return ca.densify(ca.vertcat(*parts)) if parts else ca.DM.zeros(0, 1)


def _sx_or_mx(make, what: str) -> ca.Function:
    """``make(ca.SX)``, or ``make(ca.MX)`` where SX fails (functions with MX-only nodes)."""
    err = None
    for sym in (ca.SX, ca.MX):
        try:
            return make(sym)
        except Exception as e:
            err = e
    raise BuildError(f"{what}: {err}")


def _wrap(f: ca.Function, name: str, sizes: list[int], what: str) -> ca.Function:
    """A copy of ``f`` named ``name`` with dense column-vector inputs and one dense output."""
    if f.n_in() != len(sizes):
        raise BuildError(f"{what} takes {f.n_in()} arguments, expected {len(sizes)}")
    for i, n in enumerate(sizes):
        if f.numel_in(i) != n:
            raise BuildError(f"{what}: argument {i} ({f.name_in(i)}) has {f.numel_in(i)} elements, expected {n}")

    def make(sym):
        args = [sym.sym(f"a{i}", n) for i, n in enumerate(sizes)]
        in_args = [ca.reshape(a, f.size_in(i)) for i, a in enumerate(args)]
        return ca.Function(name, args, [_dense_call(f, in_args)], [f"a{i}" for i in range(len(sizes))], ["r"])

    return _sx_or_mx(make, f"{what}: cannot wrap the CasADi function")


def _timed(f: ca.Function) -> ca.Function:
    """``f`` with time as its first argument: a time-invariant ``f(x, u, p)`` gains an unused
    one (ModelIR allows both)."""
    if f.n_in() != 3:
        return f

    def make(sym):
        args = [sym.sym(f.name_in(i), f.size_in(i)) for i in range(f.n_in())]
        return ca.Function(f.name(), [sym.sym("t")] + args, f.call(args), ["t"] + f.name_in(), f.name_out())

    return _sx_or_mx(make, f"{f.name()}: cannot add a time argument to the CasADi function")


def _output_rate(ode: ca.Function, out: ca.Function, name: str, nx: int, nu: int, np_: int, ny: int) -> ca.Function:
    """dy/dt of the ny outputs along the trajectory: dy/dt + dy/dx f_ode(t, x, u, p) + dy/du du,
    the inputs' derivative du (zero when they are held): what fmi2GetRealOutputDerivatives
    returns at order 1 (maxOutputDerivativeOrder = 1)."""

    def make(sym):
        t, x, u, p, du = sym.sym("t"), sym.sym("x", nx), sym.sym("u", nu), sym.sym("p", np_), sym.sym("du", nu)
        rate = sym.zeros(ny, 1)
        if ny:
            y = out(t, x, u, p)[0:ny]
            if ca.depends_on(y, t):
                rate = rate + ca.jacobian(y, t)
            if nx:
                rate = rate + ca.jtimes(y, x, ode(t, x, u, p))
            if nu:
                rate = rate + ca.jtimes(y, u, du)
        return ca.Function(name, [t, x, u, p, du], [rate], ["a0", "a1", "a2", "a3", "a4"], ["r"])

    return _sx_or_mx(make, f"{name}: cannot differentiate the outputs for fmi2GetRealOutputDerivatives")


def _deps(sp: ca.Sparsity, row: int) -> list[int]:
    rows, cols = sp.get_triplet()
    return sorted(c for r, c in zip(rows, cols) if r == row)


# ------------------------------------------------------------ model description


@dataclass
class _Var:
    """One scalar variable, as both FMI versions declare it."""
    vr: int
    name: str
    description: str
    causality: str
    variability: str
    initial: str | None
    type: str  # "Real", "Integer" or "Boolean" (FMI 2.0 names)
    attrs: dict  # type attributes in XML order; "derivative" is the value reference of the state


@dataclass
class _Structure:
    outputs: list[tuple[int, list[int]]]  # (value reference, value references it depends on)
    derivatives: list[tuple[int, list[int]]]
    initial: list[int]  # value references of the initial unknowns, sorted


FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def _unit_of(v: Variable, der: bool = False) -> str:
    """A state's unit, or its time derivative's in Modelica's unit syntax (m/s2 -> m/s3)."""
    u = v.unit or ""
    if der and u:
        if u == "1":
            return "1/s"
        m = re.fullmatch(r"(.*)/s(\d*)", u)
        if m:  # one more power of s in the denominator
            return f"{m.group(1)}/s{int(m.group(2) or 1) + 1}"
        if "/" in u:
            num, den = u.split("/", 1)
            return f"{num}/({den.strip('()')}.s)"
        return u + "/s"
    return u


def _common_elements(root: ET.Element, units: list[str], experiment: dict[str, float]) -> None:
    """UnitDefinitions, LogCategories and DefaultExperiment (the model's experiment
    annotation, ModelIR.experiment): the same in FMI 2.0 and 3.0."""
    ud = ET.SubElement(root, "UnitDefinitions")
    for u in units:
        unit = ET.SubElement(ud, "Unit", {"name": u})
        bu = base_unit(u)  # its SI exponents and factor, as OpenModelica writes them (units.py)
        if bu is not None:
            ET.SubElement(unit, "BaseUnit", {k: (_xml_double(v) if k in ("factor", "offset") else str(v))
                                             for k, v in bu.items()})
    lc = ET.SubElement(root, "LogCategories")
    for name, desc in LOG_CATEGORIES:
        ET.SubElement(lc, "Category", {"name": name, "description": desc})
    de = {"startTime": 0.0, **experiment}
    ET.SubElement(root, "DefaultExperiment", {k: _xml_double(de[k]) for k in
                                              ("startTime", "stopTime", "tolerance", "stepSize") if k in de})


def _variable_attrs(v: _Var) -> dict:
    a = {"name": v.name, "valueReference": str(v.vr)}
    if v.description:
        a["description"] = v.description
    a["causality"], a["variability"] = v.causality, v.variability
    if v.initial:
        a["initial"] = v.initial
    return a


def _model_description_2(ir: ModelIR, units: list[str], variables: list[_Var], structure: _Structure,
                         sources: list[str], fmi_type: str = "cs") -> ET.Element:
    """FMI 2.0: ScalarVariable elements; the ModelStructure refers to variables by index (vr + 1);
    a ModelExchange and/or CoSimulation element by ``fmi_type`` (FMI_TYPES)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": ir.name,
        "guid": "@GUID@",
        "description": ir.description or "",
        "generationTool": GENERATION_TOOL,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    common = {"canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "false",
              "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"}
    if "me" in fmi_type:  # FMI 2.0 puts ModelExchange before CoSimulation
        me = ET.SubElement(root, "ModelExchange", {
            "modelIdentifier": ir.identifier,
            "needsExecutionTool": "false",
            "completedIntegratorStepNotNeeded": "true",
            **common,
        })
        ET.SubElement(me, "SourceFiles").extend(ET.Element("File", {"name": f}) for f in sources)
    if "cs" in fmi_type:
        cs = ET.SubElement(root, "CoSimulation", {
            "modelIdentifier": ir.identifier,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "true",
            "maxOutputDerivativeOrder": "1",
            "canRunAsynchronuously": "false",
            **common,
        })
        ET.SubElement(cs, "SourceFiles").extend(ET.Element("File", {"name": f}) for f in sources)
    _common_elements(root, units, ir.experiment)
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        sv = ET.SubElement(mv, "ScalarVariable", _variable_attrs(v))
        attrs = {k: (str(a + 1) if k == "derivative" else a) for k, a in v.attrs.items() if a not in (None, "")}
        ET.SubElement(sv, v.type, attrs)

    def index_list(vrs: list[int]) -> str:
        return " ".join(str(k + 1) for k in vrs)

    ms = ET.SubElement(root, "ModelStructure")
    if structure.outputs:  # the schema wants at least one Unknown in an Outputs element
        outs = ET.SubElement(ms, "Outputs")
        for vr, dep in structure.outputs:
            ET.SubElement(outs, "Unknown", {"index": str(vr + 1), "dependencies": index_list(dep)})
    if structure.derivatives:
        ders = ET.SubElement(ms, "Derivatives")
        for vr, dep in structure.derivatives:
            ET.SubElement(ders, "Unknown", {"index": str(vr + 1), "dependencies": index_list(dep)})
    if structure.initial:
        iu = ET.SubElement(ms, "InitialUnknowns")
        for vr in structure.initial:
            ET.SubElement(iu, "Unknown", {"index": str(vr + 1)})
    return root


def _model_description_3(ir: ModelIR, units: list[str], variables: list[_Var], structure: _Structure,
                         fmi_type: str = "cs") -> ET.Element:
    """FMI 3.0: one element per variable named by its type (Float64, Int32, Boolean); derivative
    and dependencies refer to value references; a ModelExchange and/or CoSimulation element by
    ``fmi_type`` (FMI_TYPES)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": ir.name,
        "instantiationToken": "@GUID@",
        "description": ir.description or "",
        "generationTool": GENERATION_TOOL,
        "variableNamingConvention": "structured",
    })
    common = {"modelIdentifier": ir.identifier, "needsExecutionTool": "false",
              "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
              "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
              "providesAdjointDerivatives": "false"}
    if "me" in fmi_type:  # FMI 3.0 also puts ModelExchange before CoSimulation
        ET.SubElement(root, "ModelExchange", {**common, "needsCompletedIntegratorStep": "false",
                                              "providesEvaluateDiscreteStates": "false"})
    if "cs" in fmi_type:
        ET.SubElement(root, "CoSimulation", {
            **common,
            "canHandleVariableCommunicationStepSize": "true",
            "maxOutputDerivativeOrder": "1",
            "providesIntermediateUpdate": "false",
            "mightReturnEarlyFromDoStep": "false",
            "canReturnEarlyAfterIntermediateUpdate": "false",
            "hasEventMode": "false",
        })
    _common_elements(root, units, ir.experiment)
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        attrs = _variable_attrs(v)
        attrs.update({k: str(a) for k, a in v.attrs.items() if a not in (None, "")})
        ET.SubElement(mv, FMI3_TYPES[v.type], attrs)

    def vr_list(vrs: list[int]) -> str:
        return " ".join(str(k) for k in vrs)

    ms = ET.SubElement(root, "ModelStructure")
    for vr, dep in structure.outputs:
        ET.SubElement(ms, "Output", {"valueReference": str(vr), "dependencies": vr_list(dep)})
    for vr, dep in structure.derivatives:
        ET.SubElement(ms, "ContinuousStateDerivative", {"valueReference": str(vr), "dependencies": vr_list(dep)})
    for vr in structure.initial:
        ET.SubElement(ms, "InitialUnknown", {"valueReference": str(vr)})
    return root


def _build_description_3(mid: str, sources: list[str]) -> str:
    """sources/buildDescription.xml of an FMI 3.0 FMU (what ``fmpy compile`` builds from)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    bc = ET.SubElement(root, "BuildConfiguration", {
        "modelIdentifier": mid,
        "description": "pnm_fmi3.c includes pnm_fmi2.c (its fmi2 functions renamed and internal): do not "
                       "compile pnm_fmi2.c separately",
    })
    sfs = ET.SubElement(bc, "SourceFileSet", {"language": "C99"})
    for s in sources:
        ET.SubElement(sfs, "SourceFile", {"name": s})
    ET.SubElement(bc, "Library", {"name": "m", "external": "true", "description": "libm (math.h)"})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# --------------------------------------------------------------------- preparation


@dataclass
class _Job:
    identifier: str
    stage: Path  # the unzipped FMU tree
    sources: list[str]
    out_fmu: Path
    platform: str  # the binaries/ folder


def _check_ir(ir: ModelIR) -> None:
    if not _IDENT.match(ir.identifier or ""):
        raise BuildError(f"model identifier {ir.identifier!r} is not a C identifier")
    if not (ir.states or ir.outputs or ir.locals):
        raise BuildError(f"{ir.identifier}: no states, outputs or other variables, nothing for an FMU to "
                         f"compute; give the model an equation")
    names = ["time"]
    names += [v.name for v in ir.states] + [f"der({v.name})" for v in ir.states]
    names += [v.name for v in ir.inputs + ir.outputs + ir.locals + ir.parameters] + [INTERNAL_STEP_NAME]
    seen = set()
    for n in names:
        if not n:
            raise BuildError(f"{ir.identifier}: a variable has an empty name")
        if n in seen:
            raise BuildError(f"{ir.identifier}: variable name {n!r} is used twice")
        seen.add(n)
    for v in ir.parameters:
        if v.start is None:
            raise BuildError(f"{ir.identifier}: parameter {v.name!r} has no start (default) value")
        if not math.isfinite(float(v.start)):
            raise BuildError(f"{ir.identifier}: parameter {v.name!r} has the non-finite start {v.start}")
        lo, hi = getattr(v, "min", None), getattr(v, "max", None)
        for bound, word, out in ((lo, "min", lo is not None and float(v.start) < lo),
                                 (hi, "max", hi is not None and float(v.start) > hi)):
            if out:
                raise BuildError(f"{ir.identifier}: parameter {v.name!r} = {float(v.start):g} is "
                                 f"{'below' if word == 'min' else 'above'} its declared {word} {bound:g}; give it a "
                                 f"value its Modelica declaration allows (or change the {word})")


def _prepare(ir: ModelIR, out_dir: Path, internal_step: float, stage_root: Path, fmi_version: str = "2.0",
             fmi_type: str = "cs") -> _Job:
    _check_ir(ir)
    if fmi_version not in FMI_VERSIONS:
        raise BuildError(f"fmi_version must be one of {', '.join(FMI_VERSIONS)}, not {fmi_version!r}")
    if fmi_type not in FMI_TYPES:
        raise BuildError(f"fmi_type must be one of {', '.join(FMI_TYPES)}, not {fmi_type!r}")
    if not (internal_step > 0 and math.isfinite(internal_step)):
        raise BuildError(f"internal_step must be positive, not {internal_step}")
    mid = ir.identifier
    nx, nu, ny, nl, np_ = len(ir.states), len(ir.inputs), len(ir.outputs), len(ir.locals), len(ir.parameters)

    with _CASADI_LOCK:
        w = _Wrapped(
            ode=_wrap(_timed(ir.f_ode), f"{mid}_ode", [1, nx, nu, np_], "f_ode"),
            out=_wrap(_timed(ir.f_out), f"{mid}_out", [1, nx, nu, np_], "f_out"),
            init=_wrap(ir.f_init, f"{mid}_init", [np_], "f_init"),
            rate=None,
        )
        if w.ode.numel_out(0) != nx:
            raise BuildError(f"{mid}: f_ode returns {w.ode.numel_out(0)} values for {nx} states")
        if w.out.numel_out(0) != ny + nl:
            raise BuildError(f"{mid}: f_out returns {w.out.numel_out(0)} values for {ny} outputs + {nl} locals")
        if w.init.numel_out(0) != nx:
            raise BuildError(f"{mid}: f_init returns {w.init.numel_out(0)} values for {nx} states")
        w.rate = _output_rate(w.ode, w.out, f"{mid}_rate", nx, nu, np_, ny)

        p0 = [float(v.start) for v in ir.parameters]
        u0 = [float(v.start) if v.start is not None else 0.0 for v in ir.inputs]
        x0 = np.array(w.init(p0)).reshape(-1) if nx else np.zeros(0)
        sp_init_p = w.init.jac_sparsity(0, 0)
        x_exact = [len(_deps(sp_init_p, i)) == 0 for i in range(nx)]
        for i, v in enumerate(ir.states):
            if x_exact[i] and not math.isfinite(x0[i]):
                raise BuildError(f"{mid}: the start value of state {v.name!r} is {x0[i]}")
        sp_ode_t, sp_ode_x, sp_ode_u = (w.ode.jac_sparsity(0, k) for k in range(3))
        sp_out_t, sp_out_x, sp_out_u = (w.out.jac_sparsity(0, k) for k in range(3))

        stage = stage_root / mid
        src = stage / "sources"
        src.mkdir(parents=True)
        casadi_name = f"{mid}_casadi"
        cg = ca.CodeGenerator(f"{casadi_name}.c", {"with_header": True, "casadi_real": "double",
                                                    "prefix": f"{mid}_"})
        for f in (w.ode, w.out, w.init, w.rate):
            cg.add(f)
        cg.generate(str(src) + "/")
        sz = {k: max(getattr(f, f"sz_{k}")() for f in (w.ode, w.out, w.init, w.rate)) for k in ("arg", "res", "iw", "w")}

    cfile = src / f"{casadi_name}.c"
    cfile.write_text(CASADI_PRAGMA + cfile.read_text())

    # value references / ModelVariables order
    vr_x, vr_dx = 1, 1 + nx
    vr_u = vr_dx + nx
    vr_y = vr_u + nu
    vr_l = vr_y + ny
    vr_p = vr_l + nl
    vr_h = vr_p + np_
    names = (["time"] + [v.name for v in ir.states] + [f"der({v.name})" for v in ir.states]
             + [v.name for v in ir.inputs + ir.outputs + ir.locals + ir.parameters] + [INTERNAL_STEP_NAME])

    # ---- generated model header and glue
    header = f"""/* Generated by pyneuromech for {ir.name}: do not edit. */
#ifndef PNM_MODEL_{mid}_H
#define PNM_MODEL_{mid}_H

#define PNM_MODEL_IDENTIFIER {_c_string(mid)}
#define PNM_GUID "@GUID@"
#define PNM_NX {nx}
#define PNM_NU {nu}
#define PNM_NY {ny}
#define PNM_NL {nl}
#define PNM_NP {np_}
#define PNM_N_TYPED {sum(1 for v in ir.parameters + ir.outputs if v.type != "Real")} /* Integer and Boolean parameters and outputs */
#define PNM_INTERNAL_STEP {_c_double(internal_step)}
#define PNM_CO_SIMULATION {int("cs" in fmi_type)}
#define PNM_MODEL_EXCHANGE {int("me" in fmi_type)}
/* work array sizes of the CasADi functions (maximum over f_ode, f_out, f_init, the output rate) */
#define PNM_SZ_ARG {sz['arg']}
#define PNM_SZ_RES {sz['res']}
#define PNM_SZ_IW {sz['iw']}
#define PNM_SZ_W {sz['w']}

#endif
"""
    model_c = [f'/* Generated by pyneuromech for {ir.name}: do not edit. */\n#include "pnm_runtime.h"\n'
               f'#include "{casadi_name}.h"\n\n']
    model_c.append(_c_array("double", "pnm_x_start", "PNM_NX", [_c_double(v if math.isfinite(v) else 0.0) for v in x0]))
    model_c.append(_c_array("int", "pnm_x_exact", "PNM_NX", ["1" if e else "0" for e in x_exact]))
    model_c.append(_c_array("double", "pnm_u_start", "PNM_NU", [_c_double(v) for v in u0]))
    model_c.append(_c_array("double", "pnm_p_start", "PNM_NP", [_c_double(v) for v in p0]))
    p_type = {"Real": "PNM_REAL", "Integer": "PNM_INTEGER", "Boolean": "PNM_BOOLEAN"}
    model_c.append(_c_array("int", "pnm_p_type", "PNM_NP", [p_type[v.type] for v in ir.parameters]))
    model_c.append(_c_array("int", "pnm_y_type", "PNM_NY", [p_type[v.type] for v in ir.outputs]))
    model_c.append("const char *const pnm_variable_names[PNM_NVR] = {\n"
                   + "".join(f"    {_c_string(n)},\n" for n in names) + "};\n\n")
    model_c.append(f"""int pnm_eval_ode(double t, const double *x, const double *u, const double *p, double *dx, PnmWork *w)
{{
    w->arg[0] = &t;
    w->arg[1] = x;
    w->arg[2] = u;
    w->arg[3] = p;
    w->res[0] = dx;
    return {mid}_ode(w->arg, w->res, w->iw, w->w, 0);
}}

int pnm_eval_out(double t, const double *x, const double *u, const double *p, double *y, PnmWork *w)
{{
    w->arg[0] = &t;
    w->arg[1] = x;
    w->arg[2] = u;
    w->arg[3] = p;
    w->res[0] = y;
    return {mid}_out(w->arg, w->res, w->iw, w->w, 0);
}}

int pnm_eval_init(const double *p, double *x0, PnmWork *w)
{{
    w->arg[0] = p;
    w->res[0] = x0;
    return {mid}_init(w->arg, w->res, w->iw, w->w, 0);
}}

int pnm_eval_rate(double t, const double *x, const double *u, const double *p, const double *du, double *dy, PnmWork *w)
{{
    w->arg[0] = &t;
    w->arg[1] = x;
    w->arg[2] = u;
    w->arg[3] = p;
    w->arg[4] = du;
    w->res[0] = dy;
    return {mid}_rate(w->arg, w->res, w->iw, w->w, 0);
}}
""")
    model_c_text = "".join(model_c)
    (src / f"model_{mid}.c").write_text(model_c_text)
    (src / "pnm_model.h").write_text(f'/* Generated by pyneuromech. */\n#include "model_{mid}.h"\n')
    for fname in RUNTIME_FILES + (RUNTIME_FILES_FMI3 if fmi_version == "3.0" else ()):
        shutil.copyfile(RUNTIME_DIR / fname, src / fname)

    # ---- the variables, in value-reference order (one list for both FMI versions)
    variables: list[_Var] = [_Var(0, "time", "Simulation time", "independent", "continuous", None, "Real",
                                  {"unit": "s"})]
    for i, v in enumerate(ir.states):
        if x_exact[i]:
            variables.append(_Var(vr_x + i, v.name, v.description, "local", "continuous", "exact", "Real",
                                  {"unit": _unit_of(v), "start": _xml_double(x0[i])}))
        else:
            variables.append(_Var(vr_x + i, v.name, v.description, "local", "continuous", "calculated", "Real",
                                  {"unit": _unit_of(v)}))
    for i, v in enumerate(ir.states):
        variables.append(_Var(vr_dx + i, f"der({v.name})", f"der({v.description})" if v.description else "",
                              "local", "continuous", "calculated", "Real",
                              {"unit": _unit_of(v, True), "derivative": vr_x + i}))
    for i, v in enumerate(ir.inputs):
        variables.append(_Var(vr_u + i, v.name, v.description, "input", "continuous", None, "Real",
                              {"unit": v.unit, "start": _xml_double(u0[i])}))
    for i, v in enumerate(ir.outputs):
        if v.type != "Real":  # an Integer/Boolean output (a switch contact): FMI allows it discrete only
            variables.append(_Var(vr_y + i, v.name, v.description, "output", "discrete", "calculated", v.type, {}))
            continue
        variables.append(_Var(vr_y + i, v.name, v.description, "output", "continuous", "calculated", "Real",
                              {"unit": v.unit}))
    for i, v in enumerate(ir.locals):
        variables.append(_Var(vr_l + i, v.name, v.description, "local", "continuous", "calculated", "Real",
                              {"unit": v.unit}))
    for i, v in enumerate(ir.parameters):
        if v.type == "Boolean":
            variables.append(_Var(vr_p + i, v.name, v.description, "parameter", "fixed", "exact", "Boolean",
                                  {"start": "true" if p0[i] else "false"}))
            continue
        if v.type == "Integer":
            bounds = {k: str(int(b)) for k, b in (("min", v.min), ("max", v.max)) if b is not None}
            variables.append(_Var(vr_p + i, v.name, v.description, "parameter", "fixed", "exact", "Integer",
                                  {**bounds, "start": str(int(p0[i]))}))
            continue
        bounds = {k: _xml_double(b) for k, b in (("min", v.min), ("max", v.max)) if b is not None}
        variables.append(_Var(vr_p + i, v.name, v.description, "parameter", "fixed", "exact", "Real",
                              {"unit": v.unit, **bounds, "start": _xml_double(p0[i])}))
    do_step = "fmi3DoStep" if fmi_version == "3.0" else "fmi2DoStep"
    h_text = (f"Fixed RK4 step inside {do_step} (a step h uses ceil(h/_internalStep) sub-steps)"
              + ("; unused by model exchange, which its importer integrates" if "me" in fmi_type else "")
              if "cs" in fmi_type else "Unused: a model exchange FMU is integrated by its importer")
    variables.append(_Var(vr_h, INTERNAL_STEP_NAME, h_text, "parameter", "fixed", "exact", "Real",
                          {"unit": "s", "start": _xml_double(internal_step), "min": "0.0"}))
    assert [v.name for v in variables] == names and [v.vr for v in variables] == list(range(len(names)))

    def deps(sp_t: ca.Sparsity, sp_x: ca.Sparsity, sp_u: ca.Sparsity, row: int) -> list[int]:
        """The value references of the knowns an output or a derivative depends on: time (0,
        the independent variable), states and inputs."""
        return sorted(([0] if _deps(sp_t, row) else []) + [vr_x + j for j in _deps(sp_x, row)]
                      + [vr_u + j for j in _deps(sp_u, row)])

    structure = _Structure(
        outputs=[(vr_y + i, deps(sp_out_t, sp_out_x, sp_out_u, i)) for i in range(ny)],
        derivatives=[(vr_dx + i, deps(sp_ode_t, sp_ode_x, sp_ode_u, i)) for i in range(nx)],
        # outputs, der(x) and calculated states; no dependencies attribute (= may depend on all knowns)
        initial=sorted([vr_y + i for i in range(ny)] + [vr_dx + i for i in range(nx)]
                       + [vr_x + i for i in range(nx) if not x_exact[i]]),
    )
    units = sorted({u for u in ([_unit_of(v) for v in ir.states] + [_unit_of(v, True) for v in ir.states]
                                + [v.unit or "" for v in ir.inputs + ir.outputs + ir.locals + ir.parameters]
                                + ["s"]) if u})

    # ---- modelDescription.xml (and, for FMI 3.0, sources/buildDescription.xml)
    if fmi_version == "3.0":
        sources = ["pnm_fmi3.c", "pnm_solver.c", f"model_{mid}.c", f"{casadi_name}.c"]  # pnm_fmi3.c includes pnm_fmi2.c
        root = _model_description_3(ir, units, variables, structure, fmi_type)
        (src / "buildDescription.xml").write_text(_build_description_3(mid, sources))
        token_attr = "instantiationToken"
    else:
        sources = ["pnm_fmi2.c", "pnm_solver.c", f"model_{mid}.c", f"{casadi_name}.c"]
        root = _model_description_2(ir, units, variables, structure, sources, fmi_type)
        token_attr = "guid"
    ET.indent(root, space="  ")
    xml_text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"

    # ---- GUID / instantiation token: hash of everything that goes into the binary and the XML
    h = hashlib.sha256()
    h.update(xml_text.encode())
    h.update(header.encode())
    for fname in sorted(p.name for p in src.iterdir()):
        h.update(fname.encode())
        h.update((src / fname).read_bytes())
    guid = "{" + str(uuid.UUID(bytes=h.digest()[:16], version=4)) + "}"
    (src / f"model_{mid}.h").write_text(header.replace("@GUID@", guid))
    (stage / "modelDescription.xml").write_text(xml_text.replace(f'{token_attr}="@GUID@"', f'{token_attr}="{guid}"'))
    return _Job(identifier=mid, stage=stage, sources=sources, out_fmu=Path(out_dir) / f"{mid}.fmu",
                platform=PLATFORM_FMI3 if fmi_version == "3.0" else PLATFORM)


def _compile(job: _Job) -> None:
    bindir = job.stage / "binaries" / job.platform
    bindir.mkdir(parents=True, exist_ok=True)
    src = job.stage / "sources"
    run_gcc(job.identifier, CFLAGS + ["-I", str(src), "-I", str(fmi_headers_dir()), "-o",
                                      str(bindir / f"{job.identifier}.so")]
            + [str(src / s) for s in job.sources] + ["-lm"])


def run_gcc(label: str, args: list[str]) -> None:
    """Run gcc with ``args``; a BuildError naming ``label`` with gcc's first errors if it fails."""
    try:
        r = subprocess.run(["gcc", *args], capture_output=True, text=True)
    except OSError as e:
        raise BuildError(f"{label}: cannot run gcc: {e}") from e
    if r.returncode != 0:
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        first = [ln for ln in lines if "error" in ln] or lines
        raise BuildError(f"{label}: gcc failed (exit {r.returncode}):\n" + "\n".join(first[:10]))


def _package(job: _Job) -> Path:
    job.out_fmu.parent.mkdir(parents=True, exist_ok=True)
    tmp = job.out_fmu.with_name(job.out_fmu.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(job.stage.rglob("*")):
            if p.is_file():
                zf.write(p, p.relative_to(job.stage).as_posix())
    tmp.replace(job.out_fmu)
    return job.out_fmu


def build_fmu(ir: ModelIR, out_dir: Path, *, internal_step: float = 1e-4, fmi_version: str = "2.0",
              fmi_type: str = "cs") -> Path:
    """Build ``out_dir/<ir.identifier>.fmu`` and return its path: an FMI 2.0 co-simulation FMU
    (binaries/linux64) or, with ``fmi_version="3.0"``, an FMI 3.0 one (binaries/x86_64-linux) of
    the same model with the same numerics; ``fmi_type`` "me" (model exchange only) or
    "me_cs" (both interfaces in one binary) instead of "cs", in either version.

    Raises BuildError for an inconsistent ModelIR or a failed gcc (with gcc's first errors).
    Thread-safe: CasADi code generation is serialised, gcc runs concurrently.
    """
    if sys.platform != "linux":
        raise BuildError("only linux64 binaries are built")
    if fmi_version not in FMI_VERSIONS:
        raise BuildError(f"fmi_version must be one of {', '.join(FMI_VERSIONS)}, not {fmi_version!r}")
    with tempfile.TemporaryDirectory(prefix=f"pnm_{ir.identifier}_") as tmp:
        job = _prepare(ir, Path(out_dir), internal_step, Path(tmp), fmi_version, fmi_type)
        _compile(job)
        return _package(job)


def build_fmus(irs: list[ModelIR], out_dir: Path, *, internal_step: float = 1e-4,
               jobs: int | None = None, fmi_version: str = "2.0", fmi_type: str = "cs") -> list[Path]:
    """Build several FMUs (all of one FMI version); gcc runs in ``jobs`` parallel processes
    (default: CPU count)."""
    import os

    jobs = jobs or max(1, os.cpu_count() or 1)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda ir: build_fmu(ir, out_dir, internal_step=internal_step,
                                                  fmi_version=fmi_version, fmi_type=fmi_type), irs))


__all__ = ["build_fmu", "build_fmus", "BuildError", "fmi_headers_dir", "INTERNAL_STEP_NAME", "FMI_VERSIONS",
           "FMI_TYPES"]
