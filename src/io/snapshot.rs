//! HDF5 snapshots in the GADGET layout (DESIGN.md), written with the pure-Rust `hdf5-pure`.
//!
//! Stored conventions are GADGET's, because yt ignores unit attributes and assumes them:
//! comoving positions and smoothing lengths in length-unit/h, masses in mass-unit/h, velocities as
//! v_pec/√a, comoving density. `SmoothingLength` is the kernel's *support radius* (2h in our
//! Monaghan convention), as GADGET and yt expect. `MagneticField` is physical Gauss and
//! `DivergenceOfMagneticField` physical Gauss/cm. Every dataset carries GADGET-4's `to_cgs`,
//! `a_scaling`, `h_scaling`: physical CGS = stored × to_cgs × a^a_scaling × h^h_scaling.
//! Non-cosmological runs are written with a = 1 (Time = t) and HubbleParam = 1.

use super::{atomic_write_with, IoError, SnapshotMeta};
use crate::particles::{Kind, Particles};
use crate::units::{cgs, UnitSystem};
use hdf5_pure::{AttrValue, File, FileBuilder};
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

/// How one stored quantity relates to the internal (physical) value.
#[derive(Clone, Copy)]
struct Scaling {
    a: f64,
    h: f64,
    to_cgs: f64,
    /// Exponents of the unit length, mass and velocity (GADGET-4's `length_scaling` …).
    lmv: [f64; 3],
}

impl Scaling {
    /// Factor from internal physical value to stored value.
    fn store_factor(&self, a: f64, hub: f64) -> f64 {
        a.powf(-self.a) * hub.powf(-self.h)
    }

    /// The EAGLE/OWLS-style `VarDescription` that pynbody's GADGET-HDF reader parses for units:
    /// the unit symbols `U_L`, `U_M`, `U_V` (the /Units group's) with their exponents, and the
    /// CGS unit in brackets last (pynbody drops the last character before reading an exponent).
    fn var_description(&self, what: &str) -> String {
        let mut units = String::new();
        for (sym, e) in ["U_L", "U_M", "U_V"].iter().zip(self.lmv) {
            if e != 0.0 {
                units.push_str(&format!(" {sym}^{e}"));
            }
        }
        let cgs = match self.lmv {
            [0.0, 0.0, 0.0] => "[dimensionless]".to_string(),
            [l, m, v] => format!("[cm^{} g^{m} s^{}]", l + v, -v),
        };
        format!("{what}; physical value = stored x a^{} h^{} x{units} {cgs}", self.a, self.h)
    }
}

/// One-line meaning of each dataset, for `VarDescription`.
fn describe(name: &str) -> &'static str {
    match name {
        "Coordinates" => "Comoving position",
        "SmoothingLength" => "Comoving kernel support radius (2h)",
        "Velocities" => "Peculiar velocity / sqrt(a)",
        "Masses" => "Particle mass",
        "InternalEnergy" => "Specific internal energy",
        "Density" => "Comoving mass density",
        "MagneticField" => "Magnetic field in physical Gauss (B a^2 is the comoving field)",
        "DivergenceOfMagneticField" => "Divergence of the magnetic field in physical Gauss per cm",
        _ => "Particle identifier",
    }
}

/// Write the unit attributes of a dataset: GADGET-4's (`to_cgs`, `a_scaling`, `h_scaling`,
/// `length_/mass_/velocity_scaling`, read by yt) and EAGLE's (`VarDescription`,
/// `CGSConversionFactor`, `aexp-scale-exponent`, `h-scale-exponent`, read by pynbody).
fn set_unit_attrs(ds: &mut hdf5_pure::DatasetBuilder, name: &str, s: &Scaling) {
    ds.set_attr("to_cgs", AttrValue::F64(s.to_cgs));
    ds.set_attr("a_scaling", AttrValue::F64(s.a));
    ds.set_attr("h_scaling", AttrValue::F64(s.h));
    ds.set_attr("length_scaling", AttrValue::F64(s.lmv[0]));
    ds.set_attr("mass_scaling", AttrValue::F64(s.lmv[1]));
    ds.set_attr("velocity_scaling", AttrValue::F64(s.lmv[2]));
    ds.set_attr("VarDescription", AttrValue::String(s.var_description(describe(name))));
    ds.set_attr("CGSConversionFactor", AttrValue::F64(s.to_cgs));
    ds.set_attr("aexp-scale-exponent", AttrValue::F64(s.a));
    ds.set_attr("h-scale-exponent", AttrValue::F64(s.h));
}

fn scalings(u: &UnitSystem) -> HashMap<&'static str, Scaling> {
    let l = u.length_cm;
    HashMap::from([
        ("Coordinates", Scaling { a: 1.0, h: -1.0, to_cgs: l, lmv: [1.0, 0.0, 0.0] }),
        ("SmoothingLength", Scaling { a: 1.0, h: -1.0, to_cgs: l, lmv: [1.0, 0.0, 0.0] }),
        ("Velocities", Scaling { a: 0.5, h: 0.0, to_cgs: u.velocity_cm_s, lmv: [0.0, 0.0, 1.0] }),
        ("Masses", Scaling { a: 0.0, h: -1.0, to_cgs: u.mass_g, lmv: [0.0, 1.0, 0.0] }),
        ("ParticleIDs", Scaling { a: 0.0, h: 0.0, to_cgs: 1.0, lmv: [0.0; 3] }),
        ("InternalEnergy", Scaling { a: 0.0, h: 0.0, to_cgs: u.specific_energy_cgs(), lmv: [0.0, 0.0, 2.0] }),
        ("Density", Scaling { a: -3.0, h: 2.0, to_cgs: u.density_cgs(), lmv: [-3.0, 1.0, 0.0] }),
        ("MagneticField", Scaling { a: 0.0, h: 0.0, to_cgs: 1.0, lmv: [0.0; 3] }),
        ("DivergenceOfMagneticField", Scaling { a: 0.0, h: 0.0, to_cgs: 1.0, lmv: [0.0; 3] }),
    ])
}

/// A particle's position and velocity in a snapshot's frame from those in the state's frame.
pub type FrameMap<'a> = &'a (dyn Fn(&[f64; 3], &[f64; 3]) -> crate::particles::PosVel + Sync);

/// What a snapshot stores: a particle set, and how its positions and velocities map into the
/// snapshot's frame when the state's frame differs (comoving runs, the expanding sphere). The map
/// is applied as each dataset is laid out, so a snapshot copies no position or velocity array.
#[derive(Clone, Copy)]
pub struct Stored<'a> {
    /// The particles, positions and velocities in the state's frame.
    pub p: &'a Particles,
    /// The snapshot's frame (none: the state's).
    pub frame: Option<FrameMap<'a>>,
}

impl<'a> From<&'a Particles> for Stored<'a> {
    fn from(p: &'a Particles) -> Self {
        Self { p, frame: None }
    }
}

impl<'a> Stored<'a> {
    /// Position and velocity of particle `i` in the snapshot's frame.
    pub fn pos_vel(&self, i: usize) -> crate::particles::PosVel {
        match self.frame {
            Some(f) => f(&self.p.pos[i], &self.p.vel[i]),
            None => (self.p.pos[i], self.p.vel[i]),
        }
    }

    /// Every position in the snapshot's frame (borrowed when the frames agree).
    pub fn positions(&self) -> std::borrow::Cow<'a, [[f64; 3]]> {
        match self.frame {
            Some(_) => (0..self.p.len()).map(|i| self.pos_vel(i).0).collect(),
            None => std::borrow::Cow::Borrowed(&self.p.pos),
        }
    }

    /// The set's own checks, and finite positions and velocities in the snapshot's frame.
    fn validate(&self) -> Result<(), String> {
        self.p.validate().map_err(|e| e.to_string())?;
        let finite = |(x, v): crate::particles::PosVel| x.iter().chain(&v).all(|c| c.is_finite());
        match (0..self.p.len()).find(|&i| !finite(self.pos_vel(i))) {
            Some(i) => Err(format!("particle id {}: position or velocity is not finite", self.p.id[i])),
            None => Ok(()),
        }
    }
}

/// Write a snapshot (refuses nothing: the caller decides about overwriting; the write is atomic).
pub fn write_snapshot(path: &Path, p: &Particles, meta: &SnapshotMeta) -> Result<(), IoError> {
    write_stored(path, p.into(), meta)
}

/// Write a snapshot of `s` (atomic, as [`write_snapshot`]). The file is streamed to disk as it is
/// laid out, so the only copy in memory is the datasets' (not the whole file as well).
pub fn write_stored(path: &Path, s: Stored, meta: &SnapshotMeta) -> Result<(), IoError> {
    let corrupt = |detail| IoError::Corrupt { file: path.to_path_buf(), detail };
    s.validate().map_err(corrupt)?;
    let mut format_error = None;
    let written = atomic_write_with(path, |f| {
        let fb = build(s, meta).map_err(|e| std::io::Error::other(format_error.insert(e).clone()))?;
        fb.finish_to(f).map_err(|e| match e {
            hdf5_pure::Error::Io(io) => io,
            other => std::io::Error::other(format_error.insert(format!("HDF5 encoding failed: {other}")).clone()),
        })
    });
    match (written, format_error) {
        (Ok(()), _) => Ok(()),
        (Err(_), Some(detail)) => Err(corrupt(detail)),
        (Err(source), None) => Err(IoError::Os { file: path.to_path_buf(), source }),
    }
}

/// Vectors as one flat column, each component times `f`.
fn flat3(v: impl Iterator<Item = [f64; 3]>, f: f64) -> Vec<f64> {
    v.flat_map(|x| [x[0] * f, x[1] * f, x[2] * f]).collect()
}

/// Encode a snapshot into HDF5 bytes.
pub fn encode(p: &Particles, meta: &SnapshotMeta) -> Result<Vec<u8>, String> {
    let s = Stored::from(p);
    s.validate()?;
    build(s, meta)?.finish().map_err(|e| format!("HDF5 encoding failed: {e}"))
}

/// The snapshot's groups, attributes and datasets, ready to be laid out (after
/// [`Stored::validate`]).
fn build(s: Stored, meta: &SnapshotMeta) -> Result<FileBuilder, String> {
    let p = s.p;
    let a = meta.scale_factor();
    let hub = if meta.cosmological { meta.hubble } else { 1.0 };
    let u = meta.units;
    let sc = scalings(&u);
    let mut fb = FileBuilder::new();

    let counts: Vec<u32> = (0..6).map(|t| if t < 3 { p.count(Kind::ALL[t]) as u32 } else { 0 }).collect();
    let mut header = fb.create_group("Header");
    header.set_attr("NumPart_ThisFile", AttrValue::U32Array(counts.clone()));
    header.set_attr("NumPart_Total", AttrValue::U32Array(counts));
    header.set_attr("NumPart_Total_HighWord", AttrValue::U32Array(vec![0; 6]));
    header.set_attr("MassTable", AttrValue::F64Array(vec![0.0; 6]));
    header.set_attr("Time", AttrValue::F64(meta.time));
    header.set_attr("Redshift", AttrValue::F64(meta.redshift));
    header.set_attr("BoxSize", AttrValue::F64(meta.box_size));
    header.set_attr("NumFilesPerSnapshot", AttrValue::I32(1));
    header.set_attr("Omega0", AttrValue::F64(meta.omega_m));
    header.set_attr("OmegaLambda", AttrValue::F64(meta.omega_lambda));
    header.set_attr("HubbleParam", AttrValue::F64(hub));
    for flag in ["Flag_Sfr", "Flag_Cooling", "Flag_StellarAge", "Flag_Metals", "Flag_Feedback"] {
        header.set_attr(flag, AttrValue::I32(0));
    }
    header.set_attr("Flag_DoublePrecision", AttrValue::I32(1));
    header.set_attr("Dimension", AttrValue::I32(p.dim as i32));
    header.set_attr("Kernel", AttrValue::String(meta.kernel.clone()));
    header.set_attr("SmoothingLengthDefinition", AttrValue::String("kernel support radius (W = 0 beyond it)".into()));
    header.set_attr("MagneticFieldConvention", AttrValue::String("physical Gauss; comoving field is B a^2".into()));
    header.set_attr("Code", AttrValue::String(format!("frozenflux {}", env!("CARGO_PKG_VERSION"))));
    header.set_attr("Cosmological", AttrValue::I32(meta.cosmological as i32));
    fb.add_group(header.finish());

    let unit_attrs = |g: &mut hdf5_pure::GroupBuilder| {
        g.set_attr("UnitLength_in_cm", AttrValue::F64(u.length_cm));
        g.set_attr("UnitMass_in_g", AttrValue::F64(u.mass_g));
        g.set_attr("UnitVelocity_in_cm_per_s", AttrValue::F64(u.velocity_cm_s));
        g.set_attr("UnitTime_in_s", AttrValue::F64(u.time_s()));
        g.set_attr("UnitMagneticField_in_gauss", AttrValue::F64(1.0));
        g.set_attr("GravityConstantInternal", AttrValue::F64(u.g));
    };
    let mut units = fb.create_group("Units");
    unit_attrs(&mut units);
    fb.add_group(units.finish());
    let mut params = fb.create_group("Parameters");
    unit_attrs(&mut params);
    params.set_attr("HubbleParam", AttrValue::F64(hub));
    params.set_attr("Omega0", AttrValue::F64(meta.omega_m));
    params.set_attr("OmegaLambda", AttrValue::F64(meta.omega_lambda));
    params.set_attr("BoxSize", AttrValue::F64(meta.box_size));
    params.set_attr("ComovingIntegrationOn", AttrValue::I32(meta.cosmological as i32));
    params.set_attr(
        "frozenflux_toml",
        AttrValue::String(if meta.params.is_empty() { " ".into() } else { meta.params.clone() }),
    );
    fb.add_group(params.finish());

    let bgauss = u.magnetic_gauss();
    for kind in Kind::ALL {
        let r = p.range(kind);
        if r.is_empty() {
            continue;
        }
        let mut g = fb.create_group(&format!("PartType{}", kind.gadget_type()));
        let n = r.len() as u64;
        let put = |g: &mut hdf5_pure::GroupBuilder, name: &'static str, data: Vec<f64>, three: bool| {
            let s = sc[name];
            let ds = g.create_dataset(name);
            ds.with_f64_data(&data);
            if three {
                ds.with_shape(&[n, 3]);
            }
            set_unit_attrs(ds, name, &s);
        };
        let f = |name: &str| sc[name].store_factor(a, hub);
        put(&mut g, "Coordinates", flat3(r.clone().map(|i| s.pos_vel(i).0), f("Coordinates")), true);
        put(&mut g, "Velocities", flat3(r.clone().map(|i| s.pos_vel(i).1), f("Velocities")), true);
        put(&mut g, "Masses", p.mass[r.clone()].iter().map(|m| m * f("Masses")).collect(), false);
        {
            let ds = g.create_dataset("ParticleIDs");
            ds.with_u64_data(&p.id[r.clone()]);
            set_unit_attrs(ds, "ParticleIDs", &sc["ParticleIDs"]);
        }
        if kind == Kind::Gas {
            let gas = &p.gas;
            put(&mut g, "InternalEnergy", gas.u.clone(), false);
            put(&mut g, "Density", gas.rho.iter().map(|x| x * f("Density")).collect(), false);
            put(&mut g, "SmoothingLength", gas.h.iter().map(|x| 2.0 * x * f("SmoothingLength")).collect(), false);
            // a field-free run stores no field columns: its zeros are written all the same
            put(&mut g, "MagneticField", flat3((0..gas.len()).map(|i| gas.b_at(i)), bgauss), true);
            let divb_f = bgauss / u.length_cm;
            let div_b = (0..gas.len()).map(|i| gas.div_b_at(i) * divb_f).collect();
            put(&mut g, "DivergenceOfMagneticField", div_b, false);
        }
        fb.add_group(g.finish());
    }
    Ok(fb)
}

fn attr_f64(v: &AttrValue) -> Option<f64> {
    Some(match v {
        AttrValue::F64(x) => *x,
        AttrValue::F32(x) => *x as f64,
        AttrValue::I32(x) => *x as f64,
        AttrValue::I64(x) => *x as f64,
        AttrValue::U32(x) => *x as f64,
        AttrValue::U64(x) => *x as f64,
        AttrValue::F64Array(x) if x.len() == 1 => x[0],
        AttrValue::F32Array(x) if x.len() == 1 => x[0] as f64,
        AttrValue::I32Array(x) if x.len() == 1 => x[0] as f64,
        AttrValue::I64Array(x) if x.len() == 1 => x[0] as f64,
        _ => return None,
    })
}

fn attr_f64s(v: &AttrValue) -> Option<Vec<f64>> {
    Some(match v {
        AttrValue::F64Array(x) => x.clone(),
        AttrValue::F32Array(x) => x.iter().map(|&y| y as f64).collect(),
        AttrValue::I32Array(x) => x.iter().map(|&y| y as f64).collect(),
        AttrValue::I64Array(x) => x.iter().map(|&y| y as f64).collect(),
        AttrValue::U32Array(x) => x.iter().map(|&y| y as f64).collect(),
        AttrValue::U64Array(x) => x.iter().map(|&y| y as f64).collect(),
        other => vec![attr_f64(other)?],
    })
}

/// Read a GADGET-layout HDF5 snapshot (frozenflux's own, GADGET-3/4, or anything alike).
pub fn read_snapshot(path: &Path) -> Result<(Particles, SnapshotMeta), IoError> {
    let corrupt = |detail: String| IoError::Corrupt { file: path.to_path_buf(), detail };
    let file = File::open(path).map_err(|e| corrupt(format!("cannot open as HDF5: {e}")))?;
    let mut out = decode(&file).map_err(corrupt)?;
    out.1.source = format!("HDF5 {}", path.display());
    Ok(out)
}

/// [`read_snapshot`] of bytes in memory (the file's content); errors say what is wrong.
pub fn decode_bytes(bytes: Vec<u8>) -> Result<(Particles, SnapshotMeta), String> {
    let file = File::from_bytes(bytes).map_err(|e| format!("cannot open as HDF5: {e}"))?;
    decode(&file)
}

/// [`read_snapshot`] of the particles `share` picks of the one-rank order (gas, dark matter,
/// boundary; `share(n)` of the file's `n`): only their rows of each dataset are read, from a
/// file opened for streaming (not buffered whole), so a rank's memory is that of its share.
/// Every dataset's size is checked, on every rank alike. Returns the range too.
pub fn read_snapshot_share(
    path: &Path,
    share: impl FnOnce(usize) -> Range<usize>,
) -> Result<(Particles, SnapshotMeta, Range<usize>), IoError> {
    let corrupt = |detail: String| IoError::Corrupt { file: path.to_path_buf(), detail };
    let file = File::open_streaming(path).map_err(|e| corrupt(format!("cannot open as HDF5: {e}")))?;
    let mut out = decode_share(&file, share).map_err(corrupt)?;
    out.1.source = format!("HDF5 {}", path.display());
    Ok(out)
}

fn decode(file: &File) -> Result<(Particles, SnapshotMeta), String> {
    decode_share(file, |n| 0..n).map(|(p, meta, _)| (p, meta))
}

/// The rows of a dataset of `n` particles × `width` values to read for particles `lo..hi`:
/// (first row, rows). Checks the dataset's size; a flat (n·width) dataset is read in flat rows.
fn rows_of(ds: &hdf5_pure::Dataset, n: usize, width: usize, (lo, hi): (usize, usize)) -> Result<(u64, u64), String> {
    let shape = ds.shape().map_err(|e| e.to_string())?;
    let total: u64 = shape.iter().product();
    if total != (n * width) as u64 {
        return Err(format!("has {total} values, expected {} for {n} particles", n * width));
    }
    let per_row = if shape.first() == Some(&(n as u64)) { 1 } else { width };
    Ok(((lo * per_row) as u64, ((hi - lo) * per_row) as u64))
}

fn decode_share(
    file: &File,
    share: impl FnOnce(usize) -> Range<usize>,
) -> Result<(Particles, SnapshotMeta, Range<usize>), String> {
    let hdr = file.group("Header").map_err(|e| format!("no /Header group ({e}): not a GADGET-layout snapshot"))?;
    let ha = hdr.attrs().map_err(|e| format!("/Header attributes unreadable: {e}"))?;
    let get = |k: &str| ha.get(k).and_then(attr_f64);
    let npart = ha.get("NumPart_ThisFile").and_then(attr_f64s).ok_or("/Header has no NumPart_ThisFile attribute")?;
    let mass_table = ha.get("MassTable").and_then(attr_f64s).unwrap_or_else(|| vec![0.0; 6]);
    let time = get("Time").unwrap_or(0.0);
    let redshift = get("Redshift").unwrap_or(0.0);
    let files = get("NumFilesPerSnapshot").unwrap_or(1.0);
    if files > 1.0 {
        return Err(format!("multi-file snapshot (NumFilesPerSnapshot = {files}) not supported yet"));
    }
    // Other writers lack our `Cosmological` flag: GADGET-4 keeps ComovingIntegrationOn in
    // /Parameters; otherwise a scale factor 0 < Time ≤ 1 consistent with Redshift and Ω0 > 0.
    let comoving_param = file
        .group("Parameters")
        .ok()
        .and_then(|g| g.attrs().ok())
        .and_then(|a| a.get("ComovingIntegrationOn").and_then(attr_f64));
    let cosmological = match (get("Cosmological"), comoving_param) {
        (Some(c), _) | (None, Some(c)) => c != 0.0,
        (None, None) => {
            let z_of_a = if time > 0.0 { 1.0 / time - 1.0 } else { f64::NAN };
            time > 0.0
                && time <= 1.0
                && (redshift - z_of_a).abs() <= 1e-4 * (1.0 + redshift)
                && (redshift > 0.0 || get("Omega0").unwrap_or(0.0) > 0.0)
        }
    };
    let units_attrs = file.group("Units").ok().and_then(|g| g.attrs().ok());
    let uget = |k: &str| units_attrs.as_ref().and_then(|a| a.get(k)).and_then(attr_f64);
    let units = match (uget("UnitLength_in_cm"), uget("UnitMass_in_g"), uget("UnitVelocity_in_cm_per_s")) {
        (Some(l), Some(m), Some(v)) => match uget("GravityConstantInternal") {
            Some(g) => UnitSystem { length_cm: l, mass_g: m, velocity_cm_s: v, g },
            None => UnitSystem::from_cgs(l, m, v),
        },
        _ => UnitSystem::from_cgs(cgs::KPC, 1e10 * cgs::M_SUN, 1e5),
    };
    let hub_raw = get("HubbleParam").unwrap_or(1.0);
    let hub = if cosmological && hub_raw > 0.0 { hub_raw } else { 1.0 };
    let a = if cosmological { time } else { 1.0 };
    let params = file
        .group("Parameters")
        .ok()
        .and_then(|g| g.attrs().ok())
        .and_then(|a| a.get("frozenflux_toml").and_then(|v| v.as_str().map(|s| s.trim().to_string())))
        .unwrap_or_default();
    let kernel = ha.get("Kernel").and_then(|v| v.as_str().map(str::to_string)).unwrap_or_else(|| "cubic-spline".into());
    let dim = get("Dimension").map(|d| d as usize).filter(|d| (1..=3).contains(d)).unwrap_or(3);

    let mut p = Particles::new(dim);
    let mut dm_extra = false;
    let types = npart.len().min(6);
    let range = share(npart[..types].iter().map(|&n| n as usize).sum());
    let mut offset = 0;
    for t in 0..types {
        let n = npart[t] as usize;
        // this type's particles of the share: lo..hi of its n
        let (o, lo, hi) =
            (offset, range.start.clamp(offset, offset + n) - offset, range.end.clamp(offset, offset + n) - offset);
        offset += n;
        if n == 0 {
            continue;
        }
        let count = hi - lo;
        let kind = match t {
            0 => Kind::Gas,
            1 => Kind::DarkMatter,
            _ => {
                dm_extra |= t > 2;
                Kind::Boundary
            }
        };
        let gname = format!("PartType{t}");
        let g = file.group(&gname).map_err(|e| format!("NumPart_ThisFile[{t}] = {n} but /{gname} is missing ({e})"))?;
        let read = |name: &str, width: usize| -> Result<Option<Vec<f64>>, String> {
            let Ok(ds) = g.dataset(name) else { return Ok(None) };
            let (first, rows) = rows_of(&ds, n, width, (lo, hi)).map_err(|e| format!("/{gname}/{name} {e}"))?;
            let v = ds.read_f64_rows(first, rows).map_err(|e| format!("/{gname}/{name}: {e}"))?;
            if v.len() != count * width {
                return Err(format!("/{gname}/{name}: read {} values for {count} particles of {width}", v.len()));
            }
            // Convert stored → internal physical with the dataset's own scaling attributes when present.
            let attrs = ds.attrs().unwrap_or_default();
            let sa = attrs.get("a_scaling").and_then(attr_f64);
            let sh = attrs.get("h_scaling").and_then(attr_f64);
            let default = scalings(&units).get(name).copied();
            let (ea, eh) = match (sa, sh, default) {
                (Some(x), Some(y), _) => (x, y),
                (_, _, Some(s)) => (s.a, s.h),
                _ => (0.0, 0.0),
            };
            let f = a.powf(ea) * hub.powf(eh);
            Ok(Some(if f == 1.0 { v } else { v.into_iter().map(|x| x * f).collect() }))
        };
        let pos = read("Coordinates", 3)?.ok_or(format!("/{gname}/Coordinates missing"))?;
        let vel = read("Velocities", 3)?.unwrap_or_else(|| vec![0.0; 3 * count]);
        let ids: Vec<u64> = match g.dataset("ParticleIDs") {
            Ok(ds) => {
                let (first, rows) = rows_of(&ds, n, 1, (lo, hi)).map_err(|e| format!("/{gname}/ParticleIDs {e}"))?;
                ds.read_u64_rows(first, rows).map_err(|e| format!("/{gname}/ParticleIDs: {e}"))?
            }
            Err(_) => (lo..hi).map(|i| (o + i) as u64 + 1).collect(),
        };
        if ids.len() != count {
            return Err(format!("/{gname}/ParticleIDs: read {} values for {count} particles", ids.len()));
        }
        let masses = match read("Masses", 1)? {
            Some(m) => m,
            None => {
                let mass = mass_table.get(t).copied().unwrap_or(0.0) / hub;
                if mass <= 0.0 {
                    return Err(format!("/{gname} has no Masses dataset and MassTable[{t}] is {mass}"));
                }
                vec![mass; count]
            }
        };
        let start = p.len();
        for i in 0..count {
            p.push(
                kind,
                ids[i],
                masses[i],
                [pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]],
                [vel[3 * i], vel[3 * i + 1], vel[3 * i + 2]],
            );
        }
        if kind == Kind::Gas {
            let gas = &mut p.gas;
            if let Some(u) = read("InternalEnergy", 1)? {
                gas.u[start..start + count].copy_from_slice(&u);
            }
            if let Some(r) = read("Density", 1)? {
                gas.rho[start..start + count].copy_from_slice(&r);
            }
            if let Some(h) = read("SmoothingLength", 1)? {
                for i in 0..count {
                    gas.h[start + i] = 0.5 * h[i];
                }
            }
            if let Some(b) = read("MagneticField", 3)? {
                let bg = units.magnetic_gauss();
                for i in 0..count {
                    gas.b[start + i] = [b[3 * i] / bg, b[3 * i + 1] / bg, b[3 * i + 2] / bg];
                }
            }
            if let Some(d) = read("DivergenceOfMagneticField", 1)? {
                let f = units.length_cm / units.magnetic_gauss();
                for i in 0..count {
                    gas.div_b[start + i] = d[i] * f;
                }
            }
        }
    }
    if dm_extra {
        log::warn!("particle types 3-5 were read as boundary (collisionless) particles");
    }
    let meta = SnapshotMeta {
        time,
        redshift,
        cosmological,
        hubble: hub,
        omega_m: get("Omega0").unwrap_or(0.0),
        omega_lambda: get("OmegaLambda").unwrap_or(0.0),
        box_size: get("BoxSize").unwrap_or(0.0),
        units,
        kernel,
        params,
        source: "HDF5".into(),
    };
    Ok((p, meta, range))
}

/// Whether a snapshot file contains a magnetic field for its gas.
pub fn has_magnetic_field(path: &Path) -> bool {
    File::open_streaming(path).ok().and_then(|f| f.dataset("PartType0/MagneticField").ok()).is_some()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn sample(cosmo: bool) -> (Particles, SnapshotMeta) {
        let mut p = Particles::new(3);
        for i in 0..5u64 {
            let x = i as f64;
            p.push(Kind::Gas, i + 1, 0.1 + x, [x, 2.0 * x + 0.3, -x], [1.0, x, 0.5]);
        }
        for i in 0..3u64 {
            p.push(Kind::DarkMatter, 100 + i, 2.0, [i as f64 * 1.7, 0.0, 1.0], [0.0, -3.0, 1.0]);
        }
        p.push(Kind::Boundary, 999, 50.0, [10.0, 10.0, 10.0], [0.0; 3]);
        for i in 0..5 {
            p.gas.u[i] = 0.5 + i as f64;
            p.gas.rho[i] = 1.5 * (i + 1) as f64;
            p.gas.h[i] = 0.25 * (i + 1) as f64;
            p.gas.b[i] = [1e-3 * i as f64, -2e-3, 3e-4];
            p.gas.div_b[i] = 1e-6 * i as f64;
        }
        let meta = if cosmo {
            SnapshotMeta {
                time: 0.5,
                redshift: 1.0,
                cosmological: true,
                hubble: 0.5,
                omega_m: 1.0,
                omega_lambda: 0.0,
                box_size: 100.0,
                ..SnapshotMeta::default()
            }
        } else {
            SnapshotMeta { time: 0.2, units: UnitSystem::dimensionless(), ..SnapshotMeta::default() }
        };
        (p, meta)
    }

    /// A share of a snapshot on disk, read by rows of each dataset from a streamed file, is the
    /// whole read's particles of that range bit for bit, for cuts inside and across the types,
    /// empty ones included; and a dataset of the wrong size is an error for any share.
    #[test]
    fn shares_read_from_disk_are_the_whole_read_in_pieces() {
        let dir = tempfile::tempdir().unwrap();
        for cosmo in [false, true] {
            let (p, meta) = sample(cosmo);
            let path = dir.path().join(format!("s{cosmo}.hdf5"));
            write_snapshot(&path, &p, &meta).unwrap();
            let (whole, wmeta) = read_snapshot(&path).unwrap();
            let n = whole.len();
            for cut in [vec![0, n], vec![0, 3, n], vec![0, 5, 5, 8, n], vec![0, 2, 7, n], vec![0, 0, n]] {
                for w in cut.windows(2) {
                    let (q, m, r) = read_snapshot_share(&path, |total| {
                        assert_eq!(total, n);
                        w[0]..w[1]
                    })
                    .unwrap();
                    let mut want = whole.clone();
                    want.keep_range(w[0]..w[1]);
                    assert_eq!((r, &m), (w[0]..w[1], &wmeta));
                    assert_eq!(q, want, "cosmo {cosmo}: particles {w:?}");
                }
            }
        }
        // a file whose PartType0 holds 3 positions for 2 particles: refused for every share
        let mut fb = FileBuilder::new();
        let mut header = fb.create_group("Header");
        header.set_attr("NumPart_ThisFile", AttrValue::U32Array(vec![2, 0, 0, 0, 0, 0]));
        header.set_attr("MassTable", AttrValue::F64Array(vec![1.0; 6]));
        fb.add_group(header.finish());
        let mut g = fb.create_group("PartType0");
        g.create_dataset("Coordinates").with_f64_data(&[0.0; 9]).with_shape(&[3, 3]);
        fb.add_group(g.finish());
        let path = dir.path().join("bad.hdf5");
        std::fs::write(&path, fb.finish().unwrap()).unwrap();
        for share in [0..0, 0..1, 1..2, 0..2] {
            let err = read_snapshot_share(&path, |_| share.clone()).unwrap_err().to_string();
            assert!(err.contains("/PartType0/Coordinates has 9 values, expected 6 for 2 particles"), "{err}");
        }
    }

    #[test]
    fn round_trip_is_bit_exact_without_scalings() {
        let (p, meta) = sample(false);
        let bytes = encode(&p, &meta).unwrap();
        let (q, m2) = decode(&File::from_bytes(bytes).unwrap()).unwrap();
        assert_eq!(p, q);
        assert_eq!(m2.time, 0.2);
        assert_eq!(m2.units, meta.units);
        assert!(!m2.cosmological);
    }

    #[test]
    fn cosmological_round_trip_within_rounding_and_rewrite_identical() {
        let (p, meta) = sample(true);
        let bytes = encode(&p, &meta).unwrap();
        let (q, m2) = decode(&File::from_bytes(bytes.clone()).unwrap()).unwrap();
        assert!(m2.cosmological);
        assert_eq!(m2.hubble, 0.5);
        for i in 0..p.len() {
            for c in 0..3 {
                let (x, y) = (p.pos[i][c], q.pos[i][c]);
                assert!((x - y).abs() <= 1e-14 * x.abs().max(1.0), "{x} {y}");
            }
            assert!((p.mass[i] - q.mass[i]).abs() <= 1e-14 * p.mass[i]);
        }
        assert_eq!(p.id, q.id);
        // Stored datasets: coordinates are comoving kpc/h.
        let f = File::from_bytes(bytes).unwrap();
        let c = f.dataset("PartType0/Coordinates").unwrap().read_f64().unwrap();
        assert!((c[3] - 1.0 / 0.5 * 0.5).abs() < 1e-12); // x=1 kpc physical, a=0.5, h=0.5 → 1/a*h = 1
        let attrs = f.dataset("PartType0/Density").unwrap().attrs().unwrap();
        assert_eq!(attr_f64(&attrs["a_scaling"]), Some(-3.0));
        assert_eq!(attr_f64(&attrs["h_scaling"]), Some(2.0));
    }

    #[test]
    fn smoothing_length_is_support_radius() {
        let (p, meta) = sample(false);
        let f = File::from_bytes(encode(&p, &meta).unwrap()).unwrap();
        let h = f.dataset("PartType0/SmoothingLength").unwrap().read_f64().unwrap();
        assert_eq!(h[0], 2.0 * p.gas.h[0]);
    }
}
