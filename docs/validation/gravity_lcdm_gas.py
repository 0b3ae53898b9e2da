#!/usr/bin/env python3
"""Physics checks of the lcdm_gas run (docs/validation/gravity.md, "GADGET-2 `lcdm_gas`").

Usage: python3 docs/validation/gravity_lcdm_gas.py OUT_DIR [OUT_DIR_DM_ONLY] [--gadget DIR] [--json]

1. Matter power spectrum P(k) of every snapshot (CIC on a 64^3 mesh, window deconvolved; no
   shot-noise term is subtracted: the IC is a lattice, not a Poisson sample) relative to the
   initial one, against the linear growth [D(z)/D(10)]^2 on the largest scales.
2. FOF (b = 0.2 of the mean spacing of all particles, periodic, >= 20 particles, DM + gas) halo
   mass function at z = 0 against Sheth-Tormen (1999) and Press-Schechter, with sigma(M) from
   the *measured* initial spectrum grown linearly to z = 0 (so no assumption about how the IC
   was normalised).
3. With --gadget DIR (GADGET-2.0.7's OutputDir of the same example: format-1 snapshot_000..004
   at z = 5, 3, 2, 1, 0; the IC is data/gadget2-examples/ICs/lcdm_gas_littleendian.dat, the
   file both codes start from): the same measurements on GADGET-2's snapshots, the z = 0 matter
   and gas spectra of the two codes bin by bin, and the fraction of the gas above 200x the mean
   gas density (SPH density of each gas particle; equal gas masses, so a particle fraction).
Reads our HDF5 snapshots (GADGET layout: comoving kpc/h, 1e10 Msun/h) and GADGET-2's format-1
files. Prints markdown; with --json also writes validation/results/lcdm_gas_pk_growth.json,
lcdm_gas_fof.json and (with --gadget) lcdm_gas_vs_gadget2.json, lcdm_gas_vs_gadget2_halos.json
through validation/results_io.py (rendered into gravity.md by validation/stitch_docs.py).
"""
import struct
import sys
from pathlib import Path

import h5py
import numpy as np
from scipy.integrate import quad
from scipy.spatial import cKDTree
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

OM, OL, OB = 0.3, 0.7, 0.04
ROOT = Path(__file__).resolve().parents[2]
IC = ROOT / "data" / "gadget2-examples" / "ICs" / "lcdm_gas_littleendian.dat"
HALO_MASSES = (3e12, 1e13, 3e13, 1e14)  # Msun/h, the FOF counts compared with GADGET-2
K_MAX_CMP = 1.5  # h/Mpc, the last k bin of the code-to-code spectrum table


def growth(a):
    e = lambda x: np.sqrt(OM / x**3 + OL)
    return 2.5 * OM * e(a) * quad(lambda x: 1.0 / (x * e(x)) ** 3, 0, a)[0]


def load(path, split=False):
    """box, a, positions, masses of all particles of one of our HDF5 snapshots; with split also
    (n_gas, gas SPH density)."""
    with h5py.File(path, "r") as f:
        h = f["Header"].attrs
        box, a = float(h["BoxSize"]), float(h["Time"])
        pos, mass = [], []
        for t in ("PartType0", "PartType1"):
            if t in f:
                pos.append(f[t]["Coordinates"][:])
                mass.append(f[t]["Masses"][:])
        ng = len(f["PartType0"]["Masses"]) if "PartType0" in f else 0
        rho = f["PartType0"]["Density"][:] if split and ng else None
    out = (box, a, np.concatenate(pos).astype(float), np.concatenate(mass).astype(float))
    return out + (ng, rho) if split else out


def load_gadget(path, split=False):
    """The same from a GADGET-2 format-1 file (little endian, one file; header, POS, VEL, ID,
    [MASS], U, RHO, HSML blocks; the MASS block only for types whose MassTable entry is 0). The
    IC file has no RHO block (rho None) and BoxSize 0 in its header (50000 kpc/h used)."""
    buf = Path(path).read_bytes()
    blocks, off = [], 0
    while off < len(buf):
        n = struct.unpack_from("<i", buf, off)[0]
        if struct.unpack_from("<i", buf, off + 4 + n)[0] != n:
            raise SystemExit(f"{path}: bad block framing at byte {off}")
        blocks.append(buf[off + 4 : off + 4 + n])
        off += n + 8
    h = blocks[0]
    npart = np.frombuffer(h[:24], "<i4").astype(int)
    mtab = np.frombuffer(h[24:72], "<f8")
    a = struct.unpack_from("<d", h, 72)[0]
    box = struct.unpack_from("<d", h, 96 + 24 + 8)[0]
    if box == 0:  # the IC file leaves BoxSize 0; lcdm_gas.param has BoxSize 50000 (kpc/h)
        box = 50000.0
    ntot = npart.sum()
    pos = np.frombuffer(blocks[1], "<f4").reshape(ntot, 3).astype(float)
    var = [t for t in range(6) if npart[t] > 0 and mtab[t] == 0]
    mvar = np.frombuffer(blocks[4], "<f4").astype(float) if var else None
    mass, k = [], 0
    for t in range(6):
        if npart[t] == 0:
            continue
        if mtab[t] == 0:
            mass.append(mvar[k : k + npart[t]])
            k += npart[t]
        else:
            mass.append(np.full(npart[t], mtab[t]))
    rho_block = 4 + (1 if var else 0) + 1  # after U
    rho = None
    if split and npart[0] and len(blocks) > rho_block:
        rho = np.frombuffer(blocks[rho_block], "<f4").astype(float)
    out = (box, a, pos, np.concatenate(mass))
    return out + (int(npart[0]), rho) if split else out


def power(box, pos, mass, n=64):
    w = mass / mass.mean()
    u = pos / box * n
    i0 = np.floor(u).astype(int)
    f = u - i0
    rho = np.zeros((n, n, n))
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                ww = w * (f[:, 0] if dx else 1 - f[:, 0]) * (f[:, 1] if dy else 1 - f[:, 1]) * (f[:, 2] if dz else 1 - f[:, 2])
                np.add.at(rho, ((i0[:, 0] + dx) % n, (i0[:, 1] + dy) % n, (i0[:, 2] + dz) % n), ww)
    delta = rho / rho.mean() - 1
    dk = np.fft.rfftn(delta)
    kx = np.fft.fftfreq(n) * n
    kz = np.arange(n // 2 + 1)
    KX, KY, KZ = np.meshgrid(kx, kx, kz, indexing="ij")
    win = (np.sinc(KX / n) * np.sinc(KY / n) * np.sinc(KZ / n)) ** 2
    pk = np.abs(dk / win) ** 2 * box**3 / n**6
    kk = np.sqrt(KX**2 + KY**2 + KZ**2)
    bins = np.arange(0.5, n // 2, 1.0)
    idx = np.digitize(kk.ravel(), bins)
    out = []
    for b in range(1, len(bins)):
        sel = idx == b
        if sel.sum() == 0:
            continue
        out.append((2 * np.pi / box * kk.ravel()[sel].mean(), pk.ravel()[sel].mean(), int(sel.sum())))
    return np.array(out)


def fof_masses(box, pos, mass, b=0.2):
    n = len(pos)
    ll = b * box / n ** (1 / 3)
    tree = cKDTree(pos % box, boxsize=box)
    pairs = tree.query_pairs(ll, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    counts = np.bincount(lab)
    m = np.bincount(lab, weights=mass)
    return m[counts >= 20], counts[counts >= 20]


def sigma_m(m_msun_h, k, p_lin):
    rho_m = OM * 2.775e11  # Msun/h per (Mpc/h)^3
    r = (3 * m_msun_h / (4 * np.pi * rho_m)) ** (1 / 3)
    x = k * r
    wth = 3 * (np.sin(x) - x * np.cos(x)) / x**3
    return np.sqrt(np.trapezoid(k**3 * p_lin * wth**2 / (2 * np.pi**2), np.log(k)))


def growth_rows(p0, d0, snaps, loader):
    """(z, [P(k_j, z)/P(k_j, 10) / (D(z)/D(10))^2 for the three lowest k bins]) per snapshot."""
    rows = []
    for s in snaps:
        box, a, pos, mass = loader(s)
        p = power(box, pos, mass)
        g2 = (growth(a) / d0) ** 2
        rows.append((1 / a - 1, [float(p[j, 1] / p0[j, 1] / g2) for j in range(3)]))
    return rows


def mass_function(edges, k_lin, p_lin, vol):
    """Cumulative Sheth-Tormen and Press-Schechter counts N(>M) in the box at the edges [Msun/h]."""
    rho_m = OM * 2.775e11
    lm = np.linspace(np.log(edges[0]), np.log(1e16), 200)
    sig = np.array([sigma_m(np.exp(x), k_lin, p_lin) for x in lm])
    dlns = np.gradient(np.log(sig), lm)
    nu = 1.686 / sig
    a_st, p_st = 0.707, 0.3
    f_st = 0.3222 * np.sqrt(2 * a_st / np.pi) * (1 + (a_st * nu**2) ** -p_st) * nu * np.exp(-a_st * nu**2 / 2)
    f_ps = np.sqrt(2 / np.pi) * nu * np.exp(-(nu**2) / 2)
    out = []
    for e in edges:
        sel = lm >= np.log(e)
        dn = lambda f: np.trapezoid((rho_m / np.exp(lm) * f * np.abs(dlns))[sel], lm[sel]) * vol
        out.append((dn(f_st), dn(f_ps)))
    return out


def z0_measures(snap, loader):
    """The z = 0 quantities compared between runs: matter and gas P(k), FOF masses [Msun/h], the
    fraction of the gas above 200x the mean gas density."""
    box, a, pos, mass, ng, rho = loader(snap, split=True)
    m, _ = fof_masses(box, pos, mass)
    dense = None
    if rho is not None:
        dense = float((rho > 200 * mass[:ng].sum() / box**3).mean())
    return {"a": a, "p": power(box, pos, mass), "p_gas": power(box, pos[:ng], mass[:ng]) if ng else None,
            "m": m * 1e10, "dense": dense}


def main():
    args = [x for x in sys.argv[1:] if not x.startswith("--")]
    write_json = "--json" in sys.argv[1:]
    gdir = None
    if "--gadget" in sys.argv:
        gdir = sys.argv[sys.argv.index("--gadget") + 1]
        args.remove(gdir)
    out = args[0]
    dm_out = args[1] if len(args) > 1 else None
    snaps = [f"{out}/snap_{k:03d}.hdf5" for k in range(6)]
    box, a0, pos, mass = load(snaps[0])
    p0 = power(box, pos, mass)
    d0 = growth(a0)
    kb = p0[:3, 0] * 1000
    runs = [("gas + DM", growth_rows(p0, d0, snaps[1:], load))]
    if dm_out:
        runs.append(("DM-only", growth_rows(p0, d0, [f"{dm_out}/snap_{k:03d}.hdf5" for k in range(1, 6)], load)))
    if gdir:
        gb, ga0, gpos, gmass = load_gadget(IC)
        gp0 = power(gb, gpos, gmass)
        runs.append(("GADGET-2", growth_rows(gp0, growth(ga0), [f"{gdir}/snapshot_{k:03d}" for k in range(5)],
                                             load_gadget)))
    growth_tab = []
    for j in range(len(runs[0][1])):
        for name, rows in runs:
            z, r = rows[j]
            growth_tab.append([round(float(z), 2), name, *r])
    print("| z | run | " + " | ".join(f"k = {k:.3f} h/Mpc" for k in kb) + " |")
    print("|---|---|---|---|---|")
    for r in growth_tab:
        print(f"| {r[0]:.0f} | {r[1]} | " + " | ".join(f"{x:.3f}" for x in r[2:]) + " |")
    # Linear spectrum at z = 0 from the measured IC spectrum (k in h/Mpc, P in (Mpc/h)^3).
    k_lin = p0[:, 0] * 1000
    p_lin = p0[:, 1] / 1e9 * (growth(1.0) / d0) ** 2
    s8 = sigma_m(4 * np.pi / 3 * 8**3 * OM * 2.775e11, k_lin, p_lin)
    print(f"\nsigma8 of the measured IC spectrum grown to z = 0 (k = {k_lin[0]:.3f}..{k_lin[-1]:.2f} h/Mpc): {s8:.3f}")
    ff = z0_measures(snaps[-1], load)
    m_sun = ff["m"]
    edges = np.logspace(np.log10(m_sun.min()), np.log10(m_sun.max()) + 1e-6, 7)[:-1]
    vol = (box / 1000) ** 3
    theory = mass_function(edges, k_lin, p_lin, vol)
    dm = z0_measures(f"{dm_out}/snap_005.hdf5", load) if dm_out else None
    g2 = z0_measures(f"{gdir}/snapshot_004", load_gadget) if gdir else None
    if g2 is not None and abs(g2["a"] - 1) > 1e-6:
        raise SystemExit(f"{gdir}/snapshot_004 is at a = {g2['a']}, not the z = 0 output")
    print(f"\nFOF (b = 0.2, >= 20 particles) at z = {1/ff['a']-1:.2f}: {len(m_sun)} groups")
    print("| M [Msun/h] | N(>M) gas + DM | DM-only | GADGET-2 | Sheth-Tormen | Press-Schechter |")
    print("|---|---|---|---|---|---|")
    count = lambda d, e: None if d is None else int((d["m"] >= e).sum())
    fof_tab = [[float(e), count(ff, e), count(dm, e), count(g2, e), st, ps] for e, (st, ps) in zip(edges, theory)]
    for r in fof_tab:
        print("| " + " | ".join("–" if x is None else (f"{x:.2e}" if k == 0 else f"{x:.4g}") for k, x in enumerate(r)) + " |")
    cmp_tab, halo_tab = [], []
    if g2 is not None or dm is not None:
        nk = int((ff["p"][:, 0] * 1000 <= K_MAX_CMP).sum())
        print("\n| k [h/Mpc] | modes | P_matter / GADGET-2 | P_gas / GADGET-2 | P_matter gas+DM / DM-only |")
        print("|---|---|---|---|---|")
        for j in range(nk):
            row = [float(ff["p"][j, 0] * 1000), int(ff["p"][j, 2]),
                   None if g2 is None else float(ff["p"][j, 1] / g2["p"][j, 1]),
                   None if g2 is None else float(ff["p_gas"][j, 1] / g2["p_gas"][j, 1]),
                   None if dm is None else float(ff["p"][j, 1] / dm["p"][j, 1])]
            cmp_tab.append(row)
            print("| " + " | ".join("–" if x is None else f"{x:.4g}" for x in row) + " |")
        for e in HALO_MASSES:
            halo_tab.append([f"FOF N(>{e:.0e} M☉/h)".replace("e+", "e"), count(ff, e), count(dm, e), count(g2, e)])
        halo_tab.append(["FOF groups (≥ 20 particles)", len(ff["m"]), None if dm is None else len(dm["m"]),
                         None if g2 is None else len(g2["m"])])
        halo_tab.append(["gas above 200× the mean gas density (%)", 100 * ff["dense"], None,
                         None if g2 is None else 100 * g2["dense"]])
        print("\n| quantity | frozenflux gas + DM | frozenflux DM-only | GADGET-2 |\n|---|---|---|---|")
        for r in halo_tab:
            print("| " + " | ".join("–" if x is None else (x if isinstance(x, str) else f"{x:.4g}") for x in r) + " |")
    if write_json:
        write_tables(out, dm_out, gdir, kb, growth_tab, fof_tab, cmp_tab, halo_tab, s8, k_lin, len(m_sun))


def write_tables(out, dm_out, gdir, kb, growth_tab, fof_tab, cmp_tab, halo_tab, s8, k_lin, n_groups):
    """validation/results/lcdm_gas_*.json through validation/results_io.py."""
    sys.path.insert(0, str(ROOT / "validation"))
    from results_io import write_results
    cmd = ("target/release/frozenflux run examples/gadget2-lcdm_gas.toml --set run.threads=1 --out lcdm-run; "
           "the same with --set gravity.collisionless_gas=true --out lcdm-dm; "
           "python3 docs/validation/gravity_lcdm_gas.py lcdm-run lcdm-dm"
           + (" --gadget GADGET2_OUTPUT_DIR" if gdir else "") + " --json")
    runs = "gas + DM run" + (", DM-only run (gas collisionless)" if dm_out else "") + (
        ", GADGET-2.0.7's own run of the same IC and parameter file (outside the repository)" if gdir else "")
    write_results(
        "lcdm_gas_pk_growth", cmd,
        [("z", ".0f"), ("run", "")] + [(f"k = {k:.3f} h/Mpc" if j == 0 else f"{k:.3f}", ".3f") for j, k in enumerate(kb)],
        growth_tab,
        "Matter power (all particles, CIC on 64³, window deconvolved, no shot-noise term) relative to the IC "
        "(z = 10), divided by [D(z)/D(10)]², in the three lowest k bins (13, 37, 57 modes); " + runs + ".")
    write_results(
        "lcdm_gas_fof", cmd,
        [("M [M☉/h]", ".2e"), ("N(>M) gas + DM run", "d"), ("N(>M) DM-only run", "d"), ("N(>M) GADGET-2", "d"),
         ("Sheth–Tormen", ".3g"), ("Press–Schechter", ".3g")],
        fof_tab,
        f"Periodic FOF (b = 0.2, ≥ 20 particles, all particles) at z = 0; {n_groups} groups in the gas + DM run, "
        "mass edges = 6 logarithmic bins between its smallest and largest group. Theory: cumulative counts in the "
        "box with σ(M) from the measured IC spectrum grown linearly to z = 0 "
        f"(σ8 of that spectrum over k = {k_lin[0]:.2f}–{k_lin[-1]:.1f} h/Mpc: {s8:.3f}).")
    if cmp_tab:
        write_results(
            "lcdm_gas_vs_gadget2", cmd,
            [("k [h/Mpc]", ".3f"), ("modes", "d"), ("P_matter frozenflux / GADGET-2", ".4f"),
             ("P_gas frozenflux / GADGET-2", ".4f"), ("P_matter gas + DM / DM-only", ".4f")],
            cmp_tab,
            f"z = 0 power spectra (CIC on 64³, window deconvolved, no shot-noise term) bin by bin up to k = {K_MAX_CMP} "
            "h/Mpc: all particles (matter) and the gas particles alone; GADGET-2 = its z = 0 snapshot_004.")
        write_results(
            "lcdm_gas_vs_gadget2_halos", cmd,
            [("z = 0", ""), ("frozenflux gas + DM", ".4g"), ("frozenflux DM-only", ".4g"), ("GADGET-2", ".4g")],
            halo_tab,
            "Periodic FOF (b = 0.2, ≥ 20 particles) cumulative counts; dense gas = gas particles whose SPH density "
            "exceeds 200× the mean gas density of the box (both codes' own density estimate, 33 ± 2 neighbours).")


if __name__ == "__main__":
    main()
