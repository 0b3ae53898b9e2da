//! Work sharing across processes (MPI ranks), stage 1: **replicated data, shared work**.
//!
//! Every rank holds the whole particle set and advances it identically; the expensive loops (the
//! SPH density and force loops, the gravity walk) give each rank a contiguous share of their
//! targets, and the results are exchanged (`allgatherv`) so that every rank again holds all of
//! them. Each target is computed by exactly the code and the data it would see on one rank (the
//! gravity walk keeps its walk groups whole), so **the result is bit-identical for any number of
//! ranks**, and only rank 0 writes files ([`is_root`]; the others hold the same state).
//!
//! What this stage does not do (see docs/PERFORMANCE.md, MPI): memory is not distributed (every
//! rank holds every particle and both trees), the tree builds, the PM mesh, drifts and kicks are
//! repeated on every rank, and the shares are balanced by target count, not measured work.
//! Stage 2 cuts the particles among the ranks instead ([`domain`], `integrate::domains`, the
//! default under `run.domains`) on the same [`Comm`].
//!
//! Without the `mpi` cargo feature (the default build) the world is one rank ([`Serial`]) and
//! every function here reduces to the rayon loop it wraps.

#[cfg(feature = "mpi")]
pub mod mpi;

pub mod domain;
pub mod local;
pub mod placement;

pub use placement::{chained_sum, share_of, Placement};

use rayon::prelude::*;
use std::sync::OnceLock;

/// The communication a run needs: who am I, gather everyone's words, agree on a flag, stop all.
pub trait Comm: Send + Sync {
    /// This process's rank (0-based).
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Every rank's `local` words concatenated in rank order, on every rank.
    fn all_gather(&self, local: &[f64]) -> Vec<f64>;
    /// Every rank's `local` words concatenated in rank order, on rank 0 only (empty on the
    /// others): what an output written by rank 0 needs, without the whole on every rank.
    fn gather_to_root(&self, local: &[f64]) -> Vec<f64> {
        let mut send = vec![Vec::new(); self.size()];
        send[0] = local.to_vec();
        self.all_to_all(&send).concat()
    }
    /// Whether `flag` is set on any rank (on every rank).
    fn any(&self, flag: bool) -> bool;
    /// Personalised exchange: `send[r]` goes to rank r; returns what every rank sent to this
    /// one, indexed by sender (`MPI_Alltoallv`). `send.len()` must equal [`Comm::size`].
    fn all_to_all(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>>;
    /// [`Comm::all_to_all`] taking the buffers, so that large ones are freed as they are sent
    /// (one rank: moved back unchanged). What grid transposes use.
    fn all_to_all_owned(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        if self.size() == 1 {
            send
        } else {
            self.all_to_all(&send)
        }
    }
    /// Element-wise reduction of `x` over the ranks, left in `x` on every rank. The order in
    /// which the ranks' words are combined is fixed (rank order), so a sum is the same on every
    /// rank and in every run.
    fn all_reduce(&self, x: &mut [f64], op: Reduce) {
        let all = self.all_gather(x);
        reduce_rows(&all, x, op);
    }
    /// End this process with `code`; with several ranks, all of them (a rank that fails must
    /// not leave the others waiting in an exchange).
    fn abort(&self, code: i32) -> ! {
        std::process::exit(code)
    }
    /// A handle to this communicator that can be kept (e.g. by an integrator whose particles
    /// are cut among the ranks), for as long as the holder likes.
    fn handle(&self) -> std::sync::Arc<dyn Comm>;
}

/// One process: nothing to exchange.
#[derive(Debug, Default, Clone, Copy)]
pub struct Serial;

impl Comm for Serial {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn all_gather(&self, local: &[f64]) -> Vec<f64> {
        local.to_vec()
    }
    fn any(&self, flag: bool) -> bool {
        flag
    }
    fn all_to_all(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        assert_eq!(send.len(), 1, "one rank: one destination");
        send.to_vec()
    }
    fn handle(&self) -> std::sync::Arc<dyn Comm> {
        std::sync::Arc::new(Serial)
    }
}

/// Element-wise reductions of [`Comm::all_reduce`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reduce {
    /// Sum, added in rank order.
    Sum,
    /// Smallest value.
    Min,
    /// Largest value.
    Max,
}

impl Reduce {
    fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Reduce::Sum => a + b,
            Reduce::Min => a.min(b),
            Reduce::Max => a.max(b),
        }
    }
}

/// Combine the ranks' rows of `all` (each `x.len()` words, in rank order) into `x`.
fn reduce_rows(all: &[f64], x: &mut [f64], op: Reduce) {
    let n = x.len();
    if n == 0 {
        return;
    }
    x.copy_from_slice(&all[..n]);
    for row in all.chunks_exact(n).skip(1) {
        for (a, &b) in x.iter_mut().zip(row) {
            *a = op.apply(*a, b);
        }
    }
}

static WORLD: OnceLock<Box<dyn Comm>> = OnceLock::new();

/// Exchanges made, words this rank received in them, and nanoseconds it spent inside them (the
/// communication and imbalance diagnostics: a rank that finishes its share early waits there).
/// Counted by the MPI world in every collective ([`count_exchange`]), stage 1's and stage 2's.
static TRAFFIC: [std::sync::atomic::AtomicU64; 3] =
    [std::sync::atomic::AtomicU64::new(0), std::sync::atomic::AtomicU64::new(0), std::sync::atomic::AtomicU64::new(0)];

/// (exchanges, bytes received) by this rank so far; zero on one rank.
pub fn traffic() -> (u64, u64) {
    use std::sync::atomic::Ordering::Relaxed;
    (TRAFFIC[0].load(Relaxed), 8 * TRAFFIC[1].load(Relaxed))
}

/// A log line of the communication per step and of each rank's time inside the exchanges
/// (waiting for the slowest share, plus the transfer), None on one rank. Collective: every rank
/// must call it (the waits are gathered).
pub fn traffic_report(steps: u64) -> Option<String> {
    use std::sync::atomic::Ordering::Relaxed;
    let w = world();
    (w.size() > 1).then(|| {
        let (n, bytes) = traffic();
        let waits = w.all_gather(&[TRAFFIC[2].load(Relaxed) as f64 * 1e-9]);
        let waits: Vec<String> = waits.iter().map(|s| format!("{s:.1}")).collect();
        format!(
            "MPI: {} ranks, {n} exchanges, {:.1} MB received by rank {} ({:.1} kB per step); \
             time inside exchanges per rank [s]: {}",
            w.size(),
            bytes as f64 / 1e6,
            w.rank(),
            bytes as f64 / 1e3 / steps.max(1) as f64,
            waits.join(" ")
        )
    })
}

/// Count one exchange of the MPI world in [`traffic`]: `received` words from the other ranks,
/// and the time since `start` spent inside it.
#[cfg_attr(not(feature = "mpi"), allow(dead_code))]
pub(crate) fn count_exchange(received: usize, start: std::time::Instant) {
    use std::sync::atomic::Ordering::Relaxed;
    TRAFFIC[2].fetch_add(start.elapsed().as_nanos() as u64, Relaxed);
    TRAFFIC[0].fetch_add(1, Relaxed);
    TRAFFIC[1].fetch_add(received as u64, Relaxed);
}

/// A clock of a rank's own work: the wall time since it started, less the time this process
/// spent inside the MPI world's exchanges meanwhile (waiting for the other ranks, and the
/// transfers). The cut balances the measured costs of the particles; a rank that counted its
/// waits as the cost of its particles would hand work to the rank it waits for, and so feed the
/// imbalance. (Thread ranks do not count their exchanges: there it is the wall time.)
#[derive(Debug, Clone, Copy)]
pub struct WorkClock {
    start: std::time::Instant,
    waited_ns: u64,
}

impl WorkClock {
    /// Start the clock.
    pub fn start() -> Self {
        Self { start: std::time::Instant::now(), waited_ns: TRAFFIC[2].load(std::sync::atomic::Ordering::Relaxed) }
    }

    /// Seconds of own work since [`WorkClock::start`].
    pub fn seconds(&self) -> f64 {
        let waited = TRAFFIC[2].load(std::sync::atomic::Ordering::Relaxed) - self.waited_ns;
        (self.start.elapsed().as_secs_f64() - waited as f64 * 1e-9).max(0.0)
    }
}

/// The world the run shares its work with ([`Serial`] unless [`set_world`] was called).
pub fn world() -> &'static dyn Comm {
    WORLD.get().map_or(&Serial, |w| w.as_ref())
}

/// Install the world once, at start-up (before any loop runs); later calls are refused.
pub fn set_world(c: Box<dyn Comm>) -> Result<(), String> {
    WORLD.set(c).map_err(|_| "the process's communicator was already set".to_string())
}

/// Whether this process writes the outputs (rank 0).
pub fn is_root() -> bool {
    world().rank() == 0
}

/// Number of ranks a launcher (mpirun/srun) started this process among, from its environment
/// (Open MPI, MPICH/PMI, PMIx launchers such as srun); 1 when started alone.
pub fn launched_ranks() -> usize {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"]
        .iter()
        .find_map(|k| std::env::var(k).ok()?.trim().parse().ok())
        .unwrap_or(1)
}

/// Keeps MPI initialised while it lives (MPI is finalised when it is dropped): hold it in `main`.
pub struct Session {
    #[cfg(feature = "mpi")]
    _universe: Option<::mpi::environment::Universe>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (rank, size) = self.place();
        f.debug_struct("Session").field("rank", &rank).field("size", &size).finish()
    }
}

impl Session {
    /// End the session: MPI is finalised (every rank must get here), nothing without MPI.
    pub fn finish(self) {}

    /// This process's place: (rank, ranks).
    pub fn place(&self) -> (usize, usize) {
        (world().rank(), world().size())
    }
}

/// Join the ranks a launcher started (MPI is initialised only then: a lone process stays
/// [`Serial`]). A build without the `mpi` feature started as one of several ranks is refused
/// with how to build one that can.
pub fn start() -> Result<Session, String> {
    let launched = launched_ranks();
    #[cfg(feature = "mpi")]
    {
        if launched <= 1 {
            return Ok(Session { _universe: None });
        }
        let (universe, w) = mpi::init()?;
        set_world(Box::new(w))?;
        Ok(Session { _universe: Some(universe) })
    }
    #[cfg(not(feature = "mpi"))]
    {
        if launched > 1 {
            return Err(format!(
                "this frozenflux was built without MPI but was started as one of {launched} ranks (mpirun/srun); \
                 build it with `cargo build --release --features mpi` (needs the packages libopenmpi-dev and \
                 libclang-dev), or run it without mpirun"
            ));
        }
        Ok(Session {})
    }
}

/// Values that travel between ranks as f64 words, exactly (see the integer impls below).
pub trait Pack: Sized {
    /// Append this value's words.
    fn pack(&self, out: &mut Vec<f64>);
    /// Read one value from the front of `w` and advance it.
    fn unpack(w: &mut &[f64]) -> Self;
}

fn take(w: &mut &[f64]) -> f64 {
    let (x, rest) = w.split_first().expect("a rank sent fewer words than it packed");
    *w = rest;
    *x
}

impl Pack for f64 {
    fn pack(&self, out: &mut Vec<f64>) {
        out.push(*self);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        take(w)
    }
}

impl Pack for () {
    fn pack(&self, _: &mut Vec<f64>) {}
    fn unpack(_: &mut &[f64]) -> Self {}
}

impl Pack for bool {
    fn pack(&self, out: &mut Vec<f64>) {
        out.push(*self as u8 as f64);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        take(w) != 0.0
    }
}

/// Integers of at most 32 bits travel converted to an f64 word (exact).
macro_rules! pack_small_integer {
    ($($t:ty),*) => {$(
        impl Pack for $t {
            fn pack(&self, out: &mut Vec<f64>) {
                out.push(f64::from(*self));
            }
            fn unpack(w: &mut &[f64]) -> Self {
                take(w) as $t
            }
        }
    )*};
}
pack_small_integer!(u8, u32);

/// 64-bit integers (particle IDs, counts) travel as their bit pattern in an f64 word, so every
/// value arrives exactly: an ID from another code's file may exceed 2⁵³, where a converted word
/// would round. Packed words are only ever copied between ranks, never added or compared as
/// numbers, which keeps the bits.
macro_rules! pack_wide_integer {
    ($($t:ty),*) => {$(
        impl Pack for $t {
            fn pack(&self, out: &mut Vec<f64>) {
                out.push(f64::from_bits(*self as u64));
            }
            fn unpack(w: &mut &[f64]) -> Self {
                take(w).to_bits() as $t
            }
        }
    )*};
}
pack_wide_integer!(u64, usize);

impl Pack for [f64; 4] {
    fn pack(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(self);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        [take(w), take(w), take(w), take(w)]
    }
}

impl Pack for [f64; 3] {
    fn pack(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(self);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        [take(w), take(w), take(w)]
    }
}

/// Tuples travel as their fields in order (e.g. a ghost particle's row of fields).
macro_rules! pack_tuple {
    ($($t:ident),+) => {
        impl<$($t: Pack),+> Pack for ($($t,)+) {
            #[allow(non_snake_case)]
            fn pack(&self, out: &mut Vec<f64>) {
                let ($($t,)+) = self;
                $($t.pack(out);)+
            }
            fn unpack(w: &mut &[f64]) -> Self {
                ($($t::unpack(w),)+)
            }
        }
    };
}
pack_tuple!(A, B);
pack_tuple!(A, B, C);
pack_tuple!(A, B, C, D);
pack_tuple!(A, B, C, D, E);

impl<T: Pack> Pack for Vec<T> {
    fn pack(&self, out: &mut Vec<f64>) {
        self.len().pack(out);
        self.iter().for_each(|x| x.pack(out));
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let n = usize::unpack(w);
        (0..n).map(|_| T::unpack(w)).collect()
    }
}

/// Every rank's `items`, on every rank, indexed by rank (an all-gather of lists of any length).
pub fn gather_all<T: Pack>(comm: &dyn Comm, items: &[T]) -> Vec<Vec<T>> {
    let mut w = Vec::new();
    items.len().pack(&mut w);
    items.iter().for_each(|x| x.pack(&mut w));
    let all = comm.all_gather(&w);
    let mut r = &all[..];
    (0..comm.size())
        .map(|_| {
            let n = usize::unpack(&mut r);
            (0..n).map(|_| T::unpack(&mut r)).collect()
        })
        .collect()
}

/// The items in the words every rank sent (an all-to-all's result), in rank order and each
/// rank's own order.
pub fn unpack_all<T: Pack>(got: Vec<Vec<f64>>) -> Vec<T> {
    unpack_each(got).into_iter().flatten().collect()
}

/// [`unpack_all`] keeping the senders apart: the items each rank sent, indexed by sender.
pub fn unpack_each<T: Pack>(got: Vec<Vec<f64>>) -> Vec<Vec<T>> {
    got.into_iter()
        .map(|words| {
            let (mut w, mut items) = (&words[..], Vec::new());
            while !w.is_empty() {
                items.push(T::unpack(&mut w));
            }
            items
        })
        .collect()
}

/// Start of every rank's share of `n` items (and `n` at the end): contiguous, equal counts.
pub fn equal_shares(n: usize, ranks: usize) -> Vec<usize> {
    (0..=ranks).map(|r| r * n / ranks).collect()
}

/// Shares of `n` items with about equal total `cost` per rank (a cost below 1 counts as 1), cut
/// only where `cut_ok(i)` (between item i−1 and i): each cut at the first allowed place where the
/// cumulative cost reaches its rank's fraction. Balances by measured work, e.g. the gravity
/// walk's interactions of the previous step.
pub fn shares_by_cost(
    n: usize,
    ranks: usize,
    cost: impl Fn(usize) -> f64,
    cut_ok: impl Fn(usize) -> bool,
) -> Vec<usize> {
    let c: Vec<f64> = (0..n).map(|i| cost(i).max(1.0)).collect();
    let total: f64 = c.iter().sum();
    let mut b = vec![0; ranks + 1];
    b[ranks] = n;
    let (mut i, mut cum) = (0, 0.0);
    for r in 1..ranks {
        let goal = total * r as f64 / ranks as f64;
        while i < n && (cum < goal || (i > 0 && !cut_ok(i))) {
            cum += c[i];
            i += 1;
        }
        b[r] = i;
    }
    b
}

/// Make `items` whole on every rank when each rank has filled its own share
/// `bounds[rank]..bounds[rank + 1]`: the shares travel as words (`pack`) and are written into
/// the others' places (`unpack`). One rank: nothing happens.
pub fn exchange<T: Send>(
    items: &mut [T],
    bounds: &[usize],
    pack: impl Fn(&T, &mut Vec<f64>),
    unpack: impl Fn(&mut T, &mut &[f64]),
) {
    let w = world();
    if w.size() == 1 {
        return;
    }
    let me = w.rank();
    let mut local = Vec::new();
    items[bounds[me]..bounds[me + 1]].iter().for_each(|x| pack(x, &mut local));
    let all = w.all_gather(&local);
    // Every share is read back, ours too: a pack/unpack round trip is exact, so ours is unchanged.
    let mut words = &all[..];
    for x in items[..bounds[w.size()]].iter_mut() {
        unpack(x, &mut words);
    }
    assert!(words.is_empty(), "{} words left over after the exchange", words.len());
}

thread_local! {
    /// Set while this thread runs loops over its own domain's targets ([`on_own_domain`]).
    static OWN_DOMAIN: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run `f` with [`map_shared`] on this thread computing every target itself: for the loops of
/// stage 2, whose targets are already this rank's own (its domain), not a share to be exchanged.
pub fn on_own_domain<R>(f: impl FnOnce() -> R) -> R {
    /// Restores the previous setting, also when `f` panics.
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            OWN_DOMAIN.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(OWN_DOMAIN.with(|c| c.replace(true)));
    f()
}

/// The rayon map `items.par_iter().map(f).collect()`, its work shared among the ranks: each
/// computes its contiguous share and all results are exchanged, in the order of `items`
/// (inside [`on_own_domain`], this rank computes them all).
pub fn map_shared<T: Sync, R: Pack + Default + Send>(items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
    map_shared_init(items, || (), |_, x| f(x))
}

/// [`map_shared`] with a per-thread scratch value made by `init` (rayon's `map_init`).
pub fn map_shared_init<T: Sync, S, R: Pack + Default + Send>(
    items: &[T],
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, &T) -> R + Sync + Send,
) -> Vec<R> {
    let w = world();
    if w.size() == 1 || OWN_DOMAIN.with(|c| c.get()) {
        return items.par_iter().map_init(init, f).collect();
    }
    let bounds = equal_shares(items.len(), w.size());
    let mine = &items[bounds[w.rank()]..bounds[w.rank() + 1]];
    let local: Vec<R> = mine.par_iter().map_init(init, f).collect();
    let mut words = Vec::new();
    local.iter().for_each(|r| r.pack(&mut words));
    let all = w.all_gather(&words);
    let mut rd = &all[..];
    let out: Vec<R> = (0..items.len()).map(|_| R::unpack(&mut rd)).collect();
    assert!(rd.is_empty(), "{} words left over after the exchange", rd.len());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_arrive_exactly_beyond_two_to_the_53() {
        let ids: Vec<u64> = vec![0, 1, (1 << 53) + 1, u64::MAX - 2, u64::MAX];
        let (small, flag, count): (u32, u8, usize) = (u32::MAX, 255, usize::MAX - 7);
        let mut w = Vec::new();
        ids.pack(&mut w);
        small.pack(&mut w);
        flag.pack(&mut w);
        count.pack(&mut w);
        // through a copy of the words, as a rank receives them
        let words = Serial.all_gather(&w);
        let mut r = &words[..];
        assert_eq!(Vec::<u64>::unpack(&mut r), ids);
        assert_eq!((u32::unpack(&mut r), u8::unpack(&mut r), usize::unpack(&mut r)), (small, flag, count));
        assert!(r.is_empty());
    }

    #[test]
    fn shares_cover_every_item_once_and_cut_only_where_allowed() {
        for (n, ranks) in [(0, 2), (1, 2), (7, 3), (100, 4), (5, 8)] {
            let b = equal_shares(n, ranks);
            assert_eq!((b[0], b[ranks]), (0, n));
            assert!(b.windows(2).all(|w| w[0] <= w[1]), "{b:?}");
        }
        // groups of 5: cuts only at multiples of 5 (or the ends)
        // unit costs: the cuts past 23/3 and 2·23/3 move on to the next allowed places, 10 and 20
        assert_eq!(shares_by_cost(23, 3, |_| 1.0, |i| i % 5 == 0), vec![0, 10, 20, 23]);
        // a group longer than a share: some ranks get nothing, never half a group
        assert_eq!(shares_by_cost(10, 4, |_| 1.0, |i| i == 8), vec![0, 8, 8, 8, 10]);
    }

    #[test]
    fn cost_shares_balance_the_work_and_keep_groups_whole() {
        // 10 items, the first 5 ten times as costly: two ranks split near the half of the cost
        let cost = |i: usize| if i < 5 { 10.0 } else { 1.0 };
        assert_eq!(shares_by_cost(10, 2, cost, |_| true), vec![0, 3, 10]);
        // cuts only at even items: the cut moves on to 4
        assert_eq!(shares_by_cost(10, 2, cost, |i| i % 2 == 0), vec![0, 4, 10]);
        // zero costs count as one: equal counts
        assert_eq!(shares_by_cost(8, 4, |_| 0.0, |_| true), equal_shares(8, 4));
        assert_eq!(shares_by_cost(0, 3, |_| 1.0, |_| true), vec![0, 0, 0, 0]);
    }

    #[test]
    fn packed_values_come_back_bit_identical() {
        let v: Vec<u32> = vec![0, 7, u32::MAX];
        let x = [-0.0, f64::MIN_POSITIVE, 1.0 / 3.0];
        let mut w = Vec::new();
        v.pack(&mut w);
        x.pack(&mut w);
        true.pack(&mut w);
        255u8.pack(&mut w);
        let mut r = &w[..];
        assert_eq!(Vec::<u32>::unpack(&mut r), v);
        let y = <[f64; 3]>::unpack(&mut r);
        assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(bool::unpack(&mut r));
        assert_eq!(u8::unpack(&mut r), 255);
        assert!(r.is_empty());
    }

    #[test]
    fn one_rank_maps_like_rayon() {
        let items: Vec<usize> = (0..1000).collect();
        let out = map_shared(&items, |&i| (i * i) as f64);
        assert_eq!(out, items.iter().map(|&i| (i * i) as f64).collect::<Vec<_>>());
    }
}
