"""What the measurement scripts of validation/ share: the repository paths, the commit a result
was measured at, writing validation/results/NAME.json (rendered by stitch_docs.py), and the
numbers of a `/usr/bin/time -v` log."""
import json
import re
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "validation" / "results"
BIN = ROOT / "target" / "release" / "frozenflux"


def git(*args):
    """Output of `git -C ROOT ARGS`, or None."""
    try:
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def commit():
    """HEAD, with '+dirty' when tracked files outside validation/results/ (the outputs) are modified."""
    c = git("rev-parse", "HEAD")
    if c and git("status", "--porcelain", "--untracked-files=no", "--", ".", ":!validation/results"):
        c += "+dirty"
    return c


def write_results(name, command, columns, rows, notes="", commit_id=None):
    """Write RESULTS/NAME.json. `columns`: dicts {"name", "format"} or (name, format) pairs;
    `commit_id` None = the current HEAD."""
    cols = [c if isinstance(c, dict) else {"name": c[0], "format": c[1]} for c in columns]
    data = {"command": command, "commit": commit() if commit_id is None else commit_id,
            "date": time.strftime("%Y-%m-%d", time.gmtime()), "columns": cols, "rows": rows, "notes": notes}
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    print(f"wrote {path}")


def time_log_stats(text):
    """(steps, wall s, user s, peak MB) from a run log written under /usr/bin/time -v (None where absent)."""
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
