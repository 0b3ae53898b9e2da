//! SPMHD plugged into the SPH loops through [`crate::sph::hooks`]: the SPH ∇·B in the density
//! loop ([`DivB`]) and the induction equation, magnetic force, cleaning and resistivity in the
//! force loop ([`MhdForce`]). The SPH code never names MHD; the caller picks these hooks once.

use super::pair::{self, Vec3};
use super::MhdParams;
use crate::sph::hooks::{DensityHook, ForceHook, Travels};
use crate::sph::pair::{PairGeometry, Side};

/// SPH ∇·B of every particle, (1/ρ_a) Σ_b m_b (B_b − B_a)·∇_aW(h_a), in the density loop.
/// `B` holds the field per gas particle: borrowed (`&[Vec3]`) in a run, owned across domains
/// (own particles followed by ghosts, [`Travels::extended`]).
#[derive(Debug, Clone, Copy)]
pub struct DivB<B> {
    /// Magnetic field per gas particle.
    pub b: B,
}

impl<B: AsRef<[Vec3]> + Sync> DensityHook for DivB<B> {
    type Sum = f64;
    const ACTIVE: bool = true;

    #[inline]
    fn pair(&self, sum: &mut f64, a: usize, b: usize, m_b: f64, grad_a: [f64; 3]) {
        let field = self.b.as_ref();
        *sum += pair::div_b(m_b, 1.0, field[a], field[b], grad_a);
    }

    #[inline]
    fn finish(&self, sum: f64, rho: f64) -> f64 {
        if rho > 0.0 {
            sum / rho
        } else {
            0.0
        }
    }
}

impl<B: AsRef<[Vec3]>> Travels for DivB<B> {
    type Row = Vec3;
    type Extended = DivB<Vec<Vec3>>;

    fn row(&self, i: usize) -> Vec3 {
        self.b.as_ref()[i]
    }

    fn extended(&self, ghosts: Vec<Vec3>) -> DivB<Vec<Vec3>> {
        DivB { b: [self.b.as_ref(), &ghosts].concat() }
    }
}

/// Per-particle MHD sums of the force loop.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MhdSum {
    /// dB/dt (induction, cleaning, resistivity).
    pub db_dt: Vec3,
    /// ∇·B conjugate to the cleaning's ∇ψ (0 without cleaning).
    pub div_b: f64,
}

impl crate::parallel::Pack for MhdSum {
    fn pack(&self, out: &mut Vec<f64>) {
        self.db_dt.pack(out);
        self.div_b.pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        MhdSum { db_dt: Vec3::unpack(w), div_b: f64::unpack(w) }
    }
}

/// The MHD pair terms of the force loop ([`MhdParams::pair`]) with the field and ψ̃ they read
/// (borrowed in a run, owned across domains, as for [`DivB`]).
#[derive(Debug, Clone, Copy)]
pub struct MhdForce<'a, B, P> {
    /// The scheme.
    pub par: &'a MhdParams,
    /// Magnetic field per gas particle.
    pub b: B,
    /// Stored ψ̃ = ψ/c_h per gas particle (read only with cleaning).
    pub psi: P,
}

impl<B: AsRef<[Vec3]> + Sync, P: AsRef<[f64]> + Sync> ForceHook for MhdForce<'_, B, P> {
    type Sum = MhdSum;
    const ACTIVE: bool = true;

    #[inline]
    fn pair(
        &self,
        sum: &mut MhdSum,
        a: usize,
        b: usize,
        sa: &Side,
        sb: &Side,
        g: &PairGeometry,
        grad_h: bool,
        vsig: f64,
    ) -> ([f64; 3], f64) {
        let (field, psi) = (self.b.as_ref(), self.psi.as_ref());
        let psi = if self.par.cleaning_sigma.is_some() { (psi[a], psi[b]) } else { (0.0, 0.0) };
        let t = self.par.pair(sa, sb, field[a], field[b], psi, g, grad_h, vsig);
        for c in 0..3 {
            sum.db_dt[c] += t.db[c];
        }
        sum.div_b += t.div_b;
        (t.dv, t.du)
    }
}

impl<'a, B: AsRef<[Vec3]>, P: AsRef<[f64]>> Travels for MhdForce<'a, B, P> {
    type Row = (Vec3, f64);
    type Extended = MhdForce<'a, Vec<Vec3>, Vec<f64>>;

    fn row(&self, i: usize) -> (Vec3, f64) {
        (self.b.as_ref()[i], self.psi.as_ref()[i])
    }

    fn extended(&self, ghosts: Vec<(Vec3, f64)>) -> Self::Extended {
        let (gb, gpsi): (Vec<Vec3>, Vec<f64>) = ghosts.into_iter().unzip();
        MhdForce { par: self.par, b: [self.b.as_ref(), &gb].concat(), psi: [self.psi.as_ref(), &gpsi].concat() }
    }
}

/// The MHD hooks over a field and ψ̃ given for every particle of a check sample
/// (`sph::ghosts::compare_with_one_rank_with`).
#[derive(Debug, Clone)]
pub struct MhdCheck<'a> {
    /// The scheme.
    pub par: &'a MhdParams,
    /// B of every sample particle.
    pub b: Vec<Vec3>,
    /// ψ̃ of every sample particle.
    pub psi: Vec<f64>,
}

impl<'a> MhdCheck<'a> {
    /// A smooth field with noise, B = (sin 2πy, sin 2πz, sin 2πx) + 0.3 × uniform(−½, ½) per
    /// component, and ψ̃ uniform in (−½, ½), at `pos`.
    pub fn random(par: &'a MhdParams, pos: &[Vec3], seed: u64) -> Self {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let tau = std::f64::consts::TAU;
        let b = pos
            .iter()
            .map(|x| {
                let smooth = [(tau * x[1]).sin(), (tau * x[2]).sin(), (tau * x[0]).sin()];
                smooth.map(|s| s + 0.3 * (rng.random::<f64>() - 0.5))
            })
            .collect();
        let psi = pos.iter().map(|_| rng.random::<f64>() - 0.5).collect();
        MhdCheck { par, b, psi }
    }
}

impl<'a> crate::sph::ghosts::CheckHooks for MhdCheck<'a> {
    type Density = DivB<Vec<Vec3>>;
    type DensityGhosted = DivB<Vec<Vec3>>;
    type Force = MhdForce<'a, Vec<Vec3>, Vec<f64>>;
    type ForceGhosted = MhdForce<'a, Vec<Vec3>, Vec<f64>>;

    fn over(&self, idx: &[usize]) -> (Self::Density, Self::Force) {
        let b: Vec<Vec3> = idx.iter().map(|&i| self.b[i]).collect();
        let psi = idx.iter().map(|&i| self.psi[i]).collect();
        (DivB { b: b.clone() }, MhdForce { par: self.par, b, psi })
    }
}

/// The scheme of the checks across domains: every MHD pair term on (tensor force with the
/// v(∇·B) term and the Børve correction, cleaning, resistivity, transverse viscosity), so that
/// each field a ghost brings is read.
pub fn check_scheme() -> MhdParams {
    use crate::config::{MhdConfig, TensileCorrection};
    let c = MhdConfig {
        div_b_term: true,
        tensile_correction: TensileCorrection::Borve,
        cleaning: true,
        resistivity: true,
        transverse_viscosity: 0.5,
        ..Default::default()
    };
    MhdParams::from_config(&c).expect("a valid scheme").expect("MHD on")
}

/// `frozenflux selfcheck`: the SPMHD loops (∇·B in the density loop; dB/dt, the cleaning's ∇·B
/// and the magnetic forces in the force loop) across the world's ranks against one rank, on the
/// clumpy periodic sample of `sph::ghosts::selfcheck` with [`MhdCheck::random`]. Collective.
pub fn selfcheck(comm: &dyn crate::parallel::Comm, n: usize, seed: u64) -> Result<String, String> {
    use crate::sph::ghosts::{compare_with_one_rank_with, Sample};
    use crate::tree::Boundary;
    let sph = crate::sph::SphParams::from_config(&crate::config::SphConfig::default(), 3);
    let mhd = check_scheme();
    let b = Boundary::periodic([1.0; 3]);
    let g = Sample::clumpy(n, b, seed);
    let hooks = MhdCheck::random(&mhd, &g.pos, seed + 1);
    let cuts: Vec<f64> = (1..comm.size()).map(|r| r as f64 / comm.size() as f64).collect();
    let all: Vec<usize> = (0..n).collect();
    let got = compare_with_one_rank_with(comm, &sph, &g, &hooks, &vec![0.0; n], &all, b, &cuts);
    let what = format!("SPMHD across domains, {n} gas particles on {} ranks", comm.size());
    if got == [n, 0, 0] {
        Ok(format!("{what}: ∇·B, dB/dt and magnetic forces bit-identical to one rank"))
    } else {
        Err(format!("{what}: (targets, density differing, force differing) = {got:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SphConfig;
    use crate::parallel::local::run_local;
    use crate::sph::ghosts::{compare_with_one_rank_with, Sample};
    use crate::sph::SphParams;
    use crate::tree::Boundary;

    /// The MHD sums on 2–3 thread ranks equal one rank's bit for bit, open and periodic, with and
    /// without grad-h: every particle active from unknown h, and three quarters active from h
    /// known to 10%. B and ψ̃ travel with the ghosts of both loops: with the ghosts' B read as
    /// zero 401 of 2,000 ∇·B differ on the first case, with their ψ̃ as zero 445 force sums.
    #[test]
    fn mhd_across_ranks_is_bit_identical_to_one_rank() {
        let mhd = check_scheme();
        let n = 2000;
        for grad_h in [false, true] {
            let sph = SphParams::from_config(&SphConfig { grad_h, ..Default::default() }, 3);
            for b in [Boundary::open(), Boundary::periodic([1.0; 3])] {
                let g = Sample::clumpy(n, b, 5);
                let hooks = MhdCheck::random(&mhd, &g.pos, 6);
                let all: Vec<usize> = (0..n).collect();
                let h = known_h(&sph, &g, b);
                let part: Vec<usize> = (0..n).filter(|i| i % 4 != 1).collect();
                for cuts in [vec![0.5], vec![0.2, 0.7]] {
                    for (h_in, set) in [(vec![0.0; n], &all), (h.iter().map(|h| 0.9 * h).collect(), &part)] {
                        let got = run_local(cuts.len() + 1, |c| {
                            compare_with_one_rank_with(c, &sph, &g, &hooks, &h_in, set, b, &cuts)
                        });
                        assert!(got.iter().all(|&r| r == [set.len(), 0, 0]), "cuts {cuts:?}, {b:?}: {got:?}");
                    }
                }
            }
        }
    }

    /// The converged h of every particle of `g` (one rank).
    fn known_h(sph: &SphParams, g: &Sample, b: Boundary) -> Vec<f64> {
        use crate::sph::density::{density, initial_h, DensityInput};
        let n = g.pos.len();
        let tree = crate::tree::Tree::build(&g.pos, &vec![0.0; n], None, b);
        let inp = DensityInput { pos: &g.pos, vel: &g.vel, mass: &g.mass, h: &vec![0.0; n] };
        let all: Vec<usize> = (0..n).collect();
        density(sph, &tree, &inp, &all, initial_h(&g.pos, sph)).iter().map(|r| r.h).collect()
    }
}
