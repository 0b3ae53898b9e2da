#!/usr/bin/env python3
"""GADGET-2.0.7 and frozenflux on GADGET-2's two standard examples, one after the other on the
same machine, one thread / one MPI rank each, under `/usr/bin/time -v` (issue 12's targets).

    python3 validation/gadget2_side_by_side.py --gadget DIR [--bin target/release/frozenflux]
                                               [--only gassphere,lcdm_gas] [--note TEXT]

DIR holds one GADGET-2 build per example, as /work/gadget2/RUN.md describes: DIR/NAME/Gadget2 and
DIR/NAME/NAME.param (GADGET-2 is not part of this repository: build it outside, from its own
distribution). frozenflux runs `run examples/gadget2-NAME.toml --set run.threads=1` with the
analysis off. Writes validation/results/gadget2_side_by_side.json: user CPU, wall, steps, peak
memory per code and the ratio GADGET-2 / frozenflux of user CPU (> 1: frozenflux is faster).
Time it alone on the machine.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from results_io import BIN, ROOT, time_log_stats, write_results


def timed(cmd, cwd, env=None):
    """(text, wall s, user s, peak MB) of `cmd` under /usr/bin/time -v; exits on failure."""
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, cwd=cwd, capture_output=True, text=True, env=env)
    text = p.stdout + p.stderr
    if p.returncode != 0:
        raise SystemExit(f"side-by-side: {' '.join(map(str, cmd))} failed (exit {p.returncode}):\n{text[-2000:]}")
    _, wall, user, rss = time_log_stats(text)
    return text, wall, user, rss


def ours(bin_path, name):
    with tempfile.TemporaryDirectory() as d:
        cmd = [bin_path, "run", str(ROOT / "examples" / f"gadget2-{name}.toml"), "--out", str(Path(d) / "out"),
               "--set", "run.threads=1", "--set", "analysis.after_run=false"]
        text, wall, user, rss = timed(cmd, d)
    steps = re.search(r"run finished: (\d+) steps", text)
    return wall, user, rss, int(steps.group(1)) if steps else None


def gadget(gdir, name):
    run_dir = Path(gdir) / name
    env = dict(os.environ, OMPI_MCA_mpi_yield_when_idle="1")
    cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", "1", "./Gadget2", f"{name}.param"]
    text, wall, user, rss = timed(cmd, run_dir, env)
    # "Begin Step 0" (Systemstep 0) only computes the initial forces, as frozenflux's start-up
    # does; every later "Begin Step" advances the time, so the steps are one fewer than the lines
    steps = len(re.findall(r"^Begin Step", text, re.M)) - 1
    return wall, user, rss, steps if steps > 0 else None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gadget", required=True)
    ap.add_argument("--bin", default=str(BIN))
    ap.add_argument("--only", default="gassphere,lcdm_gas")
    ap.add_argument("--note", default="")
    a = ap.parse_args()
    rows = []
    for name in filter(None, a.only.split(",")):
        g = gadget(a.gadget, name)
        f = ours(a.bin, name)
        for code, (wall, user, rss, steps) in (("GADGET-2.0.7", g), ("frozenflux", f)):
            ratio = g[1] / user if code == "frozenflux" and user else None
            rows.append([name, code, user, wall, steps, rss, ratio])
            print(rows[-1], flush=True)
    cols = [("example", ""), ("code", ""), ("user CPU [s]", ".1f"), ("wall [s]", ".1f"), ("steps", "d"),
            ("peak RSS [MB]", ".0f"), ("GADGET-2 / frozenflux user CPU", ".2f")]
    shown = [x for x in sys.argv[1:] if x not in ("--note", a.note)]
    write_results("gadget2_side_by_side", "python3 validation/gadget2_side_by_side.py " + " ".join(shown), cols,
                  rows, a.note)


if __name__ == "__main__":
    main()
