//! MHD shock tubes at small N against the finite-volume HLLD reference (seconds each).

use frozenflux::problems::{run_problem, ProblemArgs};

fn run(name: &str, n: usize, sets: &[&str]) -> (frozenflux::problems::output::Summary, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let args = ProblemArgs {
        n: Some(n),
        t_end: None,
        out: dir.path().to_path_buf(),
        sets: sets.iter().map(|s| s.to_string()).collect(),
    };
    (run_problem(name, &args).unwrap(), dir)
}

#[test]
fn brio_wu_small_n_norms_waves_and_outputs() {
    let (s, dir) = run("brio-wu", 100, &[]);
    let l1 = &s.norms["L1"];
    // measured at n = 100 (docs/validation/mhd.md): ρ 0.022, B_y 0.035, p 0.036 (the light
    // side holds only 13 particles); without resistivity B_y is 0.14, with a broken drift 0.3
    assert!(l1["rho"] < 0.03, "L1 rho {}", l1["rho"]);
    assert!(l1["By"] < 0.05, "L1 By {}", l1["By"]);
    assert!(l1["p"] < 0.045, "L1 p {}", l1["p"]);
    // every wave within two smoothing lengths of the reference (measured ≤ 1.31 h)
    for w in ["fast_rarefaction_left", "compound", "contact", "slow_shock", "fast_rarefaction_right"] {
        let d = s.extra["waves"][w]["dx_over_h"].as_f64().unwrap();
        assert!(d.abs() < 2.0, "{w} off by {d} h");
    }
    let de = s.extra["energy_rel_change"].as_f64().unwrap();
    assert!(de.abs() < 5e-3, "energy drift {de}");
    for f in ["final.csv", "summary.json", "energies.csv", "profiles.png"] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
}

/// Between the tensor and Lorentz forms' measured drifts (below).
const BOUND: f64 = 0.03;

#[test]
fn brio_wu_tensor_form_conserves_energy_and_the_lorentz_form_does_not() {
    // Resistivity off (it heats by what it removes, but is not part of the comparison): the
    // tensor force eq. (13) with the induction eq. (12) conserves E_kin + E_th + E_mag up to the
    // time integration; the direct Lorentz force eq. (9) does not (it drops the B(∇·B) term).
    // Measured at n = 100: tensor ΔE/E = −9.0e-3, Lorentz +0.119 (n = 400: −1.7e-3 and +0.47,
    // docs/validation/mhd.md §3); the bound 0.03 sits between them (the geometric mean).
    let drift = |force: &str| {
        let (s, _d) = run("brio-wu", 100, &[&format!("mhd.force={force}"), "mhd.resistivity=false"]);
        s.extra["energy_rel_change"].as_f64().unwrap()
    };
    let (tensor, lorentz) = (drift("tensor"), drift("lorentz"));
    println!("Brio–Wu n = 100, no resistivity: ΔE/E tensor {tensor:.3e}, Lorentz {lorentz:.3e}");
    assert!(tensor.abs() < BOUND, "tensor form: energy drift {tensor}");
    assert!(lorentz.abs() > BOUND, "the Lorentz form should not pass: drift {lorentz}");
}

#[test]
fn ryu_jones_2a_small_n_norms_and_waves() {
    let (s, _d) = run("ryu-jones-2a", 100, &[]);
    let l1 = &s.norms["L1"];
    // measured at n = 100: ρ 0.0099, v_x 0.0065, B_y 0.0177, p 0.0180
    assert!(l1["rho"] < 0.013, "L1 rho {}", l1["rho"]);
    assert!(l1["vx"] < 0.009, "L1 vx {}", l1["vx"]);
    assert!(l1["By"] < 0.023, "L1 By {}", l1["By"]);
    // the fast and slow shocks within one h, the contact within three (measured 0.4–0.6 h, 2.0 h)
    for (w, tol) in [("fast_shock_left", 1.0), ("fast_shock_right", 1.0), ("slow_shock_right", 1.0), ("contact", 3.0)] {
        let d = s.extra["waves"][w]["dx_over_h"].as_f64().unwrap();
        assert!(d.abs() < tol, "{w} off by {d} h");
    }
    let de = s.extra["energy_rel_change"].as_f64().unwrap();
    assert!(de.abs() < 3e-3, "energy drift {de}");
}
