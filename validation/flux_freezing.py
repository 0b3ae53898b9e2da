#!/usr/bin/env python3
"""Flux-freezing diagnostics of a cosmological run: match gas particles by id between two
snapshots and compare the comoving field B a^2 and comoving density rho a^3.

Ideal MHD: B a^2 changes only by compression and stretching; for isotropic compression
B a^2 ∝ (rho a^3)^(2/3). Printed: percentiles of (B a^2)_1/(B a^2)_0, of (rho a^3)_1/(rho a^3)_0,
and of the excess  [(B a^2)_1/(B a^2)_0] / [(rho a^3)_1/(rho a^3)_0]^(2/3), overall, in the gas
whose density fell, and in the central region of the sphere (radius fraction --core).

Also the Cauchy test, which needs no assumption about the flow: ideal MHD gives
B_1 = F B_0 / det F for the comoving field, with F the Lagrangian deformation tensor of the
particle's neighbourhood (fitted by least squares to the displacements of its --k nearest
neighbours at SNAP0). Printed: percentiles of |B a^2|_1 / |F B_0 a0^2 / det F|; values far
from 1 are field the flow cannot have made (or destroyed).

Usage: flux_freezing.py SNAP0 SNAP1 [--core 0.5] [--k 32] [--json OUT.json]
"""
import argparse, json
import h5py
import numpy as np


def load(path):
    with h5py.File(path, "r") as f:
        a = float(f["Header"].attrs["Time"])
        g = f["PartType0"]
        ids = g["ParticleIDs"][:]
        b = g["MagneticField"][:]
        rho = g["Density"][:]
        x = g["Coordinates"][:]
    o = np.argsort(ids)
    # B is stored physical Gauss; Density in GADGET comoving units (comoving already)
    return a, ids[o], b[o] * a * a, rho[o], x[o]


def cauchy_ratio(x0, x1, b0, b1, k):
    """|B_1| / |F B_0 / det F| per particle, F fitted to the k nearest neighbours' displacements."""
    from scipy.spatial import cKDTree
    _, nb = cKDTree(x0).query(x0, k=k + 1)
    d0 = x0[nb[:, 1:]] - x0[:, None, :]          # (n, k, 3)
    d1 = x1[nb[:, 1:]] - x1[:, None, :]
    # least squares d1 = d0 F^T  ->  F^T = (d0^T d0)^-1 d0^T d1
    a = np.einsum("nki,nkj->nij", d0, d0)
    c = np.einsum("nki,nkj->nij", d0, d1)
    ft = np.linalg.solve(a, c)
    f = np.transpose(ft, (0, 2, 1))
    pred = np.einsum("nij,nj->ni", f, b0) / np.linalg.det(f)[:, None]
    return np.linalg.norm(b1, axis=1) / np.linalg.norm(pred, axis=1)


def pct(v, qs=(10, 50, 90)):
    return {f"p{q}": float(np.percentile(v, q)) for q in qs}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("snap0")
    ap.add_argument("snap1")
    ap.add_argument("--core", type=float, default=0.5, help="radius fraction of the gas sphere called the core")
    ap.add_argument("--k", type=int, default=32, help="neighbours for the deformation fit")
    ap.add_argument("--json")
    a = ap.parse_args()
    a0, id0, b0, r0, x0 = load(a.snap0)
    a1, id1, b1, r1, x1 = load(a.snap1)
    common, i0, i1 = np.intersect1d(id0, id1, return_indices=True)
    b0v, r0, x0, b1v, r1, x1 = b0[i0], r0[i0], x0[i0], b1[i1], r1[i1], x1[i1]
    b0, b1 = np.linalg.norm(b0v, axis=1), np.linalg.norm(b1v, axis=1)
    cauchy = cauchy_ratio(x0, x1, b0v, b1v, a.k)
    ok = b0 > 0
    gb = b1[ok] / b0[ok]
    gr = r1[ok] / r0[ok]
    ex = gb / gr ** (2.0 / 3.0)
    c = np.median(x0, axis=0)
    rr = np.linalg.norm(x0 - c, axis=1)[ok]
    core = rr < a.core * rr.max()
    fell = gr < 1.0
    out = {
        "a0": a0, "a1": a1, "n": int(ok.sum()),
        "B_a2_ratio": pct(gb), "rho_a3_ratio": pct(gr), "excess": pct(ex),
        "core_B_a2_ratio": pct(gb[core]), "core_excess": pct(ex[core]),
        "fell_fraction": float(fell.mean()),
        "cauchy": pct(cauchy[np.isfinite(cauchy)], (1, 10, 50, 90, 99)),
        "cauchy_fell": pct(cauchy[ok][fell & np.isfinite(cauchy[ok])], (1, 10, 50, 90, 99)) if fell.any() else None,
        "fell_excess": pct(ex[fell]) if fell.any() else None,
    }
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
