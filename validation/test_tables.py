#!/usr/bin/env python3
"""Make the test-summary tables of docs/validation/*.md from the CI tests that assert them.

Each table's rows are written by the tests themselves (tests/results/mod.rs::row, only when
FROZENFLUX_WRITE_RESULTS=1) to target/results-rows/TABLE/KEY.json, one file per row. For every
TABLE named (all of TABLES without arguments) this script clears that directory, runs the table's
test commands below with the variable set, merges the rows in the order the table declares
(Table::rows in the test) into validation/results/TABLE.json, and then runs stitch_docs.py to
re-render the docs. It refuses a missing row, rows that disagree on the columns or the row order,
and a failing test. `--merge-only` merges the row files already there without running anything.

    python3 validation/test_tables.py                  # all tables
    python3 validation/test_tables.py analysis_projection_tests
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from results_io import RESULTS, ROOT, commit

ROWS = ROOT / "target" / "results-rows"

# table -> the cargo test commands whose tests write its rows (run from the repository root)
TABLES = {
    "analysis_projection_tests": [["cargo", "test", "--test", "analysis_projection"]],
    "analysis_halos_tests": [["cargo", "test", "--test", "analysis_halos"]],
    "analysis_ks_tests": [["cargo", "test", "--test", "analysis_ks"]],
    "analysis_rm_statistics_tests": [["cargo", "test", "--test", "analysis_pipeline", "uniform_field_sphere"]],
    "analysis_cli_tests": [["cargo", "test", "--test", "cli", "analyse_"]],
    "ic_cosmology_tests": [["cargo", "test", "--test", "cosmology"]],
    "ic_power_tests": [["cargo", "test", "--test", "cosmology"]],
    "foundation_tests": [["cargo", "test", "--test", "foundation"], ["cargo", "test", "--test", "gadget2_examples"]],
    "ic_gaussian_field_tests": [["cargo", "test", "--test", "ic_field"]],
    "ic_seed_field_tests": [["cargo", "test", "--test", "ic_field"]],
    "ic_chaotic_seed_tests": [["cargo", "test", "--test", "ic_field"]],
    "ic_toy_cluster_tests": [["cargo", "test", "--test", "ic_toy"]],
    "run_restart_tests": [["cargo", "test", "--test", "restart", "bit_identical"],
                          ["cargo", "test", "--test", "restart", "extending"]],
    "ic_lpt_tests": [["cargo", "test", "--test", "ic_zoom"], ["cargo", "test", "--test", "ic_lpt"]],
}


def merge(name):
    """validation/results/NAME.json from target/results-rows/NAME/*.json."""
    files = sorted((ROWS / name).glob("*.json"))
    if not files:
        raise SystemExit(f"test_tables: no rows for {name} in {ROWS / name}")
    rows = [json.loads(f.read_text()) for f in files]
    first = rows[0]
    for r in rows[1:]:
        for key in ("columns", "rows", "notes"):
            if r[key] != first[key]:
                raise SystemExit(f"test_tables: {name}: row {r['key']} and row {first['key']} disagree on '{key}'")
    by_key = {r["key"]: r for r in rows}
    missing = [k for k in first["rows"] if k not in by_key]
    if missing:
        raise SystemExit(f"test_tables: {name}: no row written for {', '.join(missing)} (did a test not run?)")
    commits = sorted({r["commit"] for r in rows if r.get("commit")})
    data = {
        "command": f"python3 validation/test_tables.py {name}",
        "commit": commits[0] if len(commits) == 1 else commit(),
        "date": max(r["date"] for r in rows if r.get("date")),
        "columns": first["columns"],
        "rows": [by_key[k]["row"] for k in first["rows"]],
        "notes": first["notes"],
        "tests": [" ".join(c) for c in TABLES.get(name, [])],
    }
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    print(f"wrote {path}")


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    merge_only = "--merge-only" in sys.argv[1:]
    names = args or list(TABLES)
    for name in names:
        if name not in TABLES:
            raise SystemExit(f"test_tables: unknown table {name}; known: {', '.join(TABLES)}")
    for name in names:
        if not merge_only:
            shutil.rmtree(ROWS / name, ignore_errors=True)
            for cmd in TABLES[name]:
                print("+", " ".join(cmd), flush=True)
                subprocess.run(cmd, cwd=ROOT, check=True, env={**os.environ, "FROZENFLUX_WRITE_RESULTS": "1"})
        merge(name)
    subprocess.run([sys.executable, str(ROOT / "validation" / "stitch_docs.py")], cwd=ROOT, check=True)


if __name__ == "__main__":
    main()
