//! Export and import of the tree solver's state for exact restarts: the octree's structure
//! (kept between rebuilds and only refreshed, see `gravity.tree_rebuild_fraction`), the
//! evaluation count since the last build, and the relative criterion's |a_old|. The walk
//! groups are not stored: they are a function of the structure and `group_size`, recomputed on
//! import exactly as after a build.

use super::{Node, Octree, TreeGravity};
use crate::io::checkpoint::Record;
use crate::particles::Particles;

impl Octree {
    /// The structure (node cubes, links and particle order); moments are recomputed on import.
    pub(super) fn export_structure(&self) -> Record<'_> {
        let mut r = Record::new();
        let nd = &self.nodes;
        r.put_u64s("order", self.order.iter().map(|&i| i as u64).collect::<Vec<_>>());
        r.put_vec3s("center", nd.iter().map(|n| n.center).collect::<Vec<_>>());
        r.put_f64s("half", nd.iter().map(|n| n.half).collect::<Vec<_>>());
        r.put_u64s("first", nd.iter().map(|n| n.first as u64).collect::<Vec<_>>());
        r.put_u64s("count", nd.iter().map(|n| n.count as u64).collect::<Vec<_>>());
        r.put_u64s("next", nd.iter().map(|n| n.next as u64).collect::<Vec<_>>());
        r.put_u8s("leaf", nd.iter().map(|n| n.leaf as u8).collect::<Vec<_>>());
        r.put_u64("depth", self.depth as u64);
        r
    }

    /// A tree with the exported structure over the particles `p` (moments as after a refresh).
    pub(super) fn import_structure(r: &Record, p: &Particles) -> Result<Octree, String> {
        let n = p.len();
        let order: Vec<usize> = r.u64s("order", Some(n))?.iter().map(|&i| i as usize).collect();
        let mut seen = vec![false; n];
        for &i in &order {
            if i >= n || std::mem::replace(&mut seen[i], true) {
                return Err(format!("tree order is not a permutation of the {n} particles"));
            }
        }
        let half = r.f64s("half", None)?;
        let m = half.len();
        let center = r.vec3s("center", m)?;
        let idx = |name: &str| r.u64s(name, Some(m));
        let (first, count, next) = (idx("first")?, idx("count")?, idx("next")?);
        let leaf = r.u8s("leaf", Some(m))?;
        let mut nodes = Vec::with_capacity(m);
        for k in 0..m {
            if first[k] + count[k] > n as u64 || next[k] > m as u64 || next[k] <= k as u64 {
                return Err(format!("tree node {k} has out-of-range links"));
            }
            nodes.push(Node {
                center: center[k],
                half: half[k],
                first: first[k] as u32,
                count: count[k] as u32,
                next: next[k] as u32,
                leaf: leaf[k] != 0,
                ..Default::default()
            });
        }
        let mut rank = vec![0u32; n];
        for (k, &i) in order.iter().enumerate() {
            rank[i] = k as u32;
        }
        let mut t = Octree {
            nodes,
            pos: order.iter().map(|&i| p.pos[i]).collect(),
            mass: order.iter().map(|&i| p.mass[i]).collect(),
            eps: order.iter().map(|&i| p.softening[i]).collect(),
            order: order.iter().map(|&i| i as u32).collect(),
            rank,
            depth: r.u64("depth")? as usize,
        };
        if m > 0 {
            t.compute_moments(false);
        }
        Ok(t)
    }
}

impl TreeGravity {
    /// Everything carried from one call to the next.
    pub fn export_state(&self) -> Record<'_> {
        let mut r = Record::new();
        r.put_u64s("old_ids", &self.old_ids);
        r.put_f64s("old_acc", &self.old_acc);
        r.put_u64s("built_ids", &self.built_ids);
        r.put_u64("evals_since_build", self.evals_since_build as u64);
        r.put_u64("interactions", self.interactions);
        r.put_record("tree", self.tree.export_structure());
        r
    }

    /// Restore [`TreeGravity::export_state`] for the particles `p` it was saved with.
    pub fn import_state(&mut self, r: &Record, p: &Particles) -> Result<(), String> {
        let old_ids = r.u64s("old_ids", None)?.to_vec();
        let old_acc = r.f64s("old_acc", Some(old_ids.len()))?.to_vec();
        let built_ids = r.u64s("built_ids", None)?.to_vec();
        // a tree built on other particles is rebuilt at the next call anyway
        let tree = if built_ids == p.id { Octree::import_structure(r.record("tree")?, p)? } else { Octree::default() };
        (self.old_ids, self.old_acc, self.built_ids) = (old_ids, old_acc, built_ids);
        // the walk groups are rebuilt from the imported structure, as after a build
        self.set_tree(tree);
        self.evals_since_build = r.u64("evals_since_build")? as usize;
        self.interactions = r.u64("interactions")?;
        Ok(())
    }
}
