"""Measured force curves (pyneuromech.forcecurves): loader, FD tables, and the end-to-end check
that a measured curve set as button parameters really drives the button FMU's physics.

The curves are ThereminGoat's (https://github.com/ThereminGoat/force-curves, credit required);
they are read from ../shared/data/force-curves beside the repository and never copied into it.
Malformed-file tests write small synthetic CSVs to tmp_path.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from pyneuromech import forcecurves as fc
from pyneuromech.forcecurves import ForceCurveError

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "force-curves"
FILES = sorted(p for p in DATA.glob("*.csv") if p.name != "MANIFEST.csv") if DATA.is_dir() else []

needs_data = pytest.mark.skipif(
    not FILES, reason=f"measured force curves not found at {DATA} (ThereminGoat's data, shared "
                      f"beside the repository, not part of it)")


def curve(name: str, n: int = fc.LOAD_POINTS) -> fc.ForceCurve:
    return fc.load(DATA / f"{name}.csv", n=n)


# ---------------------------------------------------------------- loader vs datasheet (MODEL.md)

@needs_data
def test_all_31_files_present():
    assert len(FILES) == 31, [p.name for p in FILES]


@needs_data
@pytest.mark.parametrize("n", [81, fc.LOAD_POINTS])
def test_mx_black_loader_matches_datasheet(n):
    c = curve("cherry-mx-black", n)
    assert c.name == "Cherry MX Black"
    m = (c.travel >= 0.5e-3) & (c.travel <= 3.0e-3)
    slope, preload = np.polyfit(c.travel[m], c.press[m], 1)
    assert preload == pytest.approx(0.40, abs=0.03)  # 0.40 N preload (extrapolated to x = 0)
    assert 70 <= slope <= 100  # N/m over 0.5-3 mm (datasheet model: 90 N/m)
    assert c.force(2.0e-3) == pytest.approx(0.58, abs=0.05)
    mid = (c.travel > 0.5e-3) & (c.travel < 3.5e-3)
    assert np.all(c.release[mid] < c.press[mid])  # release below press (friction)
    assert c.force(2.0e-3) - c.force(2.0e-3, pressing=False) == pytest.approx(0.08, abs=0.04)
    assert c.travel[0] == 0 and 4.0e-3 <= c.travel[-1] <= 4.3e-3  # bottom-out about 4 mm


@needs_data
def test_mx_blue_tactile_bump():
    c = curve("cherry-mx-blue")
    m = (c.travel >= 1.0e-3) & (c.travel <= 2.5e-3)
    i = int(np.argmax(np.where(m, c.press, -1)))
    assert 0.63 <= c.press[i] <= 0.66  # datasheet: 0.645 N
    assert c.travel[i] == pytest.approx(1.75e-3, abs=0.15e-3)
    assert c.force(2.2e-3) < 0.5  # datasheet: 0.47 N after the snap
    assert c.force(3.5e-3) > c.force(2.2e-3)  # rising again to bottom-out
    # release dip: the click jacket returns far below the press branch
    assert c.force(1.2e-3, pressing=False) < c.force(1.2e-3) - 0.15


# ---------------------------------------------------------------- FD tables / button parameters

def _table(p: dict, n: int = fc.TABLE_POINTS):
    x = np.array([p[f"button.x_tab[{i}]"] for i in range(1, n + 1)])
    fp = np.array([p[f"button.f_press[{i}]"] for i in range(1, n + 1)])
    fr = np.array([p[f"button.f_release[{i}]"] for i in range(1, n + 1)])
    return x, fp, fr


@needs_data
@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_button_parameters_valid_table(path):
    p = fc.button_parameters(fc.load(path, n=fc.LOAD_POINTS))
    assert len(p) == 3 * fc.TABLE_POINTS + 3
    assert all(isinstance(v, float) and np.isfinite(v) for v in p.values())
    x, fp, fr = _table(p)
    assert x[0] == 0.0 and np.all(np.diff(x) > 0)  # strictly increasing from 0
    assert np.diff(x).min() >= 0.5 * fc.KNOT_GRID
    assert x[-1] == p["button.x_bottom"] <= fc.X_BOTTOM  # clipped at the bottom-out
    assert x[-1] > 2.5e-3  # every one of these switches travels more than 2.5 mm
    assert np.all(fp >= 0) and np.all(fr >= 0)
    assert np.all(fr <= fp)  # a press-release cycle never gains energy
    assert fp.max() < 2.0  # N: forces in newtons (files are in gram-force), spike cut off
    assert 0 < p["x_break"] < p["x_make"] <= x[-1]


@needs_data
def test_table_keeps_the_tactile_detail():
    c = curve("cherry-mx-blue")
    tab = fc.fd_table(c)
    bump = (tab.x > 1.4e-3) & (tab.x < 2.3e-3)
    assert bump.sum() >= 5  # the knots go where the curve bends
    xs = np.linspace(0.1e-3, tab.x_bottom, 400)
    err = np.abs(np.interp(xs, tab.x, tab.press) - np.interp(xs + tab.x_contact, c.travel, c.press))
    assert np.median(err) < 0.005 and err.max() < 0.03  # N


def test_fd_table_physical_on_synthetic_curve():
    x = np.linspace(0, 4e-3, 201)
    press = 0.4 + 90 * x
    release = press + 0.02 * np.sin(2000 * x)  # crosses above the press branch in places
    t = fc.fd_table(fc.ForceCurve("synthetic", x, press, release), n=8)
    assert t.x.size == 8 and t.x[0] == 0 and np.all(np.diff(t.x) > 0)
    assert np.all(t.release <= t.press)
    assert t.x_contact == 0.0  # already in contact at the first sample
    assert np.interp(2e-3, t.x, t.press) == pytest.approx(0.58, abs=1e-9)  # straight: exact


def test_button_parameters_arguments():
    x = np.linspace(0, 4e-3, 201)
    c = fc.ForceCurve("synthetic", x, 0.4 + 90 * x, 0.35 + 90 * x)
    p = fc.button_parameters(c, x_make=2.2e-3, x_break=1.5e-3)
    assert (p["x_make"], p["x_break"]) == (2.2e-3, 1.5e-3)
    p = fc.button_parameters(c, x_bottom=3e-3)
    assert p["button.x_bottom"] == pytest.approx(3e-3) and p["button.x_tab[24]"] == pytest.approx(3e-3)
    with pytest.raises(ForceCurveError, match="break < make"):
        fc.button_parameters(c, x_make=1.9e-3, x_break=2.0e-3)
    with pytest.raises(ForceCurveError, match="beyond"):
        fc.button_parameters(c, x_make=3.5e-3, x_break=3e-3, x_bottom=3e-3)
    with pytest.raises(ForceCurveError, match="gram-force"):
        fc.button_parameters(fc.ForceCurve("in N?", x, 1e-3 + 0 * x, 1e-3 + 0 * x))
    with pytest.raises(ForceCurveError, match="at least 2"):
        fc.button_parameters(c, n=1)


# ---------------------------------------------------------------- malformed files

GOOD_ROWS = ([f"{40 + 10 * d:.2f},{d:.3f},0,Toy" for d in np.arange(0, 4.001, 0.05)]
             + [f"{30 + 10 * d:.2f},{d:.3f},0,Toy" for d in np.arange(3.95, -0.001, -0.05)])
HEADER = "force,displacement,judge,name"

BAD = {
    "non_numeric": (HEADER + "\n" + "\n".join(GOOD_ROWS[:10] + ["abc,1.0,0,Toy"] + GOOD_ROWS[10:]),
                    "line 12"),
    "missing_cell": (HEADER + "\n" + "\n".join(GOOD_ROWS[:30] + ["12"] + GOOD_ROWS[30:]), "line 32"),
    "missing_column": ("displacement,judge,name\n" + "\n".join(r.split(",", 1)[1] for r in GOOD_ROWS),
                       "missing column force"),
    "empty": ("", "empty"),
    "header_only": (HEADER + "\n", "no data rows"),
    "press_without_release": (HEADER + "\n" + "\n".join(GOOD_ROWS[:81]), "no press followed by a release"),
    "nan": (HEADER + "\n" + "\n".join(GOOD_ROWS[:20] + ["nan,1.0,0,Toy"] + GOOD_ROWS[21:]), "NaN"),
    "inf": (HEADER + "\n" + "\n".join(GOOD_ROWS[:20] + ["20,inf,0,Toy"] + GOOD_ROWS[21:]), "NaN/inf"),
    "too_short": (HEADER + "\n" + "\n".join(GOOD_ROWS[:12]), "only 12 samples"),
    # other units: the checks at both ends of the scale (too little travel is button_parameters')
    "micrometres": (HEADER + "\n" + "\n".join(f"{r.split(',')[0]},{float(r.split(',')[1]) * 1000:g},0,Toy"
                                              for r in GOOD_ROWS), "a peak travel of 4000 mm"),
    "newtons_times_1e4": (HEADER + "\n" + "\n".join(f"{float(r.split(',')[0]) * 1e4:g},{r.split(',', 1)[1]}"
                                                    for r in GOOD_ROWS), "force must be in gram-force"),
    "reversed": (HEADER + "\n" + "\n".join(f"{r.split(',')[0]},{4 - float(r.split(',')[1]):.3f},0,Toy"
                                           for r in GOOD_ROWS), "the displacement starts at 4 mm of a 4 mm peak"),
    "release_cut_short": (HEADER + "\n" + "\n".join(GOOD_ROWS[:86]), "with only 5 samples after it"),
    # a spreadsheet in a decimal-comma locale: 40,00,0,000,0,Toy, read as force 40, displacement 0
    # and refused later for its row order; or its columns split by ';' (one column, 'force;...')
    "decimal_comma": (HEADER + "\n" + "\n".join(r.replace(".", ",") for r in GOOD_ROWS),
                      "line 2: 6 fields, more than the header's 4 (force, displacement, judge, name): a decimal comma?"),
    "semicolons": ("\n".join(r.replace(",", ";").replace(".", ",") for r in [HEADER, *GOOD_ROWS]),
                   "its columns are separated by ';', not commas"),
    "quoted_decimal_comma": (HEADER + "\n" + "\n".join(GOOD_ROWS[:5] + ['"40,5","0,250",0,Toy'] + GOOD_ROWS[5:]),
                             "line 7: force, displacement = '40,5', '0,250' is not a pair of numbers; a decimal "
                             "comma or ';' between the columns?"),
}


def test_synthetic_good_file_loads(tmp_path):
    f = tmp_path / "good.csv"
    f.write_text(HEADER + "\n" + "\n".join(GOOD_ROWS) + "\n")
    c = fc.load(f)
    assert c.name == "Toy" and c.force(2e-3) == pytest.approx(60 * fc.GF, rel=0.01)  # 60 gf
    assert len(fc.button_parameters(c)) == 3 * fc.TABLE_POINTS + 3


@pytest.mark.parametrize("kind", sorted(BAD))
def test_malformed_file_gives_one_line_error(tmp_path, kind):
    text, needle = BAD[kind]
    f = tmp_path / f"{kind}.csv"
    f.write_text(text + ("\n" if text else ""))
    with pytest.raises(ForceCurveError) as e:
        fc.load(f)
    msg = str(e.value)
    assert "\n" not in msg and str(f) in msg and needle in msg, msg


def test_a_force_beyond_any_key_switch_is_warned_of(tmp_path):
    """A curve in mN (9.8x its gram-force) loads, with one warning line that names the file
    and asks about the unit; the synthetic good curve (80 gf) loads without one."""
    told: list[str] = []
    f = tmp_path / "in_mN.csv"
    f.write_text(HEADER + "\n" + "\n".join(f"{float(r.split(',')[0]) * 9.80665:.2f},{r.split(',', 1)[1]}"
                                           for r in GOOD_ROWS) + "\n")
    c = fc.load(f, warn=told.append)
    assert c.force(2e-3) == pytest.approx(60 * 9.80665 * fc.GF, rel=0.01)  # loaded as it is
    (line,) = told
    assert line.startswith(f"warning: {f}: a peak force of 784.5") and "is the file in mN" in line, line
    assert "\n" not in line and f"above {fc.FORCE_WARNING / fc.GF:g} gf" in line
    good = tmp_path / "good.csv"
    good.write_text(HEADER + "\n" + "\n".join(GOOD_ROWS) + "\n")
    fc.load(good, warn=told.append)
    assert len(told) == 1


@needs_data
def test_no_shared_curve_is_warned_of():
    """The 31 measurements peak at 103-195 gf: none comes near the warning's threshold."""
    told: list[str] = []
    for path in FILES:
        fc.load(path, warn=told.append)
    assert told == []


def test_a_byte_order_mark_is_read_past(tmp_path):
    """Excel's "CSV UTF-8" starts the file with a byte-order mark: the same curve, and the
    file is recognised as a force curve in a folder of designs."""
    plain, bom = tmp_path / "plain.csv", tmp_path / "bom.csv"
    plain.write_text(HEADER + "\n" + "\n".join(GOOD_ROWS) + "\n")
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    a, b = fc.load(plain), fc.load(bom)
    np.testing.assert_array_equal(a.press, b.press)
    np.testing.assert_array_equal(a.release, b.release)
    assert fc.is_force_curve(bom)


def test_binary_and_missing_files(tmp_path):
    f = tmp_path / "binary.csv"
    f.write_bytes(b"\xff\xfe\x00\x01garbage\x00\n")
    with pytest.raises(ForceCurveError, match="not a readable CSV"):
        fc.load(f)
    with pytest.raises(ForceCurveError, match="cannot read"):
        fc.load(tmp_path / "absent.csv")


@needs_data
@pytest.mark.parametrize("order", ["shuffled", "sorted by force"])
def test_rows_out_of_measurement_order_are_refused(tmp_path, order):
    """A measurement is one press then its release, in order (the shared curves step back by
    at most 0.015 mm); shuffled or sorted rows would make a zig-zag FD table, so they are
    refused in one line that names a line of the file."""
    rows = (DATA / "cherry-mx-blue.csv").read_text().splitlines()
    body = rows[1:]
    if order == "shuffled":
        np.random.default_rng(3).shuffle(body)
    else:
        body.sort(key=lambda r: float(r.split(",")[0]))
    f = tmp_path / "reordered.csv"
    f.write_text("\n".join([rows[0], *body]) + "\n")
    with pytest.raises(ForceCurveError, match=r"line \d+: the displacement (falls back|rises again) by .* "
                                              r"in measurement order") as exc:
        fc.load(f)
    assert "\n" not in str(exc.value)
    fc.load(DATA / "cherry-mx-blue.csv")  # the file in its own order loads


def test_cli_corrupt_curve_exits_2(tmp_path, capsys):
    from pyneuromech.cli import main

    f = tmp_path / "bad.csv"
    f.write_text(BAD["nan"][0] + "\n")
    assert main(["press", "--force-curve", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pyneuromech: error:") and "NaN" in err and "\n" not in err
    assert main(["press", "--button", "touch", "--force-curve", str(f)]) == 2
    assert main(["press", "--make", "2"]) == 2  # --make without --force-curve


# ---------------------------------------------------------------- the curve drives the physics

@needs_data
def test_press_with_mx_black_table_activates(fmu_dir, tmp_path, capsys):
    from pyneuromech.cli import main
    from pyneuromech.protocol import simulate_press

    p = fc.button_parameters(curve("cherry-mx-black"))
    for path in ("fused", "coupled"):
        a = simulate_press("linear", seed=1, path=path, button_parameters=p)
        assert a.activated, path
        assert a.trajectory.x_b.max() > p["x_make"]
    assert main(["press", "--force-curve", str(DATA / "cherry-mx-black.csv"), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert fc.CREDIT in out and "activated at" in out


@needs_data
def test_train_result_carries_the_credit(fmu_dir, tmp_path):
    from pyneuromech.protocol import Settings, train

    p = fc.button_parameters(curve("cherry-mx-black"))
    r = train("linear", trials=1, out=tmp_path, settings=Settings(attempts=1, test_presses=2),
              figures=False, button_parameters=p, credit=fc.CREDIT, progress=None)
    assert r["credit"] == fc.CREDIT
    assert json.loads((tmp_path / "result.json").read_text())["credit"] == fc.CREDIT


def quasi_static_press(fmu: Path, params: dict, x_max: float, T: float = 2.0, h: float = 2e-5,
                       kv: float = 2e4, cv: float = 8.0):
    """Drive the button FMU's cap through a slow triangle of travel (down to x_max and back
    in T) with a stiff, damped virtual spring, as a force tester does; record travel and
    the force on the cap. Position control (kv = 2e4 N/m above every negative slope of the
    curves) traces the snap of a tactile switch instead of jumping over it."""
    from pyneuromech.fmi import Slave

    s = Slave(fmu, "button")
    try:
        s.start(params)
        pin, pout = s.port(["f_contact", "s_finger"]), s.port(["s_cap", "v_cap"])
        n = int(round(T / h))
        X, F = np.empty(n), np.empty(n)
        bo = s.get(pout).copy()
        for k in range(n):
            t = k * h
            down = t < T / 2
            xt = x_max * (t / (T / 2) if down else (T - t) / (T / 2)) - 0.2e-3
            vt = 2 * x_max / T * (1 if down else -1)
            f = max(0.0, kv * (xt + bo[0]) + cv * (vt + bo[1]))
            s.set(pin, (f, 0.0))
            s.do_step(t, h)
            bo = s.get(pout).copy()
            X[k], F[k] = -bo[0], f
    finally:
        s.close()
    return X, F, np.arange(n) * h < T / 2


@needs_data
@pytest.mark.parametrize("name", ["cherry-mx-black", "cherry-mx-blue", "kailh-box-jade"])
def test_quasi_static_press_reproduces_measured_curve(fmu_dir, name):
    """Tolerance: over 0.2 mm .. (bottom-out - 0.15 mm) on the press branch and 0.2 mm ..
    (turnaround - 0.3 mm) on the release branch (the cap sticks while the force crosses the
    hysteresis gap at the turnaround), the simulated force differs from the measured curve by
    at most 6 mN in the median and 20 mN at the 95th percentile (sensor noise ±1 mN, table
    error a few mN). The linear button FMU is used on purpose: with a tactile curve it must
    show the tactile bump, which its own default table does not have."""
    c = curve(name)
    tab = fc.fd_table(c)
    p = fc.button_parameters(c)
    x_turn = tab.x_bottom - 0.05e-3
    X, F, down = quasi_static_press(fmu_dir / "LinearButton.fmu", p, x_turn)
    assert X.max() == pytest.approx(x_turn - 0.2e-3, abs=0.05e-3)
    press = np.interp(X + tab.x_contact, c.travel, c.press)
    release = np.minimum(np.interp(X + tab.x_contact, c.travel, c.release), press)
    for branch, sel, ref in (("press", down & (X > 0.2e-3) & (X < tab.x_bottom - 0.15e-3), press),
                             ("release", ~down & (X > 0.2e-3) & (X < X.max() - 0.3e-3), release)):
        err = np.abs(F[sel] - ref[sel])
        assert sel.sum() > 10000
        assert np.median(err) < 0.006 and np.percentile(err, 95) < 0.020, (
            name, branch, np.median(err), np.percentile(err, 95))
    if name == "cherry-mx-blue":  # the bump is in the physics: peak force and where it is
        m = down & (X > 1.0e-3) & (X < 2.5e-3)
        i = np.argmax(np.where(m, F, -1))
        assert 0.62 <= F[i] <= 0.67 and X[i] == pytest.approx(1.75e-3 - tab.x_contact, abs=0.15e-3)
        j = np.argmin(np.abs(np.where(down, X, np.inf) - (2.2e-3 - tab.x_contact)))
        assert F[j] < 0.5


#: The measured switches their makers sell as linear (the rest are tactile or clicky)
LINEAR = {"cherry-mx-black", "cherry-mx-hyperglide-black-3-pin", "cherry-mx-linear-grey", "cherry-mx-red",
          "cherry-mx2a-rgb-red", "cherry-mx2a-rgb-silent-red", "cherry-mx2a-rgb-speed-silver", "kailh-box-v2-red",
          "ktt-low-profile-red", "ttc-razer-dustproof-yellow"}


@needs_data
@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_the_tactile_bump_is_found_on_tactile_switches_only(path):
    """forcecurves.tactile_bump on each measured switch's FD table (paper Fig. 10's TBC and
    TBR): none on a linear switch, a press bump within the pre-travel on every tactile or
    clicky one, its release bump no deeper than it (the click jacket returns higher)."""
    _, p = fc.load_parameters(path)
    x, fp, fr = _table(p)
    tbc, tbr = fc.tactile_bump(x, fp), fc.tactile_bump(x, fr)
    if path.stem in LINEAR:
        assert tbc is None and tbr is None
    else:
        assert tbc is not None and 0.3e-3 <= tbc <= 2.5e-3 and tbc < p["button.x_bottom"]
        assert tbr is not None and tbr <= tbc


def test_tactile_bump_on_synthetic_branches():
    x = np.linspace(0, 4e-3, 9)
    assert fc.tactile_bump(x, 0.3 + 100 * x) is None  # linear
    f = np.array([0.3, 0.4, 0.5, 0.62, 0.45, 0.5, 0.6, 0.7, 0.8])
    assert fc.tactile_bump(x, f) == x[3]  # the peak before the snap
    small = np.array([0.3, 0.4, 0.5, 0.52, 0.5, 0.55, 0.6, 0.7, 0.8])  # a 0.02 N ripple
    assert fc.tactile_bump(x, small) is None and fc.tactile_bump(x, small, min_drop=0.01) == x[3]
    assert fc.tactile_bump(x, 0.8 - 100 * x) is None  # falling from the start: no peak to pass


# ---------------------------------------------------------------- make/break from the datasheets

def test_the_datasheet_table_is_well_formed():
    """Every row of pyneuromech/switch_datasheets.csv: a make point inside its total travel,
    a reset (if stated) above the make, a basis and a source that say where it was read."""
    table = fc.datasheets()
    assert len(table) >= 20
    for key, row in table.items():
        assert key == fc._key(row["switch"])
        assert 0.5e-3 <= row["make"] <= 3e-3, row
        assert row["travel"] is None or row["make"] < row["travel"] <= 4.5e-3, row
        assert row["reset"] is None or row["reset"] < row["make"], row
        assert row["basis"] in ("datasheet", "family datasheet", "review"), row
        assert len(row["source"]) > 20, row


@needs_data
@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_each_measured_curve_agrees_with_its_switch_datasheet(path):
    """Two independent sources agree: where the measurement's bottom-out rise starts (fd_table)
    lies within 0.3 mm of the datasheet's total travel (tolerances there: ±0.3 mm for Kailh,
    -0.4/-0.5 mm for Cherry); the published make point lies past the tactile bump of every
    tactile or clicky switch (the bump is felt before the contact closes) and short of the
    bottom-out; a switch no datasheet is known for gets the table button's 2.0 / 1.9 mm."""
    c, p, pts = fc.load_switch(path)
    sheet = fc.datasheet(c, path)
    if sheet is None:
        assert (pts.make, pts.brk, pts.origin) == (fc.X_MAKE, fc.X_BREAK, "assumed")
        return
    assert pts.origin == "published" and pts.make == sheet["make"] and p["x_make"] == sheet["make"]
    assert pts.brk == pytest.approx(sheet["make"] - fc.HYSTERESIS) and p["x_break"] == pts.brk
    bottom = fc.fd_table(c, x_bottom=10e-3).x_bottom  # unclipped by the table button's 4 mm
    if sheet["travel"] is not None:
        assert abs(bottom - sheet["travel"]) <= 0.3e-3, (bottom, sheet["travel"])
    x, fp, _ = _table(p)
    bump = fc.tactile_bump(x, fp)
    assert pts.make < p["button.x_bottom"]
    if path.stem not in LINEAR:
        assert bump is not None and bump < pts.make, (bump, pts.make)


def test_given_make_break_points_come_before_the_datasheets(monkeypatch):
    """--make/--break as given, else the switch's datasheet (by the file's own name, else by
    the file name), else the table button's own; a break not given is 0.1 mm above the make,
    or the datasheet's reset point when it states one above the make."""
    x = np.linspace(0, 4e-3, 401)
    red = fc.ForceCurve("Cherry MX Red", x, 0.3 + 60 * x, 0.28 + 60 * x)
    anon = fc.ForceCurve("", x, 0.3 + 60 * x, 0.28 + 60 * x)
    pts = fc.switch_points(red)
    assert (pts.make, pts.origin, pts.basis) == (2.0e-3, "published", "datasheet") and "MX1A-Lxxx" in pts.source
    assert pts.brk == pytest.approx(1.9e-3)
    assert fc.switch_points(anon, "cherry-mx2a-rgb-speed-silver.csv").make == 1.2e-3  # by the file name
    assert fc.switch_points(anon, "mine.csv", default=(2.2e-3, 1.5e-3)) == fc.SwitchPoints(2.2e-3, 1.5e-3, "assumed")
    given = fc.switch_points(red, make=1.5e-3)
    assert (given.make, given.origin) == (1.5e-3, "given") and given.brk == pytest.approx(1.4e-3)
    assert fc.switch_points(red, make=1.5e-3, brk=1.0e-3) == fc.SwitchPoints(1.5e-3, 1.0e-3, "given")
    only_break = fc.switch_points(red, brk=1.2e-3)
    assert (only_break.make, only_break.brk, only_break.origin) == (2.0e-3, 1.2e-3, "published")
    assert "break as given" in only_break.source
    with pytest.raises(ForceCurveError, match="leaves no room for the break"):  # --make 0.05 alone
        fc.switch_points(red, make=0.05e-3)
    row = dict(fc.datasheets()[fc._key("Cherry MX Red")], reset=1.6e-3)  # a reset point stated above the make
    table = {**fc.datasheets(), fc._key("Cherry MX Red"): row}
    monkeypatch.setattr(fc, "datasheets", lambda: table)
    assert fc.switch_points(red).brk == 1.6e-3


def test_a_users_own_datasheet_table_comes_before_the_shipped_one(tmp_path):
    """--datasheets FILE: an engineer's own switches' make points, by the curve's name or file
    name, before the shipped table's; a malformed table is refused in one line naming the
    file and the line."""
    x = np.linspace(0, 4e-3, 401)
    mine = fc.ForceCurve("Prototype 7", x, 0.3 + 60 * x, 0.28 + 60 * x)
    red = fc.ForceCurve("Cherry MX Red", x, 0.3 + 60 * x, 0.28 + 60 * x)
    f = tmp_path / "mine.csv"
    f.write_text("switch,make_mm,travel_mm,reset_mm,basis,source\n"
                 "Prototype 7,1.1,3.0,0.9,,our drawing P7-2\nCherry MX Red,1.5,,,,\n")
    table = fc.read_datasheets(f)
    p7 = fc.switch_points(mine, table=table)
    assert (p7.make, p7.basis, p7.source) == (1.1e-3, "datasheet", "our drawing P7-2")
    assert p7.brk == pytest.approx(0.9e-3)  # its reset point
    assert fc.switch_points(red, table=table).make == 1.5e-3 and fc.switch_points(red).make == 2.0e-3
    assert fc.switch_points(red, table=table).source == str(f)
    bad = {"switch,travel_mm\nA,3\n": "needs the columns switch and make_mm",
           "switch,make_mm\nA,deep\n": "line 2: make_mm = 'deep' is not a number",
           "switch,make_mm\nA,12\n": "line 2: needs a switch name and a make point in 0-10 mm",
           "switch,make_mm,reset_mm\nA,1.5,1.5\n": "0 < reset < make < travel",
           "switch,make_mm\nA,1.5\na,1.6\n": "line 3: a is given twice",
           "switch,make_mm\ntwo_cols,1,5\n": "line 2: more fields than the header (3, not 2): a decimal comma?",
           "switch;make_mm\nA;1,5\n": "its columns are separated by ';'"}
    for text, words in bad.items():
        f.write_text(text)
        with pytest.raises(ForceCurveError, match=re.escape(words)) as e:
            fc.read_datasheets(f)
        assert str(f) in str(e.value) and "\n" not in str(e.value)


DATASHEET_HEADER = "switch,make_mm,travel_mm,reset_mm,basis,source\n"
#: Datasheet rows refused when the table is read (not later, blaming the force-curve file):
#: a make point that leaves no room for its break, a reset or make past its bounds, a
#: number that is not finite.
BAD_DATASHEET_ROWS = {
    "make_without_room_for_the_break": ("Cherry MX Red,0.05,4.0,,,",
                                        "Cherry MX Red: a make point of 0.05 mm leaves no room for the break 0.1 mm"),
    "make_at_the_hysteresis": ("Cherry MX Red,0.1,,,,", "a make point of 0.1 mm leaves no room for the break"),
    "travel_inf": ("Cherry MX Red,2.0,inf,,,", "travel_mm = 'inf' is not a finite number of mm"),
    "travel_nan": ("Cherry MX Red,2.0,nan,,,", "travel_mm = 'nan' is not a finite number of mm"),
    "make_nan": ("Cherry MX Red,NaN,4.0,,,", "make_mm = 'NaN' is not a finite number of mm"),
    "reset_minus_inf": ("Cherry MX Red,2.0,4.0,-inf,,", "reset_mm = '-inf' is not a finite number of mm"),
    "reset_negative": ("Cherry MX Red,2.0,4.0,-0.1,,", "0 < reset < make < travel"),
    "make_beyond_travel": ("Cherry MX Red,4.5,4.0,,,", "0 < reset < make < travel"),
    # a decimal comma: read as make 2 mm, travel 0 mm ... had the row fit the header
    "make_with_a_decimal_comma": ("Cherry MX Red,2,0,4,0,,,", "more fields than the header (8, not 6): a decimal comma?"),
    "quoted_decimal_comma": ('Cherry MX Red,"2,0",4.0,,,', "make_mm = '2,0' is not a number of mm: a decimal comma? "
                                                           "write 2.0"),
}


@pytest.mark.parametrize("kind", sorted(BAD_DATASHEET_ROWS))
def test_a_bad_datasheet_row_is_refused_naming_its_file_and_line(tmp_path, kind):
    row, words = BAD_DATASHEET_ROWS[kind]
    f = tmp_path / "mine.csv"
    f.write_text(DATASHEET_HEADER + "Prototype 7,1.1,3.0,0.9,,our drawing P7-2\n" + row + "\n")
    with pytest.raises(ForceCurveError) as e:
        fc.read_datasheets(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}: line 3: ") and words in msg and "\n" not in msg, msg


def test_a_shallow_make_point_with_room_for_its_break_is_read(tmp_path):
    """The limits of the refusals above: a make point just past the 0.1 mm hysteresis, or a
    shallow one with a reset point of its own, gives a break point above 0 mm."""
    f = tmp_path / "mine.csv"
    f.write_text(DATASHEET_HEADER + "A,0.15,,,,\nB,0.05,1.0,0.02,,\n")
    table = fc.read_datasheets(f)
    x = np.linspace(0, 4e-3, 401)
    a, b = (fc.switch_points(fc.ForceCurve(n, x, 0.3 + 60 * x, 0.28 + 60 * x), table=table) for n in "AB")
    assert (a.make, b.make, b.brk) == (0.15e-3, 0.05e-3, 0.02e-3) and a.brk == pytest.approx(0.05e-3)


def test_cli_bad_datasheet_row_blames_the_datasheet_file(tmp_path, capsys):
    """--datasheets with a make point that leaves no room for the break: exit 2 and one line
    naming the datasheet file and its line, not the force-curve file it was used for."""
    from pyneuromech.cli import main

    curve_file, sheet = tmp_path / "good.csv", tmp_path / "mine.csv"
    curve_file.write_text(HEADER + "\n" + "\n".join(r.replace(",Toy", ",Cherry MX Red") for r in GOOD_ROWS) + "\n")
    sheet.write_text(DATASHEET_HEADER + "Cherry MX Red,0.05,,,,\n")
    assert main(["press", "--force-curve", str(curve_file), "--datasheets", str(sheet),
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"pyneuromech: error: {sheet}: line 2: ") and "no room for the break" in err, err
    assert str(curve_file) not in err and "\n" not in err


@needs_data
def test_only_thereminGoats_curves_are_credited_to_them(tmp_path):
    """A curve of the shared set (its README names ThereminGoat) carries their credit; the same
    numbers in a folder of one's own are a measurement nobody credits to them; a folder of
    their repository's (a README naming them one level up) does again."""
    shared = DATA / "cherry-mx-blue.csv"
    assert fc.credit_for(shared) == fc.CREDIT
    mine = tmp_path / "mine" / "my-switch.csv"
    mine.parent.mkdir()
    mine.write_bytes(shared.read_bytes())
    assert fc.credit_for(mine) is None
    clone = tmp_path / "force-curves"
    (clone / "Cherry MX Blue").mkdir(parents=True)
    (clone / "README.md").write_text("Force curves measured by ThereminGoat.\n")
    (clone / "Cherry MX Blue" / "blue.csv").write_bytes(shared.read_bytes())
    assert fc.credit_for(clone / "Cherry MX Blue" / "blue.csv") == fc.CREDIT
