#!/usr/bin/env python3
"""The paper's cluster runs in numbers: read run directories written by `frozenflux run` (with
their `analysis/` from `analysis.after_run` or `frozenflux analyse`) and write the tables of
docs/validation/cluster.md as validation/results/cluster_*.json (rendered by stitch_docs.py).

    python3 validation/cluster_runs.py LABEL=RUN_DIR[,LOG[,ANALYSIS]] ... [--compare DIR] [--commit C]
                                       [--ablations | --by-z NAME | --zoom NAME]

LABEL names the run in the tables (e.g. "homogeneous 1x"); LOG is the run's log written under
`/usr/bin/time -v` (wall, user CPU, peak memory; optional); ANALYSIS the analysis directory inside
RUN_DIR (default `analysis`). `--ablations` writes only cluster_ablations.json; `--by-z NAME`
only cluster_NAME.json, the runs side by side at each output redshift they share; `--zoom NAME` only
NAME.json, how clean each run's zoom is (the site the log predicted, the z = 0 main halo, where its
dark matter started; docs/validation/ic.md). `--compare DIR` is an `analyse` of the
homogeneous and chaotic z = 0 snapshots together (its KS test is Fig. 6's). Every number comes
from the files; nothing is typed in except the paper's values, which are quoted beside them.
"""
import csv
import json
import re
import sys
from pathlib import Path

from results_io import time_log_stats, write_results
MSUN_PER_1E10 = 1e10
# the paper's Table 1: 25/50/75 percentiles of |div B| in G/cm, homogeneous seed, one cluster
PAPER_TABLE1 = {1.7: (1.6e-36, 2.1e-35, 2.9e-34), 0.9: (1.1e-35, 1.4e-34, 2.1e-33), 0.0: (1.2e-34, 1.7e-33, 2.3e-32)}


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def log_stats(log):
    """(steps, wall s, user s, peak MB) from a run log under /usr/bin/time -v (None if absent)."""
    if not log or not Path(log).exists():
        return None, None, None, None
    return time_log_stats(Path(log).read_text(errors="replace"))


def energy_drift(run):
    rows = read_csv(run / "energies.csv")
    tot = [float(r["total"]) for r in rows]
    w0 = abs(float(rows[0]["potential"]))
    return max(abs(e - tot[0]) for e in tot) / w0


# analysis directory inside each run directory (the third field of a run argument)
ANALYSIS = {}


def summary(run):
    return json.loads((run / ANALYSIS.get(run, "analysis") / "summary.json").read_text())


def snaps_by_z(run):
    return {round(s["redshift"], 2): s for s in summary(run)["snapshots"]}


def table(name, command, columns, rows, notes, commit):
    write_results(name, command, columns, rows, notes, commit_id=commit)


def credentials(runs, command, commit):
    rows = []
    for label, run, log in runs:
        final = sorted(run.glob("halos_*.csv"))[-1]
        h = read_csv(final)[0]
        s = summary(run)["snapshots"][0]
        steps, wall, user, rss = log_stats(log)
        rows.append([label, s["n_gas"], s["n_dark_matter"], s["n_boundary"], float(h["m200_msun"]),
                     float(h["r200_kpc"]), int(h["n_particles"]), float(h["m200_boundary_frac"]),
                     energy_drift(run), steps, wall / 60 if wall else None, user, rss])
    cols = [{"name": "run", "format": ""}, {"name": "gas", "format": "d"}, {"name": "DM", "format": "d"},
            {"name": "boundary", "format": "d"}, {"name": "M200 z=0 [M☉]", "format": ".3e"},
            {"name": "R200 [kpc]", "format": ".0f"}, {"name": "particles in R200", "format": "d"},
            {"name": "boundary frac of M200", "format": ".3f"}, {"name": "max ΔE/|W0|", "format": ".2e"},
            {"name": "steps", "format": "d"}, {"name": "wall [min]", "format": ".1f"},
            {"name": "user CPU [s]", "format": ".0f"}, {"name": "peak RSS [MB]", "format": ".0f"}]
    table("cluster_runs", command, cols, rows,
          "The paper's clusters: M200 = 0.8–2.5×10¹⁵ M☉ (section 3). Wall and CPU as measured under "
          "`/usr/bin/time -v`, one thread per run with two runs side by side on the 2 cores.", commit)


def table1(runs, command, commit):
    rows = []
    for label, run, _ in runs:
        by_z = snaps_by_z(run)
        for z, paper in PAPER_TABLE1.items():
            s = by_z.get(round(z, 2))
            t = s.get("table1_divb") if s else None
            if not t:
                continue
            p = t["abs_div_b_g_per_cm"]
            fl = t.get("floor", {})
            rows.append([label, z, p[0], p[1], p[2], "/".join(f"{v:.1e}" for v in paper), t["b_rms_gauss"], t["corr_length_kpc"],
                         t["b_over_l_g_per_cm"], t["median_over_b_over_l"], fl.get("grid_uniform"), fl.get("grid_solenoidal"),
                         t.get("sph_h_div_b_over_b"), fl.get("sph_solenoidal"), t["top10_volume_fraction"],
                         t["grid_cell_kpc"]])
    cols = [{"name": "run", "format": ""}, {"name": "z", "format": ".1f"},
            {"name": "|∇·B| 25% [G/cm]", "format": ".2e"}, {"name": "50%", "format": ".2e"},
            {"name": "75%", "format": ".2e"}, {"name": "paper 25/50/75%", "format": ""},
            {"name": "B_rms in R200 [G]", "format": ".2e"}, {"name": "l [kpc]", "format": ".0f"},
            {"name": "B/l [G/cm]", "format": ".2e"}, {"name": "median/(B/l)", "format": ".2e"},
            {"name": "floor: uniform", "format": ".2e"}, {"name": "floor: solenoidal", "format": ".2e"},
            {"name": "SPH h|∇·B|/|B| in R200", "format": ".3f"}, {"name": "floor: SPH, solenoidal", "format": ".3f"},
            {"name": "top-10% volume share", "format": ".3f"}, {"name": "grid cell [kpc]", "format": ".0f"}]
    table("cluster_table1", command, cols, rows,
          "Paper (section 4.2, homogeneous seed, one cluster): l ~ 50–70 kpc, B/l ~ 5e-30 G/cm, "
          "median/(B/l) ~ 1e-3; top-10% volume share ~3%. The grid's cell is not given in the paper; "
          "ours is 2 R200 / analysis.divb_grid. Floor columns: the same estimator for exactly divergence-free "
          "fields on the same particles with the same B_rms (uniform; solenoidal with the measured l), over the "
          "field's B/l; SPH columns: median h|∇·B|/|B| of the gas inside R200 for the field and for the "
          "solenoidal reference.", commit)


def fig2(runs, command, commit):
    rows = []
    for label, run, _ in runs:
        sm = summary(run)
        g = sm.get("growth")
        last = sm["snapshots"][-1]
        if not g:
            continue
        m = g["medians"]
        rows.append([label, m["core_top1pct"]["density_ratio"], m["core_top1pct"]["field_ratio"],
                     m["core_top1pct"]["excess_dex"], m["all"]["excess_dex"], m["expanded"]["n"] / g["n_matched"],
                     m["expanded"]["excess_dex"], g["slope_dlnB_dlnrho"], g["alfven_over_sound_median"],
                     g["alfven_over_sound_p90"], last["rms_b_ug_inside_xray_radius"]])
    cols = [{"name": "run (z = 15 → 0)", "format": ""}, {"name": "core ρ/ρ0", "format": ".3g"},
            {"name": "core B/B0", "format": ".3g"}, {"name": "core excess [dex]", "format": "+.2f"},
            {"name": "all: excess [dex]", "format": "+.2f"}, {"name": "expanded gas: share", "format": ".2f"},
            {"name": "expanded: excess [dex]", "format": "+.2f"}, {"name": "slope dlnB/dlnρ", "format": ".2f"},
            {"name": "v_A/c_s median", "format": ".3f"}, {"name": "v_A/c_s p90", "format": ".3f"},
            {"name": "B_rms in X-ray radius [µG]", "format": ".3f"}]
    table("cluster_fig2", command, cols, rows,
          "Core = the 1% of gas compressed most (comoving ρ a³, B a², matched by id from z = 15). Paper "
          "(Fig. 2): core amplification ~10³, ~1 dex above the (ρ/ρ0)^{2/3} line; v_A/c_s ≲ 0.1; "
          "core field ~10⁻⁶ G. Excess = median log10[(B/B0)/(ρ/ρ0)^{2/3}]; ideal MHD allows the gas "
          "that ended less dense no growth beyond shear stretching.", commit)


def rm_table(runs, compare, command, commit):
    rows = []
    for label, run, _ in runs:
        for z, s in sorted(snaps_by_z(run).items(), reverse=True):
            if z > 1.8 or "beams" not in s:
                continue
            prim = [a for a in s["axes"] if a["axis"] == s["primary_axis"]][0]
            f = s["excursion_fractions_mean_3_axes"]
            ks = s.get("ks_vs_observed", {})
            rows.append([label, z, s["m200_msun"], prim["rms_rm_in_xray_90"], s["beams"]["rms"], f[2], f[4], s["rms_b_ug_inside_xray_radius"],
                         s["eq15"]["coherence_length_kpc"],
                         ks.get("p_30_beams_100_draws", {}).get("median")])
    cols = [{"name": "run", "format": ""}, {"name": "z", "format": ".2f"}, {"name": "M200 [M☉]", "format": ".2e"},
            {"name": "rms RM in 90% X-ray [rad/m²]", "format": ".3g"}, {"name": "beam RM rms [rad/m²]", "format": ".3g"}, {"name": "F(|RM|>10)", "format": ".3f"},
            {"name": "F(|RM|>100)", "format": ".3f"}, {"name": "B_rms in X-ray radius [µG]", "format": ".3f"},
            {"name": "RM coherence length [kpc]", "format": ".0f"}, {"name": "KS p vs Clarke (30 beams)", "format": ".2g"}]
    notes = ("F = excursion-set area fraction of the 90% X-ray region, mean of three axes (Fig. 5). "
             "KS p: 30 beams with the observed radial distribution inside one Abell radius vs the "
             "Clarke et al. (2001) sample, median of 100 draws (Fig. 8; paper: the 10⁻⁹ G runs agree).")
    if compare:
        ks = json.loads((Path(compare) / "summary.json").read_text()).get("ks_between_snapshots", [])
        for k in ks:
            notes += f" Fig. 6, beams of {k['a']} vs {k['b']}: KS D = {k['D']:.3f}, p = {k['p']:.3g}."
    table("cluster_rm", command, cols, rows, notes, commit)


def ablations(runs, command, commit):
    """One row per variant of the same set-up: what each option moves."""
    rows = []
    for label, run, log in runs:
        sm = summary(run)
        last = sm["snapshots"][-1]
        m = sm["growth"]["medians"]
        h = read_csv(sorted(run.glob("halos_*.csv"))[-1])[0]
        prim = [a for a in last["axes"] if a["axis"] == last["primary_axis"]][0]
        steps = log_stats(log)[0]
        t = last.get("table1_divb") or {}
        fl = t.get("floor", {})
        with_floor = lambda v, f: f"{v:.3f} ({f:.3f})" if v is not None and f is not None else ""
        rows.append([label, float(h["m200_msun"]), float(h["m200_boundary_frac"]), m["core_top1pct"]["field_ratio"],
                     m["core_top1pct"]["excess_dex"], m["all"]["excess_dex"], m["expanded"]["excess_dex"],
                     last["rms_b_ug_inside_xray_radius"], prim["rms_rm_in_xray_90"],
                     with_floor(t.get("sph_h_div_b_over_b"), fl.get("sph_solenoidal")),
                     with_floor(t.get("median_over_b_over_l"), fl.get("grid_solenoidal")), energy_drift(run), steps])
    cols = [{"name": "variant (1/8 resolution, homogeneous)", "format": ""}, {"name": "M200 z=0 [M☉]", "format": ".3e"},
            {"name": "boundary frac", "format": ".3f"}, {"name": "core B/B0", "format": ".3g"},
            {"name": "core excess [dex]", "format": "+.2f"}, {"name": "all: excess [dex]", "format": "+.2f"},
            {"name": "expanded: excess [dex]", "format": "+.2f"}, {"name": "B_rms X-ray [µG]", "format": ".3f"},
            {"name": "rms RM X-ray [rad/m²]", "format": ".3g"},
            {"name": "h|∇·B|/|B| in R200 (floor)", "format": ""}, {"name": "grid median/(B/l) (floor)", "format": ""},
            {"name": "max ΔE/|W0|", "format": ".2e"}, {"name": "steps", "format": "d"}]
    table("cluster_ablations", command, cols, rows,
          "Same IC as 'homogeneous 1/8' (the first row), one option changed per row; z = 15 → 0, the paper's outputs. "
          "∇·B columns at z = 0 (Table 1's estimators, section below): the field's value and, in brackets, the same "
          "estimator's value for a divergence-free field of the same rms and correlation length on the same particles.",
          commit)


def by_z(runs, name, command, commit):
    """The runs side by side at every output redshift all of them have (e.g. a convergence pair)."""
    tables = [snaps_by_z(run) for _, run, _ in runs]
    common = sorted(set.intersection(*(set(t) for t in tables)), reverse=True)
    rows = []
    for z in common:
        if z > 2.0:
            continue
        for (label, _, _), t in zip(runs, tables):
            s = t[z]
            prim = [a for a in s["axes"] if a["axis"] == s["primary_axis"]][0]
            d = s.get("table1_divb") or {}
            rows.append([z, label, s["m200_msun"], s["m200_boundary_frac"], s["rms_b_ug_inside_xray_radius"],
                         prim["rms_rm_in_xray_90"], s["alfven_over_sound_inside_xray_radius"]["p90"],
                         d.get("sph_h_div_b_over_b")])
    cols = [{"name": "z", "format": ".2f"}, {"name": "run", "format": ""}, {"name": "M200 [M☉]", "format": ".3e"},
            {"name": "boundary frac", "format": ".3f"}, {"name": "B_rms X-ray [µG]", "format": ".2f"},
            {"name": "rms RM X-ray [rad/m²]", "format": ".0f"}, {"name": "v_A/c_s p90 X-ray", "format": ".2f"},
            {"name": "h|∇·B|/|B| in R200", "format": ".3f"}]
    table(f"cluster_{name}", command, cols, rows,
          "Each run's own analysis at the output redshifts the runs share (z ≤ 2); RM of the primary axis.", commit)


def log_zoom(text):
    """(set-up command, predicted M [M☉], R_L [Mpc], R_L/r_high, r_high [Mpc]) from a run log."""
    cmd = re.search(r'Command being timed: "(.*)"', text)
    site = re.search(r"zoom site: predicted halo ([\d.e+-]+) Msun .*Lagrangian radius ([\d.]+) Mpc comoving = ([\d.]+) r_high", text)
    rh = re.search(r"high-res radius ([\d.]+) Mpc comoving", text)
    pred = tuple(float(v) for v in site.groups()) if site else (None,) * 3
    return (cmd.group(1) if cmd else None, *pred, float(rh.group(1)) if rh else None)


def lagrangian_radii(run, halo):
    """Comoving distances [Mpc] from the zoom centre (the box centre) in snap_000 of the dark-matter
    particles inside R200 of `halo` (a halos_*.csv row) in the last snapshot, matched by id; and the
    halo's own distance from the centre [Mpc]."""
    import h5py
    import numpy as np

    def dm(path):
        with h5py.File(path, "r") as f:
            h = float(f["Header"].attrs["HubbleParam"])
            a = float(f["Header"].attrs["Time"])
            box = float(f["Header"].attrs["BoxSize"]) / h  # comoving kpc (GADGET kpc/h)
            return f["PartType1/ParticleIDs"][:], f["PartType1/Coordinates"][:] / h, a, box
    snaps = sorted(run.glob("snap_*.hdf5"))
    id1, x1, a1, box = dm(snaps[-1])
    id0, x0, _, _ = dm(snaps[0])
    c = np.full(3, box / 2)
    hc = np.array([float(halo[k]) for k in ("x_kpc", "y_kpc", "z_kpc")]) / a1  # halo catalogue: physical kpc
    inside = np.linalg.norm(x1 - hc, axis=1) * a1 < float(halo["r200_kpc"])
    _, i0, _ = np.intersect1d(id0, id1[inside], return_indices=True)
    r0 = np.linalg.norm(x0[i0] - c, axis=1) / 1e3
    return r0, float(np.linalg.norm(hc - c)) * a1 / 1e3


def zoom(runs, name, command, commit):
    """One row per run: the site its log predicted, the z = 0 main halo, where its dark matter started."""
    import numpy as np
    rows = []
    for label, run, log in runs:
        text = Path(log).read_text(errors="replace") if log and Path(log).exists() else ""
        setup, m_pred, r_l, r_l_frac, r_high = log_zoom(text)
        final = sorted(run.glob("halos_*.csv"))[-1]
        h = read_csv(final)[0]
        r0, dist = lagrangian_radii(run, h)
        steps, _, user, _ = log_stats(log)
        p50, p90, rmax = (np.percentile(r0, 50), np.percentile(r0, 90), r0.max()) if len(r0) else (None,) * 3
        rows.append([label, setup, m_pred, r_l, r_l_frac, float(h["m200_msun"]), float(h["r200_kpc"]) / 1e3,
                     int(h["n_particles"]), dist, float(h["m200_boundary_frac"]), len(r0), p50, p90, rmax, r_high,
                     rmax / r_high if rmax is not None and r_high else None, user, steps])
    cols = [("run", ""), ("command (from the log)", ""), ("site: predicted M [M☉]", ".3e"), ("R_L [Mpc]", ".2f"),
            ("R_L / r_high", ".3f"), ("z=0 main halo M200 [M☉]", ".3e"), ("R200 [Mpc]", ".2f"),
            ("particles in R200", "d"), ("from centre [Mpc]", ".1f"), ("m200_boundary_frac", ".3f"),
            ("its DM particles", "d"), ("Lagrangian r p50 [Mpc]", ".1f"), ("p90", ".1f"), ("max", ".1f"),
            ("r_high [Mpc]", ".1f"), ("max / r_high", ".3f"), ("user CPU [s]", ".0f"), ("steps", "d")]
    table(name, command, cols, rows,
          "Site and r_high from the log's `ic: zoom site:` and `high-res radius` lines; the main halo is the first row "
          "of the last `halos_*.csv` (ranked by high-resolution mass); \"Lagrangian r\" = comoving distance from the "
          "zoom centre (the box centre) in snap_000 of the dark-matter particles inside R200 of that halo in the last "
          "snapshot, matched by id. User CPU and steps from the log (`/usr/bin/time -v`, one thread, shared 2-core "
          "machine).", commit)


def main():
    args = sys.argv[1:]
    only_ablations = "--ablations" in args
    if only_ablations:
        args.remove("--ablations")
    zoom_name = None
    if "--zoom" in args:
        i = args.index("--zoom")
        zoom_name = args[i + 1]
        del args[i:i + 2]
    by_z_name = None
    if "--by-z" in args:
        i = args.index("--by-z")
        by_z_name = args[i + 1]
        del args[i:i + 2]
    compare = None
    commit = ""
    if "--compare" in args:
        i = args.index("--compare")
        compare = args[i + 1]
        del args[i:i + 2]
    if "--commit" in args:
        i = args.index("--commit")
        commit = args[i + 1]
        del args[i:i + 2]
    runs = []
    for a in args:
        label, rest = a.rsplit("=", 1)
        parts = rest.split(",")
        runs.append((label, Path(parts[0]), parts[1] if len(parts) > 1 and parts[1] else None))
        if len(parts) > 2:
            ANALYSIS[Path(parts[0])] = parts[2]
    if not runs:
        raise SystemExit(__doc__)
    shown = args + (["--compare", compare] if compare else [])
    command = "python3 validation/cluster_runs.py " + __import__("shlex").join(shown)
    if only_ablations:
        ablations(runs, command + " --ablations", commit)
        return
    if zoom_name:
        zoom(runs, zoom_name, command + f" --zoom {zoom_name}", commit)
        return
    if by_z_name:
        by_z(runs, by_z_name, command + f" --by-z {by_z_name}", commit)
        return
    credentials(runs, command, commit)
    table1([r for r in runs if "homogeneous" in r[0]], command, commit)
    fig2(runs, command, commit)
    rm_table(runs, compare, command, commit)


if __name__ == "__main__":
    main()
