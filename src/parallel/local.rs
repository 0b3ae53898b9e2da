//! Ranks as threads of one process ([`run_local`]): the [`Comm`] the tests use to run the
//! distributed code paths on 2, 3, 4 … ranks without MPI, in plain `cargo test`. Every exchange
//! is a barrier-separated write and read of a shared mailbox, so it behaves like the MPI
//! collectives (every rank must call the same exchanges in the same order).

use super::Comm;
use std::sync::{Arc, Condvar, Mutex};

/// A barrier that a panicking rank breaks: the others then panic too instead of waiting for
/// ever (std's `Barrier` cannot be broken).
struct Gate {
    /// Ranks arrived in this round, the round number, and whether a rank has failed.
    state: Mutex<(usize, u64, bool)>,
    cv: Condvar,
    ranks: usize,
}

impl Gate {
    fn wait(&self) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let round = s.1;
        s.0 += 1;
        if s.0 == self.ranks {
            (s.0, s.1) = (0, round + 1);
            self.cv.notify_all();
        }
        while s.1 == round && !s.2 {
            s = self.cv.wait(s).unwrap_or_else(|e| e.into_inner());
        }
        assert!(!s.2, "another rank failed");
    }

    fn fail(&self) {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).2 = true;
        self.cv.notify_all();
    }
}

/// Breaks the gate when its rank's thread unwinds.
struct FailOnPanic<'a>(&'a Gate);

impl Drop for FailOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.fail();
        }
    }
}

/// The mailbox of a group of thread ranks: `slots[from][to]` holds what `from` sent to `to`.
struct Shared {
    barrier: Gate,
    slots: Mutex<Vec<Vec<Vec<f64>>>>,
}

/// One thread's rank in a [`run_local`] group.
#[derive(Clone)]
pub struct LocalComm {
    rank: usize,
    size: usize,
    shared: Arc<Shared>,
}

impl LocalComm {
    /// Post `send[to]` for every `to`, then collect what every rank posted for this one.
    fn trade(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        self.shared.slots.lock().unwrap_or_else(|e| e.into_inner())[self.rank] = send;
        self.shared.barrier.wait();
        let got = {
            let slots = self.shared.slots.lock().unwrap_or_else(|e| e.into_inner());
            slots.iter().map(|row| row[self.rank].clone()).collect()
        };
        // Nobody posts the next exchange before everyone has read this one.
        self.shared.barrier.wait();
        got
    }
}

impl Comm for LocalComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn all_gather(&self, local: &[f64]) -> Vec<f64> {
        self.trade(vec![local.to_vec(); self.size]).concat()
    }
    fn any(&self, flag: bool) -> bool {
        self.all_gather(&[flag as u8 as f64]).iter().any(|&f| f != 0.0)
    }
    fn all_to_all(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        assert_eq!(send.len(), self.size, "one buffer per destination rank");
        self.trade(send.to_vec())
    }
    fn abort(&self, code: i32) -> ! {
        panic!("rank {} aborted with code {code}", self.rank)
    }
    fn handle(&self) -> Arc<dyn Comm> {
        Arc::new(self.clone())
    }
}

/// Run `f` on `ranks` threads, each with its own [`LocalComm`], and return their results in rank
/// order. A panic on any rank makes the others panic at their next exchange, and is re-raised
/// here.
pub fn run_local<R: Send>(ranks: usize, f: impl Fn(&dyn Comm) -> R + Sync) -> Vec<R> {
    assert!(ranks >= 1, "at least one rank");
    let barrier = Gate { state: Mutex::new((0, 0, false)), cv: Condvar::new(), ranks };
    let shared = Arc::new(Shared { barrier, slots: Mutex::new(vec![Vec::new(); ranks]) });
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..ranks)
            .map(|rank| {
                let (shared, f) = (Arc::clone(&shared), &f);
                s.spawn(move || {
                    let _guard = FailOnPanic(&shared.barrier);
                    f(&LocalComm { rank, size: ranks, shared: Arc::clone(&shared) })
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a rank panicked")).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::Reduce;

    #[test]
    #[should_panic]
    fn a_failing_thread_rank_fails_the_others_instead_of_hanging() {
        run_local(2, |c| {
            assert!(c.rank() != 1, "rank 1 fails");
            c.all_gather(&[1.0])
        });
    }

    #[test]
    fn thread_ranks_gather_trade_and_reduce_like_mpi() {
        let out = run_local(3, |c| {
            let r = c.rank() as f64;
            let gathered = c.all_gather(&[r, 10.0 * r]);
            let send: Vec<Vec<f64>> = (0..c.size()).map(|to| vec![100.0 * r + to as f64]).collect();
            let got = c.all_to_all(&send);
            let mut x = [r, -r];
            c.all_reduce(&mut x, Reduce::Sum);
            let mut y = [r];
            c.all_reduce(&mut y, Reduce::Max);
            let to_root = c.gather_to_root(&vec![r; c.rank()]);
            (gathered, got, x, y, c.any(c.rank() == 2), c.any(false), to_root)
        });
        for (rank, (gathered, got, x, y, any, none, to_root)) in out.into_iter().enumerate() {
            assert_eq!(gathered, vec![0.0, 0.0, 1.0, 10.0, 2.0, 20.0]);
            assert_eq!(to_root, if rank == 0 { vec![1.0, 2.0, 2.0] } else { vec![] }, "rank {rank}");
            let want: Vec<Vec<f64>> = (0..3).map(|from| vec![100.0 * from as f64 + rank as f64]).collect();
            assert_eq!(got, want);
            assert_eq!((x, y), ([3.0, -3.0], [2.0]));
            assert!(any && !none);
        }
    }
}
