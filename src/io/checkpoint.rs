//! The checkpoint container: named columns of exact binary data (f64 bit patterns, integers,
//! text, nested records) in one file, so a restart restores every bit of the integrator's state.
//!
//! Layout (little-endian): the magic `FFCKPT01`, then a record, then an FNV-1a 64-bit hash of
//! everything before it. A record is a u64 entry count followed by entries `u32 name length,
//! name (UTF-8), u8 type, u64 length, payload`, where the type is 0 = f64 values, 1 = u64
//! values, 2 = bytes, 3 = UTF-8 text, 4 = a nested record (length = its byte size). The decoder
//! checks every length against the bytes that are left before allocating, so a corrupt or
//! truncated file gives an error, never a panic or a huge allocation.

use super::{atomic_write_here, IoError};
use crate::particles::{GasFields, Kind, Particles};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;

const MAGIC: &[u8; 8] = b"FFCKPT01";
/// Deepest nesting of records a file may have (the writers use two levels).
const MAX_DEPTH: usize = 8;

/// One named column. A record being written borrows the state's arrays (a checkpoint is the
/// whole state: a copy of it would add the state's size to the run's peak memory); a decoded one
/// owns them (`Column<'static>`).
#[derive(Debug, Clone, PartialEq)]
pub enum Column<'a> {
    /// Floating-point values, stored as their bit patterns.
    F64(Cow<'a, [f64]>),
    /// Unsigned integers.
    U64(Cow<'a, [u64]>),
    /// Bytes (small integers, flags).
    U8(Cow<'a, [u8]>),
    /// Text (e.g. JSON of small settings).
    Text(Cow<'a, str>),
    /// A nested record.
    Record(Record<'a>),
}

impl Column<'_> {
    fn tag(&self) -> u8 {
        match self {
            Column::F64(_) => 0,
            Column::U64(_) => 1,
            Column::U8(_) => 2,
            Column::Text(_) => 3,
            Column::Record(_) => 4,
        }
    }

    fn kind(&self) -> &'static str {
        ["f64 values", "u64 values", "bytes", "text", "a record"][self.tag() as usize]
    }
}

/// Named columns (see the module docs); names are unique, kept sorted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record<'a> {
    cols: BTreeMap<String, Column<'a>>,
}

/// Stored f64 bits compare equal only when identical (NaN payloads and −0 included).
fn f64_bits(v: &[f64]) -> impl Iterator<Item = u64> + '_ {
    v.iter().map(|x| x.to_bits())
}

impl<'a> Record<'a> {
    /// An empty record.
    pub fn new() -> Self {
        Self::default()
    }

    /// Store (or replace) a column.
    pub fn put(&mut self, name: &str, col: Column<'a>) {
        self.cols.insert(name.to_string(), col);
    }

    /// Store f64 values (a borrowed slice or an owned vector).
    pub fn put_f64s(&mut self, name: &str, v: impl Into<Cow<'a, [f64]>>) {
        self.put(name, Column::F64(v.into()));
    }

    /// Store one f64.
    pub fn put_f64(&mut self, name: &str, x: f64) {
        self.put_f64s(name, vec![x]);
    }

    /// Store 3-vectors, flattened (a borrowed slice or an owned vector).
    pub fn put_vec3s(&mut self, name: &str, v: impl Into<Cow<'a, [[f64; 3]]>>) {
        let flat = match v.into() {
            Cow::Borrowed(b) => Cow::Borrowed(b.as_flattened()),
            Cow::Owned(o) => Cow::Owned(o.into_flattened()),
        };
        self.put(name, Column::F64(flat));
    }

    /// Store u64 values (a borrowed slice or an owned vector).
    pub fn put_u64s(&mut self, name: &str, v: impl Into<Cow<'a, [u64]>>) {
        self.put(name, Column::U64(v.into()));
    }

    /// Store one u64.
    pub fn put_u64(&mut self, name: &str, x: u64) {
        self.put_u64s(name, vec![x]);
    }

    /// Store bytes (a borrowed slice or an owned vector).
    pub fn put_u8s(&mut self, name: &str, v: impl Into<Cow<'a, [u8]>>) {
        self.put(name, Column::U8(v.into()));
    }

    /// Store text.
    pub fn put_text(&mut self, name: &str, s: &str) {
        self.put(name, Column::Text(Cow::Owned(s.to_string())));
    }

    /// Store a nested record.
    pub fn put_record(&mut self, name: &str, r: Record<'a>) {
        self.put(name, Column::Record(r));
    }

    /// Whether a column exists.
    pub fn has(&self, name: &str) -> bool {
        self.cols.contains_key(name)
    }

    fn get(&self, name: &str) -> Result<&Column<'a>, String> {
        self.cols.get(name).ok_or_else(|| format!("checkpoint entry '{name}' is missing"))
    }

    fn wrong(name: &str, want: &str, got: &Column<'_>) -> String {
        format!("checkpoint entry '{name}' holds {}, expected {want}", got.kind())
    }

    /// f64 values of `name`; with `len = Some(n)` exactly n of them.
    pub fn f64s(&self, name: &str, len: Option<usize>) -> Result<&[f64], String> {
        match self.get(name)? {
            Column::F64(v) => check_len(name, v, len),
            c => Err(Self::wrong(name, "f64 values", c)),
        }
    }

    /// One f64.
    pub fn f64(&self, name: &str) -> Result<f64, String> {
        Ok(self.f64s(name, Some(1))?[0])
    }

    /// `len` 3-vectors.
    pub fn vec3s(&self, name: &str, len: usize) -> Result<Vec<[f64; 3]>, String> {
        let v = self.f64s(name, Some(3 * len))?;
        Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }

    /// u64 values; with `len = Some(n)` exactly n of them.
    pub fn u64s(&self, name: &str, len: Option<usize>) -> Result<&[u64], String> {
        match self.get(name)? {
            Column::U64(v) => check_len(name, v, len),
            c => Err(Self::wrong(name, "u64 values", c)),
        }
    }

    /// One u64.
    pub fn u64(&self, name: &str) -> Result<u64, String> {
        Ok(self.u64s(name, Some(1))?[0])
    }

    /// Bytes; with `len = Some(n)` exactly n of them.
    pub fn u8s(&self, name: &str, len: Option<usize>) -> Result<&[u8], String> {
        match self.get(name)? {
            Column::U8(v) => check_len(name, v, len),
            c => Err(Self::wrong(name, "bytes", c)),
        }
    }

    /// Text.
    pub fn text(&self, name: &str) -> Result<&str, String> {
        match self.get(name)? {
            Column::Text(s) => Ok(s),
            c => Err(Self::wrong(name, "text", c)),
        }
    }

    /// A nested record.
    pub fn record(&self, name: &str) -> Result<&Record<'a>, String> {
        match self.get(name)? {
            Column::Record(r) => Ok(r),
            c => Err(Self::wrong(name, "a record", c)),
        }
    }

    /// Bit-exact equality (f64 compared by bit pattern).
    pub fn bit_eq(&self, other: &Record<'_>) -> bool {
        self.cols.len() == other.cols.len()
            && self.cols.iter().zip(&other.cols).all(|((na, a), (nb, b))| {
                na == nb
                    && match (a, b) {
                        (Column::F64(x), Column::F64(y)) => x.len() == y.len() && f64_bits(x).eq(f64_bits(y)),
                        (Column::Record(x), Column::Record(y)) => x.bit_eq(y),
                        _ => a == b,
                    }
            })
    }

    /// Bytes of this record's encoding (without magic and hash): the length prefix a nested
    /// record needs, computed without encoding it.
    fn encoded_len(&self) -> usize {
        8 + self
            .cols
            .iter()
            .map(|(name, col)| {
                4 + name.len()
                    + 1
                    + 8
                    + match col {
                        Column::F64(v) => 8 * v.len(),
                        Column::U64(v) => 8 * v.len(),
                        Column::U8(v) => v.len(),
                        Column::Text(s) => s.len(),
                        Column::Record(r) => r.encoded_len(),
                    }
            })
            .sum::<usize>()
    }

    /// Stream the encoding to `out` without building it in memory (a checkpoint is the whole
    /// state: a byte copy of it would double the run's peak memory at every write).
    fn encode_to(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        out.write_all(&(self.cols.len() as u64).to_le_bytes())?;
        for (name, col) in &self.cols {
            out.write_all(&(name.len() as u32).to_le_bytes())?;
            out.write_all(name.as_bytes())?;
            out.write_all(&[col.tag()])?;
            match col {
                Column::F64(v) => put_words(out, v.len(), v.iter().map(|x| x.to_bits()))?,
                Column::U64(v) => put_words(out, v.len(), v.iter().copied())?,
                Column::U8(v) => put_bytes(out, v)?,
                Column::Text(s) => put_bytes(out, s.as_bytes())?,
                Column::Record(r) => {
                    out.write_all(&(r.encoded_len() as u64).to_le_bytes())?;
                    r.encode_to(out)?;
                }
            }
        }
        Ok(())
    }

    /// Stream the whole file (magic, record, hash) to `out`.
    fn write_file(&self, out: impl std::io::Write) -> std::io::Result<()> {
        use std::io::Write as _;
        let mut h = Hashing { inner: out, hash: FNV_OFFSET };
        h.write_all(MAGIC)?;
        self.encode_to(&mut h)?;
        let hash = h.hash;
        h.inner.write_all(&hash.to_le_bytes())?;
        h.inner.flush()
    }

    /// The file bytes (magic, record, hash).
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(MAGIC.len() + self.encoded_len() + 8);
        self.write_file(&mut out).expect("writing to memory cannot fail");
        out
    }

    /// Parse file bytes; every defect is an error naming what is wrong and where.
    pub fn decode(bytes: &[u8]) -> Result<Record<'static>, String> {
        if bytes.len() < MAGIC.len() + 8 + 8 || &bytes[..8] != MAGIC {
            return Err("not a frozenflux checkpoint (no FFCKPT01 header)".into());
        }
        let (body, hash) = bytes.split_at(bytes.len() - 8);
        if fnv1a(body).to_le_bytes() != hash {
            return Err("checkpoint hash mismatch: the file is truncated or damaged".into());
        }
        let mut r = Reader { b: &body[8..], at: 8 };
        let rec = r.record(0)?;
        if !r.b.is_empty() {
            return Err(format!("{} stray bytes after the record at byte {}", r.b.len(), r.at));
        }
        Ok(rec)
    }

    /// Write atomically (temporary file, fsync, rename); under MPI rank 0 writes, as every
    /// output ([`crate::io::atomic_write_with`]).
    pub fn write(&self, path: &Path) -> Result<(), IoError> {
        match crate::parallel::is_root() {
            true => self.write_here(path),
            false => Ok(()),
        }
    }

    /// [`Record::write`] on whichever rank calls it (each rank's own checkpoint of a cut run).
    pub fn write_here(&self, path: &Path) -> Result<(), IoError> {
        atomic_write_here(path, |f| self.write_file(std::io::BufWriter::with_capacity(1 << 20, f)))
            .map_err(|source| IoError::Os { file: path.to_path_buf(), source })
    }

    /// Read a checkpoint file.
    pub fn read(path: &Path) -> Result<Record<'static>, IoError> {
        let bytes = std::fs::read(path).map_err(|source| IoError::Os { file: path.to_path_buf(), source })?;
        Record::decode(&bytes).map_err(|detail| IoError::Corrupt { file: path.to_path_buf(), detail })
    }
}

/// `body` (the magic and a record's bytes) with its hash appended, as [`Record::decode`] expects:
/// for tools and tests that build or mutate checkpoint bytes by hand.
pub fn seal(mut body: Vec<u8>) -> Vec<u8> {
    let h = fnv1a(&body);
    body.extend_from_slice(&h.to_le_bytes());
    body
}

fn check_len<'a, T>(name: &str, v: &'a [T], len: Option<usize>) -> Result<&'a [T], String> {
    match len {
        Some(n) if v.len() != n => Err(format!("checkpoint entry '{name}' has {} values, expected {n}", v.len())),
        _ => Ok(v),
    }
}

fn put_words(out: &mut impl std::io::Write, n: usize, words: impl Iterator<Item = u64>) -> std::io::Result<()> {
    out.write_all(&(n as u64).to_le_bytes())?;
    for w in words {
        out.write_all(&w.to_le_bytes())?;
    }
    Ok(())
}

fn put_bytes(out: &mut impl std::io::Write, b: &[u8]) -> std::io::Result<()> {
    out.write_all(&(b.len() as u64).to_le_bytes())?;
    out.write_all(b)
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// One FNV-1a 64-bit step over `b` from hash `h`.
fn fnv1a_from(h: u64, b: &[u8]) -> u64 {
    b.iter().fold(h, |h, &x| (h ^ x as u64).wrapping_mul(0x0100_0000_01b3))
}

/// FNV-1a, 64 bit: detects truncation and damage (not an authenticity check).
fn fnv1a(b: &[u8]) -> u64 {
    fnv1a_from(FNV_OFFSET, b)
}

/// A writer that hashes what passes through it (FNV-1a), so a file is hashed as it streams.
struct Hashing<W> {
    inner: W,
    hash: u64,
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash = fnv1a_from(self.hash, &buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Bounds-checked cursor over the bytes of a record.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if n > self.b.len() {
            return Err(format!("{what} at byte {} needs {n} bytes, {} left", self.at, self.b.len()));
        }
        let (head, rest) = self.b.split_at(n);
        self.b = rest;
        self.at += n;
        Ok(head)
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }

    /// A length prefix of `unit`-byte items, refused if the file cannot hold them.
    fn len(&mut self, unit: usize, what: &str) -> Result<usize, String> {
        let n = self.u64(what)?;
        match usize::try_from(n).ok().and_then(|n| n.checked_mul(unit)) {
            Some(bytes) if bytes <= self.b.len() => Ok(n as usize),
            _ => Err(format!("{what} at byte {} claims {n} items, more than the file holds", self.at)),
        }
    }

    fn words(&mut self, what: &str) -> Result<Vec<u64>, String> {
        let n = self.len(8, what)?;
        let raw = self.take(8 * n, what)?;
        Ok(raw.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
    }

    fn record(&mut self, depth: usize) -> Result<Record<'static>, String> {
        if depth > MAX_DEPTH {
            return Err(format!("records nested deeper than {MAX_DEPTH} at byte {}", self.at));
        }
        // each entry takes at least 4 + 1 + 8 bytes
        let n = self.len(13, "entry count")?;
        let mut rec = Record::new();
        for _ in 0..n {
            let nlen = u32::from_le_bytes(self.take(4, "name length")?.try_into().expect("4 bytes")) as usize;
            let at = self.at;
            let name = std::str::from_utf8(self.take(nlen, "entry name")?)
                .map_err(|_| format!("entry name at byte {at} is not UTF-8"))?
                .to_string();
            let tag = self.take(1, "entry type")?[0];
            let col = match tag {
                0 => Column::F64(Cow::Owned(self.words(&name)?.into_iter().map(f64::from_bits).collect())),
                1 => Column::U64(Cow::Owned(self.words(&name)?)),
                2 => Column::U8(Cow::Owned(self.bytes(&name)?.to_vec())),
                3 => Column::Text(Cow::Owned(
                    String::from_utf8(self.bytes(&name)?.to_vec())
                        .map_err(|_| format!("entry '{name}' is not UTF-8"))?,
                )),
                4 => {
                    let inner = self.bytes(&name)?;
                    let mut r = Reader { b: inner, at: self.at - inner.len() };
                    let sub = r.record(depth + 1)?;
                    if !r.b.is_empty() {
                        return Err(format!("entry '{name}': {} stray bytes after its record", r.b.len()));
                    }
                    Column::Record(sub)
                }
                t => return Err(format!("entry '{name}' at byte {at} has unknown type {t} (0–4 allowed)")),
            };
            if rec.cols.insert(name.clone(), col).is_some() {
                return Err(format!("entry '{name}' appears twice"));
            }
        }
        Ok(rec)
    }

    fn bytes(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.len(1, what)?;
        self.take(n, what)
    }
}

/// Every field of a particle set, bit for bit.
pub fn particles_record(p: &Particles) -> Record<'_> {
    let g = &p.gas;
    let mut r = Record::new();
    r.put_u64("dim", p.dim as u64);
    r.put_u8s("kind", p.kind.iter().map(|k| *k as u8).collect::<Vec<_>>());
    r.put_u64s("id", &p.id);
    r.put_f64s("mass", &p.mass);
    r.put_vec3s("pos", &p.pos);
    r.put_vec3s("vel", &p.vel);
    r.put_vec3s("acc", &p.acc);
    r.put_f64s("pot", &p.pot);
    r.put_f64s("softening", &p.softening);
    for (name, v) in [
        ("gas.u", &g.u),
        ("gas.du_dt", &g.du_dt),
        ("gas.rho", &g.rho),
        ("gas.h", &g.h),
        ("gas.div_v", &g.div_v),
        ("gas.curl_v", &g.curl_v),
    ] {
        r.put_f64s(name, v);
    }
    // without the field columns (a field-free run) the record has none: see the restore
    if g.field_stored {
        r.put_f64s("gas.div_b", &g.div_b);
        r.put_f64s("gas.psi", &g.psi);
        r.put_vec3s("gas.b", &g.b);
        r.put_vec3s("gas.db_dt", &g.db_dt);
    }
    r
}

/// The particle set of [`particles_record`], checked for consistent lengths and kind order.
pub fn particles_from_record(r: &Record) -> Result<Particles, String> {
    let kind = r
        .u8s("kind", None)?
        .iter()
        .map(|&k| Kind::ALL.get(k as usize).copied().ok_or_else(|| format!("particle kind {k} (0–2 allowed)")))
        .collect::<Result<Vec<_>, _>>()?;
    let n = kind.len();
    let ng = kind.iter().filter(|k| **k == Kind::Gas).count();
    let g = |name: &str| r.f64s(name, Some(ng)).map(<[f64]>::to_vec);
    let field_stored = r.has("gas.b");
    let f = |name: &str| if field_stored { g(name) } else { Ok(Vec::new()) };
    let v3 = |name: &str| if field_stored { r.vec3s(name, ng) } else { Ok(Vec::new()) };
    let gas = GasFields {
        u: g("gas.u")?,
        du_dt: g("gas.du_dt")?,
        rho: g("gas.rho")?,
        h: g("gas.h")?,
        b: v3("gas.b")?,
        db_dt: v3("gas.db_dt")?,
        div_b: f("gas.div_b")?,
        div_v: g("gas.div_v")?,
        curl_v: g("gas.curl_v")?,
        psi: f("gas.psi")?,
        field_stored,
    };
    let p = Particles {
        dim: usize::try_from(r.u64("dim")?).map_err(|_| "dim out of range".to_string())?,
        kind,
        id: r.u64s("id", Some(n))?.to_vec(),
        mass: r.f64s("mass", Some(n))?.to_vec(),
        pos: r.vec3s("pos", n)?,
        vel: r.vec3s("vel", n)?,
        acc: r.vec3s("acc", n)?,
        pot: r.f64s("pot", Some(n))?.to_vec(),
        softening: r.f64s("softening", Some(n))?.to_vec(),
        gas,
    };
    if !p.kind.windows(2).all(|w| w[0] <= w[1]) {
        return Err("checkpoint particles are not ordered by kind (gas, dark matter, boundary)".into());
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Record<'static> {
        let mut r = Record::new();
        r.put_f64s("x", vec![1.0, -0.0, f64::NAN, f64::MIN_POSITIVE / 3.0, f64::INFINITY]);
        r.put_u64s("n", vec![0, u64::MAX]);
        r.put_u8s("b", vec![1, 2, 3]);
        r.put_text("t", "ψ = 0");
        let mut inner = Record::new();
        inner.put_vec3s("v", vec![[0.1, 0.2, 0.3]]);
        r.put_record("inner", inner);
        r
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let r = sample();
        let back = Record::decode(&r.encode()).unwrap();
        assert!(back.bit_eq(&r));
        assert_eq!(back.f64s("x", None).unwrap()[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(back.record("inner").unwrap().vec3s("v", 1).unwrap(), vec![[0.1, 0.2, 0.3]]);
    }

    #[test]
    fn truncation_and_damage_are_errors() {
        let bytes = sample().encode();
        for cut in [0, 7, 8, 20, bytes.len() - 1] {
            assert!(Record::decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        let mut bad = bytes.clone();
        bad[30] ^= 1;
        assert!(Record::decode(&bad).unwrap_err().contains("hash"));
    }

    #[test]
    fn wrong_types_and_lengths_are_named() {
        let r = sample();
        assert!(r.u64s("x", None).unwrap_err().contains("'x'"));
        assert!(r.f64s("x", Some(2)).unwrap_err().contains("expected 2"));
        assert!(r.f64("missing").unwrap_err().contains("missing"));
    }

    #[test]
    fn particles_round_trip() {
        let (p, _) = crate::io::snapshot::tests::sample(false);
        let q = particles_from_record(&Record::decode(&particles_record(&p).encode()).unwrap()).unwrap();
        assert_eq!(p, q);
        // a field-free set stores no field columns and comes back without them
        let mut p = p;
        p.gas.drop_field();
        let q = particles_from_record(&Record::decode(&particles_record(&p).encode()).unwrap()).unwrap();
        assert_eq!((&p, q.gas.field_stored), (&q, false));
    }
}
