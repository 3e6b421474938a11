"""What a press, a training run and their memory cost, as ratios measured in one run.

Four sections, each printed as a small table.  Times are medians of repeats in this one run;
the ratios are the result (absolute times depend on the machine and its load), and the
variants compared in a table run interleaved (round-robin), so a burst of load from other
users of the machine hits all of them alike.

1. One press (the 1 s window of `Presser.press`: excitation, simulation, trajectory,
   activation, perception, cost) per button on the fused path (one composite FMU, h = 1 ms),
   the coupled separate-FMU path at its default h = 0.1 ms, the coupled path at h = 1 ms, and
   at 0.1 ms with the muscles stepping at 1 ms (``muscle_steps=10``, multirate), and at 0.1 ms
   with the finger's inputs held (``interpolate_inputs=False``); ``sim`` is the `run` call
   inside the press.  Ratios coupled / fused, single-rate / multirate, interpolated / held.
2. Where the fused press goes (LinearPress, 1000 steps of 1 ms): per-step cost of
   set + doStep + get through `pyneuromech.fmi.Slave` ports, through fmpy's list-based
   `FMU2Slave.setReal/doStep/getReal`, through fmpy's wrapped `fmi2*` calls and through the raw
   ctypes function pointers; doStep alone; the same loops in C (a small harness compiled with
   gcc that dlopens the FMU binary), which give the time spent inside the FMU; and the plain
   loops of `lean_loops.py` (fused and coupled, through the Slave methods) that the library's
   bare-call loops replaced, checked bit for bit against `FusedPress.run` / `CoupledPress.run`.
3. A training run (`train('linear', trials, figures=False)` with few test presses, in a child
   process) split into the learner's ask / tell / best seconds and the press simulations;
   then skopt's `gp_minimize` with its default arguments vs `optimizer.minimize` (the
   project's learner) on a cheap synthetic objective of the same 4-D size and the same number
   of calls, so both times are the optimiser alone; both with BLAS at 1 thread (what the
   learner uses), plus, in the full run, gp_minimize at the default thread count.
4. Memory of that child: RSS after the imports, peak RSS (`getrusage`) after the run, the RSS
   growth per trial over the second half (a leak would show here), and the size of one
   `Trajectory`.

The load average is printed at the start and at the end: on a shared machine, compare
numbers only between runs with a similar load.

    PYNEUROMECH_FMU_DIR=/tmp/fmus PYTHONPATH=. python bench/bench_press.py [--quick] [--fmu-dir DIR] [--json F]

``--quick`` (~30 s) uses fewer repeats, 20 trials and 20 optimiser calls (so its training
shares and gp_minimize / learner ratio are not the 60-trial ones).  The default run takes
1.5-2 minutes on a 2-core VM.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT = dict(n_fused=20, n_coupled=5, n_loop=7, trials=60, test_presses=10, calls=60, threads_calls=15)
QUICK = dict(n_fused=6, n_coupled=2, n_loop=3, trials=20, test_presses=3, calls=20, threads_calls=0)

# --------------------------------------------------------------------------- helpers


def now() -> float:
    return time.perf_counter()


def med(xs) -> float:
    return float(statistics.median(xs))


def loadavg() -> str:
    try:
        a = os.getloadavg()
        return f"{a[0]:.2f} {a[1]:.2f} {a[2]:.2f} (1/5/15 min, {os.cpu_count()} CPUs)"
    except OSError:
        return "n/a"


def rss_now_kb() -> int:
    """Current resident set size, KiB (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * (os.sysconf("SC_PAGE_SIZE") // 1024)
    except (OSError, ValueError):
        return 0


def peak_rss_kb() -> int:
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(r // 1024) if sys.platform == "darwin" else int(r)  # bytes on macOS, KiB on Linux


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


# --------------------------------------------------------------------------- 1. one press


def section_press(n_fused: int, n_coupled: int, out=print) -> dict:
    """Per button: the three variants interleaved (coupled, coupled, a share of the fused
    presses, repeat), so a burst of load on the shared machine hits all of them alike."""
    from pyneuromech.fmi import FMUError
    from pyneuromech.neural import Command
    from pyneuromech.protocol import BUTTONS, DEFAULT_COMMAND, Presser, Settings

    cmd = Command(*DEFAULT_COMMAND)
    pc_e = cmd.mu + 0.1
    variants = {"fused@0.001": ("fused", Settings()), "coupled@0.0001": ("coupled", Settings()),
                "coupled@0.001": ("coupled", Settings(h_coupled=1e-3)),
                "coupled@0.0001+m10": ("coupled", Settings(muscle_steps=10)),  # muscles at 1 ms (multirate)
                "coupled@0.0001+held": ("coupled", Settings(interpolate_inputs=False))}  # the finger's inputs held
    res: dict = {}
    out(f"\n1. One press (1 s window, command {DEFAULT_COMMAND}): median [min] of N presses, ms; "
        f"sim = the FMU run inside the press; variants interleaved")
    out(f"{'button':8s} {'path':8s} {'h':>7s} {'N':>3s} {'press':>9s} {'[min]':>8s} {'sim':>9s} "
        f"{'press/fused':>11s} {'sim/fused':>9s}")
    for b in BUTTONS:
        pressers, times, failed = {}, {}, {}
        try:
            for key, (path, st) in variants.items():
                p = pressers[key] = Presser(b, path=path, settings=st)
                times[key] = {"press": [], "sim": []}
                inner = p.sim.run

                def timed(*a, _inner=inner, _sim=times[key]["sim"], **k):
                    t0 = now()
                    r = _inner(*a, **k)
                    _sim.append(now() - t0)
                    return r

                p.sim.run = timed

            def press(key, seed):
                if key in failed:
                    return
                t0 = now()
                try:
                    pressers[key].press(cmd, pc_e, np.random.default_rng(seed))
                except FMUError as exc:
                    failed[key] = str(exc)
                    return
                times[key]["press"].append(now() - t0)

            for key in variants:  # warm-up (first call, caches), not recorded
                press(key, 12345)
                times[key]["press"].clear()
                times[key]["sim"].clear()
            per = max(1, n_fused // max(1, n_coupled))
            nf = 0
            for i in range(n_coupled):
                press("coupled@0.0001", [7, i])
                press("coupled@0.001", [7, i])
                press("coupled@0.0001+m10", [7, i])
                press("coupled@0.0001+held", [7, i])
                for _ in range(per):
                    if nf < n_fused:
                        press("fused@0.001", [7, nf])
                        nf += 1
            while nf < n_fused:
                press("fused@0.001", [7, nf])
                nf += 1
        finally:
            for p in pressers.values():
                p.close()
        res[b] = {}
        for key, (path, st) in variants.items():
            h = pressers[key].h
            if key in failed:
                out(f"{b:8s} {path:8s} {h * 1e3:5.1f}ms  diverged: {failed[key][:60]}")
                continue
            tp, ts = times[key]["press"], times[key]["sim"]
            res[b][key] = r = {"press": med(tp), "press_min": min(tp), "sim": med(ts), "n": len(tp),
                               "rest": med([a - s for a, s in zip(tp, ts)])}
            f = res[b].get("fused@0.001")
            ratio = (f"{r['press'] / f['press']:11.2f} {r['sim'] / f['sim']:9.2f}" if f else f"{'-':>11s} {'-':>9s}")
            out(f"{b:8s} {path:8s} {h * 1e3:5.1f}ms {len(tp):3d} {r['press'] * 1e3:9.1f} {r['press_min'] * 1e3:8.1f} "
                f"{r['sim'] * 1e3:9.1f} {ratio}" + ("  (muscles every 10 steps)" if key.endswith("+m10") else
                                                    "  (finger's inputs held)" if key.endswith("+held") else ""))
    for k in ("coupled@0.0001", "coupled@0.001"):
        v = [res[b][k]["press"] / res[b]["fused@0.001"]["press"] for b in res
             if k in res[b] and "fused@0.001" in res[b]]
        if v:
            out(f"  press {k.replace('@', ' h=')} s / fused: median over buttons {med(v):.1f}x "
                f"(range {min(v):.1f}-{max(v):.1f})")
    v = [res[b]["coupled@0.0001"]["sim"] / res[b]["coupled@0.0001+m10"]["sim"] for b in res
         if "coupled@0.0001" in res[b] and "coupled@0.0001+m10" in res[b]]
    if v:
        out(f"  coupled h=0.0001 s, sim single-rate / muscles every 10 steps (muscle_steps=10): median over "
            f"buttons {med(v):.2f}x (range {min(v):.2f}-{max(v):.2f})")
    v = [res[b]["coupled@0.0001"]["sim"] / res[b]["coupled@0.0001+held"]["sim"] for b in res
         if "coupled@0.0001" in res[b] and "coupled@0.0001+held" in res[b]]
    if v:
        out(f"  coupled h=0.0001 s, sim with the finger's inputs interpolated / held (interpolate_inputs=false): "
            f"median over buttons {med(v):.2f}x (range {min(v):.2f}-{max(v):.2f})")
    return res


# --------------------------------------------------------------------------- 2. fused breakdown

HARNESS_C = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef void *C;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*alloc)(size_t, size_t);
    void (*freem)(void *);
    void (*step_finished)(void *, int);
    void *env;
} CB;
static void logger(void *e, const char *n, int s, const char *c, const char *m, ...) {
    (void)e; (void)n; (void)s; (void)c; (void)m;
}
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
/* so guid h n repeats inputs.bin vr_in0 vr_in1 vr_param param nout vr_out... */
int main(int argc, char **argv) {
    if (argc < 11) { fprintf(stderr, "usage\n"); return 2; }
    const char *so = argv[1], *guid = argv[2];
    double h = atof(argv[3]); int n = atoi(argv[4]), reps = atoi(argv[5]);
    unsigned vin[2] = {(unsigned)atoi(argv[7]), (unsigned)atoi(argv[8])};
    unsigned vpar = (unsigned)atoi(argv[9]); double par = atof(argv[10]);
    int nout = atoi(argv[11]); unsigned vout[64]; double yout[64]; double sum = 0;
    for (int i = 0; i < nout && i < 64; i++) vout[i] = (unsigned)atoi(argv[12 + i]);
    double *u = malloc(sizeof(double) * 2 * (size_t)n);
    FILE *fh = fopen(argv[6], "rb");
    if (!fh || fread(u, sizeof(double), 2 * (size_t)n, fh) != 2 * (size_t)n) { fprintf(stderr, "inputs\n"); return 2; }
    fclose(fh);
    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    C (*inst)(const char *, int, const char *, const char *, const CB *, int, int) = dlsym(lib, "fmi2Instantiate");
    int (*setup)(C, int, double, double, int, double) = dlsym(lib, "fmi2SetupExperiment");
    int (*enter)(C) = dlsym(lib, "fmi2EnterInitializationMode");
    int (*leave)(C) = dlsym(lib, "fmi2ExitInitializationMode");
    int (*reset)(C) = dlsym(lib, "fmi2Reset");
    int (*step)(C, double, double, int) = dlsym(lib, "fmi2DoStep");
    int (*set)(C, const unsigned *, size_t, const double *) = dlsym(lib, "fmi2SetReal");
    int (*get)(C, const unsigned *, size_t, double *) = dlsym(lib, "fmi2GetReal");
    void (*freei)(C) = dlsym(lib, "fmi2FreeInstance");
    CB cb = {logger, calloc, free, NULL, NULL};
    C c = inst("harness", 1, guid, "", &cb, 0, 0);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 2; }
    double *dt[2] = {malloc(sizeof(double) * (size_t)reps), malloc(sizeof(double) * (size_t)reps)};
    int status = 0;
    /* the two loops alternate, so a burst of load hits both alike */
    for (int r = 0; r < reps; r++) {
        for (int mode = 0; mode < 2; mode++) {
            if (mode || r) status |= reset(c);
            status |= setup(c, 0, 0.0, 0.0, 0, 0.0);
            status |= set(c, &vpar, 1, &par);
            status |= enter(c);
            status |= leave(c);
            status |= set(c, vin, 2, u);
            double t0 = now();
            if (mode == 0) {
                for (int k = 0; k < n; k++) {
                    status |= set(c, vin, 2, u + 2 * k);
                    status |= step(c, (double)k * h, h, 1);
                    status |= get(c, vout, (size_t)nout, yout);
                    sum += yout[0];
                }
            } else {
                for (int k = 0; k < n; k++) status |= step(c, (double)k * h, h, 1);
                status |= get(c, vout, (size_t)nout, yout);
                sum += yout[0];
            }
            dt[mode][r] = now() - t0;
        }
    }
    for (int mode = 0; mode < 2; mode++) {
        qsort(dt[mode], (size_t)reps, sizeof(double), cmp);
        printf("%.9g\n", dt[mode][reps / 2] / n);
    }
    freei(c);
    if (status > 1) { fprintf(stderr, "an FMI call failed (status %d)\n", status); return 1; }
    fprintf(stderr, "checksum %g\n", sum);
    return 0;
}
"""


def c_harness(so: str, guid: str, h: float, u: np.ndarray, vin, vpar, par, vout, reps: int):
    """(set+doStep+get, doStep only) seconds per step in C, or None without gcc."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    with tempfile.TemporaryDirectory(prefix="pnm-bench-") as d:
        src, exe, inp = Path(d, "h.c"), Path(d, "h"), Path(d, "u.bin")
        src.write_text(HARNESS_C)
        r = subprocess.run([cc, "-std=c99", "-O2", "-D_POSIX_C_SOURCE=199309L", str(src), "-o", str(exe), "-ldl"],
                           capture_output=True, text=True)
        if r.returncode:
            print(f"  (C harness not compiled: {r.stderr.strip()[:200]})")
            return None
        np.ascontiguousarray(u, dtype=np.float64).tofile(inp)
        args = [str(exe), so, guid, repr(h), str(len(u)), str(reps), str(inp), str(vin[0]), str(vin[1]),
                str(vpar), repr(par), str(len(vout)), *map(str, vout)]
        r = subprocess.run(args, capture_output=True, text=True)
        if r.returncode:
            print(f"  (C harness failed: {r.stderr.strip()[:200]})")
            return None
        full, step = map(float, r.stdout.split())
        return full, step


def section_breakdown(reps: int, fused_press: dict | None, out=print) -> dict:
    """Per-step costs of the fused loop; the variants run round-robin, `reps` rounds."""
    from pyneuromech.cosim import FusedPress, _held
    from pyneuromech.fmi import _unzipped
    from pyneuromech.neural import Command, excitation
    from pyneuromech.protocol import DEFAULT_COMMAND, Presser
    from pyneuromech.sensing import draw_start_height

    from lean_loops import compare, plain_fused_run

    p = Presser("linear")
    st, fp = p.settings, p.sim
    sl = fp.slave
    fmu = sl._fmu
    rng = np.random.default_rng(3)
    s0 = draw_start_height("linear", rng, sd_on_cap=st.start_sd_on_cap, sd_hover=st.start_sd_hover)
    exc = excitation(Command(*DEFAULT_COMMAND), p.t_neural, rng, st.sigma_n, p.pacemaker, st.noise_model)
    h, n = st.h, int(round(st.window / st.h))
    dtn = st.dt_neural
    u = [(_held(exc.u_ag, dtn, k * h), _held(exc.u_an, dtn, k * h)) for k in range(n)]
    ts = [k * h for k in range(n)]
    params = {"s_start": s0}
    ip, op = fp._in, fp._out
    vin, vout = list(ip._vr), list(op._vr)
    F = fmu._functions

    def loop_ports():
        for k in range(n):
            sl.set(ip, u[k])
            sl.do_step(ts[k], h)
            sl.get(op)

    def loop_fmpy_lists():
        for k in range(n):
            fmu.setReal(vin, u[k])
            fmu.doStep(ts[k], h)
            fmu.getReal(vout)

    def loop_fmpy_wrapped():
        comp, iv, ov = fmu.component, ip._val, op._val
        for k in range(n):
            iv[0], iv[1] = u[k]
            fmu.fmi2SetReal(comp, ip._vr, 2, iv)
            fmu.fmi2DoStep(comp, ts[k], h, 1)
            fmu.fmi2GetReal(comp, op._vr, op._n, ov)

    def loop_raw():
        comp, iv, ov = fmu.component, ip._val, op._val
        fs, fd, fg = F["fmi2SetReal"], F["fmi2DoStep"], F["fmi2GetReal"]
        ivr, ovr, no = ip._vr, op._vr, op._n
        for k in range(n):
            iv[0], iv[1] = u[k]
            if fs(comp, ivr, 2, iv) > 1 or fd(comp, ts[k], h, 1) > 1 or fg(comp, ovr, no, ov) > 1:
                raise RuntimeError("FMI call failed")

    def loop_step_slave():
        for k in range(n):
            sl.do_step(ts[k], h)

    def loop_step_raw():
        comp, fd = fmu.component, F["fmi2DoStep"]
        for k in range(n):
            if fd(comp, ts[k], h, 1) > 1:
                raise RuntimeError("fmi2DoStep failed")

    def loop(fn):
        def once() -> float:
            sl.start(params)
            sl.set(ip, u[0])
            t0 = now()
            fn()
            return now() - t0
        return once

    def whole(run):
        def once() -> float:
            t0 = now()
            run(fp, s0, exc.u_ag, exc.u_an, duration=st.window, dt_neural=dtn, h=h)
            return now() - t0
        return once

    variants = {"run": whole(FusedPress.run), "plain_run": whole(plain_fused_run), "ports": loop(loop_ports),
                "fmpy_lists": loop(loop_fmpy_lists), "fmpy_wrapped": loop(loop_fmpy_wrapped), "raw": loop(loop_raw),
                "step_slave": loop(loop_step_slave), "step_raw": loop(loop_step_raw)}
    keys = list(variants)
    rounds: list[dict] = []
    for r in range(reps + 1):  # round 0 is a warm-up
        order = keys[r % len(keys):] + keys[:r % len(keys)]  # rotate: no variant always runs first
        rounds.append({k: variants[k]() / n for k in order})
    rounds = rounds[1:]
    res = {k: med([rd[k] for rd in rounds]) for k in keys}
    rr = lambda a, b: med([rd[a] / rd[b] for rd in rounds])  # noqa: E731  median of per-round ratios
    a = FusedPress.run(fp, s0, exc.u_ag, exc.u_an, duration=st.window, dt_neural=dtn, h=h)
    b = plain_fused_run(fp, s0, exc.u_ag, exc.u_an, duration=st.window, dt_neural=dtn, h=h)
    identical = all(np.array_equal(a[k], b[k]) for k in a)
    so = Path(_unzipped(sl.path)) / "binaries" / "linux64" / f"{sl.md.coSimulation.modelIdentifier}.so"
    cres = c_harness(str(so), sl.md.guid, h, np.asarray(u), vin, sl.vr("s_start"), s0, vout, max(3 * reps, 9)) \
        if so.is_file() else None
    p.close()
    if cres:
        res["c_full"], res["c_step"] = cres
    pc = Presser("linear", path="coupled")
    try:
        res["coupled_plain"], res["coupled_lib"], res["coupled_identical"] = compare(pc, max(2, reps // 2))
    finally:
        pc.close()

    us = lambda x: f"{x * 1e6:8.2f}"  # noqa: E731
    out(f"\n2. Where the fused press goes: LinearPress, {n} steps of h = {h * 1e3:g} ms "
        f"(10 RK4 sub-steps each); us per step, median of {reps} round-robin rounds")
    rows = [
        ("FusedPress.run (whole call: start, held inputs, record, dict; bare ctypes calls)", "run"),
        ("  the plain loop it replaced: Slave.set/do_step/get (bit-identical: %s)" % ("yes" if identical else "NO"),
         "plain_run"),
        ("Slave ports: set + do_step + get", "ports"),
        ("fmpy FMU2Slave.setReal/doStep/getReal (lists)", "fmpy_lists"),
        ("fmpy fmi2SetReal/fmi2DoStep/fmi2GetReal, preallocated arrays", "fmpy_wrapped"),
        ("raw ctypes function pointers, preallocated arrays", "raw"),
        ("Slave.do_step only", "step_slave"),
        ("raw ctypes fmi2DoStep only", "step_raw"),
        ("C harness: set + doStep + get (time inside the FMU)", "c_full"),
        ("C harness: doStep only", "c_step"),
    ]
    for label, k in rows:
        out(f"  {label:72s} {us(res[k]) if k in res else '     n/a'}")
    out(f"  ratios (median of per-round ratios): fmpy lists / Slave ports {rr('fmpy_lists', 'ports'):.2f}x;  "
        f"Slave ports / raw ctypes {rr('ports', 'raw'):.2f}x;  plain loop / FusedPress.run "
        f"{rr('plain_run', 'run'):.2f}x")
    res["ratios"] = {"fmpy_lists/ports": rr("fmpy_lists", "ports"), "ports/raw": rr("ports", "raw"),
                     "plain_run/run": rr("plain_run", "run")}
    if "c_full" in res:
        c = res["c_full"]
        out(f"  inside the FMU (C): {c / res['ports']:.0%} of a Slave-ports step, {c / res['run']:.0%} of a "
            f"FusedPress.run step; Python overhead {(res['ports'] - c) * 1e6:.2f} us/step (ports), "
            f"{(res['run'] - c) * 1e6:.2f} us/step (run)")
        if fused_press:
            press, sim, rest = fused_press["press"], fused_press["sim"], fused_press["rest"]
            fr = lambda x: sim * x / res["run"]  # noqa: E731  scale section-2 shares to section 1's sim time
            parts = [("inside the FMU (C)", fr(c)), ("bare ctypes calls", fr(res["raw"] - c)),
                     ("FusedPress.run bookkeeping (held inputs, record, start)", fr(res["run"] - res["raw"])),
                     ("rest of the press (excitation, Trajectory, activation, percept, cost)", rest)]
            out(f"  one fused linear press (section 1: median {press * 1e3:.1f} ms, sim {sim * 1e3:.1f} ms), "
                f"with the shares above:")
            tot = sum(v for _, v in parts)
            for label, v in parts:
                out(f"    {label:70s} {v * 1e3:6.1f} ms {v / tot:5.0%}")
    out(f"  coupled linear press, h = 0.1 ms (10000 steps x 4 FMUs x 3 calls): plain loop "
        f"{res['coupled_plain'] * 1e3:.0f} ms, CoupledPress.run {res['coupled_lib'] * 1e3:.0f} ms: "
        f"{res['coupled_plain'] / res['coupled_lib']:.2f}x (bit-identical: "
        f"{'yes' if res['coupled_identical'] else 'NO'}); left: {res['coupled_lib'] / 120000 * 1e6:.2f} us "
        f"per FMI call, C included")
    res["plain_identical"] = identical
    return res


# --------------------------------------------------------------------------- 3/4. training (child)


def child_train(trials: int, test_presses: int) -> None:
    """Run in a fresh process: one training run, instrumented; prints one JSON line."""
    rss_imports0 = rss_now_kb()
    import pyneuromech.cosim as cosim
    import pyneuromech.optimizer as opt
    import pyneuromech.protocol as proto
    from pyneuromech.paths import ensure_fmus

    ensure_fmus(progress=lambda s: None)
    T: dict[str, float] = {"ask": 0.0, "tell": 0.0, "best": 0.0, "press": 0.0, "sim": 0.0}
    C: dict[str, int] = {k: 0 for k in T}
    learners = []

    def wrap(cls, name, key):
        inner = getattr(cls, name)

        def w(self, *a, **k):
            if key == "ask" and not learners:
                learners.append(self)
            t0 = now()
            try:
                return inner(self, *a, **k)
            finally:
                T[key] += now() - t0
                C[key] += 1

        setattr(cls, name, w)

    wrap(opt.MotorLearner, "ask", "ask")
    wrap(opt.MotorLearner, "tell", "tell")
    wrap(opt.MotorLearner, "best", "best")
    wrap(proto.Presser, "press", "press")
    wrap(cosim.FusedPress, "run", "sim")
    from skopt.learning import GaussianProcessRegressor

    phase = ["other"]
    T["fit_tell"] = T["fit_other"] = 0.0
    inner_fit = GaussianProcessRegressor.fit

    def fit(self, *a, **k):
        t0 = now()
        try:
            return inner_fit(self, *a, **k)
        finally:
            T["fit_" + phase[0]] = T.get("fit_" + phase[0], 0.0) + now() - t0

    GaussianProcessRegressor.fit = fit
    inner_tell = opt.MotorLearner.tell

    def tell(self, *a, **k):
        phase[0] = "tell"
        try:
            return inner_tell(self, *a, **k)
        finally:
            phase[0] = "other"

    opt.MotorLearner.tell = tell
    rss_trials: list[int] = []
    rss0, peak0 = rss_now_kb(), peak_rss_kb()
    t0 = now()
    r = proto.train("linear", trials=trials, progress=lambda s: rss_trials.append(rss_now_kb()), figures=False,
                    settings=proto.Settings(test_presses=test_presses))
    wall = now() - t0
    traj = r["_tests"][0].trajectory
    arrays = [getattr(traj, f) for f in traj.__dataclass_fields__ if isinstance(getattr(traj, f), np.ndarray)]
    import pickle

    lr = learners[0]
    y = np.arange(len(rss_trials))
    half = len(rss_trials) // 2
    slope = float(np.polyfit(y[half:], rss_trials[half:], 1)[0]) if len(rss_trials) - half >= 3 else float("nan")
    print(json.dumps({
        "wall": wall, "T": T, "C": C, "tell_history": sum(s.seconds for s in lr.history),
        "trials": len(lr.history), "presses": C["press"], "overexploit_fixes": lr.overexploit_fixes,
        "rss_start": rss_imports0, "rss_before": rss0, "peak_before": peak0, "peak_after": peak_rss_kb(),
        "rss_after": rss_now_kb(), "rss_trials": rss_trials, "rss_slope_kb_per_trial": slope,
        "traj_samples": traj.n, "traj_arrays": len(arrays), "traj_nbytes": int(sum(a.nbytes for a in arrays)),
        "traj_pickle": len(pickle.dumps(traj, protocol=pickle.HIGHEST_PROTOCOL)),
        "attempt_pickle": len(pickle.dumps(r["_tests"][0], protocol=pickle.HIGHEST_PROTOCOL)),
        "traj_contiguous": all(a.flags.c_contiguous for a in arrays),
    }))


def synthetic_objective(seed: int = 0):
    """A noisy quadratic bowl on the learner's 4-D box (microseconds per call)."""
    from pyneuromech.optimizer import command_space

    dims = command_space()
    lo = np.array([d.low for d in dims])
    hi = np.array([d.high for d in dims])
    centre = np.array([0.3, 0.6, 0.4, 0.5])
    rng = np.random.default_rng(seed)

    def f(x) -> float:
        z = (np.asarray(x, dtype=float) - lo) / (hi - lo)
        return float(np.sum((z - centre) ** 2) + 0.02 * rng.standard_normal())

    return dims, f


def section_training(trials: int, test_presses: int, calls: int, threads_calls: int = 0, out=print) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parent.parent), env.get("PYTHONPATH", "")])
    r = subprocess.run([sys.executable, __file__, "--_child-train", str(trials), str(test_presses)],
                       capture_output=True, text=True, env=env)
    if r.returncode:
        out(f"\n3. training child failed:\n{r.stderr[-2000:]}")
        return {}
    d = json.loads(r.stdout.strip().splitlines()[-1])
    T, wall = d["T"], d["wall"]
    learner = T["ask"] + T["tell"] + T["best"]
    other_press = T["press"] - T["sim"]
    rest = wall - learner - T["press"]
    out(f"\n3. Training run: train('linear', trials={trials}, figures=False, test_presses={test_presses}) "
        f"in a child process, {d['presses']} presses, wall {wall:.1f} s")
    out(f"  {'part':58s} {'seconds':>8s} {'share':>6s}")
    for label, v in (("learner ask (EI-plus over-exploitation check/re-choice)", T["ask"]),
                     ("learner tell (skopt: GP fit + EI maximisation)", T["tell"]),
                     ("  of which GP hyper-parameter fits", T["fit_tell"]),
                     ("learner best (GP mean at visited points)", T["best"]),
                     ("press simulation: FusedPress.run", T["sim"]),
                     ("press, the rest (excitation, Trajectory, percept, cost)", other_press),
                     ("everything else (scoring, bookkeeping, Presser setup)", rest)):
        out(f"  {label:58s} {v:8.2f} {v / wall:6.1%}")
    out(f"  (MotorLearner.history[i].seconds, summed: {d['tell_history']:.2f} s; EI-plus re-choices in ask: "
        f"{d['overexploit_fixes']}, their GP refits {T.get('fit_ask', 0.0) + T.get('fit_other', 0.0):.2f} s)")
    out(f"  learner / press: {learner / T['press']:.2f};  learner share of wall: {learner / wall:.0%};  "
        f"per trial: learner {learner / d['trials'] * 1e3:.0f} ms, "
        f"10 presses {T['press'] / d['presses'] * 10 * 1e3:.0f} ms")

    from skopt import gp_minimize
    from threadpoolctl import threadpool_limits

    from pyneuromech.optimizer import minimize

    def timed(fn, n, threads=1):
        dims, f = synthetic_objective(0)
        with threadpool_limits(limits=threads):
            t0 = now()
            fn(f, dims, n)
            return now() - t0

    ours = lambda f, dims, n: minimize(f, dims, n, seed=1)  # noqa: E731  (limits BLAS to 1 thread itself)
    sk = lambda f, dims, n: gp_minimize(f, dims, n_calls=n, random_state=1)  # noqa: E731
    t_ours, t_sk = timed(ours, calls), timed(sk, calls)
    out(f"  reference, {calls} calls on a synthetic 4-D objective (optimiser time only, BLAS 1 thread):")
    out(f"    optimizer.minimize (the project's learner) {t_ours:6.2f} s;  skopt.gp_minimize defaults {t_sk:6.2f} s;"
        f"  ratio gp_minimize / ours {t_sk / t_ours:.1f}x")
    d["minimize_s"], d["gp_minimize_s"] = t_ours, t_sk
    if threads_calls:
        t1, tn = timed(sk, threads_calls, 1), timed(sk, threads_calls, None)
        out(f"    gp_minimize, {threads_calls} calls: BLAS 1 thread {t1:.2f} s, BLAS default threads {tn:.2f} s "
            f"({tn / t1:.1f}x: thread oversubscription at this load)")
        d["gp_threads"] = (threads_calls, t1, tn)

    mb = lambda kb: f"{kb / 1024:7.1f} MiB"  # noqa: E731
    out("\n4. Memory of the training child (Linux RSS)")
    out(f"  RSS at start of the child (interpreter + numpy)               {mb(d['rss_start'])}")
    out(f"  RSS after importing pyneuromech/skopt, before train()         {mb(d['rss_before'])}")
    out(f"  peak RSS (getrusage) after the {d['trials']}-trial train              {mb(d['peak_after'])}"
        f"  (+{(d['peak_after'] - d['rss_before']) / 1024:.1f} MiB over the imports)")
    out(f"  RSS growth per trial over the second half of the run          {d['rss_slope_kb_per_trial']:7.1f} KiB")
    out(f"  one Trajectory: {d['traj_samples']} samples x {d['traj_arrays']} arrays = "
        f"{d['traj_nbytes'] / 1024:.1f} KiB of arrays (pickled {d['traj_pickle'] / 1024:.1f} KiB; one Attempt "
        f"pickled {d['attempt_pickle'] / 1024:.1f} KiB); contiguous arrays: {d['traj_contiguous']}")
    return d


# --------------------------------------------------------------------------- main


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a ~30 s version (fewer repeats, 20 trials, 20 calls)")
    ap.add_argument("--fmu-dir", type=Path, default=None,
                    help="use the FMUs in this folder as they are (default: $PYNEUROMECH_FMU_DIR, built if stale)")
    ap.add_argument("--json", type=Path, default=None, help="also write the raw numbers to this file")
    ap.add_argument("--_child-train", nargs=2, type=int, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a._child_train:
        child_train(*a._child_train)
        return
    if a.fmu_dir:
        os.environ["PYNEUROMECH_FMU_DIR"] = str(a.fmu_dir.resolve())
        os.environ["PYNEUROMECH_NO_BUILD"] = "1"
    cfg = QUICK if a.quick else DEFAULT
    t_start = now()
    import fmpy
    import skopt

    from pyneuromech.paths import ensure_fmus

    print(f"bench_press{' --quick' if a.quick else ''}  {time.strftime('%Y-%m-%d %H:%M:%S')}  "
          f"{platform.node()}  {cpu_model()}")
    print(f"python {platform.python_version()}, numpy {np.__version__}, fmpy {fmpy.__version__}, "
          f"skopt {skopt.__version__}; FMUs: {ensure_fmus(progress=lambda s: print('  ' + s))}")
    print(f"load average at start: {loadavg()}")
    res = {"config": cfg, "load_start": os.getloadavg()}
    res["press"] = section_press(cfg["n_fused"], cfg["n_coupled"])
    res["breakdown"] = section_breakdown(cfg["n_loop"], res["press"].get("linear", {}).get("fused@0.001"))
    res["training"] = section_training(cfg["trials"], cfg["test_presses"], cfg["calls"], cfg["threads_calls"])
    res["load_end"] = os.getloadavg()
    print(f"\nload average at end: {loadavg()};  bench wall time {now() - t_start:.0f} s")
    if a.json:
        a.json.write_text(json.dumps(res, indent=1, default=float))


if __name__ == "__main__":
    main()
