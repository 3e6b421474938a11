"""Hand-made CasADi ModelIRs for the orchestrator tests (test_contract.py, test_fmi_layer.py).

- `button_ir`: a toy button that meets the contract in fmus/README.md: a cap of mass m on a
  spring k and damper d, pushed down by f_contact; s_cap, v_cap; x_b = travel = -s_cap (m).
  Keyword arguments make non-conforming variants (declarations or behaviour).
- `nan_button_ir`: the toy button turning NaN once its cap is pressed 0.5 mm.
- `nan_ir`: der(x) = -sqrt(x), x(0) = x0: x crosses 0 at t = 2 sqrt(x0) and becomes NaN.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path

import casadi as ca
import numpy as np

from pyneuromech.build.ir import ModelIR, Variable

M, K, D = 0.01, 400.0, 2.0  # kg, N/m, N.s/m: omega0 = 200 rad/s, zeta = 0.5
X_MAKE, X_BREAK = 2.0e-3, 1.2e-3


def button_ir(identifier: str = "ToyButton", *, drop: tuple[str, ...] = (), x_b_as_parameter: bool = False,
              units: dict[str, str] | None = None, x_make: float = X_MAKE, x_break: float = X_BREAK,
              with_start: bool = True, k: float = K, d: float = D, s_cap_of=lambda s: s,
              x_b_of=lambda s: -s, x_b_type: str = "Real", v_cap_of=lambda v: v) -> ModelIR:
    """s_cap_of / x_b_of: the outputs s_cap and x_b as expressions of the cap position s (the
    contract: s and -s); k, d: the spring rate and damping; x_b_type: x_b's FMI type."""
    units = {"f_contact": "N", "s_finger": "m", "s_cap": "m", "v_cap": "m/s", "x_b": "m", **(units or {})}
    params = [Variable("m", "cap mass", "kg", M), Variable("k", "spring rate", "N/m", k),
              Variable("d", "damping", "N.s/m", d)]
    tu = units["x_b"] if x_b_type == "Real" else ""  # the thresholds are in x_b's unit
    params += [Variable("x_make", "make travel", tu, x_make), Variable("x_break", "break travel", tu, x_break)]
    if with_start:
        params.append(Variable("s_finger_start", "finger start height", units.get("s_finger_start", "m"), 0.01))
    if x_b_as_parameter:
        params.append(Variable("x_b", "transducer (wrongly a parameter)", units["x_b"], 0.0))
    params = [p for p in params if p.name not in drop]
    pi = {p.name: i for i, p in enumerate(params)}
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 2), ca.SX.sym("p", len(params))
    m, k, d = p[pi["m"]], p[pi["k"]], p[pi["d"]]
    force = -u[0] - k * x[0] - d * x[1]
    outs = [Variable("s_cap", "cap top position", units["s_cap"]), Variable("v_cap", "cap velocity", units["v_cap"])]
    y = [s_cap_of(x[0]), v_cap_of(x[1])]
    if not x_b_as_parameter:
        outs.append(Variable("x_b", "travel", units["x_b"] if x_b_type == "Real" else "", type=x_b_type))
        y.append(x_b_of(x[0]))
    return ModelIR(
        name="Toy.Button", identifier=identifier, description="mass-spring-damper button",
        states=[Variable("cap.s", "cap position", "m"), Variable("cap.v", "cap velocity", "m/s")],
        inputs=[Variable("f_contact", "contact force, down", units["f_contact"], 0.0),
                Variable("s_finger", "finger pulp surface", units["s_finger"], 0.01)],
        outputs=outs, parameters=params,
        f_ode=ca.Function("f_ode", [x, u, p], [ca.vertcat(x[1], force / m)]),
        f_out=ca.Function("f_out", [x, u, p], [ca.vertcat(*y)]),
        f_init=ca.Function("f_init", [p], [ca.DM([0.0, 0.0])]),
    )


def mm_button_ir(identifier: str = "ToyInMm") -> ModelIR:
    """The conforming toy button with its positions in mm and its cap velocity in mm/s (the
    dynamics unchanged, in SI inside): the same button in other units of the same quantities."""
    return button_ir(identifier, units={"s_cap": "mm", "v_cap": "mm/s", "s_finger": "mm", "s_finger_start": "mm",
                                        "x_b": "mm"}, s_cap_of=lambda s: 1e3 * s, v_cap_of=lambda v: 1e3 * v,
                     x_b_of=lambda s: -1e3 * s, x_make=X_MAKE * 1e3, x_break=X_BREAK * 1e3)


def contact_button_ir(identifier: str = "ContactButton", closes_at: float = X_MAKE) -> ModelIR:
    """The toy button with a switch contact for x_b: a Boolean, true from `closes_at` of
    travel on (m), and no x_make / x_break (the contract's Boolean x_b)."""
    return button_ir(identifier, drop=("x_make", "x_break"), x_b_type="Boolean",
                     x_b_of=lambda s: ca.if_else(-s >= closes_at, 1, 0))


def counter_button_ir(identifier: str = "CounterButton") -> ModelIR:
    """The toy button with an Integer x_b: its travel in whole 0.1 mm steps (an encoder's
    count), with x_make = 20 (2 mm) and x_break = 12 (1.2 mm) counts."""
    return button_ir(identifier, x_b_type="Integer", x_make=20.0, x_break=12.0,
                     x_b_of=lambda s: ca.floor(-s / 1e-4 + 1e-9))


def press_ir(identifier: str = "ToyPress", x_b_type: str = "Real") -> ModelIR:
    """A toy press model with the fused path's variables (fmus/README.md): a 10 g finger
    pushed down by 2 N per unit of agonist excitation against a 50 N/m spring to its start
    height and 1 N.s/m of damping, no button. x_b is the travel below the start height (Real,
    make 2 mm, break 1.5 mm) or, with x_b_type="Boolean", a contact closed from 2 mm of travel
    (no thresholds)."""
    from pyneuromech.cosim import SIGNALS

    params = [Variable("s_start", "start height", "m", 0.0)]
    if x_b_type != "Boolean":
        params += [Variable("x_make", "make travel", "m", 2e-3), Variable("x_break", "break travel", "m", 1.5e-3)]
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 2), ca.SX.sym("p", len(params))
    travel = p[0] - x[0]
    f_ag, f_an = 2.0 * u[0], 2.0 * u[1]
    acc = (-f_ag + f_an + 50.0 * travel - 1.0 * x[1]) / 0.01
    xb = ca.if_else(travel >= 2e-3, 1, 0) if x_b_type == "Boolean" else travel
    zero = ca.SX(0)
    values = {"s_finger": x[0], "v_finger": x[1], "f_contact": zero, "delta": zero, "s_cap": ca.SX(-1.0),
              "v_cap": zero, "x_b": xb, "f_ag": f_ag, "f_an": f_an, "a_ag": u[0], "a_an": u[1], "fc_ag": f_ag,
              "fc_an": f_an}
    units = {"s_finger": "m", "v_finger": "m/s", "f_contact": "N", "delta": "m", "s_cap": "m", "v_cap": "m/s",
             "x_b": "m" if x_b_type == "Real" else "", "f_ag": "N", "f_an": "N", "a_ag": "1", "a_an": "1",
             "fc_ag": "N", "fc_an": "N"}
    return ModelIR(
        name="Toy.Press", identifier=identifier, description="finger on a spring, no button",
        states=[Variable("finger.s", "finger position", "m"), Variable("finger.v", "finger velocity", "m/s")],
        inputs=[Variable("u_ag", "agonist excitation", "1", 0.0), Variable("u_an", "antagonist excitation", "1", 0.0)],
        outputs=[Variable(n, n, units[n], type=x_b_type if n == "x_b" else "Real") for n in SIGNALS],
        parameters=params,
        f_ode=ca.Function("f_ode", [x, u, p], [ca.vertcat(x[1], acc)]),
        f_out=ca.Function("f_out", [x, u, p], [ca.vertcat(*[values[n] for n in SIGNALS])]),
        f_init=ca.Function("f_init", [p], [ca.vertcat(p[0], 0.0)]),
    )


def nan_button_ir(identifier: str = "NanButton") -> ModelIR:
    """The toy button with a term sqrt(s_cap + 0.5 mm) in its cap acceleration: it meets the
    contract, and its state becomes NaN once the cap is pressed down 0.5 mm."""
    from dataclasses import replace

    ir = button_ir(identifier)
    f = ir.f_ode
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 2), ca.SX.sym("p", f.size1_in(2))
    dx = f(x, u, p)
    return replace(ir, f_ode=ca.Function("f_ode", [x, u, p], [ca.vertcat(dx[0], dx[1] + ca.sqrt(x[0] + 5e-4))]))


def nan_ir(identifier: str = "NanTank") -> ModelIR:
    x, u, p = ca.SX.sym("x", 1), ca.SX.sym("u", 0), ca.SX.sym("p", 1)
    return ModelIR(
        name="Toy.NanTank", identifier=identifier, description="der(x) = -sqrt(x): NaN after t = 2 sqrt(x0)",
        states=[Variable("tank.x", "level", "m")], inputs=[], outputs=[Variable("level", "level", "m")],
        parameters=[Variable("x0", "initial level", "m", 1.0)],
        f_ode=ca.Function("f_ode", [x, u, p], [-ca.sqrt(x[0])]),
        f_out=ca.Function("f_out", [x, u, p], [x[0]]),
        f_init=ca.Function("f_init", [p], [p[0]]),
    )


def msd_step_response(t, F, m=M, k=K, d=D):
    """Cap position and velocity for a constant force F (down) from rest at 0."""
    a = d / (2 * m)
    wd = math.sqrt(k / m - a * a)
    A = F / k  # s(t) = -F/k + A e^{-at}(cos + a/wd sin)
    e = np.exp(-a * t)
    s = -F / k + A * e * (np.cos(wd * t) + a / wd * np.sin(wd * t))
    v = -A * e * (a * a / wd + wd) * np.sin(wd * t)
    return s, v


def edited_copy(src: Path, dst: Path, edit) -> Path:
    """A copy of the FMU ``src`` whose modelDescription.xml text is ``edit(text)``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dst


def without_member(src: Path, dst: Path, member: str) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename != member:
                zout.writestr(item, zin.read(item.filename))
    return dst


def crashing_copy(src: Path, dst: Path, after_steps: int) -> Path:
    """A copy of the FMU ``src`` rebuilt from its sources/ so that its fmi2DoStep dereferences
    NULL on call number ``after_steps`` of a process: the native crash a faulty third-party
    FMU can have, which no status code reports."""
    anchor = "    return pnm_do_step(inst, s->time, communicationStepSize);\n"
    crash = ("    { static long pnm_test_calls = 0; volatile double *pnm_test_null = NULL;\n"
             f"      if (++pnm_test_calls >= {int(after_steps)}L) *pnm_test_null = 1.0; }}\n")
    return _patched_copy(src, dst, anchor, crash)


def hanging_copy(src: Path, dst: Path, after_steps: int) -> Path:
    """A copy of the FMU ``src`` whose fmi2DoStep spins forever from its call number
    ``after_steps`` on: a simulation hung in native code, where no Python signal handler runs."""
    anchor = "    return pnm_do_step(inst, s->time, communicationStepSize);\n"
    hang = ("    { static long pnm_test_calls = 0; volatile int pnm_test_spin = 1;\n"
            f"      if (++pnm_test_calls >= {int(after_steps)}L) while (pnm_test_spin) {{ }} }}\n")
    return _patched_copy(src, dst, anchor, hang)


def nan_output_copy(src: Path, dst: Path, after_calls: int) -> Path:
    """A copy of the FMU ``src`` whose fmi2GetReal returns NaN for every value, with status
    OK, from its call number ``after_calls`` on: a third-party FMU that does not check its
    outputs (ours fail the step that makes one non-finite)."""
    anchor = "        value[i] = *real_slot(&inst->s, vr[i]);\n    }\n    return fmi2OK;\n"
    nan = ("    { static long pnm_test_calls = 0;\n"
           f"      if (++pnm_test_calls >= {int(after_calls)}L) {{ for (i = 0; i < nvr; i++) value[i] = __builtin_nan(\"\"); \n"
           "        return fmi2OK; } }\n")
    return _patched_copy(src, dst, anchor, nan, after=True)


def reset_failing_copy(src: Path, dst: Path) -> Path:
    """A copy of the FMU ``src`` whose fmi2Reset logs an error and returns fmi2Error: an
    exporter's FMU that cannot be reset, which FMI 2.0 requires."""
    anchor = '    set_defaults(inst);\n    pnm_log(inst, fmi2OK, "logEvents", "Reset.");\n'
    fail = '    pnm_log(inst, fmi2Error, "logStatusError", "this FMU does not implement fmi2Reset");\n    return fmi2Error;\n'
    return _patched_copy(src, dst, anchor, fail)


def once_per_process_copy(src: Path, dst: Path) -> Path:
    """A copy of the FMU ``src`` that declares canBeInstantiatedOnlyOncePerProcess="true" and
    means it: its library keeps one live instance in a global, and fmi2Instantiate of a
    second one while the first lives fails (as an exporter's solver in global variables would
    corrupt it)."""
    import tempfile

    refuse = ('    if (pnm_test_live) {\n        functions->logger(functions->componentEnvironment, instanceName, '
              'fmi2Error, "logStatusError", "fmi2Instantiate: this FMU can be instantiated only once per '
              'process");\n        return NULL;\n    }\n    pnm_test_live = 1;\n')
    edits = [("fmi2Component fmi2Instantiate(fmi2String instanceName,", "static int pnm_test_live = 0;\n\n"),
             ("    inst = (PnmInstance *)functions->allocateMemory(1, sizeof(PnmInstance));\n", refuse),
             ("    free_memory = inst->free_memory;\n", "    pnm_test_live = 0;\n")]
    with tempfile.TemporaryDirectory() as tmp:
        patched = _patched_copy(src, Path(tmp) / "once.fmu", *edits[0], more=edits[1:])
        return edited_copy(patched, dst, lambda xml: xml.replace('canBeInstantiatedOnlyOncePerProcess="false"',
                                                                   'canBeInstantiatedOnlyOncePerProcess="true"'))


def without_function_copy(src: Path, dst: Path, function: str) -> Path:
    """A copy of the FMU ``src`` rebuilt from its sources/ with ``function`` (e.g. fmi3GetClock)
    hidden from its binary's exported symbols: an exporter's binary that lacks one function of
    the standard (fmpy binds every one when it loads a binary)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "hide.map"
        script.write_text(f"{{ local: {function}; }};\n")
        return _patched_copy(src, dst, "", "", link=(f"-Wl,--version-script={script}",))


def _patched_copy(src: Path, dst: Path, anchor: str, code: str, after: bool = False, more=(), link=()) -> Path:
    """``src`` rebuilt from its sources/ with ``code`` inserted before (after) ``anchor`` of the
    runtime's pnm_fmi2.c (an FMI 3.0 FMU's pnm_fmi3.c includes it), which must occur once (an
    empty ``anchor``: no change); ``more``: further (anchor, code) insertions before their
    anchors; ``link``: more gcc options for the link."""
    import subprocess
    import tempfile

    from pyneuromech.build.fmu import CFLAGS, fmi_headers_dir

    Path(dst).parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        stage = Path(tmp)
        with zipfile.ZipFile(src) as z:
            z.extractall(stage)
        fmi2 = stage / "sources" / "pnm_fmi2.c"
        text = fmi2.read_text()
        assert not anchor or text.count(anchor) == 1, "the FMI runtime changed where a test patches it: update toy_fmus.py"
        if not anchor:
            pass
        elif after:  # just before the anchor's last line (its return)
            head, _, last = anchor.rstrip("\n").rpartition("\n")
            text = text.replace(anchor, head + "\n" + code + last + "\n")
        else:
            text = text.replace(anchor, code + anchor)
        for a, c in more:
            assert text.count(a) == 1, "the FMI runtime changed where a test patches it: update toy_fmus.py"
            text = text.replace(a, c + a)
        fmi2.write_text(text)
        (lib,) = (stage / "binaries").glob("*/*.so")  # linux64 (FMI 2.0) or x86_64-linux (FMI 3.0)
        build = stage / "sources" / "buildDescription.xml"  # FMI 3.0: pnm_fmi3.c includes pnm_fmi2.c
        if build.is_file():
            import xml.etree.ElementTree as ET

            srcs = [str(stage / "sources" / f.get("name")) for f in ET.parse(build).iter("SourceFile")]
        else:
            srcs = sorted(str(p) for p in (stage / "sources").glob("*.c"))
        subprocess.run(["gcc", *CFLAGS, "-I", str(stage / "sources"), "-I", str(fmi_headers_dir()),
                        "-o", str(lib), *srcs, "-lm", *link], check=True, capture_output=True, text=True)
        with zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as z:
            for p in sorted(stage.rglob("*")):
                if p.is_file():
                    z.write(p, p.relative_to(stage).as_posix())
    return dst
