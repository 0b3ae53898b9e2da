//! Artificial resistivity (`mhd.resistivity`) as a diffusion: a weak field B_y = B₀ sin(kx) in gas
//! at rest on a periodic 32² lattice (Wendland C2, ρ = 1, P = 1, γ = 5/3, β ≈ 10⁷) decays as
//! exp(−Γt). The SPH operator dB_a/dt = α_B c̄ Σ_b (m_b/ρ) F_ab (B_a − B_b) (c̄ = ½v_sig = c_f,
//! F = dW/dr) gives, for a sine on the lattice, exactly
//! Γ = −α_B c_f Σ_b (m_b/ρ) F_ab (1 − cos k δx_ab), and in the continuum limit Γ = η k² with
//! η = α_B c_f (d+1)⟨r⟩_W/(2d). Checked: the measured rate against the lattice sum (two k, two
//! α_B), the continuum η (looser: kh ≠ 0), energy (the field's loss is the gas's heat), and that
//! the "shear" signal speed |v_ab × r̂| does nothing to a field at rest.

use frozenflux::config::Config;
use frozenflux::integrate::{Boundary, Integrator};
use frozenflux::particles::{Kind, Particles};
use frozenflux::sph::SphParams;
use std::f64::consts::PI;

mod results;

const N: usize = 32;
const B0: f64 = 1e-3;

fn config(alpha_b: f64, signal: &str) -> Config {
    let text = format!(
        "[run]\nunits = \"dimensionless\"\ncosmological = false\ndim = 2\n[sph]\ngamma = 1.6666666666666667\n\
         kernel = \"wendland-c2\"\n[mhd]\nresistivity = true\nalpha_b = {alpha_b}\nresistivity_signal = \"{signal}\"\n\
         [timestep]\nmax_dt = 0.01\n"
    );
    Config::from_str_with(&text, "<resistivity test>", &[]).unwrap()
}

fn setup(k: f64) -> Particles {
    let mut p = Particles::new(2);
    let dx = 1.0 / N as f64;
    for i in 0..N {
        for j in 0..N {
            let x = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, 0.0];
            let id = p.len();
            p.push(Kind::Gas, id as u64, dx * dx, x, [0.0; 3]);
            p.gas.u[id] = 1.5;
            p.gas.b[id] = [0.0, B0 * (k * x[0]).sin(), 0.0];
        }
    }
    p
}

fn amplitude(p: &Particles, k: f64) -> f64 {
    let n = p.n_gas() as f64;
    (0..p.n_gas()).map(|i| p.gas.b[i][1] * (k * p.pos[i][0]).sin()).sum::<f64>() * 2.0 / n
}

struct Decay {
    measured: f64,
    lattice: f64,
    continuum: f64,
    energy_error: f64,
}

fn decay(k: f64, alpha_b: f64, signal: &str, t_end: f64) -> Decay {
    let cfg = config(alpha_b, signal);
    let par = SphParams::from_config(&cfg.sph, 2);
    let mut integ = Integrator::new(setup(k), &cfg, None, Boundary::periodic([1.0; 3])).unwrap();
    integ.advance_to(1e-6).unwrap();
    let e0 = integ.energies();
    // predictions from the lattice as the integrator sees it
    let (h, rho, m) = {
        let p = integ.particles();
        (p.gas.h[0], p.gas.rho[0], p.mass[0])
    };
    let cs = (5.0 / 3.0 * (2.0 / 3.0) * 1.5f64).sqrt();
    let dx = 1.0 / N as f64;
    let mut lattice = 0.0;
    let reach = (2.0 * h / dx).ceil() as i64 + 1;
    for i in -reach..=reach {
        for j in -reach..=reach {
            let d = [i as f64 * dx, j as f64 * dx, 0.0];
            let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if r > 0.0 && r < 2.0 * h {
                lattice -= alpha_b * cs * m / rho * par.kernel.dw_dr(r, h) * (1.0 - (k * d[0]).cos());
            }
        }
    }
    // ⟨r⟩ = ∫ W r dV (midpoint rule on [0, 2h])
    let nq = 4000;
    let mean_r: f64 = (0..nq)
        .map(|q| {
            let r = (q as f64 + 0.5) * 2.0 * h / nq as f64;
            par.kernel.w(r, h) * r * 2.0 * PI * r * 2.0 * h / nq as f64
        })
        .sum();
    let continuum = alpha_b * cs * 3.0 / 4.0 * mean_r * k * k;
    // measured: least-squares slope of ln a(t)
    let (mut ts, mut ls) = (vec![], vec![]);
    for s in 0..=10 {
        let t = 1e-6 + t_end * s as f64 / 10.0;
        integ.advance_to(t).unwrap();
        ts.push(t);
        ls.push(amplitude(integ.particles(), k).ln());
    }
    let nt = ts.len() as f64;
    let (mt, ml) = (ts.iter().sum::<f64>() / nt, ls.iter().sum::<f64>() / nt);
    let slope = ts.iter().zip(&ls).map(|(t, l)| (t - mt) * (l - ml)).sum::<f64>()
        / ts.iter().map(|t| (t - mt) * (t - mt)).sum::<f64>();
    let e1 = integ.energies();
    let db = e1.magnetic - e0.magnetic;
    let energy_error = if db != 0.0 { (e1.total() - e0.total()) / db.abs() } else { e1.total() - e0.total() };
    Decay { measured: -slope, lattice, continuum, energy_error }
}

#[test]
fn resistivity_diffuses_a_sine_field_at_the_predicted_rate() {
    let a = decay(2.0 * PI, 1.0, "fast", 0.5);
    let b = decay(4.0 * PI, 0.5, "fast", 0.25);
    for (name, d) in [("k=2π α=1", &a), ("k=4π α=½", &b)] {
        println!(
            "{name}: Γ measured {:.4}, lattice sum {:.4} ({:+.2}%), continuum ηk² {:.4} ({:+.2}%), ΔE_tot/|ΔE_B| {:.2e}",
            d.measured,
            d.lattice,
            100.0 * (d.measured / d.lattice - 1.0),
            d.continuum,
            100.0 * (d.measured / d.continuum - 1.0),
            d.energy_error
        );
        assert!((d.measured / d.lattice - 1.0).abs() < 0.005, "{name}: {} vs lattice {}", d.measured, d.lattice);
        assert!((d.measured / d.continuum - 1.0).abs() < 0.05, "{name}: {} vs continuum {}", d.measured, d.continuum);
        assert!(d.energy_error.abs() < 1e-3, "{name}: energy error {}", d.energy_error);
    }
    // twice k at half α: twice the rate (≈ 4 × ½, less the kh correction)
    assert!(b.measured / a.measured > 1.6 && b.measured / a.measured < 2.05, "{}", b.measured / a.measured);
    // the shear signal speed vanishes for a field at rest
    let s = decay(2.0 * PI, 1.0, "shear", 0.25);
    println!("shear signal at rest: Γ = {:.3e}", s.measured);
    assert!(s.measured.abs() < 1e-4 * a.measured, "shear-signal resistivity at rest: Γ = {}", s.measured);
}

/// The table of docs/validation/mhd.md §8 (the cases the test above asserts), written to
/// validation/results/mhd_resistivity.json:
/// `cargo test --release --test mhd_resistivity -- --ignored --nocapture`.
#[test]
#[ignore = "measurement: the resistivity table of docs/validation/mhd.md §8"]
fn resistivity_table() {
    use results::col;
    use serde_json::Value;
    let pct = |a: f64, b: f64| Value::from(100.0 * (a / b - 1.0));
    let mut rows = Vec::new();
    for (label, k, alpha_b, t_end) in [("2π, 1", 2.0 * PI, 1.0, 0.5), ("4π, ½", 4.0 * PI, 0.5, 0.25)] {
        let d = decay(k, alpha_b, "fast", t_end);
        rows.push(vec![
            label.into(),
            d.measured.into(),
            d.lattice.into(),
            pct(d.measured, d.lattice),
            d.continuum.into(),
            pct(d.measured, d.continuum),
            d.energy_error.into(),
        ]);
    }
    // the shear signal speed |v_ab × r̂| is zero at rest: both predictions are 0
    let s = decay(2.0 * PI, 1.0, "shear", 0.25);
    rows.push(vec![
        "2π, 1, \"shear\" signal".into(),
        s.measured.into(),
        0.0.into(),
        Value::Null,
        0.0.into(),
        Value::Null,
        Value::Null,
    ]);
    results::write(
        "mhd_resistivity",
        "cargo test --release --test mhd_resistivity -- --ignored --nocapture",
        &[
            col("k, α_B", ""),
            col("Γ measured", "#.5g"),
            col("lattice sum", ".4f"),
            col("measured vs lattice %", "+.2f"),
            col("continuum ηk²", ".4f"),
            col("measured vs continuum %", "+.2f"),
            col("ΔE_tot / |ΔE_B|", ".1e"),
        ],
        rows,
        "32² lattice, Wendland C2, B_y = 10⁻³ sin(kx) at rest; Γ = least-squares decay rate of the sine amplitude. \
         Tolerances of the test: 0.5% against the lattice sum, 5% against the continuum, 1e-3 in energy; the \
         \"shear\" row's predictions are 0 (no shear at rest) and its energy ratio is not defined (no field lost).",
    );
}
