//! Particle samples of standard self-gravitating systems (G = M = 1 units), used by the gravity
//! tests, benchmarks and the `plummer` / `evrard` problems. All are reproducible from their seed.

use crate::particles::{Kind, Particles};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` equal-mass (total mass `m_total`) particles of `kind`, uniformly random inside a sphere of
/// radius `radius` at the origin, at rest, softening `eps`.
pub fn uniform_sphere(n: usize, radius: f64, m_total: f64, eps: f64, kind: Kind, seed: u64) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Particles::new(3);
    let m = m_total / n as f64;
    while p.len() < n {
        let x: [f64; 3] = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        if x[0] * x[0] + x[1] * x[1] + x[2] * x[2] < 1.0 {
            let id = p.len() as u64;
            p.push(kind, id, m, [radius * x[0], radius * x[1], radius * x[2]], [0.0; 3]);
        }
    }
    p.softening.iter_mut().for_each(|e| *e = eps);
    p
}

/// Isotropic Plummer sphere (Aarseth, Hénon & Wielen 1974) of total mass 1 and scale radius
/// `a` (G = 1): density ρ = 3/(4π a³) (1 + r²/a²)^(−5/2), in virial equilibrium, centre of mass
/// and mean velocity removed. Radii are truncated at 30 a (0.4% of the mass lies beyond).
/// All particles are dark matter with softening `eps`.
pub fn plummer_sphere(n: usize, a: f64, eps: f64, seed: u64) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Particles::new(3);
    let m = 1.0 / n as f64;
    while p.len() < n {
        let x1: f64 = rng.random_range(1e-10..1.0);
        let r = 1.0 / (x1.powf(-2.0 / 3.0) - 1.0).sqrt();
        if r > 30.0 {
            continue;
        }
        let dir = random_direction(&mut rng);
        // Speed: q = v / v_esc from g(q) ∝ q² (1 − q²)^(7/2), by rejection (max of g < 0.1).
        let q = loop {
            let q: f64 = rng.random_range(0.0..1.0);
            let y: f64 = rng.random_range(0.0..0.1);
            if y < q * q * (1.0 - q * q).powf(3.5) {
                break q;
            }
        };
        let v = q * 2f64.sqrt() * (1.0 + r * r).powf(-0.25) / a.sqrt();
        let vdir = random_direction(&mut rng);
        let id = p.len() as u64;
        p.push(
            Kind::DarkMatter,
            id,
            m,
            [a * r * dir[0], a * r * dir[1], a * r * dir[2]],
            [v * vdir[0], v * vdir[1], v * vdir[2]],
        );
    }
    recentre(&mut p);
    p.softening.iter_mut().for_each(|e| *e = eps);
    p
}

/// Evrard (1988) sphere: gas of total mass 1 and radius 1 with ρ = 1/(2π r) (M(r) = r²), at rest.
/// Built as GADGET-2's `gassphere` is: a cubic lattice inside the unit sphere, stretched radially
/// r → r^(3/2) so that the uniform lattice density becomes ∝ 1/r. `n` is the approximate number
/// of particles (the lattice spacing is chosen for it). Softening `eps`.
pub fn evrard_sphere(n: usize, eps: f64) -> Particles {
    let k = ((n as f64) * 6.0 / std::f64::consts::PI).cbrt().round().max(2.0) as i64;
    let dx = 2.0 / k as f64;
    let mut pts = Vec::new();
    for i in 0..k {
        for j in 0..k {
            for l in 0..k {
                let x = [-1.0 + (i as f64 + 0.5) * dx, -1.0 + (j as f64 + 0.5) * dx, -1.0 + (l as f64 + 0.5) * dx];
                let r0 = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                if r0 < 1.0 {
                    let s = r0.sqrt(); // r = r0^(3/2) ⇒ x · r0^(1/2)
                    pts.push([x[0] * s, x[1] * s, x[2] * s]);
                }
            }
        }
    }
    let mut p = Particles::new(3);
    let m = 1.0 / pts.len() as f64;
    for (id, x) in pts.into_iter().enumerate() {
        p.push(Kind::Gas, id as u64, m, x, [0.0; 3]);
    }
    p.softening.iter_mut().for_each(|e| *e = eps);
    p
}

fn random_direction(rng: &mut ChaCha8Rng) -> [f64; 3] {
    let z: f64 = rng.random_range(-1.0..1.0);
    let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let s = (1.0 - z * z).sqrt();
    [s * phi.cos(), s * phi.sin(), z]
}

/// Remove the mass-weighted mean position and velocity.
pub fn recentre(p: &mut Particles) {
    let mt: f64 = p.mass.iter().sum();
    let (mut cx, mut cv) = ([0.0; 3], [0.0; 3]);
    for i in 0..p.len() {
        for c in 0..3 {
            cx[c] += p.mass[i] * p.pos[i][c] / mt;
            cv[c] += p.mass[i] * p.vel[i][c] / mt;
        }
    }
    for i in 0..p.len() {
        for c in 0..3 {
            p.pos[i][c] -= cx[c];
            p.vel[i][c] -= cv[c];
        }
    }
}

/// `n` equal-mass (total 1) dark-matter particles in the periodic unit cube, softening 0: half in
/// 8 Plummer-like clumps (scale 0.02, radii cut at 0.2, the first clump straddling three box
/// faces, wrapped into [0, 1)), half uniform — density contrasts ~10⁴ as in an evolved
/// cosmological box. Used by the TreePM tests and the gravity profile workload.
pub fn clustered_box(n: usize, seed: u64) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres: Vec<[f64; 3]> =
        (0..8).map(|k| if k == 0 { [0.01, 0.5, 0.99] } else { [rng.random(), rng.random(), rng.random()] }).collect();
    let mut pos = Vec::with_capacity(n);
    while pos.len() < n {
        if pos.len() % 2 == 0 {
            let c = centres[pos.len() / 2 % 8];
            let r = 0.02 / (rng.random_range(1e-6f64..1.0).powf(-2.0 / 3.0) - 1.0).sqrt();
            if r > 0.2 {
                continue;
            }
            let (u, phi): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(0.0..std::f64::consts::TAU));
            let s = (1.0 - u * u).sqrt();
            let d = [r * s * phi.cos(), r * s * phi.sin(), r * u];
            pos.push(std::array::from_fn(|k| (c[k] + d[k]).rem_euclid(1.0)));
        } else {
            pos.push([rng.random(), rng.random(), rng.random()]);
        }
    }
    let mut p = Particles::new(3);
    for (i, x) in pos.into_iter().enumerate() {
        p.push(Kind::DarkMatter, i as u64, 1.0 / n as f64, x, [0.0; 3]);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plummer_mass_profile_and_virial_ratio() {
        let p = plummer_sphere(20000, 1.0, 0.0, 7);
        // Half-mass radius of a Plummer sphere: a / sqrt(2^(2/3) − 1) = 1.3048 a.
        let mut r: Vec<f64> = p.pos.iter().map(|x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()).collect();
        r.sort_by(f64::total_cmp);
        let r_half = r[r.len() / 2];
        assert!((r_half / 1.3048 - 1.0).abs() < 0.03, "r_half = {r_half}");
        // Kinetic energy 3π/64 (W = −3π/32) of the untruncated model.
        let t: f64 = (0..p.len()).map(|i| 0.5 * p.mass[i] * p.vel[i].iter().map(|v| v * v).sum::<f64>()).sum();
        assert!((t / (3.0 * std::f64::consts::PI / 64.0) - 1.0).abs() < 0.03, "T = {t}");
    }

    #[test]
    fn evrard_mass_profile() {
        let p = evrard_sphere(5000, 0.0);
        assert!((p.len() as f64 / 5000.0 - 1.0).abs() < 0.1, "n = {}", p.len());
        // M(<r) = r²: check at r = 0.5 (quarter of the mass).
        let inside = p.pos.iter().filter(|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2] < 0.25).count();
        assert!((inside as f64 / p.len() as f64 - 0.25).abs() < 0.02, "{inside}");
    }
}
