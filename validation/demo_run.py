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

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "validation" / "results"
BIN = ROOT / "target" / "release" / "frozenflux"
COMMAND = "cargo build --release && python3 validation/demo_run.py"
SHARED = ("Shared machine: two long physics runs occupied both cores during the measurement, so the wall "
          "time is inflated; user CPU seconds are the better cost measure.")


def git(*args):
    try:
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def commit():
    c = git("rev-parse", "HEAD")
    if c and git("status", "--porcelain", "--untracked-files=no"):
        c += "+dirty"
    return c


def write(name, columns, rows, notes=""):
    data = {"command": COMMAND, "commit": commit(), "date": time.strftime("%Y-%m-%d", time.gmtime()),
            "columns": [{"name": c, "format": f} for c, f in columns], "rows": rows, "notes": notes}
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    print(f"wrote {path}")


def log_stats(text):
    steps = re.search(r"run finished: (\d+) steps", text)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", text)
    user = re.search(r"User time \(seconds\): ([\d.]+)", text)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", text)
    secs = None
    if wall:
        parts = [float(x) for x in wall.group(1).split(":")]
        secs = sum(p * 60 ** (len(parts) - 1 - k) for k, p in enumerate(parts))
    return (int(steps.group(1)) if steps else None, secs, float(user.group(1)) if user else None,
            int(rss.group(1)) / 1024 if rss else None)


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
