#!/usr/bin/env python3
"""Strong scaling of MPI stage 1 on this machine: each case as 1 rank x 1 thread, 2 ranks x 1
thread and 1 rank x 2 threads, with byte-identical outputs checked between the three.

    cargo build --release --features mpi
    python3 validation/mpi_scaling.py [--bin target/release/frozenflux] [--quick] [--only NAME,...]
                                      [--results NAME] [--note TEXT]

Cases: Evrard with 10^5 particles to t = 0.25 (`problem evrard`), and the paper-size set-up
(examples/dbl99-homogeneous.toml: 50,061 gas + 50,061 DM + 20,144 boundary) from z = 15 for its
first 30 steps (to z ~ 11; `run.max_steps`, which ends the run with a checkpoint and exit status 1).
Every run is under `/usr/bin/time -v` (user CPU includes every rank; peak RSS is the largest
single process, i.e. per rank). The 2-rank runs set OMPI_MCA_mpi_yield_when_idle=1 and print
the communication (`MPI: ... MB received by rank 0`), which goes into the table per step.

Time it alone on the machine: no build, test, helper or second run beside it.
"""
import argparse
import hashlib
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from results_io import ROOT, time_log_stats, write_results

CONFIGS = [(1, 1), (2, 1), (1, 2)]  # (ranks, threads per rank)


def cases(quick):
    """(name, arguments after the binary, files compared between configurations)."""
    ex = ROOT / "examples"
    evrard = ["problem", "evrard", "--n", "3000" if quick else "100000", "--t-end", "0.05" if quick else "0.25"]
    paper = ["run", str(ex / "dbl99-homogeneous.toml"), "--set", f"run.max_steps={2 if quick else 30}",
             "--set", "analysis.after_run=false"]
    return [("evrard_1e5", evrard, ["final.csv", "energies.csv"]),
            ("paper_size_30_steps", paper, ["energies.csv", "restart/checkpoint.bin"])]


def digest(out, files):
    """md5 over the compared output files (None when one is missing)."""
    h = hashlib.md5()
    for f in files:
        p = Path(out) / f
        if not p.exists():
            return None
        h.update(p.read_bytes())
    return h.hexdigest()


def run(binary, args, ranks, threads, d):
    """One timed run in directory d: (wall, user, rss, steps, kB per step or None, output dir)."""
    out = Path(d) / "out"
    cmd = ["/usr/bin/time", "-v"]
    env = dict(os.environ)
    if ranks > 1:
        cmd += ["mpirun", "--oversubscribe", "-np", str(ranks)]
        if os.geteuid() == 0:
            cmd.insert(3, "--allow-run-as-root")
        env["OMPI_MCA_mpi_yield_when_idle"] = "1"
    cmd += [binary] + args + ["--out", str(out), "--set", f"run.threads={threads}"]
    p = subprocess.run(cmd, cwd=d, capture_output=True, text=True, env=env)
    text = p.stdout + p.stderr
    stopped = re.search(r"stopped after run.max_steps = (\d+) steps", text)
    if p.returncode != 0 and not (p.returncode == 1 and stopped):
        raise SystemExit(f"mpi_scaling: {' '.join(cmd)} failed (exit {p.returncode}):\n{text[-2000:]}")
    steps, wall, user, rss = time_log_stats(text)
    if steps is None and stopped:
        steps = int(stopped.group(1))
    if steps is None:
        m = re.search(r'"steps": (\d+)', text)
        steps = int(m.group(1)) if m else None
    m = re.search(r"\(([\d.]+) kB per step\)", text)
    return wall, user, rss, steps, float(m.group(1)) if m else None, out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "frozenflux"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", default="")
    ap.add_argument("--results", default="")
    ap.add_argument("--note", default="")
    a = ap.parse_args()
    only = set(filter(None, a.only.split(",")))
    rows = []
    print("| case | ranks | threads | wall [s] | user CPU [s] | speed-up vs 1x1 (wall) | steps | peak RSS per rank [MB] | exchanged per step, rank 0 [kB] | outputs identical to 1x1 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, args, files in cases(a.quick):
        if only and name not in only:
            continue
        base_wall, base_digest = None, None
        for ranks, threads in CONFIGS:
            with tempfile.TemporaryDirectory() as d:
                wall, user, rss, steps, kb, out = run(a.bin, args, ranks, threads, d)
                dig = digest(out, files)
            if base_wall is None:
                base_wall, base_digest = wall, dig
            same = "yes" if dig is not None and dig == base_digest else "NO"
            row = [name, ranks, threads, wall, user, base_wall / wall, steps, rss, kb, same]
            rows.append(row)
            cells = ["–" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v)) for v in row]
            print("| " + " | ".join(cells) + " |", flush=True)
    if a.results:
        cols = [("case", ""), ("ranks", "d"), ("threads", "d"), ("wall [s]", ".1f"), ("user CPU [s]", ".1f"),
                ("speed-up vs 1x1 (wall)", ".2f"), ("steps", "d"), ("peak RSS per rank [MB]", ".0f"),
                ("exchanged per step, rank 0 [kB]", ".0f"), ("outputs identical to 1 rank x 1 thread", "")]
        shown = [x for x in sys.argv[1:] if x not in ("--results", a.results, "--note", a.note)]
        notes = "quick mode: not a benchmark. " if a.quick else ""
        write_results(a.results, "python3 validation/mpi_scaling.py " + " ".join(shown), cols, rows, notes + a.note)


if __name__ == "__main__":
    main()
