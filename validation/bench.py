#!/usr/bin/env python3
"""The benchmark suite of issue 12: the runs docs/PERFORMANCE.md quotes, timed the same way.

    python3 validation/bench.py [--bin target/release/frozenflux] [--threads 1,2] [--quick]
                                [--only NAME,...] [--results NAME] [--note TEXT]

Cases: GADGET-2's gassphere and lcdm_gas examples (`run examples/gadget2-*.toml`), Evrard with
10^5 particles to t = 0.5 and Sedov with 100^3 = 10^6 to t = 0.005 (`problem`), and the demo (`run`, its analysis
switched off so that the simulation is timed). Each case runs under `/usr/bin/time -v` for every
thread count, in a fresh temporary directory. For each it prints wall, user CPU, steps, force
evaluations (runs) and peak memory (RSS), and with `--results NAME` writes them (with the commit
and date) as validation/results/NAME.json, which validation/stitch_docs.py renders (the table
marker `<!-- results:NAME -->`); `--note` adds the machine and conditions to its notes.

Time it alone on the machine: no build, test, helper or second run beside it (docs/PERFORMANCE.md
says why). `--quick` shrinks every case to seconds, to check the script itself, not to quote.
"""
import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from results_io import ROOT, time_log_stats, write_results


def cases(quick):
    """(name, arguments after the binary, particles) for each benchmark."""
    ex = ROOT / "examples"
    q = quick
    return [
        ("gassphere", ["run", str(ex / "gadget2-gassphere.toml")] + (["--set", "run.t_end=0.2"] if q else []), 1472),
        ("lcdm_gas", ["run", str(ex / "gadget2-lcdm_gas.toml")]
         + (["--set", "cosmology.z_final=9.7", "--set", "output.redshifts=[]"] if q else []), 65536),
        # to t = 0.5 (the infall, before the bounce): a 1-thread run to t = 3 takes > 15 min here
        ("evrard_1e5", ["problem", "evrard", "--n", "2000" if q else "100000", "--t-end", "0.05" if q else "0.5"],
         2000 if q else 100000),
        # the first steps at 10^6 (cost per step and memory; to t = 0.1 takes over an hour here)
        ("sedov_1e6", ["problem", "sedov", "--n", "16" if q else "100", "--t-end", "0.005"],
         16**3 if q else 100**3),
        ("demo", ["run", "--set", "analysis.after_run=false"]
         + (["--set", "ic.n_high_res=512", "--set", "ic.n_boundary=512", "--set", "run.seed=5"] if q else []),
         1536 if q else 10150),
    ]


def timed(cmd, cwd):
    """Run `cmd` under /usr/bin/time -v; (wall s, user s, peak MB, steps, force evaluations, stdout+stderr)."""
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, cwd=cwd, capture_output=True, text=True)
    text = p.stdout + p.stderr
    if p.returncode != 0:
        raise SystemExit(f"bench: {' '.join(cmd)} failed (exit {p.returncode}):\n{text[-2000:]}")

    steps, wall, user, rss = time_log_stats(text)
    if steps is None:  # `problem` prints its summary.json
        m = re.search(r'"steps": (\d+)', text)
        steps = int(m.group(1)) if m else None
    m = re.search(r"\d+ steps, (\d+) particle force evaluations", text)
    return wall, user, rss, steps, int(m.group(1)) if m else None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "frozenflux"))
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", default="")
    ap.add_argument("--results", default="")
    ap.add_argument("--note", default="")
    a = ap.parse_args()
    if not Path(a.bin).exists():
        raise SystemExit(f"bench: {a.bin} not found; build it with `cargo build --release`")
    only = set(filter(None, a.only.split(",")))
    rows = []
    print("| case | particles | threads | wall [s] | user CPU [s] | steps | force evaluations | peak RSS [MB] |")
    print("|---|---|---|---|---|---|---|---|")
    for name, args, n in cases(a.quick):
        if only and name not in only:
            continue
        for t in [int(x) for x in a.threads.split(",")]:
            with tempfile.TemporaryDirectory() as d:
                cmd = [a.bin] + args + ["--out", str(Path(d) / "out"), "--set", f"run.threads={t}"]
                wall, user, rss, steps, forces = timed(cmd, d)
            row = [name, n, t, wall, user, steps, forces, rss]
            rows.append(row)
            cells = ["–" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v)) for v in row]
            print("| " + " | ".join(cells) + " |", flush=True)
    if a.results:
        cols = [("case", ""), ("particles", "d"), ("threads", "d"), ("wall [s]", ".1f"), ("user CPU [s]", ".1f"),
                ("steps", "d"), ("force evaluations", "d"), ("peak RSS [MB]", ".0f")]
        shown = [x for x in sys.argv[1:] if x not in ("--results", a.results, "--note", a.note)]
        notes = "quick mode: not a benchmark. " if a.quick else ""
        write_results(a.results, "python3 validation/bench.py " + " ".join(shown), cols, rows, notes + a.note)


if __name__ == "__main__":
    main()
