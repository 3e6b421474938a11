"""Measured force–displacement curves of key switches, as FD tables for a button model.

Reads the column layout of ThereminGoat's force-curve measurements (tidy copy by
jsejcksn/force-curves-tidy): ``force`` in gram-force, ``displacement`` in mm, ``judge``,
``name``; rows in measurement order, a press to bottom-out followed by the release.
The data are ThereminGoat's (https://github.com/ThereminGoat/force-curves); any figure or
table made from them must say so. pyneuromech ships none of them.
"""
from __future__ import annotations

import csv
import functools
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

GF = 9.80665e-3  # N per gram-force
#: The largest back-step of the travel a measurement in order may have (`load`), m.
MAX_JITTER = 0.1e-3
CREDIT = "Force curves: ThereminGoat, https://github.com/ThereminGoat/force-curves"


class ForceCurveError(ValueError):
    """A force-curve file is missing, malformed or physically implausible."""


@dataclass(frozen=True)
class ForceCurve:
    """Press and release branches on one travel grid (m, N)."""

    name: str
    travel: np.ndarray  # m, increasing from 0
    press: np.ndarray  # N
    release: np.ndarray  # N

    def force(self, x: float, pressing: bool = True) -> float:
        return float(np.interp(x, self.travel, self.press if pressing else self.release))


def _branch(d: np.ndarray, f: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Median force in bins around each grid point (the raw signal has ±0.1 gf noise)."""
    half = 0.5 * (grid[1] - grid[0])
    out = np.empty_like(grid)
    for i, g in enumerate(grid):
        sel = np.abs(d - g) <= half
        out[i] = np.median(f[sel]) if sel.any() else np.nan
    ok = np.isfinite(out)
    if ok.sum() < 2:
        raise ForceCurveError("too few samples on a branch")
    return np.interp(grid, grid[ok], out[ok])


#: Beyond these a file is in other units (µm, N, kgf ...), not a button: the largest travel
#: and force a measured button press has (the shipped measurements: 4.1 mm, 195 gf), m and N.
MAX_TRAVEL = 50e-3
MAX_FORCE = 5000 * GF
#: A force above this is loaded, with a warning (`load`): no key switch needs it (the 31 shared
#: curves peak at 103-195 gf, at the bottom-out), so the file is likely in another unit (mN), N.
FORCE_WARNING = 300 * GF


def is_force_curve(path: str | Path) -> bool:
    """True if the file's header has the force-curve columns (force, displacement): how a
    folder of measurements is told apart from its other CSVs (e.g. a MANIFEST.csv)."""
    try:
        with Path(path).open(newline="", encoding="utf-8-sig") as fh:  # -sig: Excel's "CSV UTF-8" BOM
            header = next(csv.reader(fh), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        return False
    return {"force", "displacement"} <= {h.strip() for h in header}


def _csv_rows(path: Path, corrupt: str = "") -> tuple[list[dict], list[str]]:
    """(rows, column names in the header's order) of a CSV file (Excel's "CSV UTF-8" BOM too);
    ForceCurveError, one line, for a file that cannot be read or is no CSV text (``corrupt``:
    the advice after it). A row with more fields than the header keeps the extra ones under
    the key None (`_extra_fields`)."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:  # -sig: Excel's "CSV UTF-8" BOM
            reader = csv.DictReader(fh)
            return list(reader), list(reader.fieldnames or ())
    except OSError as exc:
        raise ForceCurveError(f"{path}: cannot read ({exc.strerror}); check the path") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ForceCurveError(f"{path}: not a readable CSV text file ({exc}){corrupt}") from None


#: What a spreadsheet set to a decimal-comma locale writes (1,5 for 1.5, columns split by ';'),
#: and what to write instead
DECIMAL_COMMA = "write decimals with a point (1.5, not 1,5) and separate the columns with commas"


def _separator(header: list[str]) -> str | None:
    """The separator a header split by something else than commas uses (';' or a tab: one
    column named 'force;displacement;...'), or None."""
    if len(header) == 1:
        for sep, said in ((";", "';'"), ("\t", "tabs")):
            if sep in header[0]:
                return said
    return None


def _extra_fields(path: Path, rows: list[dict], header: list[str]) -> None:
    """ForceCurveError naming the first row with more fields than the header (`_csv_rows`
    keeps them under None): a decimal comma in an unquoted number splits it in two."""
    for i, r in enumerate(rows, start=2):
        if r.get(None):
            raise ForceCurveError(f"{path}: line {i}: {len(header) + len(r[None])} fields, more than the header's "
                                  f"{len(header)} ({', '.join(header)}): a decimal comma? {DECIMAL_COMMA}")


def load(path: str | Path, n: int = 81, max_travel: float | None = None, *,
         warn: Callable[[str], None] | None = print) -> ForceCurve:
    """Load one measured curve and resample both branches on ``n`` travel points. ``warn``:
    told (one line) of a file that loads but looks wrong: forces above `FORCE_WARNING`."""
    path = Path(path)
    rows, header = _csv_rows(path, "; the file is corrupt")
    columns = set(header)
    if not columns:
        raise ForceCurveError(f"{path}: the file is empty; expected a force-curve CSV "
                              f"(columns force, displacement)")
    if not {"force", "displacement"} <= columns:
        sep = _separator(header)
        if sep:
            raise ForceCurveError(f"{path}: its columns are separated by {sep}, not commas (header "
                                  f"{header[0][:60]!r}), as a decimal-comma locale saves it: {DECIMAL_COMMA}")
        missing = ", ".join(sorted({"force", "displacement"} - columns))
        raise ForceCurveError(f"{path}: not a force-curve CSV (missing column {missing}; "
                              f"needs force in gf and displacement in mm)")
    if not rows:
        raise ForceCurveError(f"{path}: has a header but no data rows; export the measurement's samples too")
    _extra_fields(path, rows, header)  # before the numbers: 0,1,0,005 reads as force 0, displacement 1
    values = np.empty((len(rows), 2))
    for i, r in enumerate(rows):
        try:
            values[i] = float(r["force"]), float(r["displacement"])
        except (TypeError, ValueError):
            cells = (r.get("force"), r.get("displacement"))
            text = " ".join(c for c in cells if isinstance(c, str))
            why = (f"a decimal comma or ';' between the columns? {DECIMAL_COMMA}" if re.search(r"\d,\d|;", text)
                   else "the file is corrupt")
            raise ForceCurveError(f"{path}: line {i + 2}: force, displacement = {cells[0]!r}, {cells[1]!r} "
                                  f"is not a pair of numbers; {why}") from None
    bad = np.nonzero(~np.all(np.isfinite(values), axis=1))[0]
    if bad.size:
        raise ForceCurveError(f"{path}: line {bad[0] + 2}: non-finite force or displacement (NaN/inf); "
                              f"the file is corrupt")
    if len(rows) < 20:
        raise ForceCurveError(f"{path}: only {len(rows)} samples; a measured press and release has thousands: "
                              f"give the whole measurement, not a summary")
    f = values[:, 0] * GF
    d = values[:, 1] * 1e-3
    k = int(np.argmax(d))
    if d[k] > MAX_TRAVEL:
        raise ForceCurveError(f"{path}: a peak travel of {d[k] * 1e3:g} mm, more than any button's "
                              f"({MAX_TRAVEL * 1e3:g} mm at most); displacement must be in mm in the file")
    if np.max(np.abs(f)) > MAX_FORCE:
        raise ForceCurveError(f"{path}: a force of {np.max(np.abs(f)) / GF:g} gf ({np.max(np.abs(f)):g} N), more "
                              f"than a finger presses ({MAX_FORCE / GF:g} gf at most); force must be in gram-force "
                              f"in the file")
    if np.max(np.abs(f)) > FORCE_WARNING and warn is not None:
        warn(f"warning: {path}: a peak force of {np.max(np.abs(f)) / GF:g} gf, beyond any key switch's (above "
             f"{FORCE_WARNING / GF:g} gf; measured switches peak at about 200 gf, at bottom-out): is the file in mN "
             f"(1 gf = 9.81 mN)? force must be in gram-force; loaded as it is")
    if d[0] > 0.5 * d[k]:
        raise ForceCurveError(f"{path}: the displacement starts at {d[0] * 1e3:g} mm of a {d[k] * 1e3:g} mm peak; "
                              f"a measurement rises from about 0 (the key at rest) to the bottom and falls back")
    if k < 10 or d.size - k < 10:
        where = "in its first 10 samples" if k < 10 else f"with only {d.size - k - 1} samples after it"
        raise ForceCurveError(f"{path}: no press followed by a release (the peak travel is at line {k + 2}, "
                              f"{where}); give a measurement of both the press and the release")
    # measurement order: the travel rises to the bottom and falls back, give or take the
    # tester's jitter (at most 0.015 mm in the 31 shared curves); rows sorted or shuffled
    # by something else would build a zig-zag table that no button has
    back = float(np.max(np.maximum.accumulate(d[: k + 1]) - d[: k + 1]))
    rise = float(np.max(d[k:] - np.minimum.accumulate(d[k:])))
    if max(back, rise) > max(MAX_JITTER, 0.05 * d[k]):
        line = int(np.argmax(np.maximum.accumulate(d[: k + 1]) - d[: k + 1])) if back >= rise else \
            k + int(np.argmax(d[k:] - np.minimum.accumulate(d[k:])))
        raise ForceCurveError(f"{path}: line {line + 2}: the displacement {'falls back' if back >= rise else 'rises again'} "
                              f"by {max(back, rise) * 1e3:.3g} mm {'before' if back >= rise else 'after'} the bottom; "
                              f"the rows must be one press then its release in measurement order (not sorted or "
                              f"shuffled)")
    top = d[k] if max_travel is None else min(d[k], max_travel)
    if not top > 0:
        raise ForceCurveError(f"{path}: the displacement never leaves 0; the file is corrupt")
    grid = np.linspace(0.0, top, n)
    try:
        press = _branch(d[: k + 1], f[: k + 1], grid)
        release = _branch(d[k:], f[k:], grid)
    except ForceCurveError as exc:
        raise ForceCurveError(f"{path}: {exc}; the file is corrupt") from None
    name = rows[0].get("name") or path.stem
    return ForceCurve(name=name, travel=grid, press=np.maximum(press, 0.0), release=np.maximum(release, 0.0))


# -- measured curve -> table button parameters ----------------------------------------------

#: Points of the FD table of the shipped table buttons (Components.PartialTableButton, DESIGN.md 4).
TABLE_POINTS = 24
#: Resampling for a table: ``load(path, n=LOAD_POINTS)`` gives ~0.02 mm bins (~6 raw samples each).
LOAD_POINTS = 201
#: Bottom-out travel of the shipped table buttons (parameter button.x_bottom), m.
X_BOTTOM = 4.0e-3
#: Datasheet make/break (Cherry MX: actuation at 2.0 mm; break as the shipped LinearButton), m.
X_MAKE, X_BREAK = 2.0e-3, 1.9e-3
#: Press force that marks first contact of the tester with the cap (20x the sensor noise), N.
CONTACT_FORCE = 0.02
#: Resolution on which the knots of the table are chosen, m.
KNOT_GRID = 1.0e-5
#: Bottom-out detection: the press slope over BOTTOM_WINDOW stays above BOTTOM_SLOPE to the end.
BOTTOM_SLOPE, BOTTOM_WINDOW = 3000.0, 5.0e-5  # N/m, m


@dataclass(frozen=True)
class FDTable:
    """An FD table for the table button: knots ``x`` (m, strictly increasing from 0) and the
    press/release forces there (N); ``x_contact`` is where x = 0 lies on the curve's travel."""

    x: np.ndarray
    press: np.ndarray
    release: np.ndarray
    x_contact: float

    @property
    def x_bottom(self) -> float:
        return float(self.x[-1])


def _check_curve(curve: ForceCurve) -> None:
    arrays = (np.asarray(curve.travel, float), np.asarray(curve.press, float),
              np.asarray(curve.release, float))
    if not (arrays[0].ndim == 1 and arrays[0].size >= 3 and all(a.shape == arrays[0].shape for a in arrays)):
        raise ForceCurveError(f"{curve.name}: travel, press and release need the same length (>= 3)")
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise ForceCurveError(f"{curve.name}: non-finite travel or force values")
    if not np.all(np.diff(arrays[0]) > 0):
        raise ForceCurveError(f"{curve.name}: travel must be strictly increasing")


def fd_table(curve: ForceCurve, n: int = TABLE_POINTS, *, x_bottom: float = X_BOTTOM) -> FDTable:
    """Represent ``curve`` by an ``n``-point piecewise-linear FD table (DESIGN.md 4.1).

    - Travel origin at first contact (press force >= CONTACT_FORCE): the tester starts above
      the cap, the model's cap rests at x = 0 under its preload.
    - Travel clipped at the bottom-out: ``x_bottom``, the end of the measurement, or the
      start of the measured bottom-out rise (press slope > BOTTOM_SLOPE to the end), whichever
      comes first; the button's stop (``button.x_bottom``) engages there.
    - Physical branches: forces >= 0 and release <= press everywhere (a press-release cycle
      dissipates energy, never gains it).
    - Knots where the curve bends: starting from the two ends, the point of largest
      interpolation error (over both branches) is added until there are ``n`` knots, so the
      tactile bump and the release dip get the knots and the straight parts few.
    """
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise ForceCurveError(f"a table needs at least 2 points (got {n})")
    if not (x_bottom > 0 and np.isfinite(x_bottom)):
        raise ForceCurveError(f"x_bottom must be a positive travel in m (got {x_bottom})")
    _check_curve(curve)
    tr = np.asarray(curve.travel, float)
    fp = np.maximum(np.asarray(curve.press, float), 0.0)
    fr = np.maximum(np.asarray(curve.release, float), 0.0)
    above = np.nonzero(fp >= CONTACT_FORCE)[0]
    if above.size == 0:
        raise ForceCurveError(f"{curve.name}: the press force never reaches {CONTACT_FORCE} N "
                              f"(forces must be in gram-force in the file)")
    i = int(above[0])
    x_contact = float(tr[0] if i == 0 else np.interp(CONTACT_FORCE, fp[i - 1:i + 1], tr[i - 1:i + 1]))
    end = min(float(tr[-1]) - x_contact, float(x_bottom))
    if end < 0.5e-3:
        raise ForceCurveError(f"{curve.name}: only {end * 1e3:.2f} mm of travel after contact "
                              f"(displacement must be in mm in the file)")
    m = max(int(round(end / KNOT_GRID)) + 1, 4 * n)
    xs = np.linspace(0.0, end, m)
    p = np.interp(xs + x_contact, tr, fp)
    # Bottom-out: the steep rise at the end of the press is the stem hitting the housing,
    # which the button's own stop (button.x_bottom, 1e5 N/m) models; the table ends where it starts.
    w = max(1, int(round(BOTTOM_WINDOW / (xs[1] - xs[0]))))
    slope = (p[w:] - p[:-w]) / (xs[w:] - xs[:-w])  # slope over [x_i, x_i+w]
    j = slope.size
    while j > 0 and slope[j - 1] > BOTTOM_SLOPE and xs[j - 1] > 0.5 * end:
        j -= 1
    if j < slope.size:
        m = j + 1
        xs, p = xs[:m], p[:m]
        end = float(xs[-1])
    r = np.minimum(np.interp(xs + x_contact, tr, fr), p)
    knots = [0, m - 1]
    while len(knots) < min(n, m):
        k = np.array(sorted(knots))
        err = np.maximum(np.abs(p - np.interp(xs, xs[k], p[k])), np.abs(r - np.interp(xs, xs[k], r[k])))
        err[k] = -1.0
        j = int(np.argmax(err))
        if err[j] <= 1e-12:  # already exact: split the widest gap
            g = int(np.argmax(np.diff(k)))
            j = int((k[g] + k[g + 1]) // 2)
        knots.append(j)
    k = np.array(sorted(knots))
    return FDTable(x=xs[k].copy(), press=p[k].copy(), release=r[k].copy(), x_contact=x_contact)


# -- make/break points: the manufacturers' datasheets ------------------------------------------

#: The make points (pre-travel) of commonly measured switches, with where each was read: a
#: measured force curve has no electrical actuation in it (its README says so).
DATASHEETS = Path(__file__).with_name("switch_datasheets.csv")
#: How far above the make point the contact breaks when a datasheet gives no reset point:
#: the shipped LinearButton's 0.1 mm (2.0 / 1.9 mm), m.
HYSTERESIS = 0.1e-3


@dataclass(frozen=True)
class SwitchPoints:
    """The make and break travel (m) a measured curve's button activates and releases at,
    and where they come from: ``origin`` "published" (a `DATASHEETS` row: its ``basis``,
    datasheet, family datasheet or review, and ``source``), "given" (--make/--break) or
    "assumed" (neither: the table button's own)."""

    make: float
    brk: float
    origin: str
    basis: str = ""
    source: str = ""
    #: the force-curve file they are of (`load_switch`: its absolute path) and the switch it
    #: names; empty for points worked out from a curve alone (`switch_points`)
    file: str = ""
    switch: str = ""

    def how(self) -> str:
        """'<basis>' / 'as given' / 'assumed: ...', for a line or a table cell."""
        return {"published": self.basis, "given": "as given",
                "assumed": "assumed: no datasheet known for it, give --make/--break"}[self.origin]

    def describe(self) -> str:
        tail = f"; {self.source}" if self.source else ""
        return f"make {self.make * 1e3:g} mm, break {self.brk * 1e3:g} mm: {self.how()}{tail}"

    def as_json(self) -> dict:
        """The points for a result.json (mm), with the curve's ``file`` and ``switch`` if known
        (what `protocol.train` records as the run's ``force_curve``)."""
        out = {"make_mm": round(self.make * 1e3, 6), "break_mm": round(self.brk * 1e3, 6), "origin": self.origin,
               "basis": self.basis, "source": self.source, "how": self.how()}
        if self.file:
            out.update(file=self.file, switch=self.switch)
        return out


def _key(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


#: The columns of a datasheet table (`DATASHEETS`, or a user's own with --datasheets FILE).
DATASHEET_COLUMNS = ("switch", "make_mm", "travel_mm", "reset_mm", "basis", "source")


def read_datasheets(path: str | Path) -> dict[str, dict]:
    """A datasheet table (columns `DATASHEET_COLUMNS`; travel, reset, basis and source may be
    empty) by switch name reduced to lower-case letters and digits: make, travel and reset in
    m (None where empty), basis and source. ForceCurveError, one line naming the file and the
    line, for anything else: a missing column, a number that is no number or not finite
    (inf, nan), a make point outside 0-10 mm or beyond its travel, a reset not above the make
    (0 < reset < make), a make point with no reset that leaves no room for the break
    `HYSTERESIS` above it, a switch given twice."""
    path = Path(path)
    rows, header = _csv_rows(path)
    if not {"switch", "make_mm"} <= set(header):
        sep = _separator(header)
        raise ForceCurveError(f"{path}: not a datasheet table (needs the columns switch and make_mm, in mm; "
                              f"travel_mm, reset_mm, basis and source may follow)"
                              + (f"; its columns are separated by {sep}: {DECIMAL_COMMA}" if sep else ""))
    table: dict[str, dict] = {}
    for i, row in enumerate(rows, start=2):
        if row.get(None):  # an unquoted 1,5: its numbers shift into the next columns
            raise ForceCurveError(f"{path}: line {i}: more fields than the header ({len(header) + len(row[None])}, "
                                  f"not {len(header)}): a decimal comma? {DECIMAL_COMMA}, and quote a source "
                                  f"that holds commas")
        name = (row.get("switch") or "").strip()
        mm = {}
        for k in ("make_mm", "travel_mm", "reset_mm"):
            text = (row.get(k) or "").strip()
            try:
                mm[k] = float(text) * 1e-3 if text else None
            except ValueError:
                comma = f": a decimal comma? write {text.replace(',', '.')}" if re.fullmatch(r"-?\d*,\d+", text) else ""
                raise ForceCurveError(f"{path}: line {i}: {k} = {text!r} is not a number of mm{comma}") from None
            if mm[k] is not None and not math.isfinite(mm[k]):
                raise ForceCurveError(f"{path}: line {i}: {k} = {text!r} is not a finite number of mm; give the "
                                      f"datasheet's figure in mm" + ("" if k == "make_mm" else " or leave it empty"))
        make, travel, reset = mm["make_mm"], mm["travel_mm"], mm["reset_mm"]
        if not name or make is None or not (0 < make <= 10e-3):
            raise ForceCurveError(f"{path}: line {i}: needs a switch name and a make point in 0-10 mm "
                                  f"(got {name!r}, {row.get('make_mm')!r})")
        if (travel is not None and not travel > make) or (reset is not None and not 0 < reset < make):
            raise ForceCurveError(f"{path}: line {i}: {name}: the make point must lie below the total travel and "
                                  f"a reset point above the make (0 < reset < make < travel)")
        if reset is None and make <= HYSTERESIS:  # its break, HYSTERESIS above the make, would be at <= 0 mm
            raise ForceCurveError(f"{path}: line {i}: {name}: a make point of {make * 1e3:g} mm leaves no room for "
                                  f"the break {HYSTERESIS * 1e3:g} mm above it; give a deeper make_mm or a "
                                  f"reset_mm (0 < reset < make)")
        key = _key(name)
        if key in table:
            raise ForceCurveError(f"{path}: line {i}: {name} is given twice; give each switch once")
        table[key] = {"switch": name, "make": make, "travel": travel, "reset": reset,
                      "basis": (row.get("basis") or "").strip() or "datasheet",
                      "source": (row.get("source") or "").strip() or str(path)}
    return table


@functools.cache
def datasheets() -> dict[str, dict]:
    """The shipped table `DATASHEETS` (`read_datasheets`)."""
    return read_datasheets(DATASHEETS)


def datasheet(curve: ForceCurve, path: str | Path | None = None, table: dict | None = None) -> dict | None:
    """The datasheet row of ``curve``'s switch (by its name, else by the file's name:
    cherry-mx-red.csv is the Cherry MX Red) in ``table`` (a user's `read_datasheets`),
    else in the shipped `datasheets`, or None."""
    for tab in ([table] if table else []) + [datasheets()]:
        for name in (curve.name, Path(path).stem if path is not None else ""):
            if name and _key(name) in tab:
                return tab[_key(name)]
    return None


def switch_points(curve: ForceCurve, path: str | Path | None = None, *, make: float | None = None,
                  brk: float | None = None, default: tuple[float, float] = (X_MAKE, X_BREAK),
                  table: dict | None = None) -> SwitchPoints:
    """Where ``curve``'s button makes and breaks (m). The make point: ``make`` as given, else
    the switch's datasheet, else ``default``'s (the table button's own, e.g. 2.0 mm). The
    break: ``brk`` as given, else the datasheet's reset point if it states one above the make,
    else `HYSTERESIS` above a make given or read (``default``'s break with its make). ``table``:
    a user's datasheet table (`read_datasheets`), looked up before the shipped one."""
    sheet = None if make is not None else datasheet(curve, path, table)
    if sheet is not None:
        reset = sheet["reset"]
        auto = reset if reset is not None and reset < sheet["make"] else sheet["make"] - HYSTERESIS
        source = sheet["source"] + ("" if brk is None else "; break as given")
        return SwitchPoints(sheet["make"], auto if brk is None else brk, "published", sheet["basis"], source)
    if make is None and brk is None:
        return SwitchPoints(default[0], default[1], "assumed")
    mk = default[0] if make is None else make
    if make is not None and brk is None and make <= HYSTERESIS:
        raise ForceCurveError(f"a make point of {make * 1e3:g} mm leaves no room for the break {HYSTERESIS * 1e3:g} mm "
                              f"above it; give a deeper --make or a --break of your own")
    return SwitchPoints(mk, brk if brk is not None else (mk - HYSTERESIS if make is not None else default[1]), "given")


def load_switch(path, *, make: float | None = None, brk: float | None = None,
                default: tuple[float, float] = (X_MAKE, X_BREAK),
                table: dict | None = None,
                warn: Callable[[str], None] | None = print) -> tuple[ForceCurve, dict, SwitchPoints]:
    """(curve, button_parameters, switch_points) of a force-curve file: make/break as given,
    else from the switch's datasheet (``table``'s, then the shipped one), else ``default``;
    an error names the file too. ``warn``: as `load`'s."""
    curve = load(path, n=LOAD_POINTS, warn=warn)
    points = switch_points(curve, path, make=make, brk=brk, default=default, table=table)
    points = replace(points, file=str(Path(path).resolve()), switch=curve.name)
    return curve, _parameters_of(path, curve, points.make, points.brk), points


def load_parameters(path, *, x_make: float = X_MAKE, x_break: float = X_BREAK,
                    warn: Callable[[str], None] | None = print) -> tuple[ForceCurve, dict]:
    """(curve, button_parameters) of a force-curve file; an error names the file too.
    ``warn``: as `load`'s."""
    curve = load(path, n=LOAD_POINTS, warn=warn)
    return curve, _parameters_of(path, curve, x_make, x_break)


def _parameters_of(path, curve: ForceCurve, x_make: float, x_break: float) -> dict:
    try:
        return button_parameters(curve, x_make=x_make, x_break=x_break)
    except ForceCurveError as exc:
        text = str(exc)
        text = text[len(curve.name) + 2:] if text.startswith(f"{curve.name}: ") else text
        raise ForceCurveError(f"{path} ({curve.name}): {text}") from None


def credit_for(path) -> str | None:
    """``CREDIT`` for a curve of ThereminGoat's collection, None for any other file: a curve
    counts as theirs when a README or MANIFEST beside it, or one folder up, names ThereminGoat
    (the shared set, a clone of their repository or of its tidy copy); a measurement of your
    own is not credited to them."""
    here = Path(path).resolve().parent
    for folder in (here, here.parent):
        for f in sorted(folder.glob("README*")) + sorted(folder.glob("MANIFEST*")):
            try:
                with open(f, encoding="utf-8", errors="replace") as fh:
                    if "ThereminGoat" in fh.read(1_000_000):
                        return CREDIT
            except OSError:
                continue
    return None


def button_parameters(curve: ForceCurve, n: int = TABLE_POINTS, *, x_make: float = X_MAKE,
                      x_break: float = X_BREAK, x_bottom: float = X_BOTTOM) -> dict[str, float]:
    """Parameters that make the shipped table button (LinearButton or TactileButton, fused or
    separate FMU) follow the measured ``curve``: ``button.x_tab[i]``, ``button.f_press[i]``,
    ``button.f_release[i]`` (i = 1..n, m and N), ``button.x_bottom`` and the datasheet
    make/break ``x_make``, ``x_break`` (m; not in the measurements). ``n`` must be the
    table size of the FMU (TABLE_POINTS for the shipped ones). Pass the result as
    ``button_parameters=`` to ``protocol.simulate_press``/``train``, and credit the data
    (``CREDIT`` for ThereminGoat's curves, `credit_for`) in whatever you make from it.
    """
    tab = fd_table(curve, n, x_bottom=x_bottom)
    if not (np.isfinite(x_make) and np.isfinite(x_break) and 0 < x_break < x_make):
        raise ForceCurveError(f"make/break must satisfy 0 < break < make (got make {x_make * 1e3:g} mm, "
                              f"break {x_break * 1e3:g} mm)")
    if x_make > tab.x_bottom:
        raise ForceCurveError(f"{curve.name}: make point {x_make * 1e3:g} mm lies beyond the switch's "
                              f"travel ({tab.x_bottom * 1e3:.2f} mm); the button could never activate")
    out: dict[str, float] = {}
    for name, values in (("x_tab", tab.x), ("f_press", tab.press), ("f_release", tab.release)):
        for i, v in enumerate(values, start=1):
            out[f"button.{name}[{i}]"] = float(v)
    out["button.x_bottom"] = tab.x_bottom
    out["x_make"] = float(x_make)
    out["x_break"] = float(x_break)
    return out


#: A tactile bump: a local maximum of a branch's force after which the force falls by at
#: least this much (N) before it rises past the maximum again (MX Blue: 0.18 N on press).
BUMP_MIN_DROP = 0.03


def tactile_bump(x, force, min_drop: float = BUMP_MIN_DROP) -> float | None:
    """The travel (m) of the first tactile bump of one FD branch (knots ``x``, forces
    ``force``): paper Fig. 10's TBC on the press branch, TBR on the release branch; None
    for a branch whose force never falls by ``min_drop`` with travel (a linear switch)."""
    x, f = np.asarray(x, float), np.asarray(force, float)
    for i in range(1, f.size - 1):
        if f[i] >= f[i - 1] and f[i] > f[i + 1]:
            j = i + 1
            while j < f.size and f[j] < f[i]:
                j += 1
            if f[i] - f[i + 1:j].min() >= min_drop:
                return float(x[i])
    return None
