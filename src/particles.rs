//! Structure-of-arrays particle store.
//!
//! Particles are kept ordered by kind — all gas first, then dark matter, then boundary — so the
//! gas fields (`GasFields`) are indexed by the same index as the common arrays, and any contiguous
//! index range (what one MPI rank will own after a space-filling-curve sort) stays a valid slice
//! of every array. Vectors are always 3-component; `dim` says how many of them are dynamical.

use serde::{Deserialize, Serialize};

/// Particle species, numbered as GADGET's `PartType` groups of the snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Kind {
    /// SPH gas (`PartType0`).
    Gas = 0,
    /// High-resolution collisionless dark matter (`PartType1`).
    DarkMatter = 1,
    /// Collisionless boundary particles of the zoom region (`PartType2`).
    Boundary = 2,
}

impl Kind {
    /// All kinds in storage order.
    pub const ALL: [Kind; 3] = [Kind::Gas, Kind::DarkMatter, Kind::Boundary];

    /// The GADGET particle-type number.
    pub fn gadget_type(self) -> usize {
        self as usize
    }
}

/// A particle's position and velocity (e.g. mapped into another frame).
pub type PosVel = ([f64; 3], [f64; 3]);

/// One column of a particle set, whatever its element type (see `Particles::each_column`).
trait Column {
    /// Keep only the elements `r` and give back the memory of the others.
    fn keep(&mut self, r: &std::ops::Range<usize>);
    /// Give back the spare capacity.
    fn shrink(&mut self);
}

impl<T> Column for Vec<T> {
    fn keep(&mut self, r: &std::ops::Range<usize>) {
        self.truncate(r.end);
        self.drain(..r.start);
        self.shrink_to_fit();
    }

    fn shrink(&mut self) {
        self.shrink_to_fit();
    }
}

/// Fields carried only by gas particles; each vector has length `n_gas`, except that the
/// magnetic-field columns (`b`, `db_dt`, `div_b`, `psi`) are empty while `field_stored` is false
/// (gas whose field is zero throughout: [`GasFields::drop_field`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GasFields {
    /// Specific internal energy u.
    pub u: Vec<f64>,
    /// du/dt.
    pub du_dt: Vec<f64>,
    /// SPH density ρ, eq. (3).
    pub rho: Vec<f64>,
    /// Smoothing length h (Monaghan convention: kernel support is 2h).
    pub h: Vec<f64>,
    /// Magnetic field B (code units, Gaussian convention: magnetic pressure B²/8π).
    pub b: Vec<[f64; 3]>,
    /// dB/dt from the induction equation.
    pub db_dt: Vec<[f64; 3]>,
    /// SPH estimate of ∇·B.
    pub div_b: Vec<f64>,
    /// SPH estimate of ∇·v (viscosity switch).
    pub div_v: Vec<f64>,
    /// SPH estimate of |∇×v| (Balsara switch).
    pub curl_v: Vec<f64>,
    /// Divergence-cleaning scalar ψ (0 unless cleaning is on).
    pub psi: Vec<f64>,
    /// Whether the field columns are stored; without them the field reads as zero
    /// ([`GasFields::b_at`]) and pushed gas gets none (64 bytes per gas particle saved).
    pub field_stored: bool,
}

impl Default for GasFields {
    fn default() -> Self {
        Self::zeros(0)
    }
}

impl GasFields {
    /// Gas fields for `n` particles, all zero.
    pub fn zeros(n: usize) -> Self {
        Self {
            u: vec![0.0; n],
            du_dt: vec![0.0; n],
            rho: vec![0.0; n],
            h: vec![0.0; n],
            b: vec![[0.0; 3]; n],
            db_dt: vec![[0.0; 3]; n],
            div_b: vec![0.0; n],
            div_v: vec![0.0; n],
            curl_v: vec![0.0; n],
            psi: vec![0.0; n],
            field_stored: true,
        }
    }

    /// Drop the magnetic-field columns and give back their memory: for gas whose field is zero
    /// and stays zero (no field, so no induction). Afterwards the field reads as zero.
    pub fn drop_field(&mut self) {
        self.b = Vec::new();
        self.db_dt = Vec::new();
        self.div_b = Vec::new();
        self.psi = Vec::new();
        self.field_stored = false;
    }

    /// B of gas particle `i` (zero when the field columns are not stored).
    pub fn b_at(&self, i: usize) -> [f64; 3] {
        if self.field_stored {
            self.b[i]
        } else {
            [0.0; 3]
        }
    }

    /// ∇·B of gas particle `i` (zero when the field columns are not stored).
    pub fn div_b_at(&self, i: usize) -> f64 {
        if self.field_stored {
            self.div_b[i]
        } else {
            0.0
        }
    }

    /// Number of gas particles.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// True when there is no gas.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }
}

/// All particles of a simulation (or of one MPI rank's domain).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Number of spatial dimensions that are dynamical (1, 2 or 3).
    pub dim: usize,
    /// Species, sorted: gas, then dark matter, then boundary.
    pub kind: Vec<Kind>,
    /// Unique particle ids.
    pub id: Vec<u64>,
    /// Masses.
    pub mass: Vec<f64>,
    /// Positions.
    pub pos: Vec<[f64; 3]>,
    /// Velocities.
    pub vel: Vec<[f64; 3]>,
    /// Total accelerations.
    pub acc: Vec<[f64; 3]>,
    /// Gravitational potential per unit mass (diagnostic).
    pub pot: Vec<f64>,
    /// Gravitational softening length ε of eq. (2).
    pub softening: Vec<f64>,
    /// Gas-only fields for indices `0..n_gas()`.
    pub gas: GasFields,
}

/// Ways a particle set can be malformed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParticleError {
    /// Array lengths disagree.
    #[error("particle arrays have inconsistent lengths: {0}")]
    Length(String),
    /// Kinds are not sorted gas → dark matter → boundary.
    #[error("particles are not ordered by kind (gas, dark matter, boundary) at index {0}")]
    Order(usize),
    /// A non-finite or non-physical value.
    #[error("particle id {id}: {quantity} = {value} is not allowed ({allowed})")]
    Value {
        /// Particle id.
        id: u64,
        /// Name of the quantity.
        quantity: &'static str,
        /// Offending value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

impl Particles {
    /// An empty store for a `dim`-dimensional problem.
    pub fn new(dim: usize) -> Self {
        Self { dim, ..Default::default() }
    }

    /// Total number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Number of gas particles (they occupy indices `0..n_gas()`).
    pub fn n_gas(&self) -> usize {
        self.gas.len()
    }

    /// Number of particles of one kind.
    pub fn count(&self, kind: Kind) -> usize {
        self.range(kind).len()
    }

    /// Index range of one kind (contiguous because of the storage order).
    pub fn range(&self, kind: Kind) -> std::ops::Range<usize> {
        let start = self.kind.partition_point(|k| *k < kind);
        let end = self.kind.partition_point(|k| *k <= kind);
        start..end
    }

    /// Room for `n` more particles in the columns every kind has (the gas columns grow as gas
    /// is pushed), so that pushing a known number does not over-allocate.
    pub fn reserve(&mut self, n: usize) {
        self.kind.reserve(n);
        self.id.reserve(n);
        self.mass.reserve(n);
        self.pos.reserve(n);
        self.vel.reserve(n);
        self.acc.reserve(n);
        self.pot.reserve(n);
        self.softening.reserve(n);
    }

    /// Keep only the particles `range` of this set (in their order; the gas among them stays
    /// first) and give back the memory of the others: a rank's share of a set every rank
    /// holds. Panics if `range` reaches past the end.
    pub fn keep_range(&mut self, range: std::ops::Range<usize>) {
        assert!(range.start <= range.end && range.end <= self.len(), "range {range:?} of {} particles", self.len());
        let ng = self.n_gas();
        let gas = range.start.min(ng)..range.end.min(ng);
        self.each_column(&mut |c| c.keep(&range), &mut |c| c.keep(&gas));
    }

    /// Give back every column's spare capacity (pushing grows a column to the next power of two:
    /// up to twice its length, e.g. for generated ICs).
    pub fn shrink_to_fit(&mut self) {
        self.each_column(&mut |c| c.shrink(), &mut |c| c.shrink());
    }

    /// `all` on every column that every kind has, `gas` on every gas column.
    fn each_column(&mut self, all: &mut dyn FnMut(&mut dyn Column), gas: &mut dyn FnMut(&mut dyn Column)) {
        all(&mut self.kind);
        all(&mut self.id);
        for v in [&mut self.mass, &mut self.pot, &mut self.softening] {
            all(v);
        }
        for v in [&mut self.pos, &mut self.vel, &mut self.acc] {
            all(v);
        }
        let g = &mut self.gas;
        for v in [&mut g.u, &mut g.du_dt, &mut g.rho, &mut g.h, &mut g.div_v, &mut g.curl_v] {
            gas(v);
        }
        if g.field_stored {
            for v in [&mut g.div_b, &mut g.psi] {
                gas(v);
            }
            gas(&mut g.b);
            gas(&mut g.db_dt);
        }
    }

    /// Append one particle; gas must be pushed before any other kind (order is checked).
    pub fn push(&mut self, kind: Kind, id: u64, mass: f64, pos: [f64; 3], vel: [f64; 3]) {
        debug_assert!(self.kind.last().is_none_or(|k| *k <= kind), "push out of kind order");
        self.kind.push(kind);
        self.id.push(id);
        self.mass.push(mass);
        self.pos.push(pos);
        self.vel.push(vel);
        self.acc.push([0.0; 3]);
        self.pot.push(0.0);
        self.softening.push(0.0);
        if kind == Kind::Gas {
            let g = &mut self.gas;
            g.u.push(0.0);
            g.du_dt.push(0.0);
            g.rho.push(0.0);
            g.h.push(0.0);
            g.div_v.push(0.0);
            g.curl_v.push(0.0);
            if g.field_stored {
                g.b.push([0.0; 3]);
                g.db_dt.push([0.0; 3]);
                g.div_b.push(0.0);
                g.psi.push(0.0);
            }
        }
    }

    /// Check lengths, kind order and finiteness/positivity of the basic fields.
    pub fn validate(&self) -> Result<(), ParticleError> {
        let n = self.len();
        for (name, len) in [
            ("kind", self.kind.len()),
            ("mass", self.mass.len()),
            ("pos", self.pos.len()),
            ("vel", self.vel.len()),
            ("acc", self.acc.len()),
            ("pot", self.pot.len()),
            ("softening", self.softening.len()),
        ] {
            if len != n {
                return Err(ParticleError::Length(format!("{name} has {len}, id has {n}")));
            }
        }
        if let Some(i) = self.kind.windows(2).position(|w| w[0] > w[1]) {
            return Err(ParticleError::Order(i + 1));
        }
        let ng = self.count(Kind::Gas);
        let g = &self.gas;
        let ng_field = if g.field_stored { ng } else { 0 };
        for (name, len, want) in [
            ("u", g.u.len(), ng),
            ("du_dt", g.du_dt.len(), ng),
            ("rho", g.rho.len(), ng),
            ("h", g.h.len(), ng),
            ("b", g.b.len(), ng_field),
            ("db_dt", g.db_dt.len(), ng_field),
            ("div_b", g.div_b.len(), ng_field),
            ("div_v", g.div_v.len(), ng),
            ("curl_v", g.curl_v.len(), ng),
            ("psi", g.psi.len(), ng_field),
        ] {
            if len != want {
                return Err(ParticleError::Length(format!("gas field {name} has {len}, not {want} (gas count {ng})")));
            }
        }
        for i in 0..n {
            let bad = |quantity, value, allowed| ParticleError::Value { id: self.id[i], quantity, value, allowed };
            if !(self.mass[i] > 0.0 && self.mass[i].is_finite()) {
                return Err(bad("mass", self.mass[i], "finite and > 0"));
            }
            for c in 0..3 {
                if !self.pos[i][c].is_finite() {
                    return Err(bad("position", self.pos[i][c], "finite"));
                }
                if !self.vel[i][c].is_finite() {
                    return Err(bad("velocity", self.vel[i][c], "finite"));
                }
            }
            if i < ng {
                if !(self.gas.u[i] >= 0.0 && self.gas.u[i].is_finite()) {
                    return Err(bad("internal energy", self.gas.u[i], "finite and >= 0"));
                }
                if let Some(&b) = self.gas.b_at(i).iter().find(|c| !c.is_finite()) {
                    return Err(bad("magnetic field", b, "finite"));
                }
            }
        }
        Ok(())
    }

    /// Total mass of one kind.
    pub fn total_mass(&self, kind: Kind) -> f64 {
        self.mass[self.range(kind)].iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Particles {
        let mut p = Particles::new(3);
        p.push(Kind::Gas, 1, 1.0, [0.0; 3], [0.0; 3]);
        p.push(Kind::Gas, 2, 1.0, [1.0, 0.0, 0.0], [0.0; 3]);
        p.push(Kind::DarkMatter, 3, 20.0, [0.0; 3], [0.0; 3]);
        p.push(Kind::Boundary, 4, 100.0, [5.0; 3], [0.0; 3]);
        p
    }

    #[test]
    fn ranges_follow_kind_order() {
        let p = sample();
        assert_eq!(p.range(Kind::Gas), 0..2);
        assert_eq!(p.range(Kind::DarkMatter), 2..3);
        assert_eq!(p.range(Kind::Boundary), 3..4);
        assert_eq!(p.n_gas(), 2);
        assert_eq!(p.total_mass(Kind::Gas), 2.0);
        p.validate().unwrap();
    }

    /// A kept range holds those particles' every column, the gas fields of its gas only.
    #[test]
    fn keep_range_keeps_the_range_and_its_gas() {
        for (r, ids, ng) in [(1..3, vec![2, 3], 1), (0..2, vec![1, 2], 2), (2..4, vec![3, 4], 0), (1..1, vec![], 0)] {
            let mut p = sample();
            p.gas.u = vec![10.0, 20.0];
            p.pos[2] = [7.0; 3];
            p.keep_range(r.clone());
            assert_eq!(p.id, ids, "{r:?}");
            assert_eq!(p.n_gas(), ng, "{r:?}");
            p.validate().unwrap();
            if r == (1..3) {
                assert_eq!((p.gas.u.clone(), p.pos[1], p.mass.clone()), (vec![20.0], [7.0; 3], vec![1.0, 20.0]));
            }
        }
    }

    /// Without the field columns a set still keeps ranges, pushes gas and validates, and its
    /// field reads as zero; a stray field column is refused.
    #[test]
    fn dropped_field_columns_stay_dropped() {
        let mut p = sample();
        p.gas.b[1] = [1.0, 2.0, 3.0];
        assert_eq!(p.gas.b_at(1), [1.0, 2.0, 3.0]);
        p.gas.drop_field();
        assert_eq!((p.gas.b.capacity(), p.gas.psi.capacity(), p.gas.b_at(1), p.gas.div_b_at(1)), (0, 0, [0.0; 3], 0.0));
        p.validate().unwrap();
        p.keep_range(1..4);
        p.validate().unwrap();
        let mut q = Particles::new(3);
        q.gas.drop_field();
        q.push(Kind::Gas, 7, 1.0, [0.0; 3], [0.0; 3]);
        assert_eq!((q.gas.u.len(), q.gas.b.len(), q.gas.db_dt.len()), (1, 0, 0));
        q.validate().unwrap();
        q.gas.div_b.push(0.0);
        assert!(matches!(q.validate(), Err(ParticleError::Length(_))));
    }

    #[test]
    fn validate_rejects_bad_values() {
        let mut p = sample();
        p.mass[2] = -1.0;
        assert!(matches!(p.validate(), Err(ParticleError::Value { id: 3, quantity: "mass", .. })));
        let mut p = sample();
        p.gas.u[1] = f64::NAN;
        assert!(matches!(p.validate(), Err(ParticleError::Value { id: 2, .. })));
        let mut p = sample();
        p.kind.swap(2, 3);
        assert_eq!(p.validate(), Err(ParticleError::Order(3)));
    }
}
