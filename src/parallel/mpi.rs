//! [`Comm`] over MPI (the `mpi` crate, rsmpi, on the system's Open MPI or MPICH). Only the main
//! thread calls MPI (rayon's workers never do), so `MPI_THREAD_FUNNELED` is all it needs.

use super::{Comm, Reduce};
use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;

/// MPI_COMM_WORLD. It holds no handle of its own: every call names the world communicator, so
/// the value can live in a global.
#[derive(Debug, Clone, Copy)]
pub struct MpiWorld {
    rank: usize,
    size: usize,
}

fn comm() -> SimpleCommunicator {
    SimpleCommunicator::world()
}

/// Initialise MPI and return the universe (finalised when dropped: keep it until the end of
/// `main`) with the world for [`super::set_world`].
pub fn init() -> Result<(mpi::environment::Universe, MpiWorld), String> {
    let (universe, level) = mpi::initialize_with_threading(mpi::Threading::Funneled)
        .ok_or("MPI was already initialised in this process")?;
    if level < mpi::Threading::Funneled {
        return Err(format!("the MPI library offers thread level {level:?}; frozenflux needs Funneled"));
    }
    let w = universe.world();
    Ok((universe, MpiWorld { rank: w.rank() as usize, size: w.size() as usize }))
}

impl Comm for MpiWorld {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn all_gather(&self, local: &[f64]) -> Vec<f64> {
        let t0 = std::time::Instant::now();
        let w = comm();
        let n = Count::try_from(local.len()).expect("a rank's share exceeds 2^31 words");
        let mut counts = vec![0 as Count; self.size];
        w.all_gather_into(&n, &mut counts[..]);
        let displs = displacements(&counts);
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        let mut buf = vec![0.0; total];
        {
            let mut part = PartitionMut::new(&mut buf[..], counts, &displs[..]);
            w.all_gather_varcount_into(local, &mut part);
        }
        super::count_exchange(total - local.len(), t0);
        buf
    }

    fn gather_to_root(&self, local: &[f64]) -> Vec<f64> {
        let t0 = std::time::Instant::now();
        let w = comm();
        let root = w.process_at_rank(0);
        let n = Count::try_from(local.len()).expect("a rank's share exceeds 2^31 words");
        if self.rank != 0 {
            root.gather_into(&n);
            root.gather_varcount_into(local);
            super::count_exchange(0, t0);
            return Vec::new();
        }
        let mut counts = vec![0 as Count; self.size];
        root.gather_into_root(&n, &mut counts[..]);
        let displs = displacements(&counts);
        let mut buf = vec![0.0; counts.iter().map(|&c| c as usize).sum()];
        {
            let mut part = PartitionMut::new(&mut buf[..], counts, &displs[..]);
            root.gather_varcount_into_root(local, &mut part);
        }
        super::count_exchange(buf.len() - local.len(), t0);
        buf
    }

    fn all_to_all(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        self.all_to_all_owned(send.to_vec())
    }

    /// The buffers are joined into one as they are freed, and the received words split off one
    /// sender at a time from the end, so at most about twice the words exchanged are held.
    fn all_to_all_owned(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        assert_eq!(send.len(), self.size, "one buffer per destination rank");
        let t0 = std::time::Instant::now();
        let w = comm();
        let counts: Vec<Count> =
            send.iter().map(|b| Count::try_from(b.len()).expect("a message exceeds 2^31 words")).collect();
        let mut recv_counts = vec![0 as Count; self.size];
        w.all_to_all_into(&counts[..], &mut recv_counts[..]);
        let mut flat = Vec::with_capacity(send.iter().map(Vec::len).sum());
        for b in send {
            flat.extend_from_slice(&b);
        }
        let (sd, rd) = (displacements(&counts), displacements(&recv_counts));
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut buf = vec![0.0; total];
        {
            let part = Partition::new(&flat[..], &counts[..], &sd[..]);
            let mut rpart = PartitionMut::new(&mut buf[..], &recv_counts[..], &rd[..]);
            w.all_to_all_varcount_into(&part, &mut rpart);
        }
        drop(flat);
        super::count_exchange(total - recv_counts[self.rank] as usize, t0);
        let mut out = vec![Vec::new(); self.size];
        for r in (0..self.size).rev() {
            out[r] = buf.split_off(rd[r] as usize);
            buf.shrink_to_fit();
        }
        out
    }

    /// One collective: Min and Max by MPI_Allreduce (exact in any order), Sum by gathering the
    /// equal-length rows (no count exchange) and adding them in rank order.
    fn all_reduce(&self, x: &mut [f64], op: Reduce) {
        let t0 = std::time::Instant::now();
        let w = comm();
        if op == Reduce::Sum {
            let mut all = vec![0.0; x.len() * self.size];
            w.all_gather_into(&x[..], &mut all[..]);
            super::reduce_rows(&all, x, op);
        } else {
            let mine = x.to_vec();
            let sop = if op == Reduce::Min { SystemOperation::min() } else { SystemOperation::max() };
            w.all_reduce_into(&mine[..], x, sop);
        }
        super::count_exchange(x.len() * (self.size - 1), t0);
    }

    fn any(&self, flag: bool) -> bool {
        let t0 = std::time::Instant::now();
        let (mine, mut all) = (flag as i32, 0i32);
        comm().all_reduce_into(&mine, &mut all, SystemOperation::max());
        super::count_exchange(0, t0);
        all != 0
    }

    fn handle(&self) -> std::sync::Arc<dyn Comm> {
        std::sync::Arc::new(*self)
    }

    fn abort(&self, code: i32) -> ! {
        comm().abort(code)
    }
}

/// Start of each rank's words in a buffer of `counts` words per rank.
fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0 as Count, |acc, &c| {
            let d = *acc;
            *acc = acc.checked_add(c).expect("the exchange exceeds 2^31 words");
            Some(d)
        })
        .collect()
}
