"""The readings experiment of docs/DESIGN.md section 7: Table 2 under each reading of the
paper that the project has measured, and which of the paper's findings each reproduces.

    PYTHONPATH=. python docs/readings.py [--seeds 1] [--jobs 2] [--out runs/readings]

Each reading is a set of `--set` assignments (protocol.Settings) run as
`pyneuromech table2 --seed S --set ...` at the default budget; the findings are
`experiments.SHAPE`, judged by `experiments.table2_shape` on each table. Writes OUT/readings.md
and OUT/readings.json (and one table2 folder per reading and seed); about a minute per
reading and seed on 2 cores. An interrupted run keeps the readings finished.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

#: name, --set assignments, what it reads differently (DESIGN.md section 7 has each's
#: paragraph), and optionally the buttons it applies to (the others' rows are the default's).
READINGS = (
    ("default", (), "the project's defaults"),
    ("learner before its fixes", ("hindsight=false", "mu_min=0"), "no hindsight points, onsets from 0 s"),
    ("pc_e in absolute time", ("pc_e_search=absolute", "hindsight=false", "mu_min=0"),
     "Eq. 2's coordinates, with the paper's learner"),
    ("rest pose fixed in space", ("rest_pose=nominal",), "muscles at rest at the mean start height"),
    ("noise per sample, random clock", ("noise_model=signal", "pacemaker_random_phase=true"),
     "white noise on the excitation, pacemaker phase random per press"),
    ("noise on the amplitude only", ("noise_model=amplitude",), "N(0, σ_n) on τ, none on μ or σ"),
    ("F_M per full activation", ("f_ref=10",), "effort normalised by 10 N"),
    ("Table 1's σ as cue variances", ("cue_variances=table1",), "MLE weights from Table 1's noise values"),
    ("bayesopt's best-point rule", ("best=uci",), "the tested command by the lowest upper bound"),
    ("a hand tracker for mid-air", ("device.scan_rate=120", "device.latency=0.03", "device.noise=0.0005",
                                    "device.buttons=midair"),
     "120 readings/s, 30 ms latency, 0.5 mm noise between transducer and software, behind mid-air only (the "
     "noise is in x_b's units, and touch's x_b is a compression of micrometres)", ("midair",)),
    ("a weaker agonist", ("model.agonist.k_max=50",),
     "F_l(L0) = 5 N at full activation instead of 10 N, so the noise on τ spreads the force half as much"),
    ("proprioception alone, no p-center", ("proprio_alone=window_start",),
     "a press with no contact and no activation has its pc_o at the window start"),
)


def main(argv=None) -> int:
    from pyneuromech.protocol import BUTTONS, Settings, to_json
    from pyneuromech.experiments import SHAPE, table2, table2_shape

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="1", help="comma-separated seeds (default 1)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="runs/readings")
    ap.add_argument("--only", default=None, help="comma-separated reading numbers (1 = default)")
    ap.add_argument("--reuse", action="store_true",
                    help="take a reading's table already in OUT (its table2.json) as it is instead of running it "
                         "again (tables from older code stay what they were)")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    chosen = [READINGS[int(i) - 1] for i in args.only.split(",")] if args.only else list(READINGS)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    done = []
    t0 = time.perf_counter()
    try:
        for n, reading in enumerate(chosen, 1):
            name, sets, what, *only = reading
            k = READINGS.index(reading) + 1  # its folder keeps its number in READINGS
            buttons = tuple(only[0]) if only else BUTTONS
            for sd in seeds:
                print(f"reading {n} of {len(chosen)}: {name} ({' '.join(sets) or 'no --set'}), seed {sd} "
                      f"[{time.perf_counter() - t0:.0f} s]", flush=True)
                slug = "".join(c if c.isalnum() else "-" for c in name).strip("-")
                folder = out / f"{k:02d}-{slug}" / f"seed-{sd}"
                if args.reuse and (folder / "table2.json").is_file():
                    t = json.loads((folder / "table2.json").read_text())
                    print(f"  reused {folder / 'table2.json'}", flush=True)
                else:
                    t = table2(seed=sd, out=folder, settings=Settings.from_assignments(list(sets)), jobs=args.jobs,
                               buttons=buttons, animations=False, progress=None)
                    if t["interrupted"]:
                        raise KeyboardInterrupt
                rows = dict(t["buttons"])
                if buttons != BUTTONS:  # the other buttons as the default reads them (same seed and budget)
                    base = out / "01-default" / f"seed-{sd}" / "table2.json"
                    if not base.is_file():
                        table2(seed=sd, out=base.parent, jobs=args.jobs, animations=False, progress=None)
                    default = json.loads(base.read_text())["buttons"]
                    rows = {b: rows[b] if b in buttons else default[b] for b in BUTTONS}
                done.append({"reading": name, "sets": list(sets), "what": what, "seed": sd,
                             "buttons": list(buttons), "shape": table2_shape(rows),
                             "rows": {b: {m: rows[b][m] for m in ("perceptual_error_ms", "perceptual_error_sd_ms",
                                                                  "activation_success", "peak_muscle_force_n")}
                                      for b in BUTTONS}})
    except KeyboardInterrupt:
        print(f"interrupted: the {len(done)} tables finished are written", file=sys.stderr)
    (out / "readings.json").write_text(to_json(done, indent=2))
    short = ["mid-air error largest", "mid-air success lowest", "touch SD largest", "tactile < linear",
             "forces in 1-3 N", "touch, mid-air force above"]
    mark = {True: "✓", False: "✗", None: "–"}
    md = [f"Table 2 under each reading (60 trials, seeds {args.seeds}); a finding per column "
          f"(experiments.SHAPE: {'; '.join(name for name, _, _ in SHAPE)}).", "",
          "| reading | seed | " + " | ".join(short) + " | error (ms) l/ta/to/m | success | force (N) |",
          "|---|---|" + "---|" * (len(short) + 3)]
    for d in done:
        r = d["rows"]

        def row(m, f):
            return "/".join("n/a" if r[b][m] is None or r[b][m] != r[b][m] else f.format(r[b][m]) for b in BUTTONS)

        md.append(f"| {d['reading']} | {d['seed']} | " + " | ".join(mark[c["holds"]] for c in d["shape"])
                  + f" | {row('perceptual_error_ms', '{:.0f}')} | {row('activation_success', '{:.0%}')} | "
                  f"{row('peak_muscle_force_n', '{:.2f}')} |")
    if len(seeds) > 1:  # each finding: on how many of the seeds it holds, per reading
        md += ["", f"On how many of the seeds {args.seeds} each finding holds:", "",
               "| reading | " + " | ".join(short) + " |", "|---|" + "---|" * len(short)]
        for name in dict.fromkeys(d["reading"] for d in done):
            runs = [d for d in done if d["reading"] == name]
            md.append(f"| {name} | " + " | ".join(
                f"{sum(1 for d in runs if d['shape'][i]['holds'])}/{len(runs)}" for i in range(len(short))) + " |")
    (out / "readings.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    print(f"written: {out / 'readings.md'}, {out / 'readings.json'} ({time.perf_counter() - t0:.0f} s)")
    return 130 if len(done) < len(chosen) * len(seeds) else 0


if __name__ == "__main__":
    sys.exit(main())
