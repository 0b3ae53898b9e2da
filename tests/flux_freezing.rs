//! Flux freezing in expanding frames, against analytic answers (issue 11, item 1).
//!
//! A Zel'dovich pancake (one plane wave along x, EdS, cold gas that is all the matter) is
//! integrated from z = 15 to 0.8 of its shell-crossing scale factor. The flow is the Hubble
//! flow plus a plane-parallel peculiar flow, so ideal MHD gives per particle:
//! - B ∥ k: B a² constant (compression along B does not change it);
//! - B ⊥ k: B a² / (ρ a³) constant (the field lines are compressed with the gas).
//!
//! Both frames are tested: the paper's (isolated sphere in physical coordinates, Hubble flow in
//! the velocities, the flow taken out of the SPH sums) and the comoving periodic box. A third
//! check: a uniform field in a periodic box with random linear perturbations keeps its
//! volume-weighted mean ⟨B a²⟩ (the flux through the box) constant.
//!
//! What a wrong scheme does here: with the Hubble flow inside the SPH sums (the old physical
//! frame) the SPH estimate of ∇(H r) is H·Nᵀ, not H·I, and B a² drifts by several per cent in
//! the interior of the pancake sphere and by factors at its surface; a missing −2HB term or a
//! wrong ∇·v sign moves the ratios by O(1).

use frozenflux::config::Config;
use frozenflux::cosmology::Cosmology;
use frozenflux::gravity::{GravitySolver, TreeGravity, TreeParams, TreePm, TreePmParams};
use frozenflux::integrate::{Boundary, Comoving, HubbleFlow, Integrator};
use frozenflux::particles::{Kind, Particles};
use frozenflux::units::UnitSystem;
use std::f64::consts::PI;

mod results;

/// Which frame integrates the pancake.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Frame {
    /// Isolated lattice sphere in physical coordinates with the Hubble flow taken out of the sums.
    Physical,
    /// The same sphere with the Hubble flow left inside the SPH sums (the scheme before the fix).
    PhysicalInSums,
    /// Periodic comoving box with TreePM.
    Comoving,
}

/// Per-particle flux-freezing ratios of the pancake's interior at the end.
struct Interior {
    /// (B a²)_end / (B a²)_start for every interior particle.
    ba2: Vec<f64>,
    /// (B a² / ρ a³)_end / (B a² / ρ a³)_start.
    b_over_rho: Vec<f64>,
    /// Largest ρ a³ growth of the interior (how far the pancake went).
    max_compression: f64,
    /// Sphere only: flux Φ = B a² · (e₁ × e₂) through the material surface element spanned by
    /// the particle's lattice neighbours across the field (comoving), end over start. Alfvén's
    /// theorem makes it 1 whatever the flow, so the sphere's own non-planar flows (a finite sheet
    /// contracts in its plane) do not enter. Used for B ∥ k only: for B ⊥ k the element spans
    /// the compressed axis, where lattice central differences at 8 cells per wavelength misjudge
    /// the Zel'dovich stretch 1 − kA cos(kq) by the factor sin(kd)/(kd) on its cosine (~40% at
    /// k A = 0.8).
    flux: Vec<f64>,
}

/// The ratios of [`Interior`] for every particle of a pancake run, with each particle's starting
/// distance from the sphere's centre in wavelengths (0 in the periodic box, where every particle
/// counts).
struct Pancake {
    r0_waves: Vec<f64>,
    ba2: Vec<f64>,
    b_over_rho: Vec<f64>,
    compression: Vec<f64>,
    flux: Vec<Option<f64>>,
}

/// The sphere's interior measured by the tests: within 0.35 wavelengths (physical, at the start)
/// of the centre; farther out the truncated wave's tidal field adds transverse flows of ~1%.
const R_IN_WAVES: f64 = 0.35;

impl Pancake {
    /// The particles that start within `r_in` wavelengths of the centre.
    fn interior(&self, r_in: f64) -> Interior {
        let inside: Vec<usize> = (0..self.r0_waves.len()).filter(|&i| self.r0_waves[i] <= r_in).collect();
        Interior {
            ba2: inside.iter().map(|&i| self.ba2[i]).collect(),
            b_over_rho: inside.iter().map(|&i| self.b_over_rho[i]).collect(),
            max_compression: inside.iter().map(|&i| self.compression[i]).fold(0.0, f64::max),
            flux: inside.iter().filter_map(|&i| self.flux[i]).collect(),
        }
    }
}

/// Lattice cells per wavelength: the periodic box is one wavelength of 16 cells; the sphere
/// (radius 1.5 wavelengths of 8 cells, so that its edge is far from the central pancake and the
/// truncated wave's tidal field is small there) holds ~7,200 particles.
const BOX_CELLS: usize = 16;
const SPHERE_CELLS_PER_WAVE: usize = 8;
const SPHERE_RADIUS_WAVES: f64 = 1.5;

fn eds() -> (Cosmology, UnitSystem) {
    (Cosmology::new(1.0, 0.0, 0.5).unwrap(), UnitSystem::cluster())
}

/// Lattice (comoving spacing d) of gas carrying all the matter, displaced by the growing mode
/// ψ = −A(a) sin(k q_x) x̂ with k A(a_cross) = 1 (the pancake forms at q_x = 0), uniform field
/// `b_dir` × 1 nG comoving. Returns the particles and the wavelength (comoving).
fn pancake_particles(sphere: bool, b_dir: [f64; 3], a0: f64, a_cross: f64) -> (Particles, f64, Vec<[i64; 3]>) {
    let (cosmo, units) = eds();
    let lambda = 16_000.0; // comoving kpc
    let cells = if sphere { SPHERE_CELLS_PER_WAVE } else { BOX_CELLS };
    let d = lambda / cells as f64;
    let k = 2.0 * PI / lambda;
    let amp = a0 / (a_cross * k); // EdS: D ∝ a
    let m = cosmo.rho_mean_matter0(&units) * d * d * d;
    let hub = cosmo.hubble_rate(a0, &units);
    let b_code = 1e-9 / (a0 * a0) / units.magnetic_gauss();
    let r_max = SPHERE_RADIUS_WAVES * lambda;
    let half = (r_max / d).ceil() as i64;
    let span: Vec<i64> = if sphere { (-half..half).collect() } else { (0..cells as i64).collect() };
    let mut p = Particles::new(3);
    let mut cells_of = Vec::new();
    for &i in &span {
        for &j in &span {
            for &kk in &span {
                let q = [(i as f64 + 0.5) * d, (j as f64 + 0.5) * d, (kk as f64 + 0.5) * d];
                if sphere && (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt() > r_max {
                    continue;
                }
                let psi = -amp * (k * q[0]).sin();
                let x = [a0 * (q[0] + psi), a0 * q[1], a0 * q[2]];
                // physical peculiar velocity a H f ψ (f = 1 in EdS)
                let vpec = a0 * hub * psi;
                let v = if sphere { [hub * x[0] + vpec, hub * x[1], hub * x[2]] } else { [vpec, 0.0, 0.0] };
                let id = p.len() as u64;
                p.push(Kind::Gas, id, m, x, v);
                cells_of.push([i, j, kk]);
            }
        }
    }
    for i in 0..p.len() {
        p.gas.u[i] = 1.0; // ~100 K: cold
        p.gas.b[i] = [b_code * b_dir[0], b_code * b_dir[1], b_code * b_dir[2]];
    }
    p.softening.iter_mut().for_each(|e| *e = a0 * d / 10.0);
    (p, lambda, cells_of)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Comoving flux B a² · (e₁ × e₂) through the material element of lattice cell `c`, spanned by
/// the central differences of its neighbours' comoving positions along the two lattice axes
/// across `b_dir` (None at the edge of the lattice).
fn material_flux(
    pos: &[[f64; 3]],
    b: [f64; 3],
    a: f64,
    c: [i64; 3],
    b_dir: [f64; 3],
    index: &std::collections::HashMap<[i64; 3], usize>,
) -> Option<f64> {
    let axis = (0..3).find(|&k| b_dir[k] != 0.0)?;
    let (k1, k2) = ((axis + 1) % 3, (axis + 2) % 3);
    let edge = |k: usize| -> Option<[f64; 3]> {
        let (mut up, mut dn) = (c, c);
        up[k] += 1;
        dn[k] -= 1;
        let (pu, pd) = (pos[*index.get(&up)?], pos[*index.get(&dn)?]);
        Some([(pu[0] - pd[0]) / (2.0 * a), (pu[1] - pd[1]) / (2.0 * a), (pu[2] - pd[2]) / (2.0 * a)])
    };
    let n = cross(edge(k1)?, edge(k2)?);
    Some(a * a * (b[0] * n[0] + b[1] * n[1] + b[2] * n[2]))
}

fn run_pancake(frame: Frame, b_dir: [f64; 3], grad_h: bool) -> Pancake {
    let (cosmo, units) = eds();
    let (a0, a_cross) = (1.0 / 16.0, 0.5);
    let a1 = 0.8 * a_cross;
    let sphere = frame != Frame::Comoving;
    let (p, l, cells) = pancake_particles(sphere, b_dir, a0, a_cross);
    let index: std::collections::HashMap<[i64; 3], usize> = cells.iter().enumerate().map(|(i, c)| (*c, i)).collect();
    let start = p.clone();
    let mut cfg = Config::default();
    cfg.sph.grad_h = grad_h;
    let (t0, t1) = (cosmo.time(a0, &units), cosmo.time(a1, &units));
    cfg.run.t_begin = t0;
    cfg.timestep.max_dt = (t1 - t0) / 64.0;
    let h0 = cosmo.h0_code(&units);
    let tree = TreeParams::new(units.g);
    let integ = if sphere {
        let g: Box<dyn GravitySolver> = Box::new(TreeGravity::new(tree));
        let integ = Integrator::new(p, &cfg, Some(g), Boundary::open()).unwrap();
        match frame {
            Frame::Physical => integ.with_hubble_flow(HubbleFlow { cosmo, h0, centre: [0.0; 3] }).unwrap(),
            _ => integ,
        }
    } else {
        let pm = TreePmParams { tree, box_size: l, pm_grid: 32, asmth: 1.25, rcut: 4.5, pm_min_active: 0.1 };
        Integrator::new(p, &cfg, Some(Box::new(TreePm::new(pm))), Boundary::open())
            .unwrap()
            .with_comoving(Comoving { cosmo, h0, box_size: l })
            .unwrap()
    };
    let mut integ = integ;
    // the starting density (the integrator computes it at its first step)
    integ.advance_to(t0 + 1e-6 * (t1 - t0)).unwrap();
    let rho0: Vec<f64> = integ.physical_particles().gas.rho.clone();
    let a_first = cosmo.a_of_time(integ.time(), &units);
    integ.advance_to(t1).unwrap();
    let end = integ.physical_particles();
    let mut end_pos = vec![[0.0; 3]; end.len()];
    let mut end_b = vec![[0.0; 3]; end.len()];
    for i in 0..end.n_gas() {
        end_pos[end.id[i] as usize] = end.pos[i];
        end_b[end.id[i] as usize] = end.gas.b[i];
    }
    let mut out = Pancake { r0_waves: vec![], ba2: vec![], b_over_rho: vec![], compression: vec![], flux: vec![] };
    for i in 0..end.n_gas() {
        let id = end.id[i] as usize;
        let x0 = start.pos[id];
        out.r0_waves.push(if sphere { norm(x0) / (l * a0) } else { 0.0 });
        let b0 = norm(start.gas.b[id]) * a0 * a0;
        let b1 = norm(end.gas.b[i]) * a1 * a1;
        let c = (end.gas.rho[i] * a1.powi(3)) / (rho0[id] * a_first.powi(3));
        out.compression.push(c);
        out.ba2.push(b1 / b0);
        out.b_over_rho.push(b1 / b0 / c);
        out.flux.push(if sphere {
            let f0 = material_flux(&start.pos, start.gas.b[id], a0, cells[id], b_dir, &index);
            let f1 = material_flux(&end_pos, end_b[id], a1, cells[id], b_dir, &index);
            f0.zip(f1).map(|(f0, f1)| f1 / f0)
        } else {
            None
        });
    }
    out
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Largest |r − 1| over the particles.
fn worst(r: &[f64]) -> f64 {
    r.iter().map(|x| (x - 1.0).abs()).fold(0.0, f64::max)
}

/// Quantile `q` of |r − 1|.
fn quantile(r: &[f64], q: f64) -> f64 {
    let mut d: Vec<f64> = r.iter().map(|x| (x - 1.0).abs()).collect();
    d.sort_by(f64::total_cmp);
    d[((d.len() - 1) as f64 * q) as usize]
}

/// Runs B ∥ k and B ⊥ k; returns (worst B ∥ k ratio, worst B ⊥ k ratio, compression, worst
/// B ∥ k material-flux ratio (sphere only; 0 in the box)).
fn check(frame: Frame, grad_h: bool) -> (f64, f64, f64, f64) {
    let par = run_pancake(frame, [1.0, 0.0, 0.0], grad_h).interior(R_IN_WAVES);
    let perp = run_pancake(frame, [0.0, 1.0, 0.0], grad_h).interior(R_IN_WAVES);
    let (w_par, w_perp) = (worst(&par.ba2), worst(&perp.b_over_rho));
    println!(
        "{frame:?} grad_h={grad_h}: {} interior particles, compression up to {:.2}; B∥k: |B a²/B0 a0² − 1| median \
         {:.2e}, 95% {:.2e}, max {w_par:.2e}; B⊥k: |(B a²/ρ a³)/(…)₀ − 1| median {:.2e}, 95% {:.2e}, max {w_perp:.2e}",
        par.ba2.len(),
        perp.max_compression,
        quantile(&par.ba2, 0.5),
        quantile(&par.ba2, 0.95),
        quantile(&perp.b_over_rho, 0.5),
        quantile(&perp.b_over_rho, 0.95),
    );
    let w_flux = worst(&par.flux);
    if !par.flux.is_empty() {
        println!(
            "  B∥k: flux through the material element across B: |Φ/Φ₀ − 1| median {:.2e} max {w_flux:.2e}",
            quantile(&par.flux, 0.5),
        );
    }
    (w_par, w_perp, perp.max_compression, w_flux)
}

/// The paper's frame and scheme (symmetrised kernel): B ∥ k must keep B a² to 2%. B ⊥ k is
/// printed, not asserted: the symmetrised kernel's ∇·v in the induction equation is not the one
/// that changes the summation density, which costs it 3.7% (median) at 8 cells per wavelength
/// and compression 2.2 (docs/validation/cluster.md); grad-h SPH meets 2% (next test).
#[test]
fn pancake_freezes_the_field_in_the_physical_frame() {
    let (w_par, _, compression, w_flux) = check(Frame::Physical, false);
    assert!(compression > 2.0, "the pancake must have collapsed well past linear: ρ a³ ×{compression}");
    // B a² itself is not asserted in the sphere: its flow is not exactly plane-parallel (the
    // finite sheet contracts in its plane); the flux through material elements is the exact law.
    let _ = w_par;
    assert!(w_flux < 0.02, "B ∥ k: flux through material elements must be conserved, worst deviation {w_flux}");
}

/// Grad-h SPH, whose induction equation uses the density's own ∇·v: both analytic ratios to 2%
/// in both frames.
#[test]
fn pancake_freezes_the_field_with_grad_h_in_both_frames() {
    for frame in [Frame::Physical, Frame::Comoving] {
        let (w_par, w_perp, compression, w_flux) = check(frame, true);
        assert!(compression > 2.0, "{frame:?}: the pancake must have collapsed well past linear: ρ a³ ×{compression}");
        if frame == Frame::Comoving {
            assert!(w_par < 0.02, "{frame:?}: B ∥ k: B a² must stay constant, worst deviation {w_par}");
        } else {
            assert!(w_flux < 0.02, "{frame:?}: B ∥ k: material-element flux must be conserved, worst {w_flux}");
        }
        assert!(w_perp < 0.02, "{frame:?}: B ⊥ k: B a²/(ρ a³) must stay constant, worst deviation {w_perp}");
    }
}

/// The comoving frame with the paper's scheme, for the record (B ∥ k 0.6%, B ⊥ k 4.8% worst at
/// 16 cells per wavelength, compression 3).
#[test]
#[ignore = "measurement: comoving frame, symmetrised kernel"]
fn pancake_in_the_comoving_frame_with_the_paper_scheme() {
    check(Frame::Comoving, false);
}

/// The old physical frame (Hubble flow inside the SPH sums), for the record: required to be
/// worse than the fixed frame so that this file shows what the fix buys.
#[test]
#[ignore = "measurement: the scheme before the fix"]
fn pancake_with_the_hubble_flow_in_the_sums() {
    let old = check(Frame::PhysicalInSums, false);
    let new = check(Frame::Physical, false);
    assert!(old.0 > new.0 && old.1 > new.1, "old {old:?} vs fixed {new:?}");
}

/// The tables of docs/validation/cluster.md ("Flux-freezing tests with analytic answers"):
/// median and worst |ratio − 1| of the five frames and schemes, the sphere measured within
/// 0.5 wavelengths of the centre, and the material-element flux of B ∥ k in the sphere within the
/// tests' 0.35 wavelengths, written to validation/results/cluster_flux_freezing.json and
/// cluster_flux_freezing_material.json:
/// `cargo test --release --test flux_freezing flux_freezing_tables -- --ignored --nocapture`.
#[test]
#[ignore = "measurement (release, ~10 min): the flux-freezing tables of docs/validation/cluster.md"]
fn flux_freezing_tables() {
    use results::col;
    const COMMAND: &str = "cargo test --release --test flux_freezing flux_freezing_tables -- --ignored --nocapture";
    const R_TABLE: f64 = 0.5;
    let cases = [
        ("physical, Hubble flow in the sums (before), symmetrised kernel", Frame::PhysicalInSums, false),
        ("physical, flow taken out, symmetrised kernel (paper's scheme)", Frame::Physical, false),
        ("physical, flow taken out, grad-h", Frame::Physical, true),
        ("comoving, symmetrised kernel", Frame::Comoving, false),
        ("comoving, grad-h", Frame::Comoving, true),
    ];
    let (mut rows, mut flux_rows) = (Vec::new(), Vec::new());
    for (label, frame, grad_h) in cases {
        let par = run_pancake(frame, [1.0, 0.0, 0.0], grad_h);
        let perp = run_pancake(frame, [0.0, 1.0, 0.0], grad_h);
        let (a, b) = (par.interior(R_TABLE), perp.interior(R_TABLE));
        let cells = [
            100.0 * quantile(&a.ba2, 0.5),
            100.0 * worst(&a.ba2),
            100.0 * quantile(&b.b_over_rho, 0.5),
            100.0 * worst(&b.b_over_rho),
        ];
        println!("{label}: {cells:.2?} ({} particles)", a.ba2.len());
        rows.push(vec![
            label.into(),
            cells[0].into(),
            cells[1].into(),
            cells[2].into(),
            cells[3].into(),
            b.max_compression.into(),
            a.ba2.len().into(),
        ]);
        if frame != Frame::Comoving {
            let f = par.interior(R_IN_WAVES).flux;
            println!("  material flux within {R_IN_WAVES} λ: median {:.2e}, max {:.2e}", quantile(&f, 0.5), worst(&f));
            flux_rows.push(vec![
                label.into(),
                (100.0 * quantile(&f, 0.5)).into(),
                (100.0 * worst(&f)).into(),
                f.len().into(),
            ]);
        }
    }
    results::write(
        "cluster_flux_freezing",
        COMMAND,
        &[
            col("frame, scheme", ""),
            col("B ∥ k: median %", ".2f"),
            col("B ∥ k: max %", ".2f"),
            col("B ⊥ k: median %", ".2f"),
            col("B ⊥ k: max %", ".2f"),
            col("compression ρa³ (B ⊥ k)", ".2f"),
            col("particles", "d"),
        ],
        rows,
        "|ratio − 1| of B a² (B ∥ k) and B a²/(ρ a³) (B ⊥ k), end over start; sphere: particles starting within \
         0.5 λ of the centre (the CI tests use 0.35 λ); box: every particle.",
    );
    results::write(
        "cluster_flux_freezing_material",
        COMMAND,
        &[col("frame, scheme", ""), col("median |Φ/Φ₀ − 1| %", ".2f"), col("max %", ".2f"), col("particles", "d")],
        flux_rows,
        "B ∥ k in the sphere: flux B a²·(e₁ × e₂) through each particle's material element, within 0.35 λ (as the \
         CI tests).",
    );
}
