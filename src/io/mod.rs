//! File formats: snapshots (HDF5, GADGET layout), GADGET format-1 reader, checkpoints.
//!
//! In memory, particles are always in *internal* units: physical positions and peculiar
//! velocities in the run's [`UnitSystem`], B in the internal Gaussian unit. The readers convert
//! from the file's conventions (comoving kpc/h, v/√a, …) and the writer converts back, so a
//! reader never needs to know how a file was made.
//!
//! Everything written goes to a temporary name in the same directory and is renamed into place
//! when complete ([`atomic_write`]), so an interrupted write never destroys an older file.

pub mod checkpoint;
pub mod gadget1;
pub mod info;
pub mod snapshot;

use crate::particles::Particles;
use crate::units::UnitSystem;
use std::path::{Path, PathBuf};

pub use snapshot::{read_snapshot, write_snapshot, write_stored, FrameMap, Stored};

/// What a snapshot says about itself besides the particles.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotMeta {
    /// Scale factor a in cosmological runs, time t (code units) otherwise.
    pub time: f64,
    /// Redshift (0 in non-cosmological runs).
    pub redshift: f64,
    /// Cosmological run (positions stored comoving, velocities as v/√a).
    pub cosmological: bool,
    /// Dimensionless Hubble constant H0/(100 km/s/Mpc) used for the h-scalings (1 when not cosmological).
    pub hubble: f64,
    /// Ω_m today.
    pub omega_m: f64,
    /// Ω_Λ today.
    pub omega_lambda: f64,
    /// Side of the (periodic or enclosing) box in comoving file units (kpc/h for cluster units).
    pub box_size: f64,
    /// Unit system of the particle data (internal units of the run).
    pub units: UnitSystem,
    /// Kernel name (e.g. "cubic-spline").
    pub kernel: String,
    /// The run's full parameter file (TOML) when known.
    pub params: String,
    /// Where the data came from (format, file), for `info`.
    pub source: String,
}

impl Default for SnapshotMeta {
    fn default() -> Self {
        Self {
            time: 0.0,
            redshift: 0.0,
            cosmological: false,
            hubble: 1.0,
            omega_m: 0.0,
            omega_lambda: 0.0,
            box_size: 0.0,
            units: UnitSystem::cluster(),
            kernel: "cubic-spline".into(),
            params: String::new(),
            source: String::new(),
        }
    }
}

impl SnapshotMeta {
    /// Scale factor (1 in non-cosmological runs).
    pub fn scale_factor(&self) -> f64 {
        if self.cosmological {
            self.time
        } else {
            1.0
        }
    }
}

/// Errors of the readers and writers; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The OS refused.
    #[error("cannot access {file}")]
    Os {
        /// File.
        file: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is not in a format we read.
    #[error("{file}: not a GADGET format-1/2 binary or HDF5 file ({detail})")]
    UnknownFormat {
        /// File.
        file: PathBuf,
        /// What was seen.
        detail: String,
    },
    /// The file is in a known format but malformed.
    #[error("{file}: {detail}")]
    Corrupt {
        /// File.
        file: PathBuf,
        /// What is wrong, and where.
        detail: String,
    },
    /// Refusing to overwrite.
    #[error("{file} already exists; refusing to overwrite it (use --force or output.force = true)")]
    Exists {
        /// File.
        file: PathBuf,
    },
}

/// Write `bytes` to `path` via a temporary file in the same directory, flushed to disk, then
/// renamed over `path` (a rename within a directory is atomic): a crash or SIGKILL at any moment
/// leaves either the old file or the new one, never a partial file under `path`.
///
/// Testing hook: when the environment variable `FROZENFLUX_PAUSE_BEFORE_RENAME` is `PATTERN` or
/// `PATTERN:N`, the N-th (default: first) write of a file whose name contains `PATTERN` prints
/// `paused before rename: TMP` to stderr and sleeps (up to 10 minutes) with the complete
/// temporary file written and the rename not yet done, so a test can kill the process mid-write
/// deterministically.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    atomic_write_with(path, |f| f.write_all(bytes))
}

/// [`atomic_write`] with the content streamed by `fill` into the temporary file (for files too
/// large to assemble in memory first, e.g. checkpoints).
///
/// Every output file goes through here. In a run shared among MPI ranks only rank 0 writes: the
/// others hold the same replicated state (see [`crate::parallel`]) and return at once.
pub fn atomic_write_with(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    if !crate::parallel::is_root() {
        return Ok(());
    }
    atomic_write_here(path, fill)
}

/// [`atomic_write_with`] on whichever rank calls it: for the files each rank writes of its own
/// (the checkpoints of particles cut among ranks).
pub fn atomic_write_here(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}{TMP_MARK}{}", std::process::id()));
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        fill(&mut f)?;
        f.sync_all()
    });
    if let Err(e) = written {
        // a failed write (bad data, a full disk) leaves neither a partial file nor the old one lost
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    pause_before_rename(&name, &tmp);
    std::fs::rename(&tmp, path)
}

/// What [`atomic_write`] puts between the file name and the process id of its temporary files.
pub const TMP_MARK: &str = ".tmp";

fn pause_before_rename(name: &str, tmp: &Path) {
    static MATCHES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let Ok(spec) = std::env::var("FROZENFLUX_PAUSE_BEFORE_RENAME") else { return };
    let (pat, nth) = match spec.rsplit_once(':') {
        Some((p, n)) if n.parse::<usize>().is_ok() => (p, n.parse().unwrap_or(1)),
        _ => (spec.as_str(), 1),
    };
    if pat.is_empty() || !name.contains(pat) {
        return;
    }
    if MATCHES.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 == nth {
        eprintln!("paused before rename: {}", tmp.display());
        std::thread::sleep(std::time::Duration::from_secs(600));
    }
}

/// Remove temporary files that an interrupted [`atomic_write`] left in `dir` (`.NAME.tmpPID`);
/// returns how many were removed.
pub fn remove_stale_temporaries(dir: &Path) -> usize {
    if !crate::parallel::is_root() {
        return 0; // rank 0 owns the output directory
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return 0 };
    let stale = |n: &str| {
        n.starts_with('.')
            && n.rfind(TMP_MARK).is_some_and(|k| {
                let pid = &n[k + TMP_MARK.len()..];
                !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
            })
    };
    entries
        .filter_map(|e| e.ok())
        .filter(|e| stale(&e.file_name().to_string_lossy()))
        .filter(|e| std::fs::remove_file(e.path()).is_ok())
        .count()
}

/// Reinterpret data read with HubbleParam `meta.hubble` as having HubbleParam `hubble`: lengths
/// and masses were divided by the old h when read, so they are rescaled by old/new. Only
/// cosmological data carries h-scalings; for other data this sets nothing but `meta.hubble`.
pub fn rescale_hubble(p: &mut Particles, meta: &mut SnapshotMeta, hubble: f64) {
    if meta.cosmological {
        let f = meta.hubble / hubble;
        p.pos.iter_mut().flatten().for_each(|x| *x *= f);
        p.mass.iter_mut().for_each(|m| *m *= f);
        p.gas.h.iter_mut().for_each(|h| *h *= f);
        p.gas.rho.iter_mut().for_each(|r| *r /= f * f);
    }
    meta.hubble = hubble;
}

/// Read any supported file: frozenflux/GADGET HDF5 or GADGET format-1/2 binary (detected from the bytes).
pub fn read_any(path: &Path) -> Result<(Particles, SnapshotMeta), IoError> {
    match read_any_kind(path)? {
        FileKind::Hdf5 => read_snapshot(path),
        FileKind::Gadget => gadget1::read(path),
    }
}

/// The formats [`read_any`] reads.
#[derive(Debug, PartialEq, Eq)]
enum FileKind {
    Hdf5,
    Gadget,
}

/// A file's format, told from its first bytes (an error for neither).
fn read_any_kind(path: &Path) -> Result<FileKind, IoError> {
    let os = |source| IoError::Os { file: path.to_path_buf(), source };
    let mut head = [0u8; 8];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(os)?;
        f.read(&mut head).map_err(os)?
    };
    if n >= 8 && head == *b"\x89HDF\r\n\x1a\n" {
        Ok(FileKind::Hdf5)
    } else if n >= 4 && gadget1::looks_like_gadget(&head[..4]) {
        Ok(FileKind::Gadget)
    } else {
        Err(IoError::UnknownFormat { file: path.to_path_buf(), detail: format!("first bytes {:02x?}", &head[..n]) })
    }
}

/// [`read_any`] of the particles `share(n)` of a file of `n` particles (in the order of a whole
/// read), and the range. Both formats are read by ranges: a GADGET binary by its records'
/// byte ranges ([`gadget1::read_share`]), an HDF5 file by the rows of each dataset
/// ([`snapshot::read_snapshot_share`]).
pub fn read_any_share(
    path: &Path,
    share: impl FnOnce(usize) -> std::ops::Range<usize>,
) -> Result<(Particles, SnapshotMeta, std::ops::Range<usize>), IoError> {
    match read_any_kind(path)? {
        FileKind::Gadget => gadget1::read_share(path, share),
        FileKind::Hdf5 => snapshot::read_snapshot_share(path, share),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A write whose content fails part-way keeps the previous file and leaves no temporary.
    #[test]
    fn failed_atomic_write_keeps_the_old_file_and_no_temporary() {
        use std::io::Write as _;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        atomic_write(&path, b"old").unwrap();
        let err = atomic_write_with(&path, |f| {
            f.write_all(b"half of the new")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "disk full");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary left behind");
    }
}
