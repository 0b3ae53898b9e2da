//! Standard test problems: set-up, reference solution, error norms.
//!
//! Each problem is a module with `run(&ProblemArgs) -> anyhow::Result<Summary>` that writes the
//! output contract of DESIGN.md ([`output`]). Register a new problem with one entry in [`PROBLEMS`].

pub mod brio_wu;
pub mod evrard;
pub mod field_loop;
pub mod gresho;
pub mod kelvin_helmholtz;
pub mod mhd_grid2d;
pub mod mhd_reference;
pub mod nbody;
pub mod orszag_tang;
pub mod output;
pub mod plummer;
pub mod riemann_exact;
pub mod ryu_jones;
pub mod sedov;
pub mod sedov_exact;
pub mod shock_tube;
pub mod sod;

use std::path::PathBuf;

/// Common command-line knobs of `frozenflux problem NAME`.
#[derive(Debug, Clone)]
pub struct ProblemArgs {
    /// Resolution knob (shock tubes: particles in the dense half); `None` = the problem's default.
    pub n: Option<usize>,
    /// End time; `None` = the problem's standard end time.
    pub t_end: Option<f64>,
    /// Output directory.
    pub out: PathBuf,
    /// `section.key=value` overrides of the problem's configuration.
    pub sets: Vec<String>,
}

/// One registered problem: its name, what `frozenflux problem NAME --help` says about it, and
/// the function that runs it.
#[derive(Debug, Clone, Copy)]
pub struct Problem {
    /// Registered name.
    pub name: &'static str,
    /// What is set up (geometry, initial state, units).
    pub setup: &'static str,
    /// What `--n` means, and its default.
    pub n: &'static str,
    /// What `--t-end` means, and its default.
    pub t_end: &'static str,
    /// The reference solution and the error measures in `summary.json`.
    pub reference: &'static str,
    /// Set up, run, compare with the reference and write the outputs into `args.out`.
    pub run: fn(&ProblemArgs) -> anyhow::Result<output::Summary>,
}

/// The registry: every problem this build knows, in the order `frozenflux problem --help` lists
/// them. A new problem is one entry here (and its module).
pub const PROBLEMS: &[Problem] = &[
    Problem {
        name: "sod",
        setup: "Sod (1978) shock tube, 1D: x in [0, 1], interface at 0.5, (rho, p) = (1, 1) | (0.125, 0.1), \
                gamma = 1.4, equal-mass particles, fixed particles beyond both ends. `--set run.dim=3`: the same \
                tube in a periodic 3D box holding the tube and its mirror image.",
        n: "particles in the dense half x < 0.5 (default 400; 3D: 100)",
        t_end: "end time in the tube's units (default 0.2)",
        reference: "the exact Riemann solution; L1 = mean |q - q_exact| of rho, v_x, p over 0.05 < x < 0.95",
        run: sod::run,
    },
    Problem {
        name: "sedov",
        setup: "Sedov-Taylor blast wave, 3D: E = 1 injected at the centre of a cold uniform medium (rho = 1, \
                gamma = 5/3), periodic unit box, cubic lattice.",
        n: "particles per side of the lattice (default 24, i.e. 24^3)",
        t_end: "end time (default 0.1)",
        reference: "the self-similar Sedov solution: shock radius (outer half maximum of the binned density) and \
                    L1 of the radial density profile",
        run: sedov::run,
    },
    Problem {
        name: "gresho",
        setup: "Gresho-Chan (1990) vortex, 2D: a steady pressure-supported vortex (rho = 1, gamma = 5/3) in a \
                periodic unit square, square lattice.",
        n: "particles per side (default 50, i.e. 50^2)",
        t_end: "end time (default 1)",
        reference: "the initial state, exact at all times: L1 = mean |v_phi - v_phi(r)| for r < 0.5",
        run: gresho::run,
    },
    Problem {
        name: "kelvin-helmholtz",
        setup: "Kelvin-Helmholtz instability, 2D: a rho = 2 stripe at v_x = -0.5 between rho = 1 layers at \
                v_x = +0.5, P = 2.5, gamma = 5/3, periodic unit square, seeded mode sin(4 pi x).",
        n: "particles per side (default 64, i.e. 64^2, masses proportional to rho)",
        t_end: "end time (default 0.5)",
        reference: "linear theory of a sharp interface, growth rate k dv sqrt(rho1 rho2)/(rho1 + rho2) = 5.92, \
                    against the rate fitted to the seeded mode's amplitude over t in [0.1, 0.35]",
        run: kelvin_helmholtz::run,
    },
    Problem {
        name: "plummer",
        setup: "A collisionless Plummer sphere (G = M = a = 1) in equilibrium, gravity only, global leapfrog step \
                timestep.max_dt (default 0.01), solver from [gravity].",
        n: "number of particles (default 10000)",
        t_end: "end time in N-body units (default 15, about 10 half-mass dynamical times)",
        reference: "equilibrium: the 10/25/50/75/90% Lagrangian radii stay at their initial values (largest \
                    relative deviation reported) and the total energy is conserved",
        run: plummer::run,
    },
    Problem {
        name: "evrard",
        setup: "Evrard (1988) adiabatic collapse of a cold gas sphere, M = R = G = 1, rho ~ 1/r, u = 0.05, \
                gamma = 5/3, SPH + self-gravity with GADGET-2's gassphere settings (all overridable with --set).",
        n: "approximate number of particles (default 1472, GADGET-2's gassphere)",
        t_end: "end time (default 3; maximum compression near t = 0.8)",
        reference: "energy conservation over the whole run, and the time, potential and thermal energy at maximum \
                    compression against GADGET-2's published values",
        run: evrard::run,
    },
    Problem {
        name: "brio-wu",
        setup: "Brio & Wu (1988) MHD shock tube, 1.5D: gamma = 2, B_x = 0.75, (rho, p, B_y) = (1, 1, 1) | \
                (0.125, 0.1, -1), Lorentz force eq. (9) plus artificial resistivity (the paper's own scheme: \
                --set mhd.resistivity=false).",
        n: "particles in the dense half (default 400 = Brio & Wu's 400 cells)",
        t_end: "end time (default 0.1)",
        reference: "finite-volume HLLD solution at min(10^4, 25 n) cells: L1 of rho, v_x, v_y, B_y, p over \
                    0.05 < x < 0.95, wave positions, the oscillation behind the slow shock, energy conservation",
        run: brio_wu::run,
    },
    Problem {
        name: "ryu-jones-2a",
        setup: "Ryu & Jones (1995) test 2a, 1.5D MHD Riemann problem with all seven waves, gamma = 5/3, \
                interface at 0.5; particles fill [-1, 1.5] so the walls stay outside the measured region.",
        n: "particles in [0, 0.5] (dense side rho = 1.08; default 400)",
        t_end: "end time (default 0.2)",
        reference: "finite-volume HLLD solution, norms as for brio-wu",
        run: ryu_jones::run,
    },
    Problem {
        name: "field-loop",
        setup: "Gardiner & Stone (2005) field-loop advection, 2D: a weak loop (A0 = 1e-3, R = 0.3, beta = 2e6) \
                carried by v = (2, 1) through a periodic [0, 2] x [0, 1] box, Wendland C2 kernel; problem keys \
                --set field_loop.curl=analytic|sph and --set field_loop.lattice=hexagonal|square.",
        n: "particles per unit length (default 32)",
        t_end: "end time (default 2; the loop is back at its start at t = 1 and t = 2)",
        reference: "the initial loop translated by v t: magnetic-energy decay E_B(t)/E_B(0), the loop's |B| \
                    profile, and h |div B| / |B|",
        run: field_loop::run,
    },
    Problem {
        name: "orszag-tang",
        setup: "Orszag & Tang (1979) vortex, 2D periodic unit square, gamma = 5/3, the Athena set-up; tensor \
                force with the Borve correction, no artificial resistivity.",
        n: "particles per side (default 64, i.e. 64^2)",
        t_end: "end time (default 0.5)",
        reference: "2D finite-volume GLM-HLLD solution at 4n cells per side (64 to 256), run in the same call: \
                    L1 of rho and p along the cuts y = 0.3125 and 0.4277 and over the map, energy change, \
                    h |div B| / |B|",
        run: orszag_tang::run,
    },
];

/// Problem `name`, if it is registered.
pub fn find(name: &str) -> Option<&'static Problem> {
    PROBLEMS.iter().find(|p| p.name == name)
}

/// The registered names, comma-separated (for help texts and errors).
pub fn names() -> String {
    PROBLEMS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
}

impl Problem {
    /// The text `frozenflux problem NAME --help` prints above the generic options.
    pub fn text(&self) -> String {
        format!(
            "frozenflux problem {}\n\n{}\n\n  --n N       {}\n  --t-end T   {}\n\nReference solution: {}.\n\
             Writes final.csv, energies.csv, summary.json (with the error norms) and PNG figures into --out.\n",
            self.name, self.setup, self.n, self.t_end, self.reference
        )
    }
}

/// Run problem `name`; unknown names give an error listing the known ones.
pub fn run_problem(name: &str, args: &ProblemArgs) -> anyhow::Result<output::Summary> {
    match find(name) {
        Some(p) => (p.run)(args),
        None => anyhow::bail!("unknown problem '{name}'; known problems: {}", names()),
    }
}

/// `integ` cut among the MPI ranks when there are several and `run.domains` is on (each rank
/// then holds its domain's particles; self-gravity must be the tree, with parameters `tree`);
/// unchanged otherwise. The results are the one-rank bits either way.
pub fn on_domains(
    integ: crate::integrate::Integrator,
    cfg: &crate::config::Config,
    tree: Option<crate::gravity::TreeParams>,
) -> anyhow::Result<crate::integrate::Integrator> {
    let tree = tree.map(crate::gravity::DomainGravity::from);
    let comm = crate::parallel::world();
    if !cfg.run.domains || comm.size() == 1 {
        return Ok(integ);
    }
    log::info!("the particles are cut among {} ranks (run.domains)", comm.size());
    Ok(integ.on_domains(comm, tree)?)
}

/// Advance `integ` to `t_end` in `n_out` equal pieces, recording the energies after each, then
/// write `final.csv` (field scaled by `b_scale`) and `energies.csv` into `out`.
pub fn evolve_and_write(
    integ: &mut crate::integrate::Integrator,
    t_end: f64,
    n_out: usize,
    out: &std::path::Path,
    b_scale: f64,
) -> anyhow::Result<Vec<output::EnergyRow>> {
    let mut rows = vec![integ.energies()];
    for k in 1..=n_out {
        integ.advance_to(t_end * k as f64 / n_out as f64)?;
        rows.push(integ.energies());
    }
    // (cut: gathered onto rank 0 alone, which writes)
    if let Some(whole) = integ.whole_on_root() {
        output::write_final_csv(out, &whole, &integ.pressure_of(&whole), b_scale)?;
    }
    output::write_energies(out, &rows)?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_problem_has_its_help_and_a_unique_name() {
        for (k, p) in super::PROBLEMS.iter().enumerate() {
            assert!(p.text().contains(p.name) && p.text().contains("--t-end"));
            assert_eq!(super::find(p.name).map(|q| q.setup), Some(p.setup));
            assert!(super::PROBLEMS[..k].iter().all(|q| q.name != p.name), "{} registered twice", p.name);
        }
        assert!(super::run_problem(
            "no-such-problem",
            &super::ProblemArgs { n: None, t_end: None, out: std::env::temp_dir(), sets: vec![] }
        )
        .unwrap_err()
        .to_string()
        .contains("orszag-tang"));
    }
}
