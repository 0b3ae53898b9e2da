//! Fuzzing the readers (issue 14): GADGET format-1/2 binaries, HDF5 snapshots, TOML parameter
//! files and `--set` overrides, and checkpoints get arbitrary and mutated bytes; every input must
//! give a value or a clean error, never a panic. A short run of every target is part of the test
//! suite; the long campaign is `fuzz_campaign` (ignored by default):
//!
//!     FUZZ_SECONDS=1500 cargo test --test fuzz_readers -- --ignored --nocapture
//!
//! which cycles through the targets until the time is up, prints how many inputs each got, and
//! writes every input that panicked to `target/fuzz-findings/` (results: docs/validation/run.md).

use frozenflux::config::Config;
use frozenflux::io::checkpoint::{seal, Record};
use frozenflux::io::{gadget1, snapshot};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A reader under test and the valid files its mutations start from.
struct Target {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    /// Read the bytes; true when they parsed (false: a clean error).
    read: fn(&[u8]) -> bool,
}

fn gadget_seed() -> Vec<u8> {
    std::fs::read(root().join("data/gadget2-examples/ICs/gassphere_littleendian.dat")).unwrap()
}

/// A small snapshot with every field set, in our HDF5 layout.
fn hdf5_seed(cosmological: bool) -> Vec<u8> {
    use frozenflux::particles::{Kind, Particles};
    let mut p = Particles::new(3);
    for i in 0..6u64 {
        let x = i as f64;
        p.push(Kind::Gas, i + 1, 0.5, [x, 0.5 * x, 1.0 - x], [x, 0.0, -x]);
    }
    p.push(Kind::DarkMatter, 10, 2.0, [3.0, 3.0, 3.0], [0.0; 3]);
    for i in 0..6 {
        (p.gas.u[i], p.gas.rho[i], p.gas.h[i], p.gas.b[i]) = (1.0, 2.0, 0.3, [1e-6, 0.0, 2e-6]);
    }
    let meta = frozenflux::io::SnapshotMeta {
        time: if cosmological { 0.5 } else { 1.25 },
        redshift: if cosmological { 1.0 } else { 0.0 },
        cosmological,
        hubble: if cosmological { 0.7 } else { 1.0 },
        omega_m: if cosmological { 0.3 } else { 0.0 },
        box_size: 10.0,
        params: "[run]\nname = \"fuzz\"\n".into(),
        ..Default::default()
    };
    snapshot::encode(&p, &meta).unwrap()
}

fn toml_seeds() -> Vec<Vec<u8>> {
    ["gadget2-gassphere.toml", "dbl99-chaotic-small.toml", "gadget2-lcdm_gas.toml"]
        .iter()
        .map(|f| std::fs::read(root().join("examples").join(f)).unwrap())
        .collect()
}

fn checkpoint_seed() -> Vec<u8> {
    let mut r = Record::new();
    r.put_f64s("x", vec![1.0, 2.5, -0.0]);
    r.put_u64s("n", vec![3, 4]);
    r.put_text("t", "text");
    let mut inner = Record::new();
    inner.put_u8s("b", vec![1, 2]);
    r.put_record("inner", inner);
    r.encode()
}

fn targets() -> Vec<Target> {
    vec![
        Target { name: "gadget", seeds: vec![gadget_seed()], read: |b| gadget1::parse(b).is_ok() },
        Target {
            name: "hdf5",
            seeds: vec![hdf5_seed(false), hdf5_seed(true)],
            read: |b| snapshot::decode_bytes(b.to_vec()).is_ok(),
        },
        Target {
            name: "toml",
            seeds: toml_seeds(),
            read: |b| Config::from_str_with(&String::from_utf8_lossy(b), "fuzz.toml", &[]).is_ok(),
        },
        Target {
            name: "set",
            seeds: vec![
                b"sph.alpha=0.5".to_vec(),
                b"output.redshifts=[1.0, 0.5]".to_vec(),
                b"ic.kind=\"zoom\"".to_vec(),
            ],
            read: |b| Config::from_str_with("", "fuzz.toml", &[String::from_utf8_lossy(b).into_owned()]).is_ok(),
        },
        Target {
            name: "checkpoint",
            seeds: vec![checkpoint_seed()],
            read: |b| {
                // re-sealed, so the parser (not just the hash check) sees the damage
                let resealed = Record::decode(&seal(b[..b.len().saturating_sub(8)].to_vec())).is_ok();
                Record::decode(b).is_ok() || resealed
            },
        },
    ]
}

/// How an input is made from a seed: byte edits, aligned 32-bit words (GADGET's counts and
/// block markers, HDF5's offsets and lengths), a cut, and an insertion; or random bytes.
#[derive(Debug, Clone)]
enum Input {
    Mutate { seed: usize, edits: Vec<(usize, u8)>, words: Vec<(usize, u32)>, cut: Option<usize>, insert: Vec<u8> },
    Random(Vec<u8>),
}

fn inputs() -> impl Strategy<Value = Input> {
    let mutate = (
        any::<usize>(),
        prop::collection::vec((any::<usize>(), any::<u8>()), 0..12),
        prop::collection::vec((any::<usize>(), prop_oneof![any::<u32>(), 0u32..4096, Just(u32::MAX)]), 0..4),
        prop::option::weighted(0.2, any::<usize>()),
        prop::collection::vec(any::<u8>(), 0..8),
    )
        .prop_map(|(seed, edits, words, cut, insert)| Input::Mutate { seed, edits, words, cut, insert });
    prop_oneof![9 => mutate, 1 => prop::collection::vec(any::<u8>(), 0..2048).prop_map(Input::Random)]
}

fn build(input: &Input, seeds: &[Vec<u8>]) -> Vec<u8> {
    match input {
        Input::Random(b) => b.clone(),
        Input::Mutate { seed, edits, words, cut, insert } => {
            let mut b = seeds[seed % seeds.len()].clone();
            let n = b.len().max(1);
            for &(at, x) in edits {
                if let Some(v) = b.get_mut(at % n) {
                    *v = x;
                }
            }
            for &(at, w) in words {
                // mostly near the start, where the headers are
                let at = 4 * ((at % n.min(1024)) / 4);
                if at + 4 <= b.len() {
                    b[at..at + 4].copy_from_slice(&w.to_le_bytes());
                }
            }
            if !insert.is_empty() {
                let at = seed.rotate_left(17) % (b.len() + 1);
                b.splice(at..at, insert.iter().copied());
            }
            if let Some(c) = cut {
                b.truncate(c % n);
            }
            b
        }
    }
}

/// Feed `cases` generated inputs to every target (stop early on the first panic: a test failure
/// names the target and the input's length; the campaign keeps going and saves the input).
/// Returns per target (name, inputs, inputs that parsed).
fn fuzz(cases: u64, seconds: f64, mut on_panic: impl FnMut(&str, &[u8])) -> Vec<(&'static str, u64, u64)> {
    let targets = targets();
    let mut runner = TestRunner::deterministic();
    let strategy = inputs();
    let began = std::time::Instant::now();
    let mut counts: Vec<(&'static str, u64, u64)> = targets.iter().map(|t| (t.name, 0, 0)).collect();
    let mut k = 0u64;
    while k < cases && began.elapsed().as_secs_f64() < seconds {
        let input = strategy.new_tree(&mut runner).unwrap().current();
        for (t, count) in targets.iter().zip(counts.iter_mut()) {
            let bytes = build(&input, &t.seeds);
            match catch_unwind(AssertUnwindSafe(|| (t.read)(&bytes))) {
                Ok(parsed) => count.2 += parsed as u64,
                Err(_) => on_panic(t.name, &bytes),
            }
            count.1 += 1;
        }
        k += 1;
    }
    counts
}

#[test]
fn valid_seeds_read_back() {
    assert!(gadget1::parse(&gadget_seed()).is_ok());
    assert!(snapshot::decode_bytes(hdf5_seed(true)).is_ok());
    assert!(Record::decode(&checkpoint_seed()).is_ok());
    for s in toml_seeds() {
        assert!(Config::from_str_with(std::str::from_utf8(&s).unwrap(), "seed.toml", &[]).is_ok());
    }
}

#[test]
fn readers_give_errors_not_panics() {
    // the default hook would print every caught panic; keep the first one for the message
    let cases = std::env::var("FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let mut found = Vec::new();
    fuzz(cases, f64::INFINITY, |name, bytes| found.push(format!("{name}: {} bytes", bytes.len())));
    assert!(found.is_empty(), "readers panicked on {} input(s): {:?}", found.len(), &found[..found.len().min(5)]);
}

#[test]
#[ignore = "long fuzz campaign: FUZZ_SECONDS=1500 cargo test --test fuzz_readers -- --ignored"]
fn fuzz_campaign() {
    let seconds = std::env::var("FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(60.0);
    let dir = root().join("target/fuzz-findings");
    std::fs::create_dir_all(&dir).unwrap();
    let mut n = 0;
    let began = std::time::Instant::now();
    std::panic::set_hook(Box::new(|_| {}));
    let counts = fuzz(u64::MAX, seconds, |name, bytes| {
        n += 1;
        std::fs::write(dir.join(format!("{name}-{n:04}.bin")), bytes).unwrap();
    });
    let _ = std::panic::take_hook();
    println!(
        "fuzz campaign: {:.0} s, (target, inputs, parsed) {counts:?}, {n} panicking input(s) in {}",
        began.elapsed().as_secs_f64(),
        dir.display()
    );
    assert_eq!(n, 0, "panicking inputs saved in {}", dir.display());
}
