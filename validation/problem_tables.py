#!/usr/bin/env python3
"""Convergence tables of the test problems, measured: run `target/release/frozenflux problem NAME
--n N [--set …]` at the resolutions the docs list, read each run's `summary.json`, and write
validation/results/NAME.json (rendered into docs/validation/*.md by stitch_docs.py).

    cargo build --release
    python3 validation/problem_tables.py TABLE ... [--out DIR] [--jobs 1]

TABLE is one of the names below (`all` for every one); runs go to DIR/TABLE/… (default
target/problem-tables) and a run whose summary.json exists already is reused, so an
interrupted measurement continues. Every number comes from a summary.json (and the user CPU
seconds of the child process); nothing is typed in.
"""
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

from results_io import BIN, ROOT, write_results
SHARED_LOAD = ("Shared machine (load average ≈ 6 on the 2 cores from other jobs during the measurement): wall "
               "times are inflated; user CPU seconds are the better cost measure.")
SHARED = ("Shared machine: two long physics runs occupied both cores during the measurement, so wall "
          "times are inflated; user CPU seconds are the better cost measure.")


def run_dir(out_root, problem, n, sets=(), t_end=None):
    """The run directory of `frozenflux problem PROBLEM --n N --set …` under out_root."""
    tag = "_".join([f"n{n}"] + [s.replace("=", "-").replace('"', "").replace(".", "_") for s in sets])
    if t_end is not None:
        tag += f"_t{t_end}"
    return Path(out_root) / problem / tag


def csv_rows(path):
    """The rows of a run's CSV file (energies.csv, divb.csv, lagrangian.csv) as dicts of floats."""
    import csv
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def run(out_root, problem, n, sets=(), t_end=None):
    """summary.json of `frozenflux problem PROBLEM --n N --set …` (reused if present), with the
    user CPU seconds of the run added as `user_cpu_s` (None for a reused run not timed here) and
    its directory as `dir`."""
    out = run_dir(out_root, problem, n, sets, t_end)
    summ = out / "summary.json"
    timing = out / "user_cpu_s.txt"
    if not summ.exists():
        out.mkdir(parents=True, exist_ok=True)
        cmd = [str(BIN), "problem", problem, "--n", str(n), "--out", str(out)]
        for s in sets:
            cmd += ["--set", s]
        if t_end is not None:
            cmd += ["--t-end", str(t_end)]
        print("+", " ".join(cmd), flush=True)
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        t0 = time.time()
        with open(out / "log.txt", "w") as log:
            subprocess.run(cmd, check=True, stdout=log, stderr=subprocess.STDOUT)
        timing.write_text(f"{resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - before}\n")
        print(f"  {time.time() - t0:.0f} s wall", flush=True)
    s = json.loads(summ.read_text())
    s["user_cpu_s"] = float(timing.read_text()) if timing.exists() else None
    s["dir"] = out
    return s


def write(name, command, columns, rows, notes=""):
    write_results(name, command, columns, rows, notes)


def order(prev, cur):
    import math
    return None if prev is None else math.log2(prev / cur)


def cmd(table):
    return f"cargo build --release && python3 validation/problem_tables.py {table}"


# ---------------------------------------------------------------------------------------------
# SPH (docs/validation/sph.md)

SOD_N = (200, 400, 800)


def sod_rows(out, gamma_sets):
    rows = []
    for ac in (0, 1):
        prev = {}
        for n in SOD_N:
            sets = list(gamma_sets) + ([f"sph.conductivity={ac}"] if ac else [])
            s = run(out, "sod", n, sets)
            l1 = s["L1"]
            row = [n, ac]
            for q in ("rho", "vx", "p"):
                row += [l1[q], order(prev.get(q), l1[q])]
                prev[q] = l1[q]
            rows.append(row + [s["energy_rel_change"], s["steps"]])
    return rows


SOD_COLS = [("n", "d"), ("AC α_u", "d"), ("L1(ρ)", ".5f"), ("order", ".2f"), ("L1(v)", ".5f"), ("order", ".2f"),
            ("L1(p)", ".5f"), ("order", ".2f"), ("ΔE/E", ".1e"), ("steps", "d")]


def sod(out):
    write("sph_sod_gamma14", cmd("sod"), SOD_COLS, sod_rows(out, []),
          "γ = 1.4 (default); order = log2(L1(n/2)/L1(n)).")
    write("sph_sod_gamma53", cmd("sod"), SOD_COLS, sod_rows(out, ["sph.gamma=1.6666666666666667"]),
          "γ = 5/3; order = log2(L1(n/2)/L1(n)).")
    rows = []
    for label, sets in (("default (h = Δx)", []), ("grad-h (`--set sph.grad_h=true`)", ["sph.grad_h=true"]),
                        ("3D-equivalent h = 1.24Δx (`--set sph.n_neighbours_1d=4.9635`)",
                         ["sph.n_neighbours_1d=4.9635"])):
        l1 = [run(out, "sod", n, sets)["L1"]["rho"] for n in SOD_N]
        rows.append([label, *l1, order(l1[1], l1[2])])
    write("sph_sod_variants", cmd("sod"),
          [("variant", ""), ("n=200 L1(ρ)", ".5f"), ("n=400 L1(ρ)", ".5f"), ("n=800 L1(ρ)", ".5f"),
           ("order 400→800", ".2f")], rows, "γ = 1.4, no conductivity.")


def sedov(out):
    rows = []
    for n in (16, 24, 48):
        s = run(out, "sedov", n)
        label = f"{n}³" + (" (default)" if n == 24 else "")
        rows.append([label, s["n_particles"], s["shock_radius"], 100 * s["shock_radius_rel_error"], s["L1"]["rho"],
                     s["energy_rel_change"], s["steps"], s["user_cpu_s"], s["wall_s"]])
    write("sph_sedov", cmd("sedov"),
          [("n³", ""), ("particles", "d"), ("R_sim", ".4f"), ("R error [%]", "+.2f"), ("L1(ρ), r<1.2R", ".3f"),
           ("ΔE/E", ".1e"), ("steps", "d"), ("CPU (user) [s]", ".1f"), ("wall [s]", ".0f")], rows,
          f"R_exact = {s['shock_radius_exact']:.5f}. {SHARED}")


def gresho(out):
    rows = []
    for label, sets in (("paper (α=1, Balsara), N_ngb,2D = 32 (default)", []),
                        ("same, N_ngb,2D = 19.3 (`--set sph.n_neighbours_2d=0`)", ["sph.n_neighbours_2d=0"]),
                        ("α=1, no Balsara, N_ngb,2D = 19.3 (`--set sph.balsara=false --set sph.n_neighbours_2d=0`)",
                         ["sph.balsara=false", "sph.n_neighbours_2d=0"])):
        s = run(out, "gresho", 50, sets)
        rows.append(["50²", label, s["L1"]["vphi"], s["energy_rel_change"], s["steps"]])
    write("sph_gresho", cmd("gresho"),
          [("n²", ""), ("scheme", ""), ("L1(v_φ), r<0.5", ".3f"), ("ΔE/E", ".1e"), ("steps", "d")], rows)


def kelvin_helmholtz(out):
    rows = []
    for label, sets in (("paper (α=1, Balsara), N_ngb,2D = 32 (default)", []),
                        ("+ conductivity α_u = 1 (`--set sph.conductivity=1`)", ["sph.conductivity=1"]),
                        ("N_ngb,2D = 19.3 (`--set sph.n_neighbours_2d=0`)", ["sph.n_neighbours_2d=0"]),
                        ("N_ngb,2D = 19.3 + conductivity", ["sph.n_neighbours_2d=0", "sph.conductivity=1"])):
        s = run(out, "kelvin-helmholtz", 64, sets)
        g = s["growth"]
        rows.append(["64²", label, g["sigma"], g["ratio"], s["energy_rel_change"], s["steps"], s["user_cpu_s"],
                     s["wall_s"]])
    write("sph_kelvin_helmholtz", cmd("kelvin-helmholtz"),
          [("n²", ""), ("scheme", ""), ("σ measured", ".2f"), ("σ / σ_linear", ".2f"), ("ΔE/E (t = 0.5)", ".0e"),
           ("steps", "d"), ("CPU (user) s", ".0f"), ("wall s", ".0f")], rows,
          f"σ_linear = {g['sigma_linear']:.2f}; fit of exp(σt) over t ∈ [0.1, 0.35]. " + SHARED_LOAD)


# ---------------------------------------------------------------------------------------------
# MHD (docs/validation/mhd.md §7, docs/validation/orszag-tang.md)

def num(x):
    """A summary number, or None for a missing / NaN / infinite one (rendered as "–")."""
    return None if x is None or x != x or x in (float("inf"), float("-inf")) else x


FIELD_LOOP = (
    ("no cleaning (paper)", []),
    ("cleaning σ = 1", ["mhd.cleaning=true"]),
    ("cleaning σ = 0", ["mhd.cleaning=true", "mhd.cleaning_sigma=0"]),
    ('resistivity "fast"', ["mhd.resistivity=true"]),
    ('resistivity "shear"', ["mhd.resistivity=true", 'mhd.resistivity_signal="shear"']),
    ('cleaning + resistivity "shear"', ["mhd.cleaning=true", "mhd.resistivity=true", 'mhd.resistivity_signal="shear"']),
    ("SPH-curl start", ["field_loop.curl=sph"]),
    ("SPH-curl start + cleaning", ["field_loop.curl=sph", "mhd.cleaning=true"]),
    ("cubic spline", ['sph.kernel="cubic-spline"']),
    ("cubic spline + cleaning", ['sph.kernel="cubic-spline"', "mhd.cleaning=true"]),
)
# N = 128 (~37,900 particles) is run with cleaning only: without it the t = 0 values stay
FIELD_LOOP_128 = ("cleaning σ = 1",)


def field_loop(out):
    rows = []
    every = [c[0] for c in FIELD_LOOP]
    for n, labels in ((32, every), (64, every), (128, FIELD_LOOP_128)):
        for label, sets in FIELD_LOOP:
            if label not in labels:
                continue
            s = run(out, "field-loop", n, sets)
            rows.append([f"{n} ({s['n_particles']})", label, s["magnetic_energy_ratio"],
                         s["magnetic_energy_ratio"] + s["cleaning_energy_ratio"],
                         num(s["h_div_b_over_b_mean_t0"]), num(s["h_div_b_over_b_mean_time_avg"]),
                         num(s["h_div_b_over_b_mean_end"]), num(s["h_div_b_over_b_max_t0"]),
                         num(s["h_div_b_over_b_max_time_avg"]), s["L1"]["B_abs_over_A0"], s["wall_s"]])
    write("mhd_field_loop", cmd("field-loop"),
          [("N (particles)", ""), ("configuration", ""), ("E_B(2)/E_B(0)", ".4f"), ("(E_B+E_ψ)/E_B(0)", ".4f"),
           ("mean h|∇·B|/|B| t=0", ".4f"), ("mean, time-avg", ".4f"), ("mean, t=2", ".4f"),
           ("max t=0", ".3f"), ("max, time-avg", ".3f"), ("L1(|B|)/A₀", ".4f"), ("wall s", ".0f")], rows,
          "“–”: no particle keeps |B| ≥ 0.1 B₀. " + SHARED)


OT_N = (24, 32, 64, 128)


def ot_divb_at(s, t):
    series = s["mean_h_divb_over_b"]
    return min(series, key=lambda r: abs(r[0] - t))[1]


def ot_divb_mean(s):
    vals = [v for t, v in s["mean_h_divb_over_b"] if t > 0]
    return sum(vals) / len(vals)


def ot_vs_512(out, n):
    """(L1 ρ, L1 p) at y = 0.3125 and 0.4277 of the run's cuts.csv against the stored 512² grid cuts,
    from data/orszag-tang/compare_cuts.py."""
    import re
    cuts = Path(out) / "orszag-tang" / f"n{n}" / "cuts.csv"
    text = subprocess.run([sys.executable, str(ROOT / "data" / "orszag-tang" / "compare_cuts.py"), str(cuts)],
                          capture_output=True, text=True, check=True).stdout
    vals = {float(m[0]): (float(m[1]), float(m[2]))
            for m in re.findall(r"y = ([\d.]+): L1\(rho\) = ([\d.e+-]+), L1\(p\) = ([\d.e+-]+)", text)}
    return [*vals[0.3125], *vals[0.4277]]


def orszag_tang(out):
    rows, divb, vs512 = [], [], []
    for n in OT_N:
        s = run(out, "orszag-tang", n)
        vs512.append([f"{n}²", *ot_vs_512(out, n)])
        c1, c2, m = s["L1_cut_0.3125"], s["L1_cut_0.4277"], s["L1_map"]
        cells = s["reference_cells"]
        rows.append([f"{n}²", f"{cells}²", c1["rho"], c1["p"], c2["rho"], c2["p"], m["rho"], m["p"], m["bmag"],
                     s["energy_rel_change"], s["energies_final"]["magnetic"], s["grid_energies_final"]["magnetic"],
                     s["steps"], s["sph_wall_s"], s["reference_wall_s"]])
        divb.append([f"{n}²", *(ot_divb_at(s, t) for t in (0.125, 0.25, 0.375, 0.5)), s["grid_mean_dx_divb_over_b"]])
    write("ot_vs_grid", cmd("orszag-tang"),
          [("N²", ""), ("grid", ""), ("L1 ρ cut 0.3125", ".4f"), ("L1 p cut 0.3125", ".4f"), ("L1 ρ cut 0.4277", ".4f"),
           ("L1 p cut 0.4277", ".4f"), ("L1 ρ map", ".4f"), ("L1 p map", ".4f"), ("L1 |B| map", ".4f"),
           ("ΔE/E", "+.1e"), ("E_mag(0.5)", ".4f"), ("E_mag(0.5) grid", ".4f"), ("steps", "d"),
           ("SPH wall s", ".0f"), ("grid wall s", ".0f")], rows, SHARED)
    write("ot_vs_512", cmd("orszag-tang"),
          [("N²", ""), ("L1 ρ cut 0.3125", ".4f"), ("L1 p cut 0.3125", ".4f"), ("L1 ρ cut 0.4277", ".4f"),
           ("L1 p cut 0.4277", ".4f")], vs512,
          "Against the stored 512² grid cuts (`python3 data/orszag-tang/compare_cuts.py DIR/cuts.csv`).")
    write("ot_divb", cmd("orszag-tang"),
          [("N²", ""), ("t = 0.125", ".2g"), ("t = 0.25", ".2g"), ("t = 0.375", ".2g"), ("t = 0.5", ".2g"),
           ("grid Δx|∇·B|/|B| (0.5)", ".2g")], divb,
          "Mean h|∇·B|/|B| over the particles (divb.csv, every 0.025); last column the in-run grid's GLM residual.")
    rows = []
    for n in (32, 64, 128):
        for label, sets in (("off", []), ("on", ["mhd.cleaning=true"])):
            s = run(out, "orszag-tang", n, sets)
            rows.append([f"{n}²", label, *(ot_divb_at(s, t) for t in (0.125, 0.25, 0.375, 0.5)), ot_divb_mean(s),
                         s["L1_map"]["rho"], s["L1_map"]["p"], s["energy_rel_change"]])
    write("ot_cleaning", cmd("orszag-tang"),
          [("N²", ""), ("cleaning", ""), ("t = 0.125", ".2g"), ("t = 0.25", ".2g"), ("t = 0.375", ".2g"),
           ("t = 0.5", ".2g"), ("time mean", ".2g"), ("L1 ρ map", ".4f"), ("L1 p map", ".4f"), ("ΔE/E", "+.1e")], rows,
          "Mean h|∇·B|/|B|; cleaning: `--set mhd.cleaning=true` (σ = 1); time mean over the divb.csv samples at t > 0.")
    rows = []
    configs = (
        ("default (tensor + Børve, no resistivity)", 32, []),
        ("tensor, no Børve (`mhd.tensile_correction=none`)", 32, ['mhd.tensile_correction="none"']),
        ("Lorentz eq. (9) (`mhd.force=lorentz`)", 32, ['mhd.force="lorentz"']),
        ("+ resistivity α_B = 0.1 (`mhd.resistivity=true mhd.alpha_b=0.1`)", 32, ["mhd.resistivity=true", "mhd.alpha_b=0.1"]),
        ("+ resistivity α_B = 0.25", 32, ["mhd.resistivity=true", "mhd.alpha_b=0.25"]),
        ("+ resistivity α_B = 1", 32, ["mhd.resistivity=true", "mhd.alpha_b=1"]),
        ("no MHD at all (`mhd.enabled=false`)", 32, ["mhd.enabled=false"]),
        ("default", 64, []),
        ("tensor, no Børve", 64, ['mhd.tensile_correction="none"']),
        ("no MHD at all", 64, ["mhd.enabled=false"]),
        ("Lorentz eq. (9)", 64, ['mhd.force="lorentz"']),
        ("+ resistivity α_B = 1", 64, ["mhd.resistivity=true", "mhd.alpha_b=1"]),
    )
    for label, n, sets in configs:
        s = run(out, "orszag-tang", n, sets)
        divb_end = None if "mhd.enabled=false" in sets else ot_divb_at(s, 0.5)
        rows.append([label, f"{n}²", s["L1_map"]["rho"], s["L1_map"]["p"], s["L1_map"]["bmag"],
                     s["L1_cut_0.4277"]["rho"], num(s["energy_rel_change"]), s["energies_final"]["magnetic"], divb_end])
    write("ot_configurations", cmd("orszag-tang"),
          [("configuration", ""), ("N²", ""), ("L1 ρ map", ".4f"), ("L1 p map", ".4f"), ("L1 |B| map", ".3f"),
           ("L1 ρ cut 0.4277", ".4f"), ("ΔE/E", "+.1e"), ("E_mag(0.5)", ".3f"), ("h|∇·B|/|B| (0.5)", ".2g")], rows,
          "L1 against the in-run grid; the Børve correction is on in every row unless stated.")


OT_DIVB_T = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5)


def ot_divb_cleaning(out):
    """mhd.md §9: mean (max) h|∇·B|/|B| over all particles from divb.csv, with and without
    cleaning, at 32² and 64² (the runs of the orszag-tang table's ot_cleaning)."""
    cases = [(n, label, sets) for n in (32, 64) for label, sets in (("no cleaning", []),
                                                                    ("cleaning", ["mhd.cleaning=true"]))]
    runs = [run(out, "orszag-tang", n, sets) for n, _, sets in cases]
    series = [csv_rows(s["dir"] / "divb.csv") for s in runs]
    rows = []
    for t in OT_DIVB_T:
        cells = []
        for rs in series:
            r = min(rs, key=lambda r: abs(r["t"] - t))
            cells.append(f"{r['mean_h_divb_over_b']:.4f} ({r['max_h_divb_over_b']:#.2g})")
        rows.append([f"{t:g}", *cells])
    means = [ot_divb_mean(s) for s in runs]
    rows.append(["time average of the mean", *(f"{m:.4f}" if k % 2 == 0 else f"{m:.4f} (×{m / means[k - 1]:.2f})"
                                               for k, m in enumerate(means))])
    de = ", ".join(f"{n}² {label}: {s['energy_rel_change']:+.1e}" for (n, label, _), s in zip(cases, runs))
    write("mhd_ot_divb_cleaning", cmd("ot-divb-cleaning"),
          [("t", ""), *((f"N = {n}² {label}", "") for n, label, _ in cases)], rows,
          "Mean (max) h|∇·B|/|B| over all particles (divb.csv, every 0.025); cleaning: `--set mhd.cleaning=true` "
          f"(σ = 1); time average over the samples at t > 0. ΔE/E over the run: {de}.")


# ---------------------------------------------------------------------------------------------
# Gravity (docs/validation/gravity.md, gadget2.md)

def plummer(out):
    """gravity.md: Lagrangian radii of the Plummer sphere in equilibrium (N = 10⁴, t = 0 → 15)."""
    s = run(out, "plummer", 10_000)
    lagr = csv_rows(s["dir"] / "lagrangian.csv")
    keys = ("r10", "r25", "r50", "r75", "r90")
    dev = s["lagrangian_radius_max_rel_deviation"]
    rows = [["initial", *(lagr[0][k] for k in keys)], [f"t = {lagr[-1]['t']:g}", *(lagr[-1][k] for k in keys)],
            ["max deviation over the run", *(f"{100 * dev[k]:.1f}%" for k in keys)]]
    write("gravity_plummer", cmd("plummer"),
          [("Lagrangian radius", ""), ("10%", ".3f"), ("25%", ".3f"), ("50%", ".3f"), ("75%", ".3f"), ("90%", ".3f")],
          rows,
          f"N = {s['n_particles']}, {s['solver']}; total energy: max |ΔE|/|E0| = {s['energy_max_rel_drift']:.1e} over "
          f"{s['steps']} steps; {s['interactions_per_particle_per_step']:.0f} interactions per particle per step. "
          "Radii sampled every 0.1 (lagrangian.csv).")


def evrard(out):
    """gadget2.md "Higher resolution": the Evrard collapse at GADGET-2's size and at N ≈ 10⁴."""
    rows = []
    for n, label in ((1472, "`problem evrard` default (GADGET-2's construction)"), (10_000, "`--n 10000`")):
        s = run(out, "evrard", n)
        t = s["max_compression_t"]
        k = min(csv_rows(s["dir"] / "energies.csv"), key=lambda r: abs(r["t"] - t))["kinetic"]
        rows.append([f"{s['n_particles']:,}", label, s["energy_first_output"], s["energy_max_rel_drift"], t,
                     s["max_compression_potential"], s["max_compression_thermal"], k, s["steps"], s["user_cpu_s"]])
    write("gadget2_evrard_resolution", cmd("evrard"),
          [("N", ""), ("run", ""), ("E(0.01)", ".4f"), ("max |ΔE|/|E0|", ".1e"), ("t of max compression", ".2f"),
           ("W", ".3f"), ("U", ".3f"), ("K at that time", ".3f"), ("steps", "d"), ("CPU (user) s", ".0f")], rows,
          "t = 0 → 3, energies every 0.01 (energies.csv; W, U, K at the sample of deepest potential). " + SHARED)


# ---------------------------------------------------------------------------------------------
# MHD shock tubes (docs/validation/mhd.md §3, §4)

BW_N = (100, 200, 400, 800, 1600)
BW_WAVES = ("fast_rarefaction_left", "compound", "contact", "slow_shock", "fast_rarefaction_right")
BW_CONFIGS = (
    ("paper", "paper: Lorentz eq. (9), no resistivity (`mhd.resistivity=false`)", ["mhd.resistivity=false"]),
    ("tensor", "tensor eq. (13), no resistivity (`mhd.force=tensor mhd.resistivity=false`)",
     ['mhd.force="tensor"', "mhd.resistivity=false"]),
    ("tensor_res", "tensor + resistivity", ['mhd.force="tensor"']),
    ("tensor_res_ac", "tensor + resistivity + conductivity α_u = 1 (`sph.conductivity=1`)",
     ['mhd.force="tensor"', "sph.conductivity=1"]),
    ("default", "**Lorentz + resistivity (default)**", []),
    ("grad_h", "default + grad-h (`sph.grad_h=true`)", ["sph.grad_h=true"]),
)
BW_OSC = (("paper (Lorentz, no resistivity), n = 400", 400, "paper"),
          ("tensor, no resistivity, n = 400", 400, "tensor"),
          ("default, n = 100", 100, "default"), ("default, n = 400", 400, "default"),
          ("default, n = 1600", 1600, "default"))
# literature scale quoted in mhd.md §3: plain SPMHD (α = α_B = 1, conductivity, grad-h) at n = 400 / 800
BW_PLAIN = {400: {"rho": 0.016, "By": 0.028}, 800: {"rho": 0.010, "By": 0.017}}


def tube_rows(out, problem, ns):
    rows, prev, runs = [], {}, {}
    for n in ns:
        s = runs[n] = run(out, problem, n)
        l1 = s["L1"]
        orders = [order(prev.get(q), l1[q]) for q in ("rho", "By")]
        prev = l1
        rows.append([n, s["n_particles"], l1["rho"], l1["vx"], l1["vy"], l1["By"], l1["p"], *orders,
                     s["energy_rel_change"], s["steps"], s["user_cpu_s"], s["wall_s"]])
    return rows, runs


TUBE_COLS = [("n", "d"), ("moving particles", "d"), ("L1 ρ", ".4f"), ("L1 v_x", ".4f"), ("L1 v_y", ".4f"),
             ("L1 B_y", ".4f"), ("L1 p", ".4f"), ("order ρ", ".2f"), ("order B_y", ".2f"), ("ΔE/E", "+.1e"),
             ("steps", "d"), ("CPU (user) s", ".0f"), ("wall s", ".0f")]


def brio_wu(out, ns=BW_N):
    import math
    rows, runs = tube_rows(out, "brio-wu", ns)
    lo, hi = (400, ns[-1]) if 400 in ns and ns[-1] > 400 else (None, None)
    over = ""
    if lo:
        r = {q: math.log2(runs[lo]["L1"][q] / runs[hi]["L1"][q]) / math.log2(hi / lo) for q in ("rho", "By")}
        over = f" Mean order {lo}→{hi}: ρ {r['rho']:.2f}, B_y {r['By']:.2f}."
    scale = []
    for n, ref in BW_PLAIN.items():
        if n in runs:
            l1 = runs[n]["L1"]
            verdict = "lower" if l1["rho"] < ref["rho"] and l1["By"] < ref["By"] else "not lower in both"
            scale.append(f"n = {n}: ρ {l1['rho']:.4f} vs {ref['rho']}, B_y {l1['By']:.4f} vs {ref['By']} ({verdict})")
    write("mhd_brio_wu", cmd("brio-wu"), TUBE_COLS, rows,
          "Default scheme; order = log2(L1(n/2)/L1(n))." + over
          + (" Against plain SPMHD (α = α_B = 1, conductivity, grad-h): " + "; ".join(scale) + "." if scale else "")
          + " " + SHARED_LOAD)
    conf = {}
    rows = []
    for key, label, sets in BW_CONFIGS:
        s = conf[key] = run(out, "brio-wu", 400, sets)
        l1 = s["L1"]
        rows.append([label, l1["rho"], l1["vy"], l1["By"], s["energy_rel_change"]])
    write("mhd_brio_wu_configurations", cmd("brio-wu"),
          [("configuration", ""), ("L1 ρ", ".4f"), ("L1 v_y", ".3f"), ("L1 B_y", ".3f"), ("ΔE/E", "+.1e")], rows,
          "n = 400; `--set …` as given; defaults: Lorentz force eq. (9), resistivity α_B = 1.")
    rows = []
    for n in [n for n in ns if n != 200]:
        w = runs[n]["waves"]
        rows.append([n, *(w[k]["dx_over_h"] for k in BW_WAVES), w["contact"]["dx"], w["slow_shock"]["dx"]])
    w0 = runs[400 if 400 in runs else ns[-1]]["waves"]  # 10⁴-cell reference from n = 400
    write("mhd_brio_wu_waves", cmd("brio-wu"),
          [("n", "d"), ("left fast rarefaction [h]", "+.2f"), ("compound [h]", "+.2f"), ("contact [h]", "+.2f"),
           ("slow shock [h]", "+.2f"), ("right fast rarefaction [h]", "+.2f"), ("contact Δx", "+.4f"),
           ("slow shock Δx", "+.4f")], rows,
          "SPH − reference equivalent-step position, in units of the local h (absolute in the last two columns); "
          "reference positions " + ", ".join(f"{w0[k]['x_ref']:.4f}" for k in BW_WAVES) + ".")
    rows = []
    for label, n, key in BW_OSC:
        if n not in ns:
            continue
        s = conf[key] if n == 400 else runs[n]
        o = s["oscillation"]
        rows.append([label, *(f"{o[q]['max']:.2g} / {o[q]['rms']:.2g}" for q in ("vx", "vy", "By", "rho"))])
    write("mhd_brio_wu_oscillation", cmd("brio-wu"),
          [("configuration", ""), ("v_x", ""), ("v_y", ""), ("B_y", ""), ("ρ", "")], rows,
          "max / RMS of |q − q_ref| over the particles on the post-shock plateau x ∈ [0.67, 0.82].")


RJ_N = (100, 200, 400)
RJ_WAVES = ("fast_shock_left", "contact", "slow_shock_right", "fast_shock_right")


def ryu_jones(out):
    rows, runs = tube_rows(out, "ryu-jones-2a", RJ_N)
    write("mhd_ryu_jones", cmd("ryu-jones"), TUBE_COLS, rows,
          "Tensor force, no resistivity (the problem's defaults); order = log2(L1(n/2)/L1(n)). " + SHARED_LOAD)
    rows = [[n, *(runs[n]["waves"][k]["dx_over_h"] for k in RJ_WAVES)] for n in RJ_N]
    write("mhd_ryu_jones_waves", cmd("ryu-jones"),
          [("n", "d"), ("left fast shock [h]", "+.2f"), ("contact [h]", "+.2f"), ("right slow shock [h]", "+.2f"),
           ("right fast shock [h]", "+.2f")], rows,
          "SPH − reference equivalent-step position in units of the local h; reference positions "
          + ", ".join(f"{runs[RJ_N[0]]['waves'][k]['x_ref']:.4f}" for k in RJ_WAVES) + ".")


TABLES = {"sod": sod, "sedov": sedov, "gresho": gresho, "field-loop": field_loop, "orszag-tang": orszag_tang,
          "brio-wu": brio_wu, "ryu-jones": ryu_jones,
          "kelvin-helmholtz": kelvin_helmholtz, "ot-divb-cleaning": ot_divb_cleaning, "plummer": plummer,
          "evrard": evrard}


def main(argv):
    out = ROOT / "target" / "problem-tables"
    names = []
    it = iter(argv)
    for a in it:
        if a == "--out":
            out = Path(next(it))
        elif a == "all":
            names += list(TABLES)
        elif a in TABLES:
            names.append(a)
        else:
            raise SystemExit(f"problem_tables: unknown table {a!r} (known: {', '.join(TABLES)}, all)")
    if not names:
        raise SystemExit(__doc__)
    if not BIN.exists():
        raise SystemExit(f"problem_tables: {BIN} missing: run `cargo build --release` first")
    for name in names:
        TABLES[name](out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
