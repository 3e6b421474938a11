"""What `--resume` saves: a training run, the same run resumed from its history.json alone
(every trial told to the learner again without a press, then the test presses again), and
resumed from its finished result.json (nothing simulated). Checks that both resumed results
equal the first, bit for bit, and prints the wall times and their ratios, interleaved over
``--rounds`` rounds so that a burst of load hits all three alike.

    PYTHONPATH=. python bench/resume.py [--trials 60] [--test-presses 10] [--rounds 2]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path


def loadavg() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--test-presses", type=int, default=10)
    ap.add_argument("--button", default="linear")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)

    from pyneuromech.paths import ensure_fmus
    from pyneuromech.protocol import Settings, train

    ensure_fmus()
    st = Settings(test_presses=args.test_presses)
    kw = dict(trials=args.trials, seed=1, settings=st, progress=None, figures=False)
    volatile = ("seconds", "resumed_trials")

    def clean(r):
        return json.dumps({k: v for k, v in r.items() if k not in volatile and not k.startswith("_")},
                          sort_keys=True, default=str)

    print(f"load average at start: {loadavg()}")
    times = {"train": [], "from history.json": [], "from result.json": []}
    identical = True
    work = Path(tempfile.mkdtemp(prefix="pnm-resume-"))
    try:
        for rnd in range(args.rounds):
            out = work / f"r{rnd}"
            t = time.perf_counter()
            first = train(args.button, out=out, **kw)
            times["train"].append(time.perf_counter() - t)
            (out / "result.json").rename(out / "result.kept")  # as an interrupt during the tests leaves it
            t = time.perf_counter()
            again = train(args.button, out=out, resume=True, **kw)
            times["from history.json"].append(time.perf_counter() - t)
            t = time.perf_counter()
            done = train(args.button, out=out, resume=True, **kw)
            times["from result.json"].append(time.perf_counter() - t)
            identical &= clean(first) == clean(again) == clean(done) and again["resumed_trials"] == args.trials
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"load average at end: {loadavg()}")
    base = statistics.median(times["train"])
    print(f"\n{args.button}, {args.trials} trials x 10 attempts, {args.test_presses} test presses; "
          f"median of {args.rounds} interleaved rounds")
    print(f"{'run':<22}{'wall':>10}{'/ train':>10}")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:<22}{m:>9.2f}s{m / base:>9.3f}x")
    print(f"\nresumed results equal the uninterrupted one, bit for bit: {'yes' if identical else 'NO'}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
