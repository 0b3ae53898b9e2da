#!/usr/bin/env python3
"""Instruction counts (callgrind) of the fixed workloads issue 12 optimises against.

    python3 validation/callgrind_table.py [--only NAME,...]

Counts are reproducible on a loaded machine (wall times are not), so this can run beside other
work. Workloads:
- the five gravity walks of tests/gravity_profile.rs (`GRAVITY_PROFILE=tree-all` etc.; only the
  measured calls are counted, `--zero-before=gravity_profile::measured`);
- `frozenflux run examples/gadget2-gassphere.toml` to t = 0.4 and `frozenflux problem sedov --n 16
  --t-end 0.02`, one thread, whole program.
Builds the release binary and the gravity_profile test binary first, then writes
validation/results/callgrind_counts.json (rendered in docs/performance/gravity.md).
"""
import argparse
import os
import re
import subprocess
import tempfile
from pathlib import Path

from results_io import BIN, ROOT, write_results

GRAVITY = ["tree-all", "tree-inner", "tree-sparse", "treepm-all", "treepm-inner"]


def sh(cmd, env=None, cwd=ROOT):
    """Run `cmd`; its stdout + stderr (raises on failure)."""
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise SystemExit(f"callgrind_table: {' '.join(map(str, cmd))} failed:\n{(p.stdout + p.stderr)[-3000:]}")
    return p.stdout + p.stderr


def profile_binary():
    """Path of the release gravity_profile test binary (built if needed)."""
    out = sh(["cargo", "test", "--release", "--test", "gravity_profile", "--no-run"])
    m = re.search(r"\((target/release/deps/gravity_profile-[0-9a-f]+)\)", out)
    if not m:
        raise SystemExit("callgrind_table: cannot find the gravity_profile binary in cargo's output")
    return ROOT / m.group(1)


def callgrind(cmd, tmp, extra=(), env=None):
    """Total instructions (Ir) of `cmd` under callgrind."""
    out_file = Path(tmp) / "cg.out"
    sh(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out_file}", *extra, *map(str, cmd)], env=env, cwd=tmp)
    ann = sh(["callgrind_annotate", str(out_file)])
    m = re.search(r"([\d,]+) \(100\.0%\)\s+PROGRAM TOTALS", ann)
    return int(m.group(1).replace(",", ""))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="")
    a = ap.parse_args()
    only = set(filter(None, a.only.split(",")))
    want = lambda n: not only or n in only  # noqa: E731
    sh(["cargo", "build", "--release"])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if any(want(w) for w in GRAVITY):
            gp = profile_binary()
            for w in filter(want, GRAVITY):
                env = dict(os.environ, GRAVITY_PROFILE=w)
                ir = callgrind([gp, "profile", "--ignored", "--exact", "--test-threads=1"], tmp,
                               ["--zero-before=gravity_profile::measured"], env)
                rows.append([w, "tests/gravity_profile.rs (measured calls only, N = 20,000)", ir])
        runs = [("gassphere_t0.4", ["run", ROOT / "examples/gadget2-gassphere.toml", "--set", "run.t_end=0.4",
                                    "--set", "run.threads=1", "--set", "analysis.after_run=false", "--out", "gs"]),
                ("sedov_16", ["problem", "sedov", "--n", "16", "--t-end", "0.02", "--set", "run.threads=1",
                              "--out", "sedov"])]
        for name, args in runs:
            if want(name):
                rows.append([name, "frozenflux " + " ".join(str(x).replace(str(ROOT) + "/", "") for x in args),
                             callgrind([BIN, *args], tmp)])
    write_results("callgrind_counts", "python3 validation/callgrind_table.py",
                  [("workload", ""), ("what is counted", ""), ("instructions (Ir)", ",d")], rows,
                  notes="valgrind --tool=callgrind (3.19), release build with debug info, one thread.")


if __name__ == "__main__":
    main()
