#!/usr/bin/env python3
"""The speed and scaling targets of issues 12 and 13 against the latest measurements.

    python3 validation/targets.py [--paper-log LOG] [--x8-log LOG [RESTART_LOG ...]]

Reads the benchmark results already in validation/results/ (gadget2_side_by_side.json,
bench.json, mpi_scaling.json) and, optionally, the log of a paper-size run z = 15 -> 0 made under
`/usr/bin/time -v` (`--paper-log`) and the log of the 8x chaotic-cluster run (`--x8-log`, finished
or still running), and writes validation/results/targets.json: one row per target with the goal,
the measured value, whether it is met (or by what factor it is missed) and where the number comes
from. Without a log, the row of the previous targets.json is kept and marked so (the logs live on
the machine of the run, not in the repository). Nothing is measured here; re-run the benchmarks
first, then this, then stitch_docs.py.
"""
import argparse
import json
import re
from pathlib import Path

from results_io import RESULTS, time_log_stats, write_results


def table(name):
    """Rows of RESULTS/NAME.json as dicts keyed by column name, with the file's commit and date."""
    d = json.loads((RESULTS / f"{name}.json").read_text())
    cols = [c["name"] for c in d["columns"]]
    return [dict(zip(cols, r)) for r in d["rows"]], f"{name}.json ({(d.get('commit') or '?')[:10]}, {d.get('date')})"


def verdict(value, goal, higher_is_better=True):
    """'met' or 'missed: x.xx× short' (the factor by which the measured value misses the goal)."""
    if value is None:
        return "not measured"
    ok = value >= goal if higher_is_better else value <= goal
    if ok:
        return "met"
    factor = goal / value if higher_is_better else value / goal
    return f"missed by {factor:.2f}×"


def gadget_rows():
    rows, src = table("gadget2_side_by_side")
    out = []
    for ex in ("gassphere", "lcdm_gas"):
        ff = next((r for r in rows if r["example"] == ex and r["code"] == "frozenflux"), None)
        g2 = next((r for r in rows if r["example"] == ex and r["code"] != "frozenflux"), None)
        if ff is None or g2 is None:
            continue
        ratio = g2["user CPU [s]"] / ff["user CPU [s]"]
        out.append([f"{ex}: GADGET-2 / frozenflux user CPU, one thread", "≥ 1.5",
                    f"{ratio:.2f} ({g2['user CPU [s]']:.1f} / {ff['user CPU [s]']:.1f} s)", verdict(ratio, 1.5), src])
        if ex == "lcdm_gas":
            out.append(["lcdm_gas: peak memory", f"≤ GADGET-2's ({g2['peak RSS [MB]']:.0f} MB)",
                        f"{ff['peak RSS [MB]']:.0f} MB", verdict(ff["peak RSS [MB]"], g2["peak RSS [MB]"], False), src])
    return out


def bench_rows():
    rows, src = table("bench")
    out = []
    ev = {r["threads"]: r for r in rows if r["case"] == "evrard_1e5"}
    if 1 in ev and 2 in ev:
        s = ev[1]["wall [s]"] / ev[2]["wall [s]"]
        out.append(["Evrard 10⁵: 2 threads vs 1 (wall)", "≥ 1.8", f"{s:.2f} ({ev[1]['wall [s]']:.1f} / {ev[2]['wall [s]']:.1f} s)",
                    verdict(s, 1.8), src])
    big = [r for r in rows if r["particles"] >= 10**6 and r["peak RSS [MB]"]]
    if big:
        r = min(big, key=lambda r: r["threads"])
        b = r["peak RSS [MB]"] * 2**20 / r["particles"]
        out.append([f"memory at 10⁶ particles ({r['case']}, trees included)", "≤ 500 B per particle",
                    f"{b:.0f} B ({r['peak RSS [MB]']:.0f} MB peak RSS)", verdict(b, 500, False), src])
    return out


def mpi_rows():
    rows, src = table("mpi_scaling")
    out = []
    for two in sorted((r for r in rows if r["ranks"] == 2 and r["threads"] == 1), key=lambda r: r["case"]):
        s = two["speed-up vs 1x1 (wall)"]
        layout = f", {two['layout']}" if two.get("layout", "–") != "–" else ""
        what = f"{two['case']}: 2 MPI ranks vs 1 (wall{layout}, issue 13)"
        out.append([what, "≥ 1.8", f"{s:.2f}", verdict(s, 1.8), src])
    return out


def paper_row(log):
    text = Path(log).read_text()
    steps, wall, _, rss = time_log_stats(text)
    ranks = re.search(r"(\d+) MPI ranks share the work", text)
    how = f"{ranks.group(1)} MPI ranks" if ranks else "one process"
    measured = f"{wall / 60:.1f} min wall, {steps} steps, {how}, {rss:.0f} MB peak RSS per process" if wall else "no /usr/bin/time output"
    return ["paper-size set-up z = 15 → 0 (examples/dbl99-homogeneous.toml)", "≤ 20 min wall",
            measured, verdict(wall / 60 if wall else None, 20.0, False), Path(log).name]


def x8_row(logs):
    """The 8x run from its logs in order (the first run, then each `run --restart`, in their own
    logs or appended to one): particle counts from the first, progress from the last; the wall
    time is summed over the sittings, so it includes the steps redone after each restart from
    the latest checkpoint."""
    # a log that `run --restart` appended to holds several sittings, each from its restart line
    texts = [part for log in logs for part in re.split(r"(?m)^(?=.*restarting from t = )", Path(log).read_text()) if part.strip()]
    parts = re.search(r"particles: gas (\d+), dark matter (\d+), boundary (\d+)", texts[0])
    n = sum(int(x) for x in parts.groups()) if parts else None
    elapsed = 0.0
    for t in texts:
        _, wall, _, _ = time_log_stats(t)
        last = re.findall(r"elapsed (\d+) s", t)
        elapsed += wall if wall else (int(last[-1]) if last else 0)
    steps, _, _, _ = time_log_stats(texts[-1])
    sessions = f"{len(texts)} sittings, " if len(texts) > 1 else ""
    if steps is not None and "Exit status: 0" in texts[-1]:
        measured, status = f"z = 0 reached: {steps} steps, {sessions}{elapsed / 3600:.2f} h wall", "met"
    else:
        last = [m for t in texts for m in re.findall(r"step (\d+) z=([\d.]+), elapsed (\d+) s", t)]
        measured = (f"running: step {last[-1][0]} at z = {last[-1][1]} after {sessions}{elapsed / 3600:.2f} h wall (pauses for benchmarks included)"
                    if last else "started")
        status = "not yet"
    return [f"the chaotic cluster at 8× the paper's mass resolution ({n:,} particles) to z = 0" if n else
            "the chaotic cluster at 8× the paper's mass resolution to z = 0", "run to z = 0", measured, status,
            ", ".join(Path(log).name for log in logs)]


def previous_row(prefix):
    """The row of the current targets.json whose target starts with `prefix`, marked as kept."""
    try:
        rows, _ = table("targets")
    except FileNotFoundError:
        return None
    r = next((r for r in rows if r["target"].startswith(prefix)), None)
    if r is None:
        return None
    kept = " (kept: no log given)"
    if r["from"].endswith(kept):
        return [r["target"], r["goal"], r["measured"], r["status"], r["from"]]
    return [r["target"], r["goal"], "as last logged: " + r["measured"], r["status"], r["from"] + kept]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--paper-log", help="log of a paper-size run z = 15 -> 0 under /usr/bin/time -v")
    ap.add_argument("--x8-log", nargs="+", help="logs of the 8x chaotic-cluster run, first run then restarts")
    a = ap.parse_args()
    rows = gadget_rows() + bench_rows()
    paper = paper_row(a.paper_log) if a.paper_log else previous_row("paper-size set-up")
    x8 = x8_row(a.x8_log) if a.x8_log else previous_row("the chaotic cluster at 8×")
    rows += [r for r in (paper, x8) if r]
    rows += mpi_rows()
    cmd = "python3 validation/targets.py" + (f" --paper-log {a.paper_log}" if a.paper_log else "") + (
        f" --x8-log {' '.join(a.x8_log)}" if a.x8_log else "")
    write_results("targets", cmd, [("target", ""), ("goal", ""), ("measured", ""), ("status", ""), ("from", "")], rows,
                  notes="Each row is read from the result file or run log named in its last column; nothing is "
                        "measured by this script.")


if __name__ == "__main__":
    main()
