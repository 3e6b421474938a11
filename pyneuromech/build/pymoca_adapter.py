"""The one place where the build works around pymoca 0.12 limitations.

Every workaround here keeps the Modelica sources standard (OpenModelica, Dymola and rumoca
read them as written); none changes what a model means.

1. ``noEvent(expr)``: pymoca does not know the builtin and fails with "Unknown function
   noEvent". The FMUs have no event handling anyway, so ``noEvent(e)`` means ``e`` here:
   :func:`rewrite_builtins` rewrites ``noEvent(`` to ``(`` in the source text (outside
   comments and strings) before parsing.
2. ``connector RealInput = input Real``: pymoca's parser drops the ``input``/``output`` base
   prefix of a short class definition, and it does not flatten a short *connector* of
   ``Real`` at all (components of that type vanish). :func:`fix_short_causal_connectors`
   turns such classes into ``type``\\ s and puts the lost prefix on every component declared
   with them (matched by the class's last name component).
   Independently of that, pymoca 0.12's flattening strips ``input``/``output`` from any
   component declared with a type class (``input SI.Force f`` loses its causality), so the
   front end takes the top-level causality from the parsed class with
   :func:`top_level_causality` instead of from pymoca's input/output lists.
3. Modifier scope: pymoca resolves the names in a component modifier in the *component's*
   scope when the component has a member of the same name, so ``finger(s_start=s_start)``
   binds ``finger.s_start`` to itself (MLS: the enclosing scope). :func:`fix_modifier_scope`
   rewrites each such reference to a hidden alias parameter ``_pnm_outer_<name> = <name>``
   declared in the enclosing class (the front end substitutes and hides these aliases).
   A parameter the enclosing class inherits (``extends``) counts as declared there, so a
   partial base class can hold the parameters its extending models pass on.
4. Package constants (``P.pi``) are not visible to pymoca's generator; the Modelica declares
   the few constants it needs locally (``constant Real pi``), which is standard Modelica.
5. Functions declared in a package or a model (``Pkg.sat``): pymoca names the CasADi
   ``Function`` of each by its qualified name, which CasADi refuses ("Function name is not
   valid"). :func:`generate` is pymoca's ``generate`` with each function class of the flattened
   tree given a CasADi-valid name (``Pkg_sat``) first; the name is only a label (the front end
   expands every call), lookup goes by the qualified name as before.
   Not used here, so not worked around: ``codegen=True`` (needs the removed ``distutils``), pymoca's
   ``simplify`` with alias detection (can drop an output aliasing a state). The front end
   never calls ``simplify``: it solves the raw flattened DAE itself (``frontend.py``).
6. Unsupported constructs (``when``, ``pre``, ``reinit``, ...): pymoca either rejects or
   silently ignores them, and its tree carries no line numbers. :func:`scan_source` finds
   them lexically (outside comments and strings) with their line and enclosing class, so the
   front end can fail with ``file:line`` in the message. The scan also lists the declarations
   with array dimensions (:class:`ArrayDecl`) and each class's dotted names with their lines
   (``ClassSpan.refs``), from which the front end finds arrays of components, 2-D arrays, package
   constants and the Modelica Standard Library (``UNSUPPORTED_USES``).
7. ``integer(x)`` (the largest Integer not greater than x, the way to give an Integer output,
   such as a contact count, a value computed from Reals): pymoca fails with "Unknown function
   integer". Its value is ``floor(x)``, which pymoca knows, and the FMUs have no events, so
   :func:`rewrite_builtins` rewrites ``integer(`` to ``floor(``; the output keeps its
   Modelica type Integer (the front end checks that only whole numbers reach it).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

# Constructs pymoca 0.12 cannot build (or would silently drop), with the advice to give.
UNSUPPORTED = {
    "when": "'when' equations are not supported by the pymoca build; "
            "write the switching as noEvent(if ...)",
    "elsewhen": "'elsewhen' is not supported by the pymoca build; "
                "write the switching as noEvent(if ...)",
    "pre": "'pre' is not supported by the pymoca build (no discrete states); "
           "keep discrete logic in the orchestrator or use a continuous state",
    "reinit": "'reinit' is not supported by the pymoca build (no events); "
              "model impacts with stiff springs instead",
    "edge": "'edge' is not supported by the pymoca build (no events)",
    "change": "'change' is not supported by the pymoca build (no events)",
    "sample": "'sample' is not supported by the pymoca build (no events)",
    "initial": "'initial()' / initial equations are not supported by the pymoca build; "
               "give states start values with fixed=true",
    "terminal": "'terminal()' is not supported by the pymoca build",
    "algorithm": "'algorithm' sections outside functions are not supported by the pymoca build; "
                 "write equations",
    "redeclare": "'redeclare' is not supported by the pymoca build (pymoca keeps the original component's "
                 "equations beside the new one's, so the model comes out unbalanced); declare the component "
                 "with your class in a model of your own (extend the partial model, as Examples.LinearPress "
                 "extends BaseClasses.PartialPress), or change the component by modifiers",
    "assert": "'assert' is not supported by the pymoca build (pymoca cannot read it, in an equation section "
              "or a function, and the FMUs make no run-time checks); remove it and check the condition "
              "outside the model",
    "enumeration": "enumeration types are not supported by the pymoca build; use an Integer parameter "
                   "(parameter Integer mode = 1 \"1: off, 2: on\") or a Boolean one",
}
# Constructs found by the front end's checks of the scan (not by a keyword), same form.
UNSUPPORTED_USES = {
    "component array": "arrays of model or block components ({what}) are not supported by the pymoca build "
                       "(it cannot flatten their equations); write the components one by one ({example})",
    "2-D array": "arrays of more than one dimension ({what}) are not supported by the pymoca build (it "
                 "makes scalars of 1-D arrays only); declare one 1-D array per column ({example}), as "
                 "Components.PartialTableButton declares x_tab, f_press and f_release",
    "package constant": "package constants ({what}) are not visible to the pymoca build; declare the "
                        "constant in the model that uses it ({example})",
    "msl": "{what} is from the Modelica Standard Library, which is not available to this build; use "
           "NeuroMechanic.Units for SI types ({example}) and the NeuroMechanic package's own components "
           "and sources (NeuroMechanic.Sources)",
}
# Keywords that are unsupported by themselves, and those only when called like a function.
_KEYWORDS = {"when", "elsewhen", "algorithm", "redeclare"}
_CALLS = {"pre", "reinit", "edge", "change", "sample", "initial", "terminal", "assert", "enumeration"}

_CLASS_KINDS = r"(model|block|class|connector|package|function|record|type|operator)"
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z_0-9]*(?:\s*\.\s*[A-Za-z_][A-Za-z_0-9]*)*")


def mask_comments_and_strings(text: str) -> str:
    """Return ``text`` with comments and string literals replaced by spaces (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append('"' + re.sub(r"[^\n]", " ", text[i + 1:j - 1]) + '"')
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


#: Builtin calls pymoca does not know, and what they are rewritten to (workarounds 1 and 7).
_BUILTINS = {"noEvent": "(", "integer": "floor("}


def rewrite_builtins(text: str) -> str:
    """Rewrite ``noEvent(`` to ``(`` and ``integer(`` to ``floor(`` outside comments and
    strings (workarounds 1 and 7)."""
    masked = mask_comments_and_strings(text)
    parts, last = [], 0
    for m in re.finditer(r"(?<![\w.])(noEvent|integer)\s*\(", masked):
        parts.append(text[last:m.start()])
        parts.append(_BUILTINS[m.group(1)])
        last = m.end()
    parts.append(text[last:])
    return "".join(parts)


@dataclass
class ClassSpan:
    """A class found lexically in a source file."""

    name: str  # fully qualified
    file: str
    start: int  # offset of the class header
    end: int  # offset after 'end Name;' (or the ';' of a short definition)
    kind: str = "class"  # model, block, function, package, ...
    imports: dict[str, str] = field(default_factory=dict)  # alias -> qualified name
    body_tokens: set[str] = field(default_factory=set)
    # (dotted name, line) of each dotted name in the class's own text outside annotations
    refs: list[tuple[str, int]] = field(default_factory=list)


@dataclass
class ArrayDecl:
    """A declaration with array dimensions (``HillMuscle m[2]``, ``Real tab[4, 2]``)."""

    type: str  # the type as written (``NeuroMechanic.Components.HillMuscle``)
    name: str
    dims: list[str]  # each dimension's text, type dimensions (Real[4] x) first
    file: str
    line: int
    class_name: str  # innermost enclosing class, fully qualified


@dataclass
class Hit:
    """An unsupported construct found in a source file."""

    construct: str
    file: str
    line: int
    class_name: str  # innermost enclosing class, fully qualified ("" if none)

    def message(self) -> str:
        text = UNSUPPORTED[self.construct]
        if self.construct == "enumeration" and self.class_name:
            text = text.replace("enumeration types", f"enumeration types ({self.class_name.rsplit('.', 1)[-1]})")
        return f"{self.file}:{self.line}: {text}"


@dataclass
class SourceScan:
    classes: dict[str, ClassSpan]
    hits: list[Hit]
    short_causal: dict[str, str]  # short connector class name (last component) -> prefix
    # (line, name, open class) of each 'end NAME;' that names no class open where it stands
    mismatched_ends: list[tuple[int, str, str]] = field(default_factory=list)
    arrays: list[ArrayDecl] = field(default_factory=list)  # declarations with dimensions


def scan_source(text: str, file: str) -> SourceScan:
    """Lexically index classes, unsupported constructs and short causal connectors."""
    masked = mask_comments_and_strings(text)
    line_starts = [0] + [m.end() for m in re.finditer(r"\n", masked)]

    def line_of(pos: int) -> int:
        lo, hi = 0, len(line_starts) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if line_starts[mid] <= pos:
                lo = mid
            else:
                hi = mid - 1
        return lo + 1

    within = ""
    m = re.match(r"\s*within\s*([A-Za-z_][\w.]*)?\s*;", masked)
    if m and m.group(1):
        within = m.group(1)
    header = re.compile(
        r"\b(?:(?:partial|encapsulated|final|replaceable|expandable|pure|impure|operator)\s+)*"
        + _CLASS_KINDS + r"\s+(?P<extends>extends\s+)?(?P<name>[A-Za-z_]\w*)\s*(?P<short>=)?")
    end_re = re.compile(r"\bend\s+([A-Za-z_]\w*)\s*;")
    events = []
    for mh in header.finditer(masked):
        if mh.group(1) == "function" and not mh.group("extends") and masked.startswith("(", mh.end()):
            continue  # 'function f(p = 1)': a function's partial application in an expression, no class
        events.append((mh.start(), "open", mh))
    for me in end_re.finditer(masked):
        events.append((me.start(), "close", me))
    events.sort(key=lambda e: e[0])
    stack: list[ClassSpan] = []
    classes: dict[str, ClassSpan] = {}
    spans: list[ClassSpan] = []
    short_causal: dict[str, str] = {}
    mismatched: list[tuple[int, str, str]] = []
    for pos, kind, mm in events:
        if kind == "open":
            name = mm.group("name")
            parent = stack[-1].name if stack else within
            qual = f"{parent}.{name}" if parent else name
            if mm.group("short"):  # short class definition: ends at the next ';'
                semi = masked.find(";", mm.end())
                span = ClassSpan(qual, file, pos, semi + 1 if semi >= 0 else len(masked), mm.group(1))
                classes[qual] = span
                spans.append(span)
                rhs = masked[mm.end():span.end]
                mc = re.match(r"\s*(input|output)\s+Real\b", rhs)
                if mc and mm.group(1) == "connector":
                    short_causal[name] = mc.group(1)
                span.body_tokens = {t.replace(" ", "") for t in _TOKEN.findall(rhs)}
                continue
            span = ClassSpan(qual, file, pos, len(masked), mm.group(1))
            stack.append(span)
            classes[qual] = span
            spans.append(span)
        else:
            if stack and stack[-1].name.rsplit(".", 1)[-1] == mm.group(1):
                span = stack.pop()
                span.end = mm.end()
            elif (stack and mm.group(1) not in ("if", "for", "when", "while")
                  and mm.group(1) not in {s.name.rsplit(".", 1)[-1] for s in stack}):
                mismatched.append((line_of(pos), mm.group(1), stack[-1].name))
    # Imports and referenced names of each class (its own text, nested classes excluded).
    for span in spans:
        own = list(masked[span.start:span.end])
        for other in spans:
            if other is not span and span.start < other.start and other.end <= span.end:
                for k in range(other.start, other.end):
                    own[k - span.start] = " "
        own_text = "".join(own)
        for mi in re.finditer(r"\bimport\s+([A-Za-z_]\w*)\s*=\s*([A-Za-z_][\w.]*)\s*;", own_text):
            span.imports[mi.group(1)] = mi.group(2)
        for mi in re.finditer(r"\bimport\s+([A-Za-z_][\w.]*?)(\.\*)?\s*;", own_text):
            if mi.group(2) is None:
                span.imports[mi.group(1).rsplit(".", 1)[-1]] = mi.group(1)
        span.body_tokens |= {t.replace(" ", "") for t in _TOKEN.findall(own_text)}
        for mt in _TOKEN.finditer(blank_annotations(own_text)):
            if "." in mt.group(0) and (mt.start() == 0 or own_text[mt.start() - 1] != "."):
                span.refs.append((re.sub(r"\s+", "", mt.group(0)), line_of(span.start + mt.start())))
    # Unsupported constructs, attributed to the innermost enclosing class.
    hits: list[Hit] = []
    pattern = re.compile(r"\b(" + "|".join(sorted(_KEYWORDS | _CALLS)) + r")\b(\s*\()?")
    for mk in pattern.finditer(masked):
        word = mk.group(1)
        initial_section = word == "initial" and re.match(r"\s*(equation|algorithm)\b",
                                                         masked[mk.end(1):])
        if word in _CALLS and not mk.group(2) and not initial_section:
            continue
        if word == "algorithm" and re.search(r"\binitial\s*$", masked[max(0, mk.start() - 12):mk.start()]):
            continue  # reported as 'initial'
        # 'end when;' closes a when that was already reported
        if re.search(r"\bend\s*$", masked[max(0, mk.start() - 10):mk.start()]):
            continue
        enclosing = [s for s in spans if s.start <= mk.start() < s.end]
        enclosing.sort(key=lambda s: s.end - s.start)
        if word == "algorithm" and enclosing and enclosing[0].kind == "function":
            continue  # algorithms inside functions are fine
        hits.append(Hit(word, file, line_of(mk.start()), enclosing[0].name if enclosing else ""))
    arrays: list[ArrayDecl] = []
    for md in _ARRAY_DECL.finditer(masked):
        dims = [d for g in ("tdims", "dims") if md.group(g) for d in _split_top(md.group(g)[1:-1])]
        enclosing = sorted((s for s in spans if s.start <= md.start("name") < s.end), key=lambda s: s.end - s.start)
        arrays.append(ArrayDecl(re.sub(r"\s+", "", md.group("type")), md.group("name"), dims, file,
                                line_of(md.start("name")), enclosing[0].name if enclosing else ""))
    return SourceScan(classes, hits, short_causal, mismatched, arrays)


# Words that start no declaration (a declaration is 'prefixes Type[dims] name[dims]').
_NOT_A_TYPE = ("and|or|not|if|then|else|elseif|for|loop|in|while|end|equation|algorithm|initial|protected|public|"
               "extends|import|within|return|break|each|final|der|connect|annotation|constrainedby|external|"
               "encapsulated|partial|model|block|class|connector|package|function|record|type|operator|when|"
               "elsewhen|redeclare|replaceable|parameter|constant|input|output|discrete|flow|stream|inner|outer|"
               "true|false|time")
# a declaration with dimensions only (the trailing conditional fails one with neither)
_ARRAY_DECL = re.compile(
    r"(?:^|(?<=[;\n]))\s*(?:(?:redeclare|final|replaceable|inner|outer|parameter|constant|discrete|input|output|"
    r"flow|stream)\s+)*(?!(?:" + _NOT_A_TYPE + r")\b)(?P<type>[A-Za-z_]\w*(?:\s*\.\s*[A-Za-z_]\w*)*)\s*"
    r"(?P<tdims>\[[^\]\[;]*\])?\s+(?!(?:" + _NOT_A_TYPE + r")\b)(?P<name>[A-Za-z_]\w*)\s*(?P<dims>\[[^\]\[;]*\])?"
    r"(?(tdims)|(?(dims)|(?!)))")


def _split_top(text: str) -> list[str]:
    """``text`` split at its commas outside parentheses and braces."""
    out, depth, last = [], 0, 0
    for i, c in enumerate(text):
        if c in "({":
            depth += 1
        elif c in ")}":
            depth -= 1
        elif c == "," and depth == 0:
            out.append(text[last:i].strip())
            last = i + 1
    out.append(text[last:].strip())
    return out


def blank_annotations(masked: str) -> str:
    """``masked`` (comments and strings already blanked) with every ``annotation(...)`` blanked too
    (newlines kept, so offsets and lines stay)."""
    out, i = [], 0
    for m in re.finditer(r"\bannotation\s*\(", masked):
        if m.start() < i:
            continue
        out.append(masked[i:m.start()])
        j, depth = m.end(), 1
        while j < len(masked) and depth:
            depth += {"(": 1, ")": -1}.get(masked[j], 0)
            j += 1
        out.append(re.sub(r"[^\n]", " ", masked[m.start():j]))
        i = j
    out.append(masked[i:])
    return "".join(out)


def resolve(token: str, scope: str, classes: dict[str, ClassSpan]) -> str | None:
    """Resolve a (possibly dotted) name as Modelica lookup would, lexically, from ``scope``."""
    head, _, rest = token.partition(".")
    s = scope
    while True:
        span = classes.get(s)
        if span is not None and head in span.imports:
            cand = span.imports[head] + ("." + rest if rest else "")
            return cand if cand in classes else None
        cand = f"{s}.{token}" if s else token
        if cand in classes:
            return cand
        if not s:
            return None
        s = s.rsplit(".", 1)[0] if "." in s else ""


def dependency_closure(class_name: str, classes: dict[str, ClassSpan]) -> set[str]:
    """Classes ``class_name`` uses (extends, component types, ...), found lexically."""
    seen: set[str] = set()
    todo = [class_name]
    while todo:
        c = todo.pop()
        if c in seen or c not in classes:
            continue
        seen.add(c)
        scope = c
        for tok in classes[c].body_tokens:
            r = resolve(tok, scope, classes)
            if r is not None and r not in seen:
                todo.append(r)
    return seen


def fix_short_causal_connectors(tree, short_causal: dict[str, str]) -> None:
    """Workaround 2: make ``connector X = input Real`` usable by pymoca (mutates ``tree``)."""
    if not short_causal:
        return

    def walk(cls):
        for name, sub in cls.classes.items():
            if name in short_causal and getattr(sub, "is_short_class_definition", False):
                sub.type = "type"
            walk(sub)
        for sym in cls.symbols.values():
            t = getattr(sym, "type", None)
            tname = getattr(t, "name", None)
            if tname is None:
                continue
            last = _last_name(t)
            prefix = short_causal.get(last)
            if prefix and prefix not in sym.prefixes:
                sym.prefixes.append(prefix)

    walk(tree)


def _last_name(cref) -> str:
    while getattr(cref, "child", None):
        cref = cref.child[0]
    return cref.name.rsplit(".", 1)[-1]


ALIAS_PREFIX = "_pnm_outer_"


def fix_modifier_scope(tree) -> None:
    """Workaround 3: make component modifiers refer to the enclosing class (mutates ``tree``).

    Only references to parameters/constants declared in the enclosing class are rewritten.
    """
    import copy

    from pymoca import ast

    def crefs(node, out):
        if isinstance(node, ast.ComponentRef):
            out.append(node)
            for idx in node.indices:
                for e in idx or []:
                    if e is not None:
                        crefs(e, out)
        elif isinstance(node, ast.Expression):
            for o in node.operands:
                crefs(o, out)
        elif isinstance(node, ast.IfExpression):
            for o in list(node.conditions) + list(node.expressions):
                crefs(o, out)
        elif isinstance(node, ast.Array):
            for o in node.values:
                crefs(o, out)

    def mod_values(cmod, out):
        for arg in getattr(cmod, "arguments", []):
            em = arg.value
            if not isinstance(em, ast.ElementModification):
                continue
            for m in em.modifications:
                if isinstance(m, ast.ClassModification):
                    mod_values(m, out)
                else:
                    crefs(m, out)

    simple = {"Real", "Integer", "Boolean", "String"}

    builtin_of: dict[str, str] = {}  # a short type's name -> the builtin it extends (Position -> Real)

    def collect_types(cls):
        for name, sub in cls.classes.items():
            if sub.type == "type" or getattr(sub, "is_short_class_definition", False):
                simple.add(name)
                base = [_last_name(e.component) for e in getattr(sub, "extends", [])]
                if base and base[0] in ("Real", "Integer", "Boolean", "String"):
                    builtin_of[name] = base[0]
            collect_types(sub)

    collect_types(tree)

    def walk(cls, qual: str):
        for name, sub in cls.classes.items():
            walk(sub, f"{qual}.{name}" if qual else name)
        own = cls.symbols
        visible = {}
        for base in reversed(_bases(tree, cls, qual.rsplit(".", 1)[0] if "." in qual else "")):
            visible.update(base.symbols)
        visible.update(own)
        new = {}
        for sym in list(own.values()):
            cmod = getattr(sym, "class_modification", None)
            if cmod is None or _last_name(sym.type) in simple:
                continue  # attribute modifiers of simple types are resolved correctly
            refs = []
            mod_values(cmod, refs)
            for ref in refs:
                target = visible.get(ref.name)
                if target is None or ref.name.startswith(ALIAS_PREFIX):
                    continue
                if not ({"parameter", "constant"} & set(target.prefixes)):
                    continue
                alias = ALIAS_PREFIX + ref.name
                if ref.name not in own:  # inherited: a base class may hold its own alias
                    alias += "__" + (qual.rsplit(".", 1)[-1] or "root")
                if alias not in own and alias not in new:
                    a = copy.copy(target)
                    a.name = alias
                    a.prefixes = ["parameter"]
                    # the alias lives in this class, where the target's type name (SI.Position,
                    # under an import of the base class's file) may not resolve: its builtin
                    base = builtin_of.get(_last_name(target.type))
                    if base is not None:
                        a.type = ast.ComponentRef(name=base)
                    a.comment = "alias of " + ref.name + " (pymoca modifier-scope workaround)"
                    a.class_modification = copy.deepcopy(target.class_modification) \
                        if target.class_modification is not None else None
                    # bind the alias to the original: replace (or add) the 'value' modification
                    binding = [ast.ComponentRef(name=ref.name)]
                    if a.class_modification is None:
                        a.class_modification = ast.ClassModification()
                    for g in a.class_modification.arguments:
                        g.scope = cls  # the alias lives (and is resolved) in this class
                    vals = [g for g in a.class_modification.arguments
                            if isinstance(g.value, ast.ElementModification)
                            and g.value.component.name == "value"]
                    if vals:
                        for g in vals:
                            g.value.modifications = binding
                    else:
                        arg = ast.ClassModificationArgument()
                        arg.value = ast.ElementModification(
                            component=ast.ComponentRef(name="value"), modifications=binding)
                        arg.scope = cls
                        a.class_modification.arguments.append(arg)
                    a.value = ast.ComponentRef(name=ref.name)
                    a.order = target.order
                    new[alias] = a
                ref.name = alias
        own.update(new)

    walk(tree, "")


def _find_class(tree, dotted: str):
    cls = tree
    for part in dotted.split("."):
        cls = cls.classes.get(part)
        if cls is None:
            return None
    return cls


def _direct_bases(tree, cls, scope: str) -> list[tuple[object, str]]:
    """(class, its enclosing scope) of each class ``cls`` extends, looked up by name from
    ``scope`` (the qualified name of the class enclosing ``cls``) outwards."""
    out = []
    for ext in getattr(cls, "extends", []):
        comp = getattr(ext, "component", None)
        if comp is None:
            continue
        ename = str(comp) if not hasattr(comp, "to_tuple") else ".".join(comp.to_tuple())
        s = scope
        while True:
            qual = f"{s}.{ename}" if s else ename
            base = _find_class(tree, qual)
            if base is not None:
                out.append((base, qual.rsplit(".", 1)[0] if "." in qual else ""))
                break
            if not s:
                break
            s = s.rsplit(".", 1)[0] if "." in s else ""
    return out


def _bases(tree, cls, scope: str) -> list:
    """Every class ``cls`` inherits from, nearest first (depth first)."""
    out, todo, seen = [], list(_direct_bases(tree, cls, scope)), set()
    while todo:
        base, s = todo.pop(0)
        if id(base) in seen:
            continue
        seen.add(id(base))
        out.append(base)
        todo.extend(_direct_bases(tree, base, s))
    return out


def top_level_causality(tree, class_name: str) -> tuple[list[str], list[str]]:
    """Names of the inputs and outputs declared in ``class_name`` (and the classes it
    extends, looked up by name), in declaration order."""
    inputs: list[str] = []
    outputs: list[str] = []
    seen = set()

    def visit(cls, scope: str):
        if id(cls) in seen:
            return
        seen.add(id(cls))
        for base, s in _direct_bases(tree, cls, scope):
            visit(base, s)
        for sym in sorted(cls.symbols.values(), key=lambda x: x.order):
            if "input" in sym.prefixes and sym.name not in inputs:
                inputs.append(sym.name)
            elif "output" in sym.prefixes and sym.name not in outputs:
                outputs.append(sym.name)

    cls = _find_class(tree, class_name)
    if cls is not None:
        visit(cls, class_name.rsplit(".", 1)[0] if "." in class_name else "")
    return inputs, outputs


def casadi_name(name: str) -> str:
    """A valid CasADi function name for the Modelica class ``name`` (``Pkg.sat`` -> ``Pkg_sat``:
    a letter first, then letters, digits and single underscores)."""
    out = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9]", "_", name)).strip("_")
    return out if out[:1].isalpha() else "f_" + out


def generate(tree, class_name: str):
    """Workaround 5: pymoca's ``generator.generate(tree, class_name)``, with the functions of the
    flattened tree named as CasADi allows."""
    from pymoca import ast
    from pymoca.backends.casadi import generator
    from pymoca.tree import flatten

    flat = flatten(tree, ast.ComponentRef.from_string(class_name))
    for cls in flat.classes.values():
        if cls.type == "function" and "." in cls.name:
            cls.name = casadi_name(cls.name)
    gen = generator.Generator(flat, class_name, generator._merge_default_options(None))
    generator.GeneratorWalker().walk(gen, flat)
    return gen.model
