//! Field growth (M-14, paper Fig. 2): per gas particle |B|/|B_init| against ρ/ρ_init, both in
//! comoving form (B a², ρ a³), particles matched by id between two snapshots. Flux freezing in
//! isotropic compression gives |B| ∝ ρ^{2/3}.

use crate::analysis::stats::percentile;
use crate::particles::Particles;
use std::collections::HashMap;

/// Matched particle ratios.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Growth {
    /// ρ/ρ_init (comoving).
    pub density_ratio: Vec<f64>,
    /// |B|/|B_init| (comoving).
    pub field_ratio: Vec<f64>,
    /// Alfvén / sound speed ratio at the later snapshot.
    pub alfven_over_sound: Vec<f64>,
}

/// Match gas particles by id between `init` (scale factor `a0`) and `later` (scale factor `a1`)
/// and form the comoving ratios; particles with zero initial |B| or ρ are skipped. `gamma`,
/// `mu` give the sound speed c_s² = γ (γ−1) u (code units), v_A² = B²/(4πρ) (code units).
pub fn field_growth(init: &Particles, a0: f64, later: &Particles, a1: f64, gamma: f64) -> Growth {
    let mut by_id: HashMap<u64, usize> = HashMap::with_capacity(init.n_gas());
    for i in 0..init.n_gas() {
        by_id.insert(init.id[i], i);
    }
    let bnorm = |b: [f64; 3]| (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    let mut g = Growth::default();
    for j in 0..later.n_gas() {
        let Some(&i) = by_id.get(&later.id[j]) else { continue };
        let (b0, b1) = (bnorm(init.gas.b_at(i)) * a0 * a0, bnorm(later.gas.b_at(j)) * a1 * a1);
        let (r0, r1) = (init.gas.rho[i] * a0.powi(3), later.gas.rho[j] * a1.powi(3));
        if b0 <= 0.0 || r0 <= 0.0 || r1 <= 0.0 {
            continue;
        }
        g.density_ratio.push(r1 / r0);
        g.field_ratio.push(b1 / b0);
        let cs2 = gamma * (gamma - 1.0) * later.gas.u[j];
        let va2 = bnorm(later.gas.b_at(j)).powi(2) / (4.0 * std::f64::consts::PI * later.gas.rho[j]);
        g.alfven_over_sound.push(if cs2 > 0.0 { (va2 / cs2).sqrt() } else { f64::INFINITY });
    }
    g
}

/// Least-squares slope of log |B| ratio against log ρ ratio (2/3 for flux freezing).
pub fn growth_slope(g: &Growth) -> f64 {
    let pts: Vec<(f64, f64)> = g
        .density_ratio
        .iter()
        .zip(&g.field_ratio)
        .filter(|(d, b)| **d > 0.0 && **b > 0.0)
        .map(|(d, b)| (d.ln(), b.ln()))
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx).powi(2)));
    sxy / sxx
}

/// Medians of one group of matched particles: ρ/ρ_init, |B|/|B_init| and the excess of the
/// field over flux freezing in isotropic compression, log10[(B/B_init)/(ρ/ρ_init)^{2/3}] (dex;
/// 0 = the line of Fig. 2, the paper's core sits ~1 dex above it).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GroupMedians {
    /// Particles in the group.
    pub n: usize,
    /// Median ρ/ρ_init.
    pub density_ratio: f64,
    /// Median |B|/|B_init|.
    pub field_ratio: f64,
    /// Median excess over (ρ/ρ_init)^{2/3} [dex].
    pub excess_dex: f64,
}

/// Fig. 2 in numbers: the core (the 1% of particles compressed most; the paper's ~10³
/// amplification), all matched gas, and the gas that ended less dense than it started (where
/// ideal MHD allows no growth beyond stretching; a large excess there is numerical).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GrowthSummary {
    /// The 1% of matched particles with the largest ρ/ρ_init.
    pub core_top1pct: GroupMedians,
    /// All matched particles.
    pub all: GroupMedians,
    /// Particles with ρ/ρ_init < 1.
    pub expanded: GroupMedians,
}

fn group(g: &Growth, idx: &[usize]) -> GroupMedians {
    let median = |f: &dyn Fn(usize) -> f64| percentile(&idx.iter().map(|&k| f(k)).collect::<Vec<_>>(), 50.0);
    GroupMedians {
        n: idx.len(),
        density_ratio: median(&|k| g.density_ratio[k]),
        field_ratio: median(&|k| g.field_ratio[k]),
        excess_dex: median(&|k| (g.field_ratio[k] / g.density_ratio[k].powf(2.0 / 3.0)).log10()),
    }
}

/// The medians of [`GrowthSummary`] from matched ratios.
pub fn growth_summary(g: &Growth) -> GrowthSummary {
    let mut order: Vec<usize> = (0..g.density_ratio.len()).collect();
    order.sort_by(|&a, &b| g.density_ratio[b].total_cmp(&g.density_ratio[a]).then(a.cmp(&b)));
    let n_core = order.len().div_ceil(100);
    let expanded: Vec<usize> = (0..g.density_ratio.len()).filter(|&k| g.density_ratio[k] < 1.0).collect();
    GrowthSummary { core_top1pct: group(g, &order[..n_core]), all: group(g, &order), expanded: group(g, &expanded) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;

    #[test]
    fn homologous_compression_gives_two_thirds() {
        // A uniform sphere compressed by factor s in radius: ρ ∝ s⁻³, B ∝ s⁻² (flux freezing).
        let mut a = Particles::new(3);
        let mut b = Particles::new(3);
        for k in 0..50u64 {
            a.push(Kind::Gas, k, 1.0, [0.0; 3], [0.0; 3]);
            b.push(Kind::Gas, 49 - k, 1.0, [0.0; 3], [0.0; 3]);
            a.gas.rho[k as usize] = 1.0;
            a.gas.b[k as usize] = [1.0, 0.0, 0.0];
            a.gas.u[k as usize] = 1.0;
        }
        for j in 0..50usize {
            let s = 1.0 + (49 - j) as f64 * 0.1;
            b.gas.rho[j] = s.powi(3);
            b.gas.b[j] = [0.0, s * s, 0.0];
            b.gas.u[j] = 1.0;
        }
        let g = field_growth(&a, 1.0, &b, 1.0, 5.0 / 3.0);
        assert_eq!(g.density_ratio.len(), 50);
        assert!((growth_slope(&g) - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn summary_medians_and_excess() {
        // 200 particles: ρ ratio 10^(k/50) for k = -50..150, B on the 2/3 line except the
        // expanded ones, which carry 10x too much field (1 dex of excess)
        let mut g = Growth::default();
        for k in -50..150 {
            let d = 10f64.powf(k as f64 / 50.0);
            let b = d.powf(2.0 / 3.0) * if d < 1.0 { 10.0 } else { 1.0 };
            g.density_ratio.push(d);
            g.field_ratio.push(b);
            g.alfven_over_sound.push(0.0);
        }
        let s = growth_summary(&g);
        assert_eq!(s.core_top1pct.n, 2);
        let core = 0.5 * (10f64.powf(149.0 / 50.0) + 10f64.powf(148.0 / 50.0));
        assert!((s.core_top1pct.density_ratio / core - 1.0).abs() < 1e-12);
        assert!(s.core_top1pct.excess_dex.abs() < 1e-12);
        assert_eq!(s.expanded.n, 50);
        assert!((s.expanded.excess_dex - 1.0).abs() < 1e-12);
        assert!(s.all.excess_dex.abs() < 1e-12, "150 of 200 on the line");
    }
}
