#!/usr/bin/env python3
"""The tiny-zoom ablations of docs/validation/cluster.md: the built-in demo shrunk to
`ic.n_high_res = 512`, `ic.n_boundary = 512`, five outputs (z = 15 -> 0), one option changed per
variant; each run with the release binary, then `validation/flux_freezing.py snap_000 -> last
snapshot` on it; writes validation/results/tiny_zoom_ablations.json (rendered by stitch_docs.py).

    cargo build --release
    python3 validation/tiny_zoom_ablations.py [--out DIR] [--jobs N] [--reuse] [--sphere]

`--sphere` instead runs the unperturbed sphere of the frame section (the demo's particle counts,
`cosmology.sigma8 = 1e-6`, `ic.resim = false`, homogeneous seed) with the Hubble flow in the SPH
sums (`cosmology.exact_hubble_flow = false`) and taken out, and writes
validation/results/cluster_unperturbed_sphere.json.

DIR (default target/tiny-zoom-ablations) holds one run directory per variant, its `run.log`
and its `flux_freezing.json`. `--reuse` reads existing run directories instead of running.
A run that fails is a row saying so (its last log line), not a missing row. Nothing is typed in.
"""
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from cluster_runs import log_zoom
from results_io import BIN, ROOT, time_log_stats, write_results

# run.seed = 5: with the demo's own seed (1999) the 512-cell region has no site passing the dominance
# criterion (`run` refuses: every candidate has a bigger neighbour); seed 5 has one.
BASE = ["--set", "ic.n_high_res=512", "--set", "ic.n_boundary=512", "--set", "output.n_snapshots=5",
        "--set", "run.seed=5", "--set", "run.threads=1", "--set", "analysis.after_run=false"]
# (key, label, extra --set options); the demo's seed is chaotic (ic.b_kind's default)
VARIANTS = [
    ("chaotic", "chaotic seed (demo default, paper scheme)", []),
    ("homogeneous", "homogeneous seed (`ic.b_kind = \"homogeneous\"`)", ["ic.b_kind=homogeneous"]),
    ("cleaning", "chaotic, `mhd.cleaning = true`", ["mhd.cleaning=true"]),
    ("grad_h", "chaotic, `sph.grad_h = true`", ["sph.grad_h=true"]),
    ("old_frame", "chaotic, Hubble flow in the sums (old frame, `cosmology.exact_hubble_flow = false`)",
     ["cosmology.exact_hubble_flow=false"]),
    ("resistivity", "chaotic, `mhd.resistivity = true`", ["mhd.resistivity=true"]),
]
SPHERE_BASE = ["--set", "cosmology.sigma8=1e-6", "--set", "ic.resim=false", "--set", "ic.b_kind=homogeneous",
               "--set", "run.threads=1", "--set", "analysis.after_run=false"]
SPHERE = [("sphere_old_frame", "Hubble flow in the sums (old)", ["cosmology.exact_hubble_flow=false"]),
          ("sphere_now", "taken out (now)", ["cosmology.exact_hubble_flow=true"])]
FF = ROOT / "validation" / "flux_freezing.py"


def run_one(out, key, base, extra, reuse):
    d = out / key
    log = out / f"{key}.log"
    cpu = None
    if not reuse:
        cmd = [str(BIN), "run", *base, *sum((["--set", s] for s in extra), []), "--out", str(d)]
        print("+", " ".join(cmd), flush=True)
        t0 = time.time()
        with open(log, "w") as f:
            p = subprocess.Popen(["/usr/bin/time", "-v", *cmd], stdout=f, stderr=subprocess.STDOUT)
            p.wait()
        print(f"{key}: exit {p.returncode} after {time.time() - t0:.0f} s", flush=True)
    text = log.read_text(errors="replace")
    steps, _, user, _ = time_log_stats(text)
    snaps = sorted(d.glob("snap_*.hdf5"))
    ok = "run finished" in text and len(snaps) >= 2
    ff = None
    if ok:
        js = out / f"{key}.flux_freezing.json"
        if not (reuse and js.exists()):
            subprocess.run([sys.executable, str(FF), str(snaps[0]), str(snaps[-1]), "--json", str(js)],
                           check=True, stdout=subprocess.DEVNULL)
        ff = json.loads(js.read_text())
    last = [l for l in text.splitlines() if l.strip() and not l.startswith("\t") and "Command being timed" not in l]
    _, m_pred, _, rl_frac, _ = log_zoom(text)
    return {"key": key, "ok": ok, "site": (m_pred, rl_frac), "ff": ff, "steps": steps, "user": user, "snaps": [s.name for s in snaps],
            "last_line": last[-1] if last else ""}


def sphere(res):
    """Quantity rows, one column per frame: what flux_freezing.py measured on each run."""
    fmt = lambda d, ks, f: " / ".join(format(d[k], f) for k in ks) if d else "–"
    quantities = [
        ("core (inner half radius) B a² ratio, p10 / p50 / p90", lambda f: fmt(f["core_B_a2_ratio"], ("p10", "p50", "p90"), ".3f")),
        ("all gas B a² ratio, p10 / p50 / p90", lambda f: fmt(f["B_a2_ratio"], ("p10", "p50", "p90"), ".3f")),
        ("all gas ρ a³ ratio, p10 / p50 / p90", lambda f: fmt(f["rho_a3_ratio"], ("p10", "p50", "p90"), ".3f")),
        ("Cauchy ratio, p1 / p10 / p50 / p90 / p99", lambda f: fmt(f["cauchy"], ("p1", "p10", "p50", "p90", "p99"), ".3f")),
        ("gas whose density fell: fraction", lambda f: format(f["fell_fraction"], ".3f")),
        ("Cauchy ratio in gas whose density fell, p1 / p50 / p99", lambda f: fmt(f["cauchy_fell"], ("p1", "p50", "p99"), ".3f")),
        ("gas matched", lambda f: str(f["n"])),
    ]
    rows = [[q, *(get(r["ff"]) if r["ok"] else f"failed: {r['last_line'][-120:]}" for r in res)] for q, get in quantities]
    rows.append(["steps; user CPU [s]", *(f"{r['steps']}; {r['user']:.1f}" if r["user"] is not None else "–" for r in res)])
    cols = [("quantity (z = 15 → 0)", ""), *((label, "") for _, label, _ in SPHERE)]
    notes = ("`validation/flux_freezing.py` on snap_000 → the last snapshot of `frozenflux run` with "
             + " ".join(SPHERE_BASE[1::2]) + " and, per column, " + " / ".join(" ".join(e) for _, _, e in SPHERE)
             + " (the demo's particle counts; no perturbations, so the spread of ρ a³ is the sphere's surface "
             "expanding into the vacuum and the boundary's stirring). Ideal MHD gives a Cauchy ratio of exactly 1.")
    write_results("cluster_unperturbed_sphere",
                  "cargo build --release && python3 validation/tiny_zoom_ablations.py --sphere", cols, rows, notes)


def main(argv):
    out = ROOT / "target" / "tiny-zoom-ablations"
    jobs = 2
    reuse = "--reuse" in argv
    if "--out" in argv:
        out = Path(argv[argv.index("--out") + 1])
    if "--jobs" in argv:
        jobs = int(argv[argv.index("--jobs") + 1])
    sph = "--sphere" in argv
    variants, base = (SPHERE, SPHERE_BASE) if sph else (VARIANTS, BASE)
    if not BIN.exists():
        raise SystemExit(f"tiny_zoom_ablations: {BIN} missing: run `cargo build --release` first")
    out.mkdir(parents=True, exist_ok=True)
    if not reuse:
        for key, _, _ in variants:
            if (out / key).exists() and any((out / key).iterdir()):
                raise SystemExit(f"tiny_zoom_ablations: {out / key} is not empty (--reuse reads it)")
    with ThreadPoolExecutor(jobs) as pool:
        res = list(pool.map(lambda v: run_one(out, v[0], base, v[2], reuse), variants))
    if sph:
        sphere(res)
        return
    rows = []
    for (key, label, _), r in zip(VARIANTS, res):
        if not r["ok"]:
            rows.append([label, None, None, None, None, None, None, None, None, r["steps"], r["user"],
                         f"failed: {r['last_line'][-160:]}"])
            continue
        f = r["ff"]
        fell = f["fell_excess"] or {}
        cf = f["cauchy_fell"] or {}
        rows.append([label, f["excess"]["p50"], f["excess"]["p10"], f["excess"]["p90"], f["fell_fraction"],
                     fell.get("p50"), f["core_excess"]["p50"], f["cauchy"]["p50"], cf.get("p50"), r["steps"],
                     r["user"], f"{r['snaps'][0]} → {r['snaps'][-1]}, {f['n']} gas matched; site predicted "
                     f"{r['site'][0]:.3g} M☉, R_L = {r['site'][1]:.3f} r_high"])
    cols = [("variant", ""), ("median excess, all gas", ".2f"), ("p10", ".2f"), ("p90", ".1f"),
            ("density fell: fraction", ".3f"), ("density fell: median excess", ".2f"),
            ("core (inner half) median excess", ".2f"), ("Cauchy ratio p50", ".2f"),
            ("Cauchy p50, density fell", ".2f"), ("steps", "d"), ("user CPU [s]", ".1f"), ("run", "")]
    notes = ("Excess = (B a²)₁/(B a²)₀ over [(ρ a³)₁/(ρ a³)₀]^{2/3} per gas particle matched by id from z = 15 "
             "(snap_000) to z = 0; Cauchy ratio = |B₁| / |F B₀ / det F| with F fitted to 32 initial neighbours "
             "(`validation/flux_freezing.py`). Set-up: the built-in demo (dm 2.56e12 M☉, mass-targeted site with the "
             "dominance criterion) with " + " ".join(BASE[1::2]) + "; each row changes one option. "
             "User CPU from `/usr/bin/time -v`, two runs side by side on a shared 2-core machine.")
    write_results("tiny_zoom_ablations", "cargo build --release && python3 validation/tiny_zoom_ablations.py",
                  cols, rows, notes)


if __name__ == "__main__":
    main(sys.argv[1:])
