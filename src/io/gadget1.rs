//! Reader for GADGET-2 "format 1" (and labelled format 2) unformatted binary snapshots / ICs.
//!
//! A file is a sequence of Fortran records `u32 n | n bytes | u32 n`. The 256-byte header comes
//! first, then POS, VEL, ID, MASS (only for types whose MassTable entry is 0), U (gas), and in
//! snapshots RHO, HSML. Both byte orders are read (detected from the first marker), single or
//! double precision floats and 32/64-bit ids (detected from the block sizes). Every size is checked
//! against the header counts and the file length *before* anything is allocated, so a corrupt
//! count can never trigger a huge allocation.
//!
//! GADGET format-1 files carry no units: GADGET's defaults (kpc/h, 10¹⁰ M☉/h, km/s) are assumed.
//! Cosmological files (a > 0, z > 0 in the header) store comoving positions and v/√a; they are
//! converted to physical positions and peculiar velocities with the header's HubbleParam (taken
//! as 1, with a warning, when it is 0 as in GADGET-2's example ICs).

use super::{IoError, SnapshotMeta};
use crate::particles::{Kind, Particles};
use crate::units::UnitSystem;
use std::borrow::Cow;
use std::ops::Range;
use std::path::Path;

/// The 256-byte GADGET header.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Header {
    /// Particles of each type in this file.
    pub npart: [u32; 6],
    /// Fixed mass per type (0: read from the MASS block).
    pub mass: [f64; 6],
    /// Time or scale factor.
    pub time: f64,
    /// Redshift.
    pub redshift: f64,
    /// Star-formation flag.
    pub flag_sfr: i32,
    /// Feedback flag.
    pub flag_feedback: i32,
    /// Totals over all files (low words).
    pub npart_total: [u32; 6],
    /// Cooling flag.
    pub flag_cooling: i32,
    /// Files per snapshot.
    pub num_files: i32,
    /// Box side.
    pub box_size: f64,
    /// Ω0.
    pub omega0: f64,
    /// ΩΛ.
    pub omega_lambda: f64,
    /// HubbleParam.
    pub hubble: f64,
    /// Stellar-age flag.
    pub flag_stellarage: i32,
    /// Metals flag.
    pub flag_metals: i32,
    /// Totals, high words.
    pub npart_total_hw: [u32; 6],
    /// U block holds entropy instead of u.
    pub flag_entropy_instead_u: i32,
}

/// True when the first four bytes are a record marker of 256 (format 1) or 8 (format 2) in either byte order.
pub fn looks_like_gadget(first4: &[u8]) -> bool {
    let b: [u8; 4] = match first4.try_into() {
        Ok(b) => b,
        Err(_) => return false,
    };
    [256, 8].contains(&u32::from_le_bytes(b)) || [256, 8].contains(&u32::from_be_bytes(b))
}

/// One N-byte word of the file in big-endian order (reversed when the file is little-endian).
fn word<const N: usize>(bytes: &[u8], big: bool) -> [u8; N] {
    let mut w: [u8; N] = bytes.try_into().expect("word width checked by the caller");
    if !big {
        w.reverse();
    }
    w
}

/// Where a file's bytes come from: held in memory, or read from disk piece by piece (so that a
/// rank reading its share of a file reads only that share's bytes).
trait Bytes {
    fn len(&self) -> usize;
    /// The bytes `r` (inside `0..len()`, which the callers check first).
    fn get(&self, r: Range<usize>) -> Result<Cow<'_, [u8]>, String>;
}

impl Bytes for [u8] {
    fn len(&self) -> usize {
        <[u8]>::len(self)
    }
    fn get(&self, r: Range<usize>) -> Result<Cow<'_, [u8]>, String> {
        Ok(Cow::Borrowed(&self[r]))
    }
}

/// A file on disk, read at offsets.
struct FileBytes {
    file: std::fs::File,
    len: usize,
}

impl Bytes for FileBytes {
    fn len(&self) -> usize {
        self.len
    }
    fn get(&self, r: Range<usize>) -> Result<Cow<'_, [u8]>, String> {
        use std::os::unix::fs::FileExt;
        let mut buf = vec![0u8; r.len()];
        self.file.read_exact_at(&mut buf, r.start as u64).map_err(|e| format!("reading bytes {r:?}: {e}"))?;
        Ok(Cow::Owned(buf))
    }
}

/// The Fortran records of a file, in turn; each is checked (both markers present and equal,
/// the payload inside the file) and given as the byte range of its payload.
struct Records<'a, B: Bytes + ?Sized> {
    data: &'a B,
    pos: usize,
    big: bool,
    labelled: bool,
    index: usize,
}

impl<B: Bytes + ?Sized> Records<'_, B> {
    fn u32_at(&self, at: usize) -> Result<u32, String> {
        Ok(u32::from_be_bytes(word(&self.data.get(at..at + 4)?, self.big)))
    }

    fn at_end(&self) -> bool {
        self.pos >= self.data.len()
    }

    /// Next record's payload, checked: both markers present and equal, payload inside the file.
    fn next(&mut self, what: &str) -> Result<Range<usize>, String> {
        if self.labelled {
            let label = self.raw(&format!("label of {what}"))?;
            if label.len() != 8 {
                return Err(format!("format-2 label record before {what} has {} bytes, expected 8", label.len()));
            }
        }
        self.raw(what)
    }

    fn raw(&mut self, what: &str) -> Result<Range<usize>, String> {
        self.index += 1;
        let start = self.pos;
        if start + 4 > self.data.len() {
            return Err(format!("truncated: record {} ({what}) missing at byte {start}", self.index));
        }
        let n = self.u32_at(start)? as usize;
        let end = start.checked_add(8).and_then(|s| s.checked_add(n));
        match end {
            Some(e) if e <= self.data.len() => {}
            _ => {
                return Err(format!(
                    "truncated: record {} ({what}) at byte {start} declares {n} bytes but only {} remain",
                    self.index,
                    self.data.len().saturating_sub(start + 8)
                ))
            }
        }
        let trailer = self.u32_at(start + 4 + n)? as usize;
        if trailer != n {
            return Err(format!(
                "record {} ({what}) at byte {start}: leading marker {n} and trailing marker {trailer} differ",
                self.index
            ));
        }
        self.pos = start + 8 + n;
        Ok(start + 4..start + 4 + n)
    }

    /// The bytes of the values `values` of `block`, which holds `count` values of 4 or 8 bytes
    /// (told by its size: else an error naming the block `what`, its `noun` and the two kinds
    /// `kinds`), read from the file alone; with the width.
    fn values(
        &self,
        block: Range<usize>,
        count: usize,
        values: Range<usize>,
        (what, noun, kinds): (&str, &str, [&str; 2]),
    ) -> Result<(usize, Cow<'_, [u8]>), String> {
        let w = width(block.len(), count).ok_or_else(|| {
            let (len, [four, eight]) = (block.len(), kinds);
            format!("{what} block has {len} bytes; {count} {noun} need {} {four} or {} {eight}", 4 * count, 8 * count)
        })?;
        Ok((w, self.data.get(block.start + w * values.start..block.start + w * values.end)?))
    }

    /// The values `values` of a float block of `count` values (single or double precision,
    /// told by the block's size), read from the file alone.
    fn floats(&self, block: Range<usize>, count: usize, what: &str, values: Range<usize>) -> Result<Vec<f64>, String> {
        let (w, bytes) = self.values(block, count, values, (what, "values", ["(float)", "(double)"]))?;
        Ok(match w {
            4 => bytes.chunks_exact(4).map(|c| f32::from_be_bytes(word(c, self.big)) as f64).collect(),
            _ => bytes.chunks_exact(8).map(|c| f64::from_be_bytes(word(c, self.big))).collect(),
        })
    }

    /// The ids `values` of the ID block of `count` ids (32 or 64 bits, told by its size).
    fn ids(&self, block: Range<usize>, count: usize, values: Range<usize>) -> Result<Vec<u64>, String> {
        let (w, bytes) = self.values(block, count, values, ("ID", "ids", ["(32-bit)", "(64-bit)"]))?;
        Ok(match w {
            4 => bytes.chunks_exact(4).map(|c| u32::from_be_bytes(word(c, self.big)) as u64).collect(),
            _ => bytes.chunks_exact(8).map(|c| u64::from_be_bytes(word(c, self.big))).collect(),
        })
    }
}

/// The bytes per value of a block of `len` bytes holding `count` values: 4 or 8 (None: neither).
fn width(len: usize, count: usize) -> Option<usize> {
    [4, 8].into_iter().find(|w| len == w * count)
}

/// Parse the 256-byte header payload.
pub fn parse_header(b: &[u8], big: bool) -> Result<Header, String> {
    if b.len() != 256 {
        return Err(format!("header record has {} bytes, expected 256", b.len()));
    }
    let u = |o: usize| u32::from_be_bytes(word(&b[o..o + 4], big));
    let d = |o: usize| f64::from_be_bytes(word(&b[o..o + 8], big));
    let arr_u = |o: usize| std::array::from_fn(|k| u(o + 4 * k));
    Ok(Header {
        npart: arr_u(0),
        mass: std::array::from_fn(|k| d(24 + 8 * k)),
        time: d(72),
        redshift: d(80),
        flag_sfr: u(88) as i32,
        flag_feedback: u(92) as i32,
        npart_total: arr_u(96),
        flag_cooling: u(120) as i32,
        num_files: u(124) as i32,
        box_size: d(128),
        omega0: d(136),
        omega_lambda: d(144),
        hubble: d(152),
        flag_stellarage: u(160) as i32,
        flag_metals: u(164) as i32,
        npart_total_hw: arr_u(168),
        flag_entropy_instead_u: u(192) as i32,
    })
}

/// Read a GADGET format-1/2 file from disk.
pub fn read(path: &Path) -> Result<(Particles, SnapshotMeta), IoError> {
    read_share(path, |n| 0..n).map(|(p, meta, _)| (p, meta))
}

/// Read the particles `share(n)` of a GADGET format-1/2 file of `n` particles (in the file's
/// order: gas, then the other types in turn, which is the order of a read of the whole file),
/// and the range read. Only the header, the record markers and the share's bytes are read, so
/// a rank reading its share holds its share alone. The whole file is checked as [`read`]
/// checks it.
pub fn read_share(
    path: &Path,
    share: impl FnOnce(usize) -> Range<usize>,
) -> Result<(Particles, SnapshotMeta, Range<usize>), IoError> {
    let os = |source| IoError::Os { file: path.to_path_buf(), source };
    let file = std::fs::File::open(path).map_err(os)?;
    let len = file.metadata().map_err(os)?.len() as usize;
    let (p, mut meta, _, range) = parse_share(&FileBytes { file, len }, share)
        .map_err(|detail| IoError::Corrupt { file: path.to_path_buf(), detail })?;
    meta.source = format!("GADGET binary {}", path.display());
    Ok((p, meta, range))
}

/// Parse a whole GADGET binary file held in memory; also returns the raw header.
pub fn parse(data: &[u8]) -> Result<(Particles, SnapshotMeta, Header), String> {
    parse_share(data, |n| 0..n).map(|(p, meta, header, _)| (p, meta, header))
}

/// The blocks of a GADGET file after its header, as byte ranges of their payloads.
struct Blocks {
    pos: Range<usize>,
    vel: Range<usize>,
    id: Range<usize>,
    mass: Option<Range<usize>>,
    u: Option<Range<usize>>,
    rho: Option<Range<usize>>,
    hsml: Option<Range<usize>>,
}

/// [`parse`] of the particles `share(n)` of a file of `n` particles: the particles, the
/// metadata, the header and the range.
fn parse_share<B: Bytes + ?Sized>(
    data: &B,
    share: impl FnOnce(usize) -> Range<usize>,
) -> Result<(Particles, SnapshotMeta, Header, Range<usize>), String> {
    if data.len() < 4 || !looks_like_gadget(&data.get(0..4)?) {
        return Err("first record marker is neither 256 (format 1) nor 8 (format 2)".into());
    }
    let first: [u8; 4] = data.get(0..4)?[..].try_into().expect("4");
    let le = u32::from_le_bytes(first);
    let big = !(le == 256 || le == 8);
    let marker = if big { u32::from_be_bytes(first) } else { le };
    let mut rec = Records { data, pos: 0, big, labelled: marker == 8, index: 0 };
    let header = parse_header(&data.get(rec.next("header")?)?, big)?;
    if header.num_files > 1 {
        return Err(format!(
            "multi-file snapshots (num_files = {}) are not supported; concatenate the parts",
            header.num_files
        ));
    }
    let n: usize = header.npart.iter().map(|&x| x as usize).sum();
    // Every particle needs at least 28 bytes (pos, vel, id in single precision): a count the file
    // cannot hold is corrupt, and is refused before anything is allocated.
    if n.saturating_mul(28) > data.len() {
        return Err(format!(
            "truncated or corrupt: header claims {n} particles, more than the {} bytes of the file can hold",
            data.len()
        ));
    }
    let ngas = header.npart[0] as usize;
    let n_mass: usize = (0..6).filter(|&t| header.mass[t] == 0.0).map(|t| header.npart[t] as usize).sum();
    let (pos, vel, id) = (rec.next("POS")?, rec.next("VEL")?, rec.next("ID")?);
    let mass = if n_mass > 0 { Some(rec.next("MASS")?) } else { None };
    let u = if ngas > 0 { Some(rec.next("U")?) } else { None };
    // RHO and HSML (snapshots) are read when their sizes fit
    let fits = |b: &Range<usize>| width(b.len(), ngas).is_some();
    let rho = if ngas > 0 && !rec.at_end() { Some(rec.next("RHO")?).filter(fits) } else { None };
    let hsml = if rho.is_some() && !rec.at_end() { Some(rec.next("HSML")?).filter(fits) } else { None };
    let blocks = Blocks { pos, vel, id, mass, u, rho, hsml };
    let range = share(n);
    assert!(range.start <= range.end && range.end <= n, "share {range:?} of {n} particles");
    let p = particles_of(&rec, &header, &blocks, range.clone())?;
    Ok((p, meta_of(&header), header, range))
}

/// The particles `range` of the file, converted to physical units (module docs).
fn particles_of<B: Bytes + ?Sized>(
    rec: &Records<'_, B>,
    header: &Header,
    b: &Blocks,
    range: Range<usize>,
) -> Result<Particles, String> {
    let n: usize = header.npart.iter().map(|&x| x as usize).sum();
    let ngas = header.npart[0] as usize;
    let gas = range.start.min(ngas)..range.end.min(ngas);
    let pos = rec.floats(b.pos.clone(), 3 * n, "POS", 3 * range.start..3 * range.end)?;
    let vel = rec.floats(b.vel.clone(), 3 * n, "VEL", 3 * range.start..3 * range.end)?;
    let id = rec.ids(b.id.clone(), n, range.clone())?;
    // the MASS block holds the particles of the types without a MassTable entry, in turn
    let type_start: Vec<usize> = (0..=6).map(|t| header.npart[..t].iter().map(|&x| x as usize).sum()).collect();
    let in_mass_block = |k: usize| -> usize {
        (0..6)
            .filter(|&t| header.mass[t] == 0.0)
            .map(|t| k.clamp(type_start[t], type_start[t + 1]) - type_start[t])
            .sum()
    };
    let (km0, km1) = (in_mass_block(range.start), in_mass_block(range.end));
    let n_mass = in_mass_block(n);
    let masses = match &b.mass {
        Some(m) => rec.floats(m.clone(), n_mass, "MASS", km0..km1)?,
        None => Vec::new(),
    };
    let gas_block = |blk: &Option<Range<usize>>, what| match blk {
        Some(blk) => rec.floats(blk.clone(), ngas, what, gas.clone()).map(Some),
        None => Ok(None),
    };
    let (u, rho, hsml) =
        (gas_block(&b.u, "U")?.unwrap_or_default(), gas_block(&b.rho, "RHO")?, gas_block(&b.hsml, "HSML")?);

    let (a, hub) = frame_of(header);
    let (lscale, vscale, mscale) = (a / hub, a.sqrt(), 1.0 / hub);
    let mut p = Particles::new(3);
    p.reserve(range.len());
    let mut km = 0usize; // running index into this share's MASS values
    for t in 0..6 {
        let kind = match t {
            0 => Kind::Gas,
            1 => Kind::DarkMatter,
            _ => Kind::Boundary,
        };
        for k in type_start[t].max(range.start)..type_start[t + 1].min(range.end) {
            let m = if header.mass[t] == 0.0 {
                km += 1;
                masses[km - 1]
            } else {
                header.mass[t]
            };
            let j = k - range.start;
            let x = [pos[3 * j] * lscale, pos[3 * j + 1] * lscale, pos[3 * j + 2] * lscale];
            let v = [vel[3 * j] * vscale, vel[3 * j + 1] * vscale, vel[3 * j + 2] * vscale];
            p.push(kind, id[j], m * mscale, x, v);
            if t == 0 {
                p.gas.u[j] = u[j];
                if let Some(r) = &rho {
                    p.gas.rho[j] = r[j] * hub * hub / (a * a * a);
                }
                if let Some(hs) = &hsml {
                    // GADGET's HSML is the kernel support radius; ours is half of it.
                    p.gas.h[j] = 0.5 * hs[j] * lscale;
                }
            }
        }
    }
    Ok(p)
}

/// The header's scale factor (1 outside cosmological files) and Hubble parameter (1 when 0).
fn frame_of(header: &Header) -> (f64, f64) {
    let cosmological = header.time > 0.0 && header.redshift > 0.0;
    let a = if cosmological { header.time } else { 1.0 };
    (a, if header.hubble > 0.0 { header.hubble } else { 1.0 })
}

/// The metadata of a file with `header`, warning about what the header leaves unsaid.
fn meta_of(header: &Header) -> SnapshotMeta {
    let cosmological = header.time > 0.0 && header.redshift > 0.0;
    let (a, hub) = frame_of(header);
    if cosmological && header.hubble <= 0.0 {
        log::warn!(
            "HubbleParam is 0 in the GADGET header: taking h = 1, so lengths and masses stay in the file's h-units"
        );
    }
    if header.flag_entropy_instead_u != 0 {
        log::warn!("the U block holds entropy A, not u (flag_entropy_instead_u = 1); it is kept as read");
    }
    SnapshotMeta {
        time: if cosmological { a } else { header.time },
        redshift: if cosmological { header.redshift } else { 0.0 },
        cosmological,
        hubble: hub,
        omega_m: header.omega0,
        omega_lambda: header.omega_lambda,
        box_size: header.box_size,
        units: UnitSystem::cluster(),
        kernel: "cubic-spline".into(),
        params: String::new(),
        source: "GADGET binary".into(),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Build a little-endian format-1 file: 2 gas (per-particle masses) + 1 DM (MassTable).
    pub(crate) fn tiny_file(big: bool) -> Vec<u8> {
        let mut out = Vec::new();
        let put_u32 = |o: &mut Vec<u8>, v: u32| o.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
        let rec = |o: &mut Vec<u8>, payload: &[u8]| {
            put_u32(o, payload.len() as u32);
            o.extend_from_slice(payload);
            put_u32(o, payload.len() as u32);
        };
        let f32s = |v: &[f32]| -> Vec<u8> {
            v.iter().flat_map(|x| if big { x.to_be_bytes() } else { x.to_le_bytes() }).collect()
        };
        let mut h = vec![0u8; 256];
        let w32 = |h: &mut Vec<u8>, o: usize, v: u32| {
            h[o..o + 4].copy_from_slice(&if big { v.to_be_bytes() } else { v.to_le_bytes() })
        };
        w32(&mut h, 0, 2);
        w32(&mut h, 4, 1);
        let dm_mass = if big { 5.0f64.to_be_bytes() } else { 5.0f64.to_le_bytes() };
        h[32..40].copy_from_slice(&dm_mass);
        rec(&mut out, &h);
        rec(&mut out, &f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0, 0.0]));
        rec(&mut out, &f32s(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]));
        let idb: Vec<u8> =
            [7u32, 8, 9].iter().flat_map(|x| if big { x.to_be_bytes() } else { x.to_le_bytes() }).collect();
        rec(&mut out, &idb);
        rec(&mut out, &f32s(&[0.25, 0.75]));
        rec(&mut out, &f32s(&[0.05, 0.1]));
        out
    }

    #[test]
    fn reads_both_byte_orders() {
        for big in [false, true] {
            let (p, meta, h) = parse(&tiny_file(big)).unwrap();
            assert_eq!(h.npart[..2], [2, 1]);
            assert_eq!(p.count(Kind::Gas), 2);
            assert_eq!(p.count(Kind::DarkMatter), 1);
            assert_eq!(p.mass, vec![0.25, 0.75, 5.0]);
            assert_eq!(p.id, vec![7, 8, 9]);
            assert_eq!(p.pos[2], [0.0, 2.0, 0.0]);
            assert_eq!(p.vel[0], [0.5, 0.0, 0.0]);
            assert!((p.gas.u[1] - 0.1).abs() < 1e-7);
            assert!(!meta.cosmological);
        }
    }

    /// Every share of a file, read from disk, holds the particles of the whole read in that
    /// range, bit for bit (per-particle and MassTable masses, gas and the rest), and the shares
    /// of the GADGET-2 example ICs put together are the whole file.
    #[test]
    fn shares_read_from_disk_are_the_whole_read_in_pieces() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tiny.dat");
        let mut files = vec![path.clone()];
        std::fs::write(&path, tiny_file(false)).unwrap();
        let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/gadget2-examples/ICs");
        files.extend(["gassphere_littleendian.dat", "lcdm_gas_littleendian.dat"].map(|f| examples.join(f)));
        for file in files {
            let (whole, meta) = read(&file).unwrap();
            let n = whole.len();
            for cut in [vec![0, n], vec![0, 1, n], vec![0, n / 3, n / 3, 2 * n / 3 + 1, n]] {
                let mut joined = Particles::new(3);
                for w in cut.windows(2) {
                    let (p, m, r) = read_share(&file, |total| {
                        assert_eq!(total, n);
                        w[0]..w[1]
                    })
                    .unwrap();
                    assert_eq!((r, &m), (w[0]..w[1], &meta));
                    let mut want = whole.clone();
                    want.keep_range(w[0]..w[1]);
                    assert_eq!(p, want, "{} particles {:?}", file.display(), w);
                    joined.kind.extend(&p.kind);
                }
                assert_eq!(joined.kind, whole.kind);
            }
        }
    }

    #[test]
    fn truncated_and_bad_markers_are_errors() {
        let f = tiny_file(false);
        for cut in [3, 100, 260, f.len() - 1] {
            let e = parse(&f[..cut]).unwrap_err();
            assert!(e.contains("truncated") || e.contains("marker"), "{cut}: {e}");
        }
        let mut bad = f.clone();
        bad[260] ^= 0x01; // trailing marker of the header record
        assert!(parse(&bad).unwrap_err().contains("differ"));
    }

    #[test]
    fn huge_counts_refused_before_allocation() {
        let mut f = tiny_file(false);
        f[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(parse(&f).unwrap_err().contains("more than"));
    }
}
