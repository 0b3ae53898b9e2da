"""Interoperability: snapshots written by frozenflux open in h5py, yt and pynbody as they are.

Run by .ci/run after the Rust tests: FROZENFLUX=path/to/binary pytest tests/python
"""
import os
import struct
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("FROZENFLUX", str(ROOT / "target" / "release" / "frozenflux"))
ICS = ROOT / "data" / "gadget2-examples" / "ICs"


def read_gadget1(path):
    """Independent minimal GADGET format-1 reader (little-endian, float32, uint32 ids)."""
    b = path.read_bytes()
    off = 0

    def record():
        nonlocal off
        (n,) = struct.unpack_from("<I", b, off)
        payload = b[off + 4 : off + 4 + n]
        (n2,) = struct.unpack_from("<I", b, off + 4 + n)
        assert n == n2
        off += n + 8
        return payload

    h = record()
    npart = np.frombuffer(h, dtype="<u4", count=6, offset=0)
    masstab = np.frombuffer(h, dtype="<f8", count=6, offset=24)
    time, z = struct.unpack_from("<dd", h, 72)
    n = int(npart.sum())
    pos = np.frombuffer(record(), dtype="<f4").reshape(n, 3)
    vel = np.frombuffer(record(), dtype="<f4").reshape(n, 3)
    ids = np.frombuffer(record(), dtype="<u4")
    nm = int(sum(npart[t] for t in range(6) if masstab[t] == 0))
    mass = np.frombuffer(record(), dtype="<f4") if nm else None
    return dict(npart=npart, masstab=masstab, time=time, z=z, pos=pos, vel=vel, ids=ids, mass=mass)


# lcdm_gas.param: Omega0 0.3, OmegaLambda 0.7, HubbleParam 0.7, BoxSize 50000 (the IC header has zeros)
EXTRA = {"lcdm_gas": ["--omega-m", "0.3", "--omega-lambda", "0.7", "--hubble", "0.7", "--box-size", "50000"]}


def convert(tmp_path, name):
    out = tmp_path / f"{name}.hdf5"
    subprocess.run([BIN, "convert", str(ICS / f"{name}_littleendian.dat"), str(out)] + EXTRA.get(name, []), check=True)
    return out


def test_h5py_gassphere(tmp_path):
    ref = read_gadget1(ICS / "gassphere_littleendian.dat")
    snap = convert(tmp_path, "gassphere")
    with h5py.File(snap, "r") as f:
        hdr = f["Header"].attrs
        assert list(hdr["NumPart_ThisFile"]) == [1472, 0, 0, 0, 0, 0]
        assert list(hdr["NumPart_Total"]) == [1472, 0, 0, 0, 0, 0]
        for key in ["MassTable", "Time", "Redshift", "BoxSize", "NumFilesPerSnapshot", "Omega0", "OmegaLambda", "HubbleParam"]:
            assert key in hdr, key
        g = f["PartType0"]
        for name in ["Coordinates", "Velocities", "Masses", "ParticleIDs", "InternalEnergy", "Density",
                     "SmoothingLength", "MagneticField", "DivergenceOfMagneticField"]:
            assert name in g, name
            for a in ["to_cgs", "a_scaling", "h_scaling"]:
                assert a in g[name].attrs, (name, a)
        assert g["Coordinates"].shape == (1472, 3) and g["Coordinates"].dtype == np.float64
        assert g["MagneticField"].shape == (1472, 3)
        assert g["ParticleIDs"].dtype == np.uint64
        np.testing.assert_array_equal(g["ParticleIDs"][:], ref["ids"])
        np.testing.assert_array_equal(g["Coordinates"][:], ref["pos"].astype(np.float64))
        np.testing.assert_array_equal(g["Masses"][:], ref["mass"].astype(np.float64))
        assert abs(g["Masses"][:].sum() - 1.0) < 1e-4
        np.testing.assert_allclose(g["InternalEnergy"][:], 0.05, rtol=1e-6)
        assert abs(g["Coordinates"].attrs["to_cgs"] - 3.0856775814913673e21) < 1e9
        assert "UnitLength_in_cm" in f["Units"].attrs


def test_h5py_cosmological_conventions(tmp_path):
    ref = read_gadget1(ICS / "lcdm_gas_littleendian.dat")
    snap = convert(tmp_path, "lcdm_gas")
    with h5py.File(snap, "r") as f:
        hdr = f["Header"].attrs
        assert abs(hdr["Time"] - ref["time"]) < 1e-12 and abs(hdr["Redshift"] - 10.0) < 1e-9
        # stored in GADGET's conventions again: comoving coordinates, v/sqrt(a)
        np.testing.assert_allclose(f["PartType1/Coordinates"][:], ref["pos"][32768:], rtol=1e-12)
        np.testing.assert_allclose(f["PartType0/Velocities"][:], ref["vel"][:32768], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(f["PartType0/Masses"][:], ref["masstab"][0], rtol=1e-12)
        assert f["PartType0/Coordinates"].attrs["a_scaling"] == 1.0
        assert f["PartType0/Velocities"].attrs["a_scaling"] == 0.5


def test_yt_opens_snapshot(tmp_path):
    yt = pytest.importorskip("yt")
    snap = convert(tmp_path, "lcdm_gas")
    ds = yt.load(str(snap))
    assert ds.dataset_type.lower().startswith("gadget")
    ad = ds.all_data()
    assert ad["PartType0", "particle_mass"].size == 32768
    assert ad["PartType1", "particle_mass"].size == 32768
    m_gas = ad["PartType0", "particle_mass"].to("1e10*Msun/h").d
    np.testing.assert_allclose(m_gas, 4.235076, rtol=1e-6)
    assert abs(ds.current_redshift - 10.0) < 1e-6
    assert ds.cosmological_simulation
    assert abs(ds.hubble_constant - 0.7) < 1e-12
    # comoving kpc/h as stored; the box is 50 Mpc/h
    x = ad["PartType1", "particle_position_x"].to("kpccm/h").d
    assert 0 <= x.min() and x.max() < 50000
    assert abs(ds.domain_width[0].to("kpccm/h").d - 50000) < 1e-6
    assert ("PartType0", "MagneticField") in ds.field_list


def test_yt_opens_noncosmological(tmp_path):
    yt = pytest.importorskip("yt")
    snap = convert(tmp_path, "gassphere")
    ds = yt.load(str(snap))
    ad = ds.all_data()
    assert ad["PartType0", "particle_mass"].size == 1472


def test_pynbody_opens_snapshot(tmp_path):
    pynbody = pytest.importorskip("pynbody")
    snap = convert(tmp_path, "lcdm_gas")
    s = pynbody.load(str(snap))
    assert len(s.gas) == 32768 and len(s.dm) == 32768
    m = s.gas["mass"].in_units("1e10 Msol h**-1")
    np.testing.assert_allclose(np.asarray(m), 4.235076, rtol=1e-5)


def test_foreign_gadget_hdf5_without_units_or_density(tmp_path):
    """A minimal GADGET-layout file as another code writes it (h5py here): float32, no /Units, no
    scaling attributes, masses from MassTable, no Density/SmoothingLength. frozenflux must take
    GADGET's conventions (comoving kpc/h at a = Time, 1e10 Msun/h) and compute the SPH density."""
    rng = np.random.default_rng(1)
    n, hub = 400, 0.7
    com = (2000.0 + 100.0 * rng.standard_normal((n, 3))).astype(np.float32)
    path = tmp_path / "foreign.hdf5"
    with h5py.File(path, "w") as f:
        h = f.create_group("Header")
        h.attrs["NumPart_ThisFile"] = np.array([n, n, 0, 0, 0, 0], dtype=np.int32)
        h.attrs["NumPart_Total"] = np.array([n, n, 0, 0, 0, 0], dtype=np.uint32)
        h.attrs["NumPart_Total_HighWord"] = np.zeros(6, dtype=np.uint32)
        h.attrs["MassTable"] = np.array([0.01, 0.1, 0, 0, 0, 0])
        h.attrs["Time"], h.attrs["Redshift"] = 0.5, 1.0
        h.attrs["BoxSize"], h.attrs["NumFilesPerSnapshot"] = 4000.0, 1
        h.attrs["Omega0"], h.attrs["OmegaLambda"], h.attrs["HubbleParam"] = 0.3, 0.7, hub
        for t, ids in ((0, np.arange(n)), (1, np.arange(n, 2 * n))):
            g = f.create_group(f"PartType{t}")
            g["Coordinates"] = com if t == 0 else com[::-1].copy()
            g["Velocities"] = np.zeros((n, 3), dtype=np.float32)
            g["ParticleIDs"] = ids.astype(np.uint32)
            if t == 0:
                g["InternalEnergy"] = np.full(n, 100.0, dtype=np.float32)
    info = subprocess.run([BIN, "info", str(path)], capture_output=True, text=True)
    assert info.returncode == 0, info.stderr
    assert "a = 0.5" in info.stdout and "HubbleParam = 0.7" in info.stdout
    # gas mass 0.01 (1e10 Msun/h) = 0.01/0.7 in 1e10 Msun
    assert "1.428571e-2" in info.stdout, info.stdout
    out = tmp_path / "an"
    run = subprocess.run([BIN, "analyse", str(path), "--out", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert (out / "halos.csv").exists() and (out / "sigma_z.fits").exists()
    # physical positions = comoving kpc/h × a / h: the halo sits at 2000 × 0.5 / 0.7 kpc
    rows = (out / "halos.csv").read_text().splitlines()
    x = float(rows[1].split(",")[1])
    assert abs(x - 2000 * 0.5 / hub) < 30, rows[:2]


def test_pynbody_reads_kpc_msun_kms(tmp_path):
    """pynbody takes its units from our per-dataset attributes (VarDescription, CGSConversionFactor,
    aexp-/h-scale-exponent): physical kpc, Msun and km/s must come out as GADGET-2's IC file says,
    with no "Unable to infer units" warning."""
    pynbody = pytest.importorskip("pynbody")
    import warnings

    ref = read_gadget1(ICS / "lcdm_gas_littleendian.dat")
    snap = convert(tmp_path, "lcdm_gas")
    a, hub, ng = ref["time"], 0.7, 32768
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = pynbody.load(str(snap))
        pos = np.asarray(s.gas["pos"].in_units("kpc"))
        vel = np.asarray(s.dm["vel"].in_units("km s**-1"))
        mass = np.asarray(s.dm["mass"].in_units("Msol"))
        rho = np.asarray(s.gas["rho"].in_units("g cm**-3"))
    unit_warnings = [str(w.message) for w in caught if "nit" in str(w.message)]
    assert not unit_warnings, unit_warnings
    # GADGET ICs: comoving kpc/h, v_pec/sqrt(a), 1e10 Msun/h
    np.testing.assert_allclose(pos, ref["pos"][:ng] * a / hub, rtol=1e-6)
    np.testing.assert_allclose(vel, ref["vel"][ng:] * np.sqrt(a), rtol=1e-5, atol=1e-6)
    # our M_sun is IAU 2015's nominal GM/G = 1.98841e33 g, pynbody's 1.98842e33 g (5e-6 apart)
    np.testing.assert_allclose(mass, ref["masstab"][1] * 1e10 / hub, rtol=1e-5)
    with h5py.File(snap, "r") as f:
        m_unit = f["Units"].attrs["UnitMass_in_g"]
    grams = np.asarray(s.dm["mass"].in_units("g"))
    np.testing.assert_allclose(grams, ref["masstab"][1] / hub * m_unit, rtol=1e-6)
    with h5py.File(snap, "r") as f:
        d = f["PartType0/Density"]
        expect = d[:] * d.attrs["to_cgs"] * a ** d.attrs["a_scaling"] * hub ** d.attrs["h_scaling"]
    np.testing.assert_allclose(rho, expect, rtol=1e-6)
