//! Integrator: thread-count determinism, hierarchical bins with energy conservation, NaN errors,
//! fixed and collisionless particles, the Λ term of eq. (14).

use frozenflux::config::Config;
use frozenflux::gravity::GravitySolver;
use frozenflux::integrate::{Boundary, IntegrateError, Integrator};
use frozenflux::particles::{Kind, Particles};
use rand::{Rng, SeedableRng};

fn cfg() -> Config {
    Config::from_str_with(
        "[run]\nunits = \"dimensionless\"\ncosmological = false\n[timestep]\nmax_dt = 0.05\n",
        "test",
        &[],
    )
    .unwrap()
}

/// Jittered 8³ lattice in a periodic unit box with a hot centre (so several time bins occur).
fn blob() -> Particles {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let n = 8;
    let mut p = Particles::new(3);
    let m = 1.0 / (n * n * n) as f64;
    let mut id = 0;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = [i, j, k].map(|a| (a as f64 + 0.5 + 0.2 * (rng.random::<f64>() - 0.5)) / n as f64);
                let v = [0.1 * (rng.random::<f64>() - 0.5), 0.1 * (rng.random::<f64>() - 0.5), 0.0];
                p.push(Kind::Gas, id, m, x, v);
                let r2: f64 = x.iter().map(|c| (c - 0.5) * (c - 0.5)).sum();
                p.gas.u[id as usize] = 0.1 + 20.0 * (-r2 / 0.01).exp();
                id += 1;
            }
        }
    }
    p
}

fn run_blob(threads: usize) -> (Particles, usize, usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut it = Integrator::new(blob(), &cfg(), None, Boundary::periodic([1.0; 3])).unwrap();
        let (mut min_active, mut steps) = (usize::MAX, 0);
        while it.time() < 0.05 - 1e-12 || !it.is_synchronised() {
            let s = it.step().unwrap();
            min_active = min_active.min(s.active);
            steps += 1;
        }
        (it.into_particles(), min_active, steps)
    })
}

#[test]
fn bit_identical_with_one_and_two_threads() {
    let (a, _, _) = run_blob(1);
    let (b, _, _) = run_blob(2);
    assert_eq!(a.pos, b.pos);
    assert_eq!(a.vel, b.vel);
    assert_eq!(a.gas.u, b.gas.u);
    assert_eq!(a.gas.rho, b.gas.rho);
}

#[test]
fn hierarchical_steps_conserve_energy_and_momentum() {
    let mut it = Integrator::new(blob(), &cfg(), None, Boundary::periodic([1.0; 3])).unwrap();
    let e0 = it.energies().total();
    let p0 = it.momentum();
    let mut min_active = usize::MAX;
    let mut n_steps = 0;
    while it.time() < 0.1 - 1e-12 || !it.is_synchronised() {
        min_active = min_active.min(it.step().unwrap().active);
        n_steps += 1;
    }
    let n = it.particles().len();
    assert!(min_active < n / 2, "time bins were not used (min active {min_active} of {n})");
    let e1 = it.energies().total();
    let p1 = it.momentum();
    assert!(((e1 - e0) / e0).abs() < 2e-3, "energy {e0} -> {e1} in {n_steps} steps");
    for c in 0..3 {
        assert!((p1[c] - p0[c]).abs() < 1e-4, "momentum[{c}] {} -> {}", p0[c], p1[c]);
    }
}

/// Uniform field g; optionally returns NaN for particle id `bad` from call `bad_call` on.
struct Uniform {
    g: [f64; 3],
    calls: usize,
    bad: Option<(u64, usize)>,
}

impl GravitySolver for Uniform {
    fn name(&self) -> String {
        "uniform".into()
    }
    fn compute(&mut self, p: &Particles, active: &[usize], acc: &mut [[f64; 3]], pot: &mut [f64]) {
        self.calls += 1;
        for (k, &i) in active.iter().enumerate() {
            acc[k] = self.g;
            pot[k] = -self.g[2] * p.pos[i][2];
            if let Some((id, call)) = self.bad {
                if p.id[i] == id && self.calls >= call {
                    acc[k][1] = f64::NAN;
                }
            }
        }
    }
}

#[test]
fn nan_mid_run_is_an_error_naming_particle_step_and_quantity() {
    let grav = Uniform { g: [0.0, 0.0, -1.0], calls: 0, bad: Some((77, 4)) };
    let mut it = Integrator::new(blob(), &cfg(), Some(Box::new(grav)), Boundary::periodic([1.0; 3])).unwrap();
    let err = it.advance_to(0.2).unwrap_err();
    assert!(matches!(err, IntegrateError::NonFinite { id: 77, quantity: "acceleration", .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("id 77") && msg.contains("step") && msg.contains("acceleration"), "{msg}");
}

#[test]
fn collisionless_fall_fixed_particles_and_lambda_term() {
    // two gas particles (one fixed) far apart, and dark matter falling in a uniform field
    let mut p = Particles::new(3);
    p.push(Kind::Gas, 0, 1.0, [0.0, 0.0, 0.0], [0.0; 3]);
    p.push(Kind::Gas, 1, 1.0, [50.0, 0.0, 0.0], [0.0; 3]);
    p.gas.u = vec![1.0, 1.0];
    p.push(Kind::DarkMatter, 2, 1.0, [10.0, 0.0, 5.0], [1.0, 0.0, 2.0]);
    p.softening[2] = 0.1;
    let grav = Uniform { g: [0.0, 0.0, -1.0], calls: 0, bad: None };
    let mut it = Integrator::new(p, &cfg(), Some(Box::new(grav)), Boundary::open())
        .unwrap()
        .with_fixed(vec![true, false, false])
        .unwrap();
    it.advance_to(1.0).unwrap();
    let q = it.particles();
    assert_eq!(q.pos[0], [0.0, 0.0, 0.0], "fixed particle moved");
    // leapfrog is exact for constant acceleration
    assert!((q.pos[2][0] - 11.0).abs() < 1e-12);
    assert!((q.pos[2][2] - (5.0 + 2.0 - 0.5)).abs() < 1e-12, "{}", q.pos[2][2]);
    assert!((q.vel[2][2] - 1.0).abs() < 1e-12);

    // Λ term alone: x'' = Ω_Λ H0² x → x = x0 cosh(√k t)
    let mut p = Particles::new(3);
    p.push(Kind::DarkMatter, 0, 1.0, [1.0, 0.0, 0.0], [0.0; 3]);
    p.softening[0] = 0.01;
    let mut c = cfg();
    c.timestep.max_dt = 0.001;
    let mut it = Integrator::new(p, &c, None, Boundary::open()).unwrap().with_lambda_acceleration(0.7, 2.0);
    it.advance_to(1.0).unwrap();
    let exact = (2.8f64).sqrt().cosh();
    assert!((it.particles().pos[0][0] - exact).abs() < 1e-5 * exact, "{} vs {exact}", it.particles().pos[0][0]);
}

#[test]
fn block_cap_replaces_max_dt() {
    // A time-dependent cap (cosmological runs: Δln a / H(t)) sets the block lengths instead of
    // timestep.max_dt = 0.05: here 0.01 before t = 0.02 and 0.2 after.
    let p = cold_lattice();
    let mut it = Integrator::new(p, &cfg(), None, Boundary::periodic([1.0; 3]))
        .unwrap()
        .with_block_cap(Box::new(|t| if t < 0.02 - 1e-12 { 0.01 } else { 0.2 }));
    let mut blocks = Vec::new();
    while it.time() < 0.42 - 1e-12 {
        let s = it.step().unwrap();
        if it.is_synchronised() {
            blocks.push((s.time, s.block_dt));
        }
    }
    assert!((blocks[0].1 - 0.01).abs() < 1e-12 && (blocks[1].1 - 0.01).abs() < 1e-12, "{blocks:?}");
    assert!(blocks[2..].iter().all(|b| (b.1 - 0.2).abs() < 1e-12), "{blocks:?}");
}

/// A uniform, cold, still lattice: every particle may take the longest step.
fn cold_lattice() -> Particles {
    let n = 6;
    let mut p = Particles::new(3);
    let m = 1.0 / (n * n * n) as f64;
    for i in 0..n * n * n {
        let x = [i % n, (i / n) % n, i / (n * n)].map(|a| (a as f64 + 0.5) / n as f64);
        p.push(Kind::Gas, i as u64, m, x, [0.0; 3]);
        p.gas.u[i] = 1e-8;
    }
    p
}

/// `sph.h_min_softening` (GADGET-2's MinGasHsmlFractional): in a comoving box the kernel support
/// 2h never falls below fraction · 2.8 ε, ε comoving, i.e. h ≥ fraction · 1.4 ε a physical.
#[test]
fn softening_floor_on_h_is_comoving() {
    use frozenflux::cosmology::Cosmology;
    use frozenflux::integrate::Comoving;
    use frozenflux::units::UnitSystem;
    let units = UnitSystem::cluster();
    let cosmo = Cosmology::new(0.3, 0.7, 0.7).unwrap();
    let (l, n, a0, a1) = (10_000.0, 6usize, 0.5, 0.52); // comoving kpc
    let dq = l / n as f64;
    let m = cosmo.rho_mean_matter0(&units) * l * l * l / (n * n * n) as f64;
    let eps = 2.0 * dq; // floor h = 0.5 · 1.4 ε = 1.4 dq comoving, above the lattice's own h ≈ dq (33 neighbours)
    let run = |frac: f64| {
        let mut p = Particles::new(3);
        for i in 0..n * n * n {
            let q = [i / (n * n), (i / n) % n, i % n].map(|c| (c as f64 + 0.5) * dq * a0);
            p.push(Kind::Gas, i as u64, m, q, [0.0; 3]);
            p.gas.u[i] = 1.0;
        }
        p.softening.iter_mut().for_each(|e| *e = eps);
        let mut cfg = Config::default();
        cfg.sph.n_neighbours = 33.0;
        cfg.sph.n_neighbours_tolerance = 2.0;
        cfg.sph.h_min_softening = frac;
        let (t0, t1) = (cosmo.time(a0, &units), cosmo.time(a1, &units));
        cfg.run.t_begin = t0;
        cfg.timestep.max_dt = t1 - t0;
        let mut integ = Integrator::new(p, &cfg, None, Boundary::open())
            .unwrap()
            .with_comoving(Comoving { cosmo, h0: cosmo.h0_code(&units), box_size: l })
            .unwrap();
        integ.advance_to(t1).unwrap();
        let a = integ.scale_factor();
        integ.particles().gas.h.iter().map(|h| h / a).fold(f64::INFINITY, f64::min)
        // comoving h
    };
    let free = run(0.0);
    let floor = 1.4 * 0.5 * eps; // fraction 0.5: 2h ≥ 0.5 · 2.8 ε
    assert!(free < floor, "the lattice's own h ({free}) must lie below the floor ({floor}) for the test to bite");
    let held = run(0.5);
    assert!((held / floor - 1.0).abs() < 1e-9, "comoving h {held} vs the floor {floor}");
}

/// The blob with a tangled magnetic field (MHD with divergence cleaning), to t = 0.02.
fn run_magnetised_blob(loop_chunk: Option<usize>) -> Particles {
    let mut p = blob();
    for (i, b) in p.gas.b.iter_mut().enumerate() {
        let x = p.pos[i];
        *b = [0.3 * (6.0 * x[1]).sin(), 0.2 * (6.0 * x[2]).cos(), 0.1 + 0.1 * (6.0 * x[0]).sin()];
    }
    let toml =
        "[run]\nunits = \"dimensionless\"\ncosmological = false\n[timestep]\nmax_dt = 0.05\n[mhd]\ncleaning = true\n";
    let cfg = Config::from_str_with(toml, "test", &[]).unwrap();
    let mut it = Integrator::new(p, &cfg, None, Boundary::periodic([1.0; 3])).unwrap();
    if let Some(n) = loop_chunk {
        it = it.with_loop_chunk(n);
    }
    while it.time() < 0.02 - 1e-12 || !it.is_synchronised() {
        it.step().unwrap();
    }
    it.into_particles()
}

/// The density and force loops store their results chunk by chunk (bounded memory). That is
/// exact only while no loop reads what an earlier chunk has stored (today a particle's density
/// reads only its own old h, and the force loop none of its outputs): chunks of 7 particles
/// against the default (all 512 in one chunk), MHD with cleaning, bit-identical.
#[test]
fn loop_chunks_do_not_change_results() {
    let (a, b) = (run_magnetised_blob(None), run_magnetised_blob(Some(7)));
    assert!(a.gas.psi.iter().any(|&p| p != 0.0), "cleaning ran");
    assert_eq!(a.pos, b.pos);
    assert_eq!(a.vel, b.vel);
    assert_eq!(a.gas.u, b.gas.u);
    assert_eq!(a.gas.h, b.gas.h);
    assert_eq!(a.gas.rho, b.gas.rho);
    assert_eq!(a.gas.b, b.gas.b);
    assert_eq!(a.gas.psi, b.gas.psi);
}
