"""Modelica front end: pymoca flattening -> explicit ODE as CasADi functions (:class:`ModelIR`).

Steps of :func:`load_model`:

1. Lexical scan of every ``.mo`` file under ``modelica_dir`` (``pymoca_adapter.scan_source``):
   unsupported constructs (``when``, ``pre``, ``reinit``, ``assert``, ``enumeration``, ...) in the
   requested class or any class it uses raise :class:`BuildError` with ``file:line``, as do the
   uses pymoca fails on with an internal error (:func:`_unsupported_uses`: a class of the Modelica
   Standard Library, a package constant, an array of model/block components, a 2-D array) and a
   modifier of a ``final`` element (:func:`_check_final_modifications`), which pymoca takes.
   ``fixed=true`` on a variable that is not a state is refused once the model is flattened.
2. Parse all files once (pymoca), apply the adapter's workarounds, cache the merged tree
   (keyed by file paths and mtimes), and flatten the requested class with pymoca's CasADi
   generator. pymoca's ``simplify`` (alias elimination) is NOT used.
3. Scalarise: array parameters/variables become scalars named ``name[i]`` (1-based, as
   OpenModelica writes them). Parameters whose binding is a literal are the free (tunable)
   parameters; parameters bound to expressions of other parameters are substituted and
   reported as ``locals``. Inputs/outputs of sub-components (``finger.v_cap``) are unknowns
   of the flattened model, not model inputs/outputs.
4. Solve the DAE residual ``F(xdot, z, x, u, p) = 0`` for ``(xdot, z)``: block-triangular
   ordering of the Jacobian sparsity (``Sparsity.btf``), each block must be affine in its own
   unknowns (checked symbolically with ``jacobian`` / ``depends_on``) and is solved exactly
   (``solve`` of the small block), forward substitution in SX. A structurally singular
   system (e.g. ``der()`` of an algebraic variable: no index reduction here) or a non-affine
   block raise :class:`BuildError`.
"""
from __future__ import annotations

import logging
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from . import pymoca_adapter as adapter
from .errors import BuildError
from .ir import ModelIR, Variable
from .models import identifier as _identifier

logger = logging.getLogger(__name__)

__all__ = ["load_model", "classes_in", "BuildError", "clear_cache"]


def classes_in(files: list[Path]) -> list[tuple[str, str, bool]]:
    """(qualified name, kind, partial) of every class the ``files`` define, in file order
    (lexical scan; the files are not parsed)."""
    out = []
    for f in files:
        try:
            text = Path(f).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise BuildError(f"{f}: cannot read this Modelica file ({exc}); give a UTF-8 text file") from None
        masked = adapter.mask_comments_and_strings(text)
        for name, span in adapter.scan_source(text, str(f)).classes.items():
            partial = bool(re.match(r"(?:(?:encapsulated|final|replaceable|expandable)\s+)*partial\b",
                                    masked[span.start:]))
            out.append((name, span.kind, partial))
    return out


@dataclass
class _Library:
    tree: object
    scans: dict[str, adapter.SourceScan]  # file -> scan
    classes: dict[str, adapter.ClassSpan]
    files: list[str]
    short_causal: dict[str, str] = None  # short connector class name (last component) -> prefix


_CACHE: dict[tuple, _Library] = {}


def clear_cache() -> None:
    _CACHE.clear()


def _rel(path: Path) -> str:
    """Path as shown in messages: relative to the cwd when possible."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _library(modelica_dir: Path, extra: tuple[Path, ...] = ()) -> _Library:
    """Every .mo file under ``modelica_dir`` plus the ``extra`` files (a user's own models,
    which may use the package's classes), parsed into one tree."""
    modelica_dir = Path(modelica_dir)
    if not modelica_dir.is_dir():
        raise BuildError(f"{modelica_dir}: Modelica directory not found")
    files = sorted(p for p in modelica_dir.rglob("*.mo") if p.is_file())
    if not files:
        raise BuildError(f"{modelica_dir}: no .mo files")
    for f in extra:
        f = Path(f)
        if not f.is_file():
            raise BuildError(f"{f}: Modelica file not found")
        if f.suffix != ".mo":
            raise BuildError(f"{f}: not a Modelica file (.mo)")
        if f.resolve() not in {g.resolve() for g in files}:
            files.append(f)
    key = (str(modelica_dir.resolve()),) + tuple((str(f), f.stat().st_mtime_ns) for f in files)
    lib = _CACHE.get(key)
    if lib is not None:
        return lib
    from pymoca import parser  # slow import (antlr), only when parsing

    tree = None
    scans: dict[str, adapter.SourceScan] = {}
    classes: dict[str, adapter.ClassSpan] = {}
    short_causal: dict[str, str] = {}
    texts = {}
    for f in files:
        try:
            text = f.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise BuildError(f"{_rel(f)}: cannot read this Modelica file ({exc}); give a UTF-8 text file") from None
        shown = _rel(f)
        scan = adapter.scan_source(text, shown)
        if scan.mismatched_ends:
            line, name, open_ = scan.mismatched_ends[0]
            own = open_.rsplit(".", 1)[-1]
            raise BuildError(f"{shown}:{line}: 'end {name};' closes no class open there ({open_} is); Modelica "
                             f"ends a class with its own name: write 'end {own};'")
        scans[shown] = scan
        classes.update(scan.classes)
        short_causal.update(scan.short_causal)
        texts[shown] = text
    for shown, text in texts.items():
        try:
            parsed = parser.parse(adapter.rewrite_builtins(text))
        except Exception as exc:  # pymoca raises bare Exceptions / NotImplementedError
            raise BuildError(f"{shown}: pymoca cannot parse this file: {exc}") from exc
        if parsed is None:
            raise BuildError(f"{shown}: pymoca cannot parse this file")
        if tree is None:
            tree = parsed
        else:
            tree.extend(parsed)
    adapter.fix_short_causal_connectors(tree, short_causal)
    adapter.fix_modifier_scope(tree)
    lib = _Library(tree, scans, classes, [_rel(f) for f in files], short_causal)
    _CACHE[key] = lib
    return lib


def _check_constructs(class_name: str, lib: _Library) -> list[str]:
    """Raise BuildError for unsupported constructs used by ``class_name``; return its files."""
    if class_name not in lib.classes:
        short = class_name.rsplit(".", 1)[-1]
        full = sorted(c for c in lib.classes if c.rsplit(".", 1)[-1] == short and c != class_name)
        hint = f"; did you mean {' or '.join(full[:4])}? (classes are named in full)" if full else ""
        raise BuildError(f"class {class_name} not found in {', '.join(lib.files)}{hint}")
    deps = adapter.dependency_closure(class_name, lib.classes)
    hits = [h for scan in lib.scans.values() for h in scan.hits if h.class_name in deps]
    if hits:
        raise BuildError("; ".join(h.message() for h in hits))
    uses = _unsupported_uses(deps, lib)
    if uses:
        raise BuildError("; ".join(uses))
    _check_final_modifications(deps, lib)
    return sorted({lib.classes[c].file for c in deps})


def _dotted(cref) -> str:
    return ".".join(cref.to_tuple()) if hasattr(cref, "to_tuple") else str(cref)


def _member(lib: _Library, qual: str, name: str, depth: int = 0):
    """(symbol, qualified name of the class declaring it) of the element ``name`` of the class
    ``qual``, its own or inherited (looked up by name, lexically); (None, None) if none."""
    cls = adapter._find_class(lib.tree, qual) if qual else None
    if cls is None or depth > 32:
        return None, None
    if name in cls.symbols:
        return cls.symbols[name], qual
    for ext in getattr(cls, "extends", []):
        base = adapter.resolve(_dotted(ext.component), qual, lib.classes)
        if base is not None:
            sym, owner = _member(lib, base, name, depth + 1)
            if sym is not None:
                return sym, owner
    return None, None


def _final_modified(lib: _Library, cmod, qual: str, path: list[str], depth: int = 0):
    """(path, symbol, declaring class) of the first final element the class modification ``cmod``
    of an element of class ``qual`` modifies, else None."""
    from pymoca import ast

    if depth > 32:
        return None
    for arg in getattr(cmod, "arguments", []):
        em = arg.value
        if not isinstance(em, ast.ElementModification):
            continue
        cur, sym, owner = qual, None, None
        parts = list(em.component.to_tuple())
        for k, part in enumerate(parts):
            sym, owner = _member(lib, cur, part)
            if sym is None:
                break
            if getattr(sym, "final", False):
                return path + parts[:k + 1], sym, owner
            if k < len(parts) - 1:
                cur = adapter.resolve(_dotted(sym.type), owner, lib.classes)
                if cur is None:
                    sym = None
                    break
        if sym is None:
            continue
        sub = [m for m in em.modifications if isinstance(m, ast.ClassModification)]
        if sub:
            t = adapter.resolve(_dotted(sym.type), owner, lib.classes)
            if t is not None and lib.classes[t].kind != "type":
                for m in sub:
                    r = _final_modified(lib, m, t, path + parts, depth + 1)
                    if r:
                        return r
    return None


def _check_final_modifications(deps: set[str], lib: _Library) -> None:
    """A modifier of a ``final`` element (``press(finger(m=0.05))`` where Finger declares
    ``final parameter SI.Mass m = rho*pi*radius^2*length``) is an error in Modelica; pymoca takes
    it, and the FMU would expose the final parameter as settable."""
    for c in sorted(deps, key=lambda n: (lib.classes[n].file, lib.classes[n].start)):
        cls = adapter._find_class(lib.tree, c)
        if cls is None:
            continue
        found = []
        for ext in getattr(cls, "extends", []):
            base = adapter.resolve(_dotted(ext.component), c, lib.classes)
            mod = getattr(ext, "class_modification", None)
            if base is not None and mod is not None:
                r = _final_modified(lib, mod, base, [])
                if r:
                    found.append(([_dotted(ext.component).rsplit(".", 1)[-1]], r))
        for sym in cls.symbols.values():
            mod = getattr(sym, "class_modification", None)
            if mod is None or sym.name.startswith(adapter.ALIAS_PREFIX):
                continue
            t = adapter.resolve(_dotted(sym.type), c, lib.classes)
            if t is not None and lib.classes[t].kind != "type":
                r = _final_modified(lib, mod, t, [sym.name])
                if r:
                    found.append(([], r))
        if not found:
            continue
        lead, (path, fsym, owner) = found[0]
        span = lib.classes[c]
        try:
            masked = adapter.mask_comments_and_strings(Path(span.file).read_text(encoding="utf-8"))
        except OSError:
            masked = ""
        pos, line_pos = span.start, span.start
        for k, w in enumerate(lead + path):
            pat = (rf"\bextends\s+(?:[\w\s.]*?\.\s*)?{re.escape(w)}\b" if lead and k == 0
                   else rf"(?<![\w.]){re.escape(w)}\b")
            m = re.compile(pat).search(masked, pos, span.end)
            if m is None:
                break
            pos, line_pos = m.end(), m.start()
        line = masked.count("\n", 0, line_pos) + 1
        dotted = ".".join(path)
        hint = "remove the modification"
        binding = None
        ospan = lib.classes.get(owner)
        if ospan is not None:
            otext = masked if ospan.file == span.file else adapter.mask_comments_and_strings(
                Path(ospan.file).read_text(encoding="utf-8"))
            mb = re.compile(rf"\bfinal\b[^;]*?\b{re.escape(fsym.name)}\s*(?:\([^;]*?\))?\s*=\s*([^;]+?)\s*\"?\s*;"
                            ).search(otext, ospan.start, ospan.end)
            if mb:
                binding = " ".join(mb.group(1).strip(' "').split())
        if binding:
            names = []
            for w in re.findall(r"(?<![\w.])[A-Za-z_]\w*(?![\w(])", binding):
                s_, _ = _member(lib, owner, w)
                if (s_ is not None and "parameter" in s_.prefixes and not getattr(s_, "final", False)
                        and w not in names):
                    names.append(w)
            head = ".".join(path[:-1])
            if names:
                hint = "set " + ", ".join(f"{head}.{n}" if head else n for n in names) + " instead"
            binding = f" (bound to {binding} in {owner})"
        raise BuildError(f"{span.file}:{line}: {dotted} is final{binding or f' (in {owner})'} and cannot be "
                         f"modified; {hint}")


_SIMPLE_KINDS = ("type",)  # an array of a type (SI.Position x[2]) is an array of Reals


def _expand_imports(token: str, scope: str, classes: dict[str, adapter.ClassSpan]) -> str:
    """``token`` with its first name replaced by what an import of ``scope`` or an enclosing
    class makes of it (``SI.Mass`` under ``import Modelica.Units.SI;``), else as written."""
    head, _, rest = token.partition(".")
    s = scope
    while True:
        span = classes.get(s)
        if span is not None and head in span.imports:
            return span.imports[head] + ("." + rest if rest else "")
        cand = f"{s}.{head}" if s else head
        if cand in classes or not s:
            return token
        s = s.rsplit(".", 1)[0] if "." in s else ""


def _unsupported_uses(deps: set[str], lib: _Library) -> list[str]:
    """One message (file:line first) per use of a construct that pymoca 0.12 fails on with an
    internal error or flattens wrongly: a class of the Modelica Standard Library, a package
    constant, an array of model or block components, an array of more than one dimension."""
    out: list[str] = []
    msg = adapter.UNSUPPORTED_USES
    have_msl = "Modelica" in lib.classes
    msl_uses = 0
    for c in sorted(deps, key=lambda n: (lib.classes[n].file, lib.classes[n].start)):
        span = lib.classes[c]
        for tok, line in span.refs:
            full = _expand_imports(tok, c, lib.classes)
            if full.split(".", 1)[0] == "Modelica" and not have_msl:
                msl_uses += 1
                if msl_uses > 1:  # the first use says it all
                    continue
                si = full.startswith("Modelica.Units.SI") or full.startswith("Modelica.SIunits")
                what = f"{tok} ({full})" if full != tok else tok
                out.append(f"{span.file}:{line}: " + msg["msl"].format(
                    what=what, example="import SI = NeuroMechanic.Units; then SI.Mass, SI.Force, ..." if si
                    else "import SI = NeuroMechanic.Units;"))
                continue
            prefix, _, last = tok.rpartition(".")
            owner = adapter.resolve(prefix, c, lib.classes)
            if (owner is not None and lib.classes[owner].kind == "package"
                    and adapter.resolve(tok, c, lib.classes) is None
                    and _member(lib, c, tok.split(".", 1)[0])[0] is None):  # a component's name shadows
                out.append(f"{span.file}:{line}: " + msg["package constant"].format(
                    what=tok, example=f"constant Real {last} = ...; then {last}"))
    for scan in lib.scans.values():
        for a in scan.arrays:
            if a.class_name not in deps or lib.classes[a.class_name].kind == "function":
                continue
            where = f"{a.file}:{a.line}: "
            if len(a.dims) > 1:
                shown = f"{a.name}[{', '.join(a.dims)}]"
                n = a.dims[0] if a.dims[0] not in (":", "") else "n"
                out.append(where + msg["2-D array"].format(
                    what=shown, example=f"{a.type} {a.name}_1[{n}], {a.name}_2[{n}], ..."))
                continue
            cls = adapter.resolve(a.type, a.class_name, lib.classes)
            if cls is None or lib.classes[cls].kind in _SIMPLE_KINDS or (
                    cls.rsplit(".", 1)[-1] in lib.short_causal):
                continue
            # arrays of records and connectors flatten (p.a[1], c.e[1]); pymoca writes a model's or
            # a block's equations as array equations, where a product (k*x, m*der(v)) is a matrix
            # product of two columns and fails
            if lib.classes[cls].kind in ("model", "block"):
                last = a.type.rsplit(".", 1)[-1]
                out.append(where + msg["component array"].format(
                    what=f"{last} {a.name}[{', '.join(a.dims)}]",
                    example=f"{last} {a.name}1(...), {last} {a.name}2(...)"))
    if msl_uses > 1:
        k = next(i for i, m in enumerate(out) if "Modelica Standard Library" in m)
        out[k] += f" ({msl_uses - 1} more use{'s' if msl_uses > 2 else ''} of it in the model's classes)"
    return out


def _locate(pattern: str, files: list[str]) -> str:
    """Best-effort 'file:line' of the first match of ``pattern`` in ``files`` (outside comments
    and strings), else the first file."""
    pat = re.compile(pattern)
    for f in files:
        try:
            masked = adapter.mask_comments_and_strings(Path(f).read_text(encoding="utf-8"))
        except OSError:
            continue
        m = pat.search(masked)
        if m:
            return f"{f}:{masked.count(chr(10), 0, m.start()) + 1}"
    return files[0] if files else "?"


def _locate_der(name: str, files: list[str]) -> str:
    """Best-effort 'file:line' of der(<last component of name>) in ``files``."""
    return _locate(r"\bder\s*\(\s*" + re.escape(name.rsplit(".", 1)[-1]) + r"\s*\)", files)


def _locate_equation(name: str, files: list[str]) -> str:
    """Best-effort 'file:line' of the equation ``<last component of name> = ...`` in ``files``."""
    return _locate(r"(?m)^\s*" + re.escape(name.rsplit(".", 1)[-1]) + r"\s*=(?!=)", files)


def _to_float(value) -> float | None:
    """A numeric literal (possibly DM / numpy) -> float list, else None."""
    if value is None:
        return None
    if isinstance(value, (int, float, np.integer, np.floating)):
        v = float(value)
        return None if np.isnan(v) else v
    return None


def _numeric_array(value, n: int):
    """Literal value of a parameter of size n, or None if it is an expression."""
    if isinstance(value, ca.MX):
        if value.is_constant():
            value = ca.DM(ca.evalf(value))
        else:
            return None
    if isinstance(value, ca.DM):
        arr = np.array(value, dtype=float).ravel(order="F")
    elif isinstance(value, (list, tuple, np.ndarray)):
        try:
            arr = np.array(value, dtype=float).ravel()
        except (TypeError, ValueError):
            return None
    else:
        v = _to_float(value)
        if v is None:
            return None
        arr = np.array([v])
    if arr.size == 1 and n > 1:
        arr = np.full(n, arr[0])
    if arr.size != n or np.any(np.isnan(arr)):
        return None
    return arr


def _scalar_names(sym: ca.MX) -> list[str]:
    n = sym.numel()
    name = sym.name()
    return [name] if n == 1 else [f"{name}[{i + 1}]" for i in range(n)]


def _meta(var, attr, default=""):
    v = getattr(var, attr, default)
    return v if isinstance(v, str) else default


def _fmi_type(var) -> str:
    """The FMI type a Modelica Integer or Boolean variable keeps (CasADi sees a double), else Real."""
    return {bool: "Boolean", int: "Integer"}.get(getattr(var, "python_type", float), "Real")


def _bound(var, attr) -> float | None:
    """A literal, finite min/max attribute of a pymoca symbol, else None."""
    v = getattr(var, attr, None)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _undeclared(exc: Exception, source_files, class_name: str) -> str | None:
    """pymoca's KeyError for a name the model uses but nobody declares, as one line with the
    file and line of its first use (None for any other failure)."""
    import re

    if not (isinstance(exc, KeyError) and exc.args and isinstance(exc.args[0], str)):
        return None
    name = exc.args[0]
    word = re.compile(rf"(?<![\w.]){re.escape(name)}(?![\w])")
    for f in source_files:
        try:
            lines = Path(f).read_text().splitlines()
        except OSError:
            continue
        for i, line in enumerate(lines, 1):
            code = line.split("//")[0]
            if word.search(re.sub(r'"[^"]*"', "", code)):
                return (f"{f}:{i}: '{name}' is not declared (no variable, parameter, constant or class of that "
                        f"name in {class_name}); declare it or correct the name")
    return (f"{class_name} ({', '.join(map(str, source_files))}): '{name}' is not declared (no variable, parameter, "
            f"constant or class of that name); declare it or correct the name")


def load_model(class_name: str, modelica_dir: Path, extra: tuple[Path, ...] = ()) -> ModelIR:
    """Flatten ``class_name`` from the Modelica sources under ``modelica_dir`` (and the
    ``extra`` .mo files) to a ModelIR."""
    t0 = time.perf_counter()
    lib = _library(Path(modelica_dir), tuple(extra))
    span = lib.classes.get(class_name)
    if span is not None and span.kind in ("package", "connector", "record", "function", "type", "operator"):
        inner = sorted(n for n, s in lib.classes.items() if n.startswith(class_name + ".")
                       and s.kind in ("model", "block", "class"))
        hint = f", e.g. {', '.join(inner[:3])}" if inner else ""
        raise BuildError(f"{class_name} is a {span.kind}, not a model: an FMU is built from a model or block; "
                         f"give one{' of its models' if span.kind == 'package' else ''}{hint}")
    source_files = _check_constructs(class_name, lib)
    try:
        model = adapter.generate(lib.tree, class_name)
    except Exception as exc:
        undeclared = _undeclared(exc, source_files, class_name)
        if undeclared:
            raise BuildError(undeclared) from exc
        raise BuildError(f"{class_name} ({', '.join(source_files)}): pymoca cannot flatten "
                         f"this model: {type(exc).__name__}: {exc}") from exc
    ir = _build_ir(class_name, model, source_files, lib)
    logger.info("loaded %s in %.2f s", class_name, time.perf_counter() - t0)
    return ir


def _build_ir(class_name: str, model, source_files: list[str], lib: _Library) -> ModelIR:
    where = f"{class_name} ({', '.join(source_files)})"
    if model.initial_equations:
        raise BuildError(f"{where}: initial equations are not supported; use start/fixed")
    if getattr(model, "delay_states", None):
        raise BuildError(f"{where}: delay() is not supported by the pymoca build")

    # ---- classify symbols -------------------------------------------------------------
    states = list(model.states)
    der_states = list(model.der_states)
    # Causality from the class's own declarations (pymoca drops input/output of
    # components declared with a type class, e.g. RealInput; see pymoca_adapter).
    decl_in, decl_out = adapter.top_level_causality(lib.tree, class_name)
    pool = {v.symbol.name(): v for v in list(model.inputs) + list(model.alg_states)}
    missing_in = [n for n in decl_in if n not in pool]
    if missing_in:
        raise BuildError(f"{where}: declared inputs lost in flattening: {missing_in}")
    top_inputs = [pool[n] for n in decl_in]
    in_set = set(decl_in)
    algs = [v for v in list(model.alg_states) + list(model.inputs)
            if v.symbol.name() not in in_set]
    _check_fixed_algebraics(algs, source_files)
    out_names = list(decl_out)

    # ---- parameters: free (literal) vs dependent (expression) -------------------------
    free_vars, dep = [], []  # free: (var, value array); dep: parameters bound to an expression
    for v in model.parameters:
        n = v.symbol.numel()
        arr = _numeric_array(v.value, n)
        if arr is None and isinstance(v.value, ca.MX):
            dep.append(v)
        elif arr is None:
            # no binding at all: OpenModelica takes the start value (0 unless given) with a
            # warning; a parameter a user forgot to set would silently be 0 here, so refuse it
            raise BuildError(f"{where}: parameter {v.symbol.name()} has no value; give it one "
                             f"(parameter ... {v.symbol.name().rsplit('.', 1)[-1]} = VALUE) or bind it in a modifier")
        else:
            free_vars.append((v, arr))
    consts_mx = [c.symbol for c in model.constants]
    consts_vals = [ca.MX(c.value) if not isinstance(c.value, ca.MX) else c.value
                  for c in model.constants]

    # ---- scalar SX symbols -------------------------------------------------------------
    def sx_for(sym: ca.MX) -> ca.SX:
        return ca.vertcat(*[ca.SX.sym(nm) for nm in _scalar_names(sym)])

    x_mx = [v.symbol for v in states]
    xd_mx = [v.symbol for v in der_states]
    z_mx = [v.symbol for v in algs]
    u_mx = [v.symbol for v in top_inputs]
    p_mx = [v.symbol for v, _ in free_vars]
    d_mx = [v.symbol for v in dep]
    t_mx = model.time

    x_sx = [sx_for(s) for s in x_mx]
    xd_sx = [sx_for(s) for s in xd_mx]
    z_sx = [sx_for(s) for s in z_mx]
    u_sx = [sx_for(s) for s in u_mx]
    p_sx = [sx_for(s) for s in p_mx]
    t_sx = ca.SX.sym("time")

    # Dependent parameters and constants: substitute until only free parameters remain.
    sub_from = d_mx + consts_mx
    sub_to = [ca.MX(v.value) for v in dep] + consts_vals
    sub_cat = ca.vertcat(*[ca.vec(a) for a in sub_from]) if sub_from else None

    def resolve_params(exprs: list) -> list:
        exprs = [ca.MX(e) for e in exprs]
        if not sub_from:
            return exprs
        for _ in range(len(sub_from) + 2):
            if not any(ca.depends_on(ca.vec(e), sub_cat) for e in exprs if e.numel()):
                return exprs
            exprs = ca.substitute(exprs, sub_from, sub_to)
        raise BuildError(f"{where}: cyclic parameter bindings")

    dep_vals = resolve_params([v.value for v in dep])

    # ---- residual in SX ----------------------------------------------------------------
    eqs = [ca.vec(ca.MX(e)) for e in model.equations]
    res_mx = ca.vertcat(*eqs) if eqs else ca.MX(0, 1)
    res_mx = resolve_params([res_mx])[0]
    mx_in = [t_mx] + x_mx + xd_mx + z_mx + u_mx + p_mx
    sx_in = [t_sx] + x_sx + xd_sx + z_sx + u_sx + p_sx
    try:
        f_res = ca.Function("res", mx_in, [res_mx], {"allow_free": True})
        if f_res.has_free():
            raise BuildError(f"{where}: equations use unknown symbols {f_res.get_free()}")
        res = f_res.expand()(*sx_in)
    except RuntimeError as exc:
        raise BuildError(f"{where}: cannot turn the flattened equations into CasADi SX: {exc}")
    dep_fun = ca.Function("dep", [t_mx] + p_mx, dep_vals) if dep_vals else None
    # .call returns a list whatever the number of outputs (a call with one returns the bare SX)
    dep_sx = [ca.vec(e) for e in dep_fun.expand().call([t_sx, *p_sx])] if dep_fun else []

    X = ca.vertcat(*x_sx) if x_sx else ca.SX(0, 1)
    XD = ca.vertcat(*xd_sx) if xd_sx else ca.SX(0, 1)
    Z = ca.vertcat(*z_sx) if z_sx else ca.SX(0, 1)
    U = ca.vertcat(*u_sx) if u_sx else ca.SX(0, 1)
    P = ca.vertcat(*p_sx) if p_sx else ca.SX(0, 1)
    W = ca.vertcat(XD, Z)
    nw = W.numel()
    if res.numel() > 0:
        # Equations without any unknown constrain states: der() was applied to a variable that
        # an algebraic equation fixes (index > 1), which needs index reduction (also when the
        # equations are as many as the unknowns: then another unknown is left without one).
        Jw = ca.jacobian(res, W).sparsity()
        x_names_ = [nm for s in x_mx for nm in _scalar_names(s)]
        culprits = []
        rows_with_unknowns = set(Jw.row())
        for r in range(res.numel()):
            if r not in rows_with_unknowns:
                for i, nm in enumerate(x_names_):
                    if ca.depends_on(res[r], X[i]) and nm not in culprits:
                        culprits.append(nm)
        if culprits:
            raise BuildError(
                f"{'; '.join(_locate_der(nm, source_files) for nm in culprits)}: der() of a "
                f"variable fixed by an algebraic equation (one of {culprits}) needs index "
                f"reduction, which the pymoca build does not do; write an explicit velocity "
                f"state (der(s) = v)")
    if res.numel() != nw:
        raise BuildError(f"{where}: model is not balanced: {res.numel()} scalar equations for "
                         f"{nw} unknowns ({XD.numel()} derivatives, {Z.numel()} algebraics)")
    if ca.depends_on(res, t_sx):
        logger.debug("%s: equations depend on time", class_name)

    sol = _solve_explicit(res, W, where, source_files,
                          [nm for s in xd_mx for nm in _scalar_names(s)],
                          [nm for s in z_mx for nm in _scalar_names(s)])
    # sol expresses W in terms of (t, X, U, P)
    xdot = sol[:XD.numel()]
    zsol = sol[XD.numel():]

    # ---- outputs / locals --------------------------------------------------------------
    x_names = [nm for s in x_mx for nm in _scalar_names(s)]
    z_names = [nm for s in z_mx for nm in _scalar_names(s)]
    value_of = {}
    for i, nm in enumerate(x_names):
        value_of[nm] = X[i]
    for i, nm in enumerate(z_names):
        value_of[nm] = zsol[i]
    missing = [n for n in out_names if n not in value_of]
    if missing:
        raise BuildError(f"{where}: declared outputs lost in flattening: {missing}")
    var_by_name = {}
    for v in list(states) + list(algs) + list(top_inputs) + [fv for fv, _ in free_vars] + dep:
        for nm in _scalar_names(v.symbol):
            var_by_name[nm] = v
    descr = _descriptions(lib, class_name)

    def mkvar(nm, start=None):
        v = var_by_name.get(nm)
        unit, lo, hi = "", None, None
        if v is not None:
            unit = _meta(v, "unit", "")
            lo, hi = _bound(v, "min"), _bound(v, "max")
        return Variable(name=nm, description=descr.get(re.sub(r"\[\d+\]", "", nm), ""), unit=unit, start=start,
                        min=lo, max=hi)

    outputs = [mkvar(n) for n in out_names]
    for o in outputs:  # an Integer or Boolean output (a switch contact) keeps its type in the FMU
        o.type = _fmi_type(var_by_name.get(o.name))
        if o.type != "Real":
            o.unit = ""
    out_exprs = [value_of[n] for n in out_names]
    local_names = [n for n in z_names if n not in set(out_names)]
    # sub-component inputs are locals too; dependent parameters are reported as locals
    loc_exprs = [value_of[n] for n in local_names]
    locals_ = [mkvar(n) for n in local_names]
    for v, e in zip(dep, dep_sx):
        if v.symbol.name().rsplit(".", 1)[-1].startswith(adapter.ALIAS_PREFIX):
            continue  # hidden alias of the modifier-scope workaround
        for i, nm in enumerate(_scalar_names(v.symbol)):
            locals_.append(mkvar(nm))
            loc_exprs.append(e[i])

    # ---- initial states ----------------------------------------------------------------
    x0 = []
    for v in states:
        start = v.start
        n = v.symbol.numel()
        if isinstance(start, ca.MX):
            e = resolve_params([start])[0]
            fe = ca.Function("x0", [t_mx] + p_mx, [ca.vec(e)], {"allow_free": True})
            if fe.has_free():
                raise BuildError(f"{where}: start value of {v.symbol.name()} uses non-parameters "
                                 f"{fe.get_free()}")
            ex = fe.expand()(0, *p_sx)
            x0.extend([ex[i] for i in range(n)] if ex.numel() == n else [ex[0]] * n)
        else:
            arr = _numeric_array(getattr(start, "value", start), n)
            if arr is None:
                arr = np.zeros(n)
            x0.extend([ca.SX(float(a)) for a in arr])
        if not getattr(v, "fixed", True):
            logger.debug("%s: state %s has fixed=false; start used as initial value",
                         class_name, v.symbol.name())

    # time enters as the functions' first argument (a Modelica source such as a pulse or a
    # tremor reads it); a time-invariant model simply ignores it
    f_ode = ca.Function("f_ode", [t_sx, X, U, P], [xdot], ["t", "x", "u", "p"], ["xdot"])
    y = ca.vertcat(*out_exprs, *loc_exprs) if (out_exprs or loc_exprs) else ca.SX(0, 1)
    f_out = ca.Function("f_out", [t_sx, X, U, P], [y], ["t", "x", "u", "p"], ["y"])
    x0v = ca.vertcat(*x0) if x0 else ca.SX(0, 1)
    f_init = ca.Function("f_init", [P], [x0v], ["p"], ["x0"])

    st_vars = [mkvar(nm) for nm in x_names]
    x0_num = np.array(f_init(np.concatenate([a if a is not None else np.zeros(fv.symbol.numel())
                                             for fv, a in free_vars]) if free_vars else []),
                      dtype=float).ravel() if x_names else []
    for var, val in zip(st_vars, x0_num):
        var.start = float(val)
    in_vars = []
    for v in top_inputs:
        s = _numeric_array(getattr(v.start, "value", v.start), v.symbol.numel())
        for i, nm in enumerate(_scalar_names(v.symbol)):
            in_vars.append(mkvar(nm, float(s[i]) if s is not None else 0.0))
    par_vars = []
    for v, arr in free_vars:
        # a Modelica Integer or Boolean parameter keeps its type in the FMU (CasADi sees a double)
        typ = _fmi_type(v)
        for i, nm in enumerate(_scalar_names(v.symbol)):
            par_vars.append(mkvar(nm, float(arr[i]) if arr is not None else None))
            par_vars[-1].type = typ
    no_default = [p.name for p in par_vars if p.start is None]
    if no_default:
        raise BuildError(f"{where}: parameters without a value: {no_default}")
    # Outputs equal to inputs at t=0 etc. are fine; check numerics once
    p0 = np.array([p.start for p in par_vars], dtype=float)
    u0 = np.array([u.start for u in in_vars], dtype=float)
    xdot0 = np.array(f_ode(0.0, np.array(x0_num), u0, p0), dtype=float)
    if not np.all(np.isfinite(xdot0)):
        raise BuildError(f"{where}: right-hand side not finite at the start point")

    _check_discrete_outputs(outputs, f_out, np.asarray(x0_num, dtype=float), u0, p0, where, source_files)

    cls_span = lib.classes.get(class_name)
    return ModelIR(
        name=class_name,
        identifier=_identifier(class_name),
        description=descr.get("", ""),
        states=st_vars,
        inputs=in_vars,
        outputs=outputs,
        parameters=par_vars,
        f_ode=f_ode,
        f_out=f_out,
        f_init=f_init,
        locals=locals_,
        source_files=source_files if cls_span else [],
        experiment=_experiment(lib, class_name),
    )


#: Points at which an Integer or Boolean output's expression is evaluated: its start point and
#: states and inputs drawn over the scales of a press (0.1 mm .. 1 m, N, m/s, either sign).
DISCRETE_CHECK_POINTS = 64


def _check_discrete_outputs(outputs, f_out, x0, u0, p0, where: str, files: list[str]) -> None:
    """An Integer (Boolean) output must be given an Integer (Boolean) expression: Modelica
    refuses ``Integer n = x / 0.0015``, and CasADi, which sees doubles, would otherwise let the
    runtime round it (or read any non-zero as true) without a word. Every value of such an
    expression is a whole number (0 or 1) by construction, so one that is not, at the start
    point or at any of `DISCRETE_CHECK_POINTS` random states and inputs, proves a Real one."""
    typed = [(i, o) for i, o in enumerate(outputs) if o.type != "Real"]
    if not typed:
        return
    rng = np.random.default_rng(0)
    points = [(x0, u0)]
    for _ in range(DISCRETE_CHECK_POINTS):
        def draw(n):
            return rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-4, 0, n)
        points.append((x0 + draw(x0.size), u0 + draw(u0.size)))
    times = [0.0] + list(rng.uniform(0.0, 10.0, len(points) - 1))  # a time-dependent expression too
    for (x, u), t in zip(points, times):
        y = np.array(f_out(t, x, u, p0), dtype=float).ravel()
        for i, o in typed:
            v = y[i]
            if not np.isfinite(v):
                continue
            bad = (v not in (0.0, 1.0)) if o.type == "Boolean" else abs(v - round(v)) > 1e-9 * max(1.0, abs(v))
            if bad:
                kind, fix = (("Boolean", "a comparison or a Boolean expression, e.g. x_b = -s >= x_contact")
                             if o.type == "Boolean" else
                             ("Integer", "integer(...), or an if-expression of Integers, e.g. "
                                         "x_b = if -s >= 0.0015 then 1 else 0"))
                raise BuildError(f"{_locate_equation(o.name, files)}: the {kind} output '{o.name}' is given a Real "
                                 f"expression (it takes the value {v:.6g}), which Modelica refuses; give it "
                                 f"{fix}, or declare '{o.name}' Real ({where})")


def _check_fixed_algebraics(algs, files: list[str]) -> None:
    """``fixed=true`` on a variable that is not a state (an equation gives its value) over-determines
    the initialization: a standard tool refuses it, and the start value would silently lose here."""
    for v in algs:
        fixed = getattr(v, "fixed", False)
        if isinstance(fixed, (ca.MX, ca.SX, ca.DM)) or not fixed:
            continue
        name = v.symbol.name()
        last = re.escape(name.rsplit(".", 1)[-1])
        loc = _locate(rf"\b{last}\s*(?:\[[^\]]*\])?\s*\([^;]*?\bfixed\s*=\s*true\b", files)
        raise BuildError(f"{loc}: fixed=true on a variable that is not a state: {name} (an equation gives its "
                         f"value, so its start value cannot also hold at the start: the initialization is "
                         f"over-determined); remove fixed=true (its start value is then a guess, unused here)")


def _solve_explicit(res: ca.SX, W: ca.SX, where: str, files: list[str],
                    der_names: list[str], z_names: list[str]) -> ca.SX:
    """Solve ``res(W, ...) = 0`` for W block by block; every block must be affine in W."""
    nw = W.numel()
    names = der_names + z_names
    if nw == 0:
        return ca.SX(0, 1)
    J = ca.jacobian(res, W)
    sp = J.sparsity()
    if ca.sprank(sp) < nw:
        # Find unknowns that cannot be matched: typically der() of an algebraic variable.
        unmatched = _unmatched_columns(sp)
        ders = [names[c] for c in unmatched if c < len(der_names)]
        if ders:
            locs = [_locate_der(d[4:-1], files) for d in ders]
            raise BuildError("; ".join(
                f"{loc}: der() of a variable fixed by an algebraic equation ({d}) needs index "
                f"reduction, which the pymoca build does not do; write an explicit velocity "
                f"state (der(s) = v)" for loc, d in zip(locs, ders)))
        raise BuildError(f"{where}: structurally singular equation system; cannot determine "
                         f"{[names[c] for c in unmatched]}: each unknown needs an equation of its own")
    nb, rowperm, colperm, rowblock, colblock, _, _ = sp.btf()
    blocks = [(list(rowperm[rowblock[b]:rowblock[b + 1]]), list(colperm[colblock[b]:colblock[b + 1]]))
              for b in range(nb)]
    # Order blocks so each depends only on unknowns solved before it.
    order = []
    solved_cols: set[int] = set()
    pending = list(range(nb))
    dep_cols = []
    for rows, cols in blocks:
        dc = set()
        for r in rows:
            dc |= set(J[r, :].sparsity().get_col())
        dep_cols.append(dc - set(cols))
    while pending:
        progress = False
        for b in list(pending):
            if dep_cols[b] <= solved_cols:
                order.append(b)
                solved_cols |= set(blocks[b][1])
                pending.remove(b)
                progress = True
        if not progress:
            raise BuildError(f"{where}: cannot order the equation blocks (internal error)")
    sol = [None] * nw
    done_syms, done_vals = [], []
    for b in order:
        rows, cols = blocks[b]
        Rb = ca.vertcat(*[res[r] for r in rows])
        Wb = ca.vertcat(*[W[c] for c in cols])
        if done_syms:
            Rb = ca.substitute(Rb, ca.vertcat(*done_syms), ca.vertcat(*done_vals))
        A = ca.jacobian(Rb, Wb)
        if ca.depends_on(A, Wb):
            raise BuildError(f"{where}: the equations for {[names[c] for c in cols]} are not "
                             f"affine in them (nonlinear algebraic loop); the pymoca build "
                             f"needs an explicit ODE: make the loop explicit or add a state")
        b0 = ca.substitute(Rb, Wb, ca.SX.zeros(Wb.shape))
        if len(cols) == 1:
            xb = -b0 / A
        else:
            xb = -ca.solve(A, b0)
        for k, c in enumerate(cols):
            sol[c] = xb[k]
            done_syms.append(W[c])
            done_vals.append(xb[k])
    return ca.vertcat(*sol)


def _unmatched_columns(sp: ca.Sparsity) -> list[int]:
    """Columns left unmatched by a maximum bipartite matching of the sparsity pattern."""
    row, colind = sp.row(), sp.colind()
    rows_of = [list(row[colind[c]:colind[c + 1]]) for c in range(sp.size2())]
    match_row: dict[int, int] = {}

    def augment(c, seen):
        for r in rows_of[c]:
            if r in seen:
                continue
            seen.add(r)
            if r not in match_row or augment(match_row[r], seen):
                match_row[r] = c
                return True
        return False

    unmatched = []
    for c in range(sp.size2()):
        if not augment(c, set()):
            unmatched.append(c)
    return unmatched


_DECL = re.compile(r"(?P<name>[A-Za-z_]\w*)\s*(?:\[[^\]]*\])?\s*(?:\((?:[^;()\"]|\"[^\"]*\")*?\))?\s*"
                   r"(?:=\s*[^;\"]*?)?\s*\"(?P<descr>[^\"]*)\"\s*;")
_EXTENDS = re.compile(r"\bextends\s+([A-Za-z_][\w.]*)")


_COMPONENT = re.compile(r"(?:^|[;\n])\s*(?:(?:final|parameter|constant|input|output|discrete|flow|replaceable|"
                        r"inner|outer)\s+)*(?P<type>[A-Za-z_][\w.]*)\s+(?P<name>[A-Za-z_]\w*)\s*[\[(\";=]")
_NOT_TYPES = {"extends", "import", "equation", "algorithm", "model", "block", "connector", "package", "function",
              "record", "type", "class", "end", "connect", "if", "for", "when", "within", "partial", "annotation",
              "protected", "public", "initial", "der"}


def _without_annotations(text: str) -> str:
    """``text`` with every ``annotation(...)`` (balanced parentheses, strings skipped) cut out,
    so that a declaration's description is found before one (``x "descr" annotation(Dialog(
    group="Display"));``, as OMEdit writes Placement and Dialog annotations)."""
    out, i = [], 0
    for m in re.finditer(r"\bannotation\s*\(", text):
        if m.start() < i:
            continue
        out.append(text[i:m.start()])
        i = _after_parenthesis(text, m.end())
    out.append(text[i:])
    return "".join(out)


def _after_parenthesis(text: str, j: int) -> int:
    """The index after the parenthesis that closes the one opened just before ``text[j]``
    (strings, with their escaped quotes, skipped); len(text) if it never closes."""
    n, depth = len(text), 1
    while j < n and depth:
        c = text[j]
        if c == '"':
            j += 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
        elif c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        j += 1
    return j


#: The experiment annotation's settings and the FMI DefaultExperiment attribute of each.
EXPERIMENT_KEYS = {"StartTime": "startTime", "StopTime": "stopTime", "Tolerance": "tolerance",
                   "Interval": "stepSize"}


def _experiment(lib: _Library, class_name: str) -> dict[str, float]:
    """The class's own ``annotation(experiment(StartTime=..., StopTime=..., Interval=...,
    Tolerance=...))`` as DefaultExperiment attributes (an experiment annotation is not
    inherited); {} without one. A value that is not a number is a one-line BuildError."""
    span = lib.classes.get(class_name)
    if span is None:
        return {}
    try:
        body = Path(span.file).read_text(encoding="utf-8")[span.start:span.end]
    except OSError:
        return {}
    masked = adapter.mask_comments_and_strings(body)
    m = re.search(r"\bexperiment\s*\(", masked)
    if m is None:
        return {}
    args = masked[m.end():_after_parenthesis(masked, m.end()) - 1]
    if "(" in args:
        raise BuildError(f"{span.file}: {class_name}'s experiment annotation has an expression "
                         f"({' '.join(args.split())}); give StartTime, StopTime, Interval and Tolerance as numbers")
    out: dict[str, float] = {}
    for item in filter(None, (a.strip() for a in args.split(","))):
        key, _, value = (t.strip() for t in item.partition("="))
        if key not in EXPERIMENT_KEYS:
            continue
        try:
            v = float(value)
        except ValueError:
            raise BuildError(f"{span.file}: {class_name}'s experiment annotation has {key} = {value!r}; "
                             f"give it a number (e.g. {key}=0.6)") from None
        if not math.isfinite(v) or (key != "StartTime" and v <= 0):
            raise BuildError(f"{span.file}: {class_name}'s experiment annotation has {key} = {value}; "
                             f"give it a {'finite' if key == 'StartTime' else 'positive'} number")
        out[EXPERIMENT_KEYS[key]] = v
    if out.get("stopTime", math.inf) <= out.get("startTime", 0.0):
        raise BuildError(f"{span.file}: {class_name}'s experiment annotation stops at or before it starts; "
                         f"give it a StopTime after its StartTime")
    return out


def _descriptions(lib: _Library, class_name: str) -> dict[str, str]:
    """Description strings of the declarations of ``class_name`` and the classes it extends
    (lexical, best effort; the nearest declaration wins), and of its components' declarations
    under their dotted paths (``finger.c_f``: the description of ``c_f`` in the finger's
    class), as OpenModelica writes them; key "" is the class's own description."""
    out: dict[str, str] = {}

    def visit(name: str, own: bool, prefix: str, seen: set[str], depth: int) -> None:
        span = lib.classes.get(name)
        if span is None or name in seen or depth > 8:
            return
        seen.add(name)
        try:
            text = Path(span.file).read_text(encoding="utf-8")
        except OSError:
            return
        body = text[span.start:span.end]
        if own and not prefix:
            m = re.match(r"[^\"]*?\b" + re.escape(name.rsplit(".", 1)[-1]) + r"\s*\"([^\"]*)\"", body)
            if m:
                out[""] = m.group(1)
        for md in _DECL.finditer(_without_annotations(body)):
            out.setdefault(prefix + md.group("name"), md.group("descr"))
        masked = adapter.mask_comments_and_strings(body)
        for mc in _COMPONENT.finditer(masked):
            if mc.group("type") in _NOT_TYPES or mc.group("name") in _NOT_TYPES:
                continue
            cls = adapter.resolve(mc.group("type"), name, lib.classes)
            if cls is not None and cls != name:
                visit(cls, True, f"{prefix}{mc.group('name')}.", set(), depth + 1)
        for me in _EXTENDS.finditer(masked):
            base = adapter.resolve(me.group(1), name, lib.classes)
            if base is not None:
                visit(base, False, prefix, seen, depth)

    visit(class_name, True, "", set(), 0)
    return out
