"""Co-simulation master: one press of finger + agonist + antagonist + button.

Two paths give the same press (DESIGN.md §6):

- `FusedPress`: the composite Modelica model (`Examples.<Kind>Press`) exported as one FMU;
  the path the shipped buttons learn on.
- `CoupledPress`: the separate FMUs (finger, two instances of the Hill muscle, a button —
  ours or any FMU meeting the contract in `fmus/README.md`) coupled by this master at a
  fixed communication step, Gauss–Seidel order muscles -> finger -> button; the muscles
  are given the finger state predicted at the end of the step, the finger and the button
  the step's trapezoid mean of the muscle and contact forces (second order where no light
  cap rides on the pulp). The loop runs in C (pnm_master.so, built with the FMUs) or, the
  same bit for bit, in Python.

Both take the excitation of each muscle as samples on a neural grid (`dt_neural`, held
constant between samples) and return a dict of equally spaced arrays on the recording grid.
Instances are created once and re-initialised with `fmi2Reset` (`fmi3Reset`) between presses;
a button FMU may be FMI 2.0 or 3.0 (`fmi.Slave3`).
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fmi import DerivativePort, FMUError, Slave, SlaveME, TypedPort, address, bound, enumeration_items, refusal

#: Signals recorded for every press (names as in the composite FMUs and fmus/README.md).
SIGNALS = ("s_finger", "v_finger", "f_contact", "delta", "s_cap", "v_cap", "x_b",
           "f_ag", "f_an", "a_ag", "a_an", "fc_ag", "fc_an")

BUTTON_INPUTS = ("f_contact", "s_finger")
BUTTON_OUTPUTS = ("s_cap", "v_cap", "x_b")
BUTTON_PARAMETERS = ("x_make", "x_break")

#: Parameters the protocol sets itself before every press (start height, the muscles' rest pose,
#: mid-air's reference, the muscle anchor, the runtime's internal step): not model parameters
#: a user sets (protocol.Settings has the start heights, rest_pose and midair_plane).
PROTOCOL_PARAMETERS = frozenset({"s_start", "s_rest_offset", "s_ref", "s_finger_start", "origin.s0",
                                 "_internalStep"})


@dataclass(frozen=True)
class ModelParameter:
    """A parameter of the press model, named as in the composite Modelica model
    (`Examples.<Kind>Press`): ``finger.c_f``, ``agonist.PCSA``, ``L0``, ``button.m_cap``,
    ``x_make``; ``targets`` are the (FMU role, variable) pairs it is set on: ("press", name)
    for the fused FMU, or the separate finger, agonist, antagonist and button FMUs."""

    name: str
    value: float | None
    unit: str
    description: str
    targets: tuple[tuple[str, str], ...]
    min: float | None = None  # the declared range (modelDescription min/max), None: unbounded
    max: float | None = None
    type: str = "Real"  # its FMI type: Real, Integer, Enumeration or Boolean (0 / 1 here)
    declared: str = ""  # the type as its FMU declares it (FMI 3.0: Float64, Int32), '' if as `type`
    items: tuple[tuple[int, str], ...] = ()  # an Enumeration's items (value, name)

    @property
    def type_name(self) -> str:
        """Its type in its FMU's own words (Int32 for an FMI 3.0 Integer)."""
        return self.declared or self.type

    def refuses(self, value: float) -> str:
        """Why ``value`` will not do ('lies below its minimum 0', 'is not a whole number'), or ''."""
        return refusal(value, self.type, self.min, self.max, dict(self.items))


#: the FMI types of the parameters the master sets (FMI 3.0: Float64, Int32, Enumeration, Boolean)
SETTABLE = ("Real", "Integer", "Enumeration", "Boolean")


def _parameters(md) -> list:
    return [v for v in md.modelVariables if v.type in SETTABLE and not getattr(v, "dimensions", None)
            and v.causality == "parameter" and v.name not in PROTOCOL_PARAMETERS]


def unsettable(md, name: str) -> str:
    """Why the FMU (model description ``md``) declares a parameter ``name`` that the master does
    not set (a type it does not pass, an FMI 3.0 array, a structural parameter), or ''."""
    from .fmi import fmi_type, fmi_type_names

    v = next((v for v in md.modelVariables if v.name == name), None)
    if v is None or v.causality not in ("parameter", "structuralParameter") or name in PROTOCOL_PARAMETERS:
        return ""
    *first, last = fmi_type_names(md, ("Real", "Integer", "Boolean", "Enumeration"))
    types = f"{', '.join(first)} and {last}"
    if v.causality == "structuralParameter":
        return (f"'{name}' is a structural parameter (it fixes the FMU's structure, e.g. an array size), which "
                f"the master does not set; change it in the model and re-export")
    if v.type not in SETTABLE:
        typ = fmi_type(md, v)
        return (f"'{name}' is {'an' if typ[0] in 'AEIOU' else 'a'} {typ} parameter, and the master sets only {types} parameters; "
                f"declare it as one of these in the model and re-export to set it")
    if getattr(v, "dimensions", None):
        return (f"'{name}' is an array parameter (FMI 3.0), which the master does not set; declare its elements "
                f"as scalar parameters in the model and re-export to set them")
    return ""


def _param(name: str, v, targets, md=None) -> ModelParameter:
    if v.start is None:
        start = None
    elif v.type == "Boolean":
        start = 1.0 if str(v.start).strip().lower() in ("true", "1") else 0.0
    else:
        start = float(v.start)
    from .fmi import fmi_type

    declared = fmi_type(md, v) if md is not None else v.type
    return ModelParameter(name, start, v.unit or "", v.description or "", tuple(targets),
                          bound(v, "min"), bound(v, "max"), v.type, "" if declared == v.type else declared,
                          tuple(sorted(enumeration_items(v).items())))


def fused_parameters(md) -> dict[str, ModelParameter]:
    """The settable parameters of a composite press FMU (its modelDescription ``md``)."""
    return {v.name: _param(v.name, v, [("press", v.name)], md) for v in _parameters(md)}


def coupled_parameters(finger_md, muscle_md, button_md) -> dict[str, ModelParameter]:
    """The same parameters over the separate FMUs, under the composite model's names: the
    finger's as ``finger.<name>`` (its gravity as ``g``), each muscle instance's as
    ``agonist.<name>`` / ``antagonist.<name>`` (last path component), the rest length ``L0``
    on both, and the button's by its own names (a name the finger or muscles use wins)."""
    out: dict[str, ModelParameter] = {}
    for v in _parameters(finger_md):
        name = "g" if v.name == "g" else f"finger.{v.name}"
        out[name] = _param(name, v, [("finger", v.name)])
    for v in _parameters(muscle_md):
        if v.name == "L0":
            out["L0"] = _param("L0", v, [("agonist", "L0"), ("antagonist", "L0")])
            continue
        key = v.name.rsplit(".", 1)[-1]
        for role in ("agonist", "antagonist"):
            out.setdefault(f"{role}.{key}", _param(f"{role}.{key}", v, [(role, v.name)]))
    for v in _parameters(button_md):
        out.setdefault(v.name, _param(v.name, v, [("button", v.name)], button_md))
    return out


def _check_run(duration: float, h: float, dt_neural: float, u_ag, u_an) -> int:
    if not (h > 0 and duration > 0 and dt_neural > 0):
        raise FMUError(f"duration ({duration}), step ({h}) and neural step ({dt_neural}) must be > 0")
    if len(u_ag) == 0 or len(u_an) == 0:
        raise FMUError("the excitation signals are empty; give at least one sample per muscle")
    return int(round(duration / h))


def _held(samples: np.ndarray, dt_neural: float, t: float) -> float:
    k = min(int(t / dt_neural + 1e-9), len(samples) - 1)
    return float(samples[k])


def _held_all(samples, n: int, h: float, dt_neural: float) -> list[float]:
    """`_held` at t = k h for k < n, as Python floats (the same float operations)."""
    idx = (np.arange(n) * h / dt_neural + 1e-9).astype(np.int64)  # int() truncates: t >= 0
    return np.asarray(samples, dtype=float)[np.minimum(idx, len(samples) - 1)].tolist()


def _times(n: int, h: float) -> list[float]:
    """t = k h for k < n (the same floats as the Python product)."""
    return (np.arange(n) * h).tolist()


class _Transducer:
    """The x_b of a button or press FMU (fmus/README.md): an Integer or Boolean one (a count, a
    switch contact) is read with its own call after the Real outputs (`typed`, else None); a
    contact is made while true (x_make = 1, x_break = 0), any other x_b at the FMU's thresholds,
    or at the ones a press sets (`thresholds`)."""

    def __init__(self, slave: Slave):
        xb = slave.variables.get("x_b")
        self.typed = slave.typed_port(["x_b"]) if xb is not None and xb.type != "Real" else None
        self.x_b_type = "Real" if self.typed is None else self.typed.type
        if self.x_b_type == "Boolean":  # true makes, false breaks
            self.x_make, self.x_break = 1.0, 0.0
        else:
            self.x_make = slave.start_value("x_make")
            self.x_break = slave.start_value("x_break")

    def thresholds(self, params: dict) -> tuple[float, float]:
        """(x_make, x_break) of a press run with the FMU parameters ``params``."""
        if self.x_b_type == "Boolean":  # a contact's own x_make / x_break are no thresholds
            return self.x_make, self.x_break
        return float(params.get("x_make", self.x_make)), float(params.get("x_break", self.x_break))


class FusedPress:
    """The composite press system as one FMU (the fast path)."""

    def __init__(self, fmu: str | Path):
        self.slave = Slave(fmu, "press")
        self._in = self.slave.port(["u_ag", "u_an"])
        #: an Integer or Boolean x_b (a press model with a contact, as a button's): read with its
        #: own call into the port's last value, and put back in SIGNALS' order per record
        self._transducer = tr = _Transducer(self.slave)
        self._xb, self.x_b_type, self.x_make, self.x_break = tr.typed, tr.x_b_type, tr.x_make, tr.x_break
        if self._xb is None:
            self._out = self.slave.port(list(SIGNALS))
            self._order = None
        else:
            reals = [n for n in SIGNALS if n != "x_b"]
            self._out = self.slave.port(reals, extra=1)
            self._order = np.array([(reals + ["x_b"]).index(n) for n in SIGNALS])

    def model_parameters(self) -> dict[str, ModelParameter]:
        """The parameters `run(parameters=...)` takes, by name (`fused_parameters`)."""
        return fused_parameters(self.slave.md)

    def run(self, s_start: float, u_ag: np.ndarray, u_an: np.ndarray, *, duration: float,
            dt_neural: float = 1e-3, h: float = 1e-3, parameters: dict | None = None) -> dict:
        n = _check_run(duration, h, dt_neural, u_ag, u_an)
        params = {"s_start": s_start, **(parameters or {})}
        sl, pin, pout = self.slave, self._in, self._out
        sl.start(params)
        sl.set(pin, (float(u_ag[0]), float(u_an[0])))
        rec = np.empty((n + 1, len(SIGNALS)))
        xp, order = self._xb, self._order
        if xp is not None:
            gx, x_bool, nr = sl.raw_typed_get(xp), xp.type == "Boolean", pout._n
            sl.get(pout)
            pout._val[nr] = sl.get_typed(xp)[0]
            rec[0] = pout._view[order]
        else:
            rec[0] = sl.get(pout)
        # the inner loop makes the calls of sl.set / do_step / get through the bare ctypes
        # functions (Slave.raw_calls): same calls, same results, less Python per step
        comp, f_set, f_step, f_get = sl.raw_calls()
        ivr, ival, ni, ovr, oval, no, oview = pin._vr, pin._val, pin._n, pout._vr, pout._val, pout._n, pout._view
        ua, un = _held_all(u_ag, n, h, dt_neural), _held_all(u_an, n, h, dt_neural)
        n0 = len(sl.records)
        for k, t in enumerate(_times(n, h)):
            ival[0] = ua[k]
            ival[1] = un[k]
            st = f_set(comp, ivr, ni, ival)
            if st > 1:
                raise sl.failed("set", st, n0, port=pin)
            st = f_step(comp, t, h, 1)
            if st > 1:
                raise sl.failed("step", st, n0, t=t, h=h)
            st = f_get(comp, ovr, no, oval)
            if st > 1:
                raise sl.failed("get", st, n0, port=pout)
            if xp is None:
                rec[k + 1] = oview
                continue
            st = gx(comp, xp._vr, xp._n, xp._val)
            if st > 1:
                raise sl.failed("get", st, n0, port=xp)
            oval[nr] = (1.0 if xp._val[0] else 0.0) if x_bool else float(xp._val[0])
            rec[k + 1] = oview[order]
        if not np.all(np.isfinite(rec)):
            raise FMUError(f"{self.slave.path.name}: the simulation produced non-finite values; "
                           f"lower the command amplitude or the step")
        out = {name: rec[:, i].copy() for i, name in enumerate(SIGNALS)}
        out["t"] = np.arange(n + 1) * h
        out["x_make"], out["x_break"] = self._transducer.thresholds(params)
        return out

    def close(self) -> None:
        self.slave.close()


_MASTER = "pnm_master.so"
_MASTERS: dict[str, object] = {}


class _NativeFMU(ctypes.Structure):
    """pnm_master.c's pnm_fmu: one instance's FMI calls and its ports' buffers."""

    _fields_ = [("component", ctypes.c_void_p), ("set", ctypes.c_void_p), ("step", ctypes.c_void_p),
                ("get", ctypes.c_void_p), ("in_vr", ctypes.c_void_p), ("n_in", ctypes.c_size_t),
                ("in_val", ctypes.c_void_p), ("out_vr", ctypes.c_void_p), ("n_out", ctypes.c_size_t),
                ("out_val", ctypes.c_void_p), ("get_typed", ctypes.c_void_p), ("typed_vr", ctypes.c_void_p),
                ("n_typed", ctypes.c_size_t), ("typed_val", ctypes.c_void_p), ("typed_boolean", ctypes.c_int),
                ("in_a", ctypes.c_void_p), ("in_b", ctypes.c_void_p), ("out_a", ctypes.c_void_p),
                ("out_b", ctypes.c_void_p), ("set_der", ctypes.c_void_p), ("der_vr", ctypes.c_void_p),
                ("der_order", ctypes.c_void_p), ("der_val", ctypes.c_void_p), ("n_der", ctypes.c_size_t)]

    @classmethod
    def of(cls, slave: Slave, pin, pout, typed: TypedPort | None = None, units=None,
           der: DerivativePort | None = None) -> "_NativeFMU":
        comp, set_real, do_step, get_real = slave.raw_calls()
        more = ((address(slave.raw_typed_get(typed)), address(typed._vr), typed._n, address(typed._val),
                 int(typed.type == "Boolean")) if typed is not None else (None, None, 0, None, 0))
        scale = tuple(address(a) for a in units) if units is not None else (None,) * 4
        ders = ((address(slave.raw_set_input_derivatives()), address(der._vr), address(der._order),
                 address(der._val), der._n) if der is not None else (None, None, None, None, 0))
        return cls(comp.value if hasattr(comp, "value") else comp, address(set_real), address(do_step), address(get_real),
                   address(pin._vr), pin._n, address(pin._val), address(pout._vr), pout._n, address(pout._val), *more,
                   *scale, *ders)


def _load_native(folder: Path):
    """(pnm_coupled_loop, the library) of folder/pnm_master.so (loaded once per process), or
    (None, None)."""
    path = Path(folder) / _MASTER
    key = str(path)
    if key not in _MASTERS:
        fn = lib = None
        if path.is_file():
            try:
                lib = ctypes.CDLL(key)
                fn = lib.pnm_coupled_loop
                lib.pnm3_do_step  # noqa: B018 (an older build without the FMI 3.0 adapters is not used,
                lib.pnm_multirate  # noqa: B018  nor one whose loop has no muscle_every,
                lib.pnm_interpolating  # noqa: B018  nor one that cannot give the finger input derivatives)
            except (OSError, AttributeError):
                fn = lib = None
        if fn is not None:
            p, d, L = ctypes.POINTER(_NativeFMU), ctypes.POINTER(ctypes.c_double), ctypes.c_long
            fn.argtypes = [p, p, p, p, d, d, d, L, ctypes.c_double, ctypes.c_double, ctypes.c_double, L,
                           d, d, ctypes.POINTER(L), L]
            fn.restype = ctypes.c_int
        _MASTERS[key] = (fn, lib)
    return _MASTERS[key]


class CoupledPress:
    """Separate finger, muscle (x2) and button FMUs coupled at a fixed communication step."""

    def __init__(self, finger: str | Path, muscle: str | Path, button: str | Path, *, native: bool | None = None,
                 me_step: float | None = None):
        """`native`: run the loop in C (pnm_master.so beside the finger FMU, built with the
        FMUs); None: in C when it is there, else in Python; False: in Python (the reference).
        `me_step`: the RK4 step of a Model Exchange button (`fmi.SlaveME`; default fmi.ME_STEP)."""
        from .contract import check_button

        check_button(button, str(button))  # before any instance exists: nothing to leak
        self.finger = self.agonist = self.antagonist = self.button = None
        try:
            self.finger = Slave(finger, "finger")
            self.agonist = Slave(muscle, "agonist")
            self.antagonist = Slave(muscle, "antagonist")
            self.button = Slave(button, "button")
            if me_step is not None and isinstance(self.button, SlaveME):
                self.button.set_step(me_step)
        except Exception:
            self.close()
            raise
        L0 = self.agonist.start_value("L0")
        if L0 is None or not L0 > 0:
            self.close()
            raise FMUError(f"{Path(muscle).name}: the muscle FMU has no positive parameter 'L0' (rest length)")
        self.L0 = L0
        self._f_in = self.finger.port(["f_drive", "s_cap", "v_cap"])
        self._f_out = self.finger.port(["s_finger", "v_finger", "f_contact", "delta"])
        #: the finger's inputs interpolated within each step (its canInterpolateInputs; DESIGN.md §6),
        #: each to first order, the order every interpolating FMU takes (OpenModelica's only that)
        self._f_der = (self.finger.derivative_port(["f_drive", "s_cap", "v_cap"], [1, 1, 1])
                       if self.finger.interpolates_inputs else None)
        self._m_in = [m.port(["u", "l", "ldot"]) for m in (self.agonist, self.antagonist)]
        self._m_out = [m.port(["f", "a", "f_c"]) for m in (self.agonist, self.antagonist)]
        self._b_in = self.button.port(list(BUTTON_INPUTS))
        #: an Integer or Boolean x_b (a switch contact, a counter): read after the Real outputs with
        #: fmi2GetInteger/-Boolean (fmi3GetInt32/-Boolean) into the port's third value (fmus/README.md)
        self._transducer = tr = _Transducer(self.button)
        self._xb, self.x_b_type, self.x_make, self.x_break = tr.typed, tr.x_b_type, tr.x_make, tr.x_break
        if self._xb is None:
            self._b_out = self.button.port(list(BUTTON_OUTPUTS))
        else:
            self._b_out = self.button.port(list(BUTTON_OUTPUTS[:2]), extra=1)
        self._units = self._unit_scales()
        self._has_start = self.button.has("s_finger_start")
        # the four instances in the loop's order, with their (input, output) ports
        self._slaves = (self.agonist, self.antagonist, self.finger, self.button)
        self._ports = ((self._m_in[0], self._m_out[0]), (self._m_in[1], self._m_out[1]),
                       (self._f_in, self._f_out), (self._b_in, self._b_out))
        self._params = coupled_parameters(self.finger.md, self.agonist.md, self.button.md)
        self.native, lib = _load_native(Path(finger).parent) if native is not False else (None, None)
        # an FMI 3.0 FMU (a button, or a finger or muscle built so) is called through pnm_master.so's
        # adapters in the C loop (fmi.Slave3); an FMI 2.0 one directly
        for sl in self._slaves:
            sl.use_adapters(lib)
        if native and self.native is None:
            self.close()
            raise FMUError(f"no {_MASTER} beside {finger}: build the FMUs with 'pyneuromech build-fmus' "
                           f"(it compiles the coupled loop too), or pass native=None")

    def model_parameters(self) -> dict[str, ModelParameter]:
        """The parameters `run(parameters=...)` takes, by the composite model's names
        (`coupled_parameters`)."""
        return dict(self._params)

    def run(self, s_start: float, u_ag: np.ndarray, u_an: np.ndarray, *, duration: float,
            dt_neural: float = 1e-3, h: float = 1e-4, record_every: int = 10,
            parameters: dict | None = None, muscle_every: int = 1, interpolate: bool = True) -> dict:
        """One press; ``parameters`` by the composite model's names (`model_parameters`), plus
        the protocol's ``s_rest_offset`` and (mid-air) ``s_finger_start``. ``muscle_every``:
        the muscles step every that many steps h, over that many (multirate; DESIGN.md §6).
        ``interpolate``: give the finger its inputs' time derivatives over each step when its
        FMU takes them (`interpolating`); False holds them over the step."""
        n = _check_run(duration, h, dt_neural, u_ag, u_an)
        if record_every < 1:
            raise FMUError(f"record_every must be >= 1 (got {record_every})")
        if not (isinstance(muscle_every, (int, np.integer)) and muscle_every >= 1 and n % muscle_every == 0):
            raise FMUError(f"muscle_every must be a whole number >= 1 that divides the run's {n} steps "
                           f"(got {muscle_every!r})")
        muscle_every = int(muscle_every)
        p = dict(parameters or {})
        # the muscles' rest pose relative to the start pose, as the composite FMUs' parameter
        s_rest = s_start + float(p.pop("s_rest_offset", 0.0))
        given: dict[str, dict] = {role: {} for role in ("finger", "agonist", "antagonist", "button")}
        start_ref = p.pop("s_finger_start", s_start)  # the optional contract parameter, if the button has it
        if self._has_start:
            f, o = self._start_conv or (1.0, 0.0)
            given["button"]["s_finger_start"] = start_ref if self._start_conv is None else (start_ref - o) / f
        for name, value in p.items():
            par = self._params.get(name)
            if par is None:
                raise FMUError(f"the coupled press has no parameter '{name}' (finger {self.finger.path.name}, "
                               f"muscles {self.agonist.path.name}, button {self.button.path.name}); "
                               f"'pyneuromech parameters' lists them")
            for role, var in par.targets:
                given[role][var] = value
        L0 = float(given["agonist"].get("L0", self.L0))
        if not L0 > 0:
            raise FMUError(f"the muscles' rest length L0 = {L0!r} m must be positive")
        bparams = given["button"]
        self.finger.start({"s_start": s_start, **given["finger"]})
        self.agonist.start(given["agonist"])
        self.antagonist.start(given["antagonist"])
        self.button.start(bparams)
        rows = []
        # consistent inputs at t = 0 before the first record (no default-input artefacts)
        self._button_set(0.0, s_start)
        bo = self._button_get().copy()
        self.finger.set(self._f_in, (0.0, bo[0], bo[1]))
        fo = self.finger.get(self._f_out).copy()
        self._button_set(fo[2], fo[0])
        bo = self._button_get().copy()
        d0 = s_start - s_rest  # the loop's disp at t = 0: agonist L0 + disp, antagonist L0 - disp
        f_m = []
        for i, m in enumerate((self.agonist, self.antagonist)):
            m.set(self._m_in[i], (_held((u_ag, u_an)[i], dt_neural, 0.0), (L0 + d0, L0 - d0)[i], 0.0))
            f_m.append(float(m.get(self._m_out[i])[0]))
        # The Gauss-Seidel loop, on the bare ctypes calls (Slave.raw_calls) and the ports'
        # ctypes buffers: the same FMI calls with the same values as through Slave.set /
        # do_step / get (bit-identical results), 1.8-2.6x faster (bench/lean_loops.py); in C
        # (pnm_master.so, `native`) when it was built: the same again, bit for bit.
        # Every get (above too) leaves its values in the port's buffer, read by row().
        aov, nov, fov, bov = self._m_out[0]._val, self._m_out[1]._val, self._f_out._val, self._b_out._val
        ua, un = _held_all(u_ag, n, h, dt_neural), _held_all(u_an, n, h, dt_neural)
        n0 = [len(x.records) for x in self._slaves]

        def row():
            return (fov[0], fov[1], fov[2], fov[3], bov[0], bov[1], bov[2],
                    aov[0], nov[0], aov[1], nov[1], aov[2], nov[2])

        rows.append(row())
        s, v = float(fo[0]), float(fo[1])
        b0, b1 = float(bo[0]), float(bo[1])
        # the coupling's second-order terms (DESIGN.md §6): each muscle is given the finger state
        # predicted at the end of the step (from its last two velocities), so that the force it
        # reports there is consistent with where the finger will be; the finger is given the
        # muscle force at t with its slope to t + h and the cap's state at t with its velocity
        # and last acceleration (input derivatives, `interpolating`), or, held, the step's mean
        # muscle force (trapezoid of the forces at t and t + h); the button the step's mean
        # contact force (trapezoid of the finger's f_contact at t and t + h)
        f_drive, fc, v_last = -f_m[0] + f_m[1], float(fo[2]), v
        state = (s, v, v_last, f_drive, fc, b0, b1, b1)  # the last: the cap's velocity a step before
        fd = self._f_der if interpolate else None
        if self.native is not None:
            rec = np.vstack((np.asarray(rows), self._native_loop(n, h, record_every, ua, un, L0, s_rest, state, n0,
                                                                 muscle_every, fd)))
        else:
            rec = np.asarray(rows + self._python_loop(n, h, record_every, ua, un, L0, s_rest, state, n0, row,
                                                      muscle_every, fd))
        if not np.all(np.isfinite(rec)):
            i, j = np.argwhere(~np.isfinite(rec))[0]
            src = self._source_of(SIGNALS[j])
            raise self._upstream(float(i * h * record_every), ((float(rec[i, j]), src, SIGNALS[j]),))
        out = {name: rec[:, i] for i, name in enumerate(SIGNALS)}
        out["t"] = np.arange(len(rec)) * h * record_every
        out["x_make"], out["x_break"] = self._transducer.thresholds(bparams)
        return out

    def _button_get(self) -> np.ndarray:
        """The button's s_cap, v_cap, x_b (an Integer or Boolean x_b read with its own call),
        s_cap and v_cap in m and m/s."""
        bo = self.button.get(self._b_out)
        if self._units is not None:  # before the typed x_b, as the loops do
            _, _, oa, ob = self._units
            for i in range(self._b_out._n):
                bo[i] = bo[i] * oa[i] + ob[i]
        if self._xb is not None:
            bo[2] = self.button.get_typed(self._xb)[0]
        return bo

    def _button_set(self, f_contact: float, s_finger: float) -> None:
        if self._units is not None:
            ia, ib, _, _ = self._units
            f_contact, s_finger = f_contact * ia[0] + ib[0], s_finger * ia[1] + ib[1]
        self.button.set(self._b_in, (f_contact, s_finger))

    def _unit_scales(self):
        """(in_a, in_b, out_a, out_b) as ctypes arrays when the button declares a contract
        variable in another unit of its quantity (contract.unit_conversions: s_cap in mm, ...):
        the inputs f_contact, s_finger go to it as in_a * value + in_b, its outputs s_cap, v_cap
        come back as out_a * value + out_b; None for a button in the contract's units (then
        nothing is computed, so its presses stay bit for bit what they were)."""
        from .contract import unit_conversions

        conv = unit_conversions(self.button.md)
        self._start_conv = conv.get("s_finger_start")
        if not any(n in conv for n in (*BUTTON_INPUTS, *BUTTON_OUTPUTS[:2])):
            return None
        inv = [conv.get(n, (1.0, 0.0)) for n in BUTTON_INPUTS]  # contract -> FMU: (v - o) / f
        out = [conv.get(n, (1.0, 0.0)) for n in self._b_out.names]  # the Real outputs read (x_b: as it is)
        arr = lambda vals: (ctypes.c_double * len(vals))(*vals)  # noqa: E731
        return (arr([1.0 / f for f, _ in inv]), arr([-o / f for f, o in inv]),
                arr([f for f, _ in out]), arr([o for _, o in out]))

    @property
    def interpolating(self) -> bool:
        """The finger FMU takes its inputs' derivatives (FMI 2.0 canInterpolateInputs), so `run`
        gives them by default: the cap's position and velocity extrapolated linearly within the
        step from the cap's velocity and last acceleration, the muscles' force interpolated to
        its value at the step's end, instead of held (DESIGN.md §6)."""
        return self._f_der is not None

    def _python_loop(self, n, h, record_every, ua, un, L0, s_rest, state, n0, row, muscle_every=1,
                     fd=None) -> list:
        """The Gauss-Seidel steps k = 0 .. n-1 (see `run`); the recorded rows. The muscles
        step every ``muscle_every`` steps over that many steps (a multirate master), the
        finger and button every step, given the muscles' force interpolated linearly over
        the muscles' step. ``fd``: the finger's `DerivativePort` (interpolated inputs), or None."""
        ag, an, fi, bu = self.agonist, self.antagonist, self.finger, self.button
        (ca, sa, da, ga), (cn, sn, dn, gn) = ag.raw_calls(), an.raw_calls()
        (cf, sf, df, gf), (cb, sb, db, gb) = fi.raw_calls(), bu.raw_calls()
        pai, pao, pni, pno = self._m_in[0], self._m_out[0], self._m_in[1], self._m_out[1]
        pfi, pfo, pbi, pbo = self._f_in, self._f_out, self._b_in, self._b_out
        aiv, aov, niv, nov = pai._val, pao._val, pni._val, pno._val
        fiv, fov, biv, bov = pfi._val, pfo._val, pbi._val, pbo._val
        s, v, v_last, f_drive, fc, b0, b1, b1_prev = state
        if fd is not None:
            sd, fdv = fi.raw_set_input_derivatives(), fd._val
        xp = self._xb
        gx, x_bool = (bu.raw_typed_get(xp), xp.type == "Boolean") if xp is not None else (None, False)
        ia, ib, oa, ob = self._units if self._units is not None else (None,) * 4
        rows = []
        m = muscle_every
        hm = h * m  # the muscles' step
        f_start = f_end = f_drive
        for k, t in enumerate(_times(n, h)):
            j = k % m
            if j == 0:  # the muscles' step from t to t + hm
                dv = v - v_last
                v_last = v
                v_end = v + dv
                disp = s + (v + 0.5 * dv) * hm - s_rest
                # agonist anchored L0 below the rest pose, antagonist L0 above (DESIGN.md §3)
                aiv[0] = ua[k]
                aiv[1] = L0 + disp
                aiv[2] = v_end
                if (st := sa(ca, pai._vr, pai._n, aiv)) > 1:
                    raise self._fail(0, 0, st, n0, t, hm, s, v, b0, b1)
                if (st := da(ca, t, hm, 1)) > 1:
                    raise self._fail(0, 1, st, n0, t, hm, s, v, b0, b1)
                if (st := ga(ca, pao._vr, pao._n, aov)) > 1:
                    raise self._fail(0, 2, st, n0, t, hm, s, v, b0, b1)
                niv[0] = un[k]
                niv[1] = L0 - disp
                niv[2] = -v_end
                if (st := sn(cn, pni._vr, pni._n, niv)) > 1:
                    raise self._fail(1, 0, st, n0, t, hm, s, v, b0, b1)
                if (st := dn(cn, t, hm, 1)) > 1:
                    raise self._fail(1, 1, st, n0, t, hm, s, v, b0, b1)
                if (st := gn(cn, pno._vr, pno._n, nov)) > 1:
                    raise self._fail(1, 2, st, n0, t, hm, s, v, b0, b1)
                f_start = f_drive
                f_end = -aov[0] + nov[0]
                f_drive = f_end
            # the finger's step: the mean of the muscles' force over it (a trapezoid of its
            # linear interpolation from f_start at the muscles' step's start to f_end at its end)
            fa = f_start + (f_end - f_start) * (j / m)
            fb = f_end if j + 1 == m else f_start + (f_end - f_start) * ((j + 1) / m)
            # held over the step: the mean force; interpolated: the force from fa to fb, the cap
            # on from its last acceleration
            fiv[0] = 0.5 * (fa + fb) if fd is None else fa
            fiv[1] = b0
            fiv[2] = b1
            if (st := sf(cf, pfi._vr, pfi._n, fiv)) > 1:
                raise self._fail(2, 0, st, n0, t, h, s, v, b0, b1)
            if fd is not None:
                fdv[0] = (fb - fa) / h
                fdv[1] = b1
                fdv[2] = (b1 - b1_prev) / h
                if (st := sd(cf, fd._vr, fd._n, fd._order, fdv)) > 1:
                    raise self._fail(2, 4, st, n0, t, h, s, v, b0, b1)
            if (st := df(cf, t, h, 1)) > 1:
                raise self._fail(2, 1, st, n0, t, h, s, v, b0, b1)
            if (st := gf(cf, pfo._vr, pfo._n, fov)) > 1:
                raise self._fail(2, 2, st, n0, t, h, s, v, b0, b1)
            s = fov[0]
            v = fov[1]
            biv[0] = 0.5 * (fc + fov[2])
            fc = fov[2]
            biv[1] = s
            if ia is not None:  # to the button's own units, as pnm_master.c does
                biv[0] = biv[0] * ia[0] + ib[0]
                biv[1] = biv[1] * ia[1] + ib[1]
            if (st := sb(cb, pbi._vr, pbi._n, biv)) > 1:
                raise self._fail(3, 0, st, n0, t, h, s, v, b0, b1)
            if (st := db(cb, t, h, 1)) > 1:
                raise self._fail(3, 1, st, n0, t, h, s, v, b0, b1)
            if (st := gb(cb, pbo._vr, pbo._n, bov)) > 1:
                raise self._fail(3, 2, st, n0, t, h, s, v, b0, b1)
            if oa is not None:  # from the button's own units, as pnm_master.c does
                for j in range(pbo._n):
                    bov[j] = bov[j] * oa[j] + ob[j]
            if xp is not None:
                if (st := gx(cb, xp._vr, xp._n, xp._val)) > 1:
                    raise self._fail(3, 3, st, n0, t, h, s, v, b0, b1)
                bov[2] = (1.0 if xp._val[0] else 0.0) if x_bool else float(xp._val[0])
            b0 = bov[0]
            b1_prev = b1
            b1 = bov[1]
            if (k + 1) % record_every == 0:
                rows.append(row())
        return rows

    def _native_loop(self, n, h, record_every, ua, un, L0, s_rest, state, n0, muscle_every=1,
                     fd=None) -> np.ndarray:
        """The same steps in C (pnm_master.c); the recorded rows."""
        fmus = [_NativeFMU.of(sl, pin, pout, *((self._xb, self._units) if sl is self.button else (None, None)),
                              der=fd if sl is self.finger else None)
                for sl, (pin, pout) in zip(self._slaves, self._ports)]
        times = np.ascontiguousarray(np.arange(n) * h)  # the floats of _times
        ua_a, un_a = np.ascontiguousarray(ua, dtype=float), np.ascontiguousarray(un, dtype=float)
        rec = np.empty((n // record_every, len(SIGNALS)))
        st_buf = (ctypes.c_double * 8)(*state)
        fail = (ctypes.c_long * 3)()
        dp = ctypes.POINTER(ctypes.c_double)
        st = self.native(*[ctypes.byref(f) for f in fmus], ua_a.ctypes.data_as(dp), un_a.ctypes.data_as(dp),
                         times.ctypes.data_as(dp), n, h, L0, s_rest, record_every, st_buf,
                         rec.ctypes.data_as(dp), fail, muscle_every)
        if st:
            s, v, _, _, _, b0, b1, _ = st_buf
            hf = h * muscle_every if fail[1] < 2 else h  # the muscles step hm, the others h
            raise self._fail(fail[1], fail[2], st, n0, float(times[fail[0]]), hf,
                             s, v, b0, b1)
        return rec

    def _fail(self, who: int, call: int, st: int, n0, t: float, h: float, s, v, b0, b1) -> FMUError:
        """The error of FMU `who` (agonist, antagonist, finger, button) failing `call` (set,
        step, get) at t, worded as its Slave would; a non-finite input it choked on is blamed
        on the FMU that produced it (`_upstream`)."""
        slave, (pin, pout) = self._slaves[who], self._ports[who]
        if call == 3:  # the button's Integer/Boolean x_b
            return slave.failed("get", st, n0[who], port=self._xb)
        if call == 4:  # the finger's input derivatives: of the muscles' force and the cap's state
            return self._upstream(t, ((self._m_out[0]._val[0], self.agonist, "f"),
                                      (self._m_out[1]._val[0], self.antagonist, "f"),
                                      (b0, self.button, "s_cap"), (b1, self.button, "v_cap"))) or \
                slave.failed("derivatives", st, n0[who], port=self._f_der)
        name = ("set", "step", "get")[call]
        if call == 2:
            return slave.failed("get", st, n0[who], port=pout)
        fi = self.finger
        given = (((s, fi, "s_finger"), (v, fi, "v_finger")) if who < 2 else
                 ((self._m_out[0]._val[0], self.agonist, "f"), (self._m_out[1]._val[0], self.antagonist, "f"),
                  (b0, self.button, "s_cap"), (b1, self.button, "v_cap")) if who == 2 else
                 ((self._f_out._val[2], fi, "f_contact"), (s, fi, "s_finger")))
        blamed = self._upstream(t, given)
        if blamed is not None:
            return blamed
        return slave.failed(name, st, n0[who], port=pin) if call == 0 else slave.failed(name, st, n0[who], t=t, h=h)

    def _source_of(self, signal: str) -> Slave:
        if signal in BUTTON_OUTPUTS:
            return self.button
        if signal.endswith("_ag"):
            return self.agonist
        return self.antagonist if signal.endswith("_an") else self.finger

    def _upstream(self, t: float, given) -> FMUError | None:
        """When an FMU failed on a non-finite input, the error of the FMU that produced it
        (name, output, time), not of the one that choked on it; None if all were finite."""
        for value, src, name in given:
            if not math.isfinite(value):
                hint = (f"the button FMU breaks down while pressed; 'pyneuromech check-button {src.path}' presses "
                        f"it once, and its model's equations or parameters need a look" if src is self.button
                        else "lower the command amplitude or the communication step")
                return FMUError(f"{src.name} ({src.path.name}): its output {name} became {value} at "
                                f"t = {t:.6g} s (a coupled press); {hint}")
        return None

    def close(self) -> None:
        for s in (self.finger, self.agonist, self.antagonist, self.button):
            if s is not None:
                s.close()
