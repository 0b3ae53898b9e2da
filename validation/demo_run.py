#!/usr/bin/env python3
"""The demo cluster end to end, measured: run `target/release/frozenflux run --out DIR
--set run.threads=1` (the built-in demo, with its analysis after the run) under `/usr/bin/time -v`,
then write

  validation/results/demo_run.json       the z = 0 state (docs/validation/run.md)
  validation/results/demo_run_cost.json  steps, CPU, wall, memory (docs/performance/run.md)

from the run's log, `energies.csv` and `analysis/summary.json`. Nothing is typed in.

    cargo build --release
    python3 validation/demo_run.py [--out DIR] [--reuse]

`--reuse` reads an existing DIR (with its `run.log`) instead of running again.
"""
import csv
import json
import re
import subprocess
import sys
import time
from pathlib import Path

from results_io import BIN, ROOT, time_log_stats as log_stats, write_results
COMMAND = "cargo build --release && python3 validation/demo_run.py"
SHARED = ("Shared machine: two long physics runs occupied both cores during the measurement, so the wall "
          "time is inflated; user CPU seconds are the better cost measure.")


def write(name, columns, rows, notes=""):
    write_results(name, COMMAND, columns, rows, notes)


def main(argv):
    out = ROOT / "target" / "demo-run"
    reuse = "--reuse" in argv
    if "--out" in argv:
        out = Path(argv[argv.index("--out") + 1])
    log = out / "run.log"
    if not reuse:
        if not BIN.exists():
            raise SystemExit(f"demo_run: {BIN} missing: run `cargo build --release` first")
        if out.exists() and any(out.iterdir()):
            raise SystemExit(f"demo_run: {out} is not empty (use --reuse to read it, or remove it)")
        out.mkdir(parents=True, exist_ok=True)
        cmd = ["/usr/bin/time", "-v", str(BIN), "run", "--out", str(out), "--set", "run.threads=1"]
        print("+", " ".join(cmd), flush=True)
        with open(log, "w") as f:
            subprocess.run(cmd, check=True, stdout=f, stderr=subprocess.STDOUT)
    steps, wall, user, rss = log_stats(log.read_text(errors="replace"))
    summ = json.loads((out / "analysis" / "summary.json").read_text())
    last = summ["snapshots"][-1]
    first = summ["snapshots"][0]
    h = last["halos"][0] if last.get("halos") else {}
    axes = {a["axis"]: a for a in last.get("axes", [])}
    rms = [axes[a].get("rms_rm_in_xray_90") if a in axes else None for a in ("x", "y", "z")]
    beams = last.get("beams", {})
    va = last.get("alfven_over_sound_inside_xray_radius", {})
    divb = last.get("divb_h_over_b", {})
    rows = [[last["snapshot"], last["redshift"], last.get("m200_msun"), last.get("r200_kpc"), h.get("n_particles"),
             last.get("m200_boundary_frac"), *rms, beams.get("mean"), beams.get("median"), beams.get("rms"),
             va.get("p50"), va.get("p90"), divb.get("p50"), steps]]
    energies = list(csv.DictReader(open(out / "energies.csv")))
    tot = [float(r["total"]) for r in energies]
    w0 = abs(float(energies[0]["potential"]))
    write("demo_run",
          [("snapshot", ""), ("z", ".2f"), ("M200 [M☉]", ".3g"), ("R200 [kpc]", ".0f"), ("particles in R200", "d"),
           ("boundary frac of M200", ".3f"), ("rms RM 90% X-ray, x", ".0f"), ("y", ".0f"), ("z", ".0f"),
           ("beam ⟨RM⟩", ".0f"), ("beam median RM", ".0f"), ("beam rms RM", ".0f"),
           ("v_A/c_s in r_X: median", ".2f"), ("90th pct", ".2f"), ("h|∇·B|/|B| median", ".2f"), ("steps", "d")],
          rows,
          f"The built-in demo ({first['n_gas']} gas + {first['n_dark_matter']} DM + {first['n_boundary']} boundary "
          f"particles), z = 15 → 0, one thread; RM in rad m⁻²; max |ΔE|/|W0| over the run "
          f"{max(abs(e - tot[0]) for e in tot) / w0:.2e} (`energies.csv`).")
    write("demo_run_cost",
          [("run", ""), ("threads", "d"), ("steps", "d"), ("user CPU [s]", ".0f"), ("wall [min]", ".1f"),
           ("peak RSS [MB]", ".0f")],
          [["demo (`frozenflux run`, then its analysis)", 1, steps, user, wall / 60 if wall else None, rss]],
          "Measured under `/usr/bin/time -v` (run + analysis). " + SHARED)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
