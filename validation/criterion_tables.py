#!/usr/bin/env python3
"""Run criterion benchmarks and write their results as doc tables.

    python3 validation/criterion_tables.py [NAME ...] [--no-run] [--note TEXT]

For each NAME (default: sph gravity ic analysis, the files of benches/) this runs
`cargo bench --bench NAME` and reads what criterion wrote for every benchmark of that run
(`target/criterion/**/new/benchmark.json` and `estimates.json`, those newer than the run's start),
then writes validation/results/criterion_NAME.json: one row per benchmark with its group, id, the
median and mean time per iteration (with criterion's standard deviation) and, when the benchmark
declares a throughput, the elements per second at the median. stitch_docs.py renders it at the
`<!-- results:criterion_NAME -->` marker. `--no-run` only reads the files of the latest run
(all of them, whatever their age).

Time it alone on the machine (docs/PERFORMANCE.md says why): criterion's own statistics do not
see other processes.
"""
import argparse
import json
import subprocess
import time
from pathlib import Path

from results_io import ROOT, write_results

CRIT = ROOT / "target" / "criterion"


def run(name):
    """`cargo bench --bench NAME`; raises with its output on failure."""
    p = subprocess.run(["cargo", "bench", "--bench", name], cwd=ROOT, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"criterion_tables: cargo bench --bench {name} failed:\n{(p.stdout + p.stderr)[-3000:]}")


def seconds(ns):
    """A time in ns as a readable number of ms (the tables' unit)."""
    return ns / 1e6


def rows_since(t0):
    """One row per benchmark whose `new/benchmark.json` is newer than `t0` (epoch seconds)."""
    out = []
    for bj in sorted(CRIT.glob("**/new/benchmark.json")):
        if bj.stat().st_mtime < t0:
            continue
        b = json.loads(bj.read_text())
        e = json.loads((bj.parent / "estimates.json").read_text())
        med, mean = e["median"]["point_estimate"], e["mean"]["point_estimate"]
        sd = e["std_dev"]["point_estimate"]
        thr = b.get("throughput") or {}
        elems = thr.get("Elements") or thr.get("Bytes")
        rate = elems / (med * 1e-9) if elems else None
        ident = "/".join(x for x in (b.get("function_id"), b.get("value_str")) if x)
        out.append([b["group_id"], ident, seconds(med), seconds(mean), seconds(sd), rate])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", default=["sph", "gravity", "ic", "analysis"])
    ap.add_argument("--no-run", action="store_true")
    ap.add_argument("--note", default="2-core x86_64 VM (Debian 12), alone on the machine; release profile.")
    a = ap.parse_args()
    cols = [("group", ""), ("benchmark", ""), ("median [ms]", ".3g"), ("mean [ms]", ".3g"),
            ("std dev [ms]", ".2g"), ("elements / s at the median", ".3g")]
    for name in a.names:
        t0 = 0.0 if a.no_run else time.time()
        if not a.no_run:
            run(name)
        rows = rows_since(t0)
        if not rows:
            raise SystemExit(f"criterion_tables: no criterion results for bench {name}")
        write_results(f"criterion_{name}", f"python3 validation/criterion_tables.py {name}", cols, rows,
                      notes=a.note + f" `cargo bench --bench {name}` (criterion; its own sample counts).")


if __name__ == "__main__":
    main()
