//! Density + force loop throughput (particle updates per second) in 3D with ~64 neighbours,
//! on 1 and 2 threads: `cargo bench --bench sph`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use frozenflux::config::SphConfig;
use frozenflux::sph::density::{density, DensityInput};
use frozenflux::sph::force::{force, ForceInput};
use frozenflux::sph::{GasState, SphParams};
use frozenflux::tree::{Boundary, Tree};
use rand::{Rng, SeedableRng};

type Set = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<f64>, Vec<f64>);

fn setup(n1: usize) -> Set {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut pos = Vec::new();
    let mut vel = Vec::new();
    for i in 0..n1 {
        for j in 0..n1 {
            for k in 0..n1 {
                pos.push([i, j, k].map(|a| (a as f64 + 0.5 + 0.3 * (rng.random::<f64>() - 0.5)) / n1 as f64));
                vel.push([rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5]);
            }
        }
    }
    let n = pos.len();
    (pos, vel, vec![1.0 / n as f64; n], vec![1.0; n])
}

fn bench(c: &mut Criterion) {
    let n1 = 24;
    let (pos, vel, mass, u) = setup(n1);
    let n = pos.len();
    let par = SphParams::from_config(&SphConfig::default(), 3);
    let b = Boundary::periodic([1.0; 3]);
    let active: Vec<usize> = (0..n).collect();
    // converge h once so the benchmark measures steady-state updates
    let tree = Tree::build(&pos, &vec![0.0; n], None, b);
    let h0 = vec![0.0; n];
    // Hydro only (no magnetic field, the `NoHook` loops): the paper-configuration hydro cost.
    let res = density(&par, &tree, &DensityInput { pos: &pos, vel: &vel, mass: &mass, h: &h0 }, &active, 0.05);
    let h: Vec<f64> = res.iter().map(|r| r.h).collect();
    let rho: Vec<f64> = res.iter().map(|r| r.rho).collect();
    let dv: Vec<f64> = res.iter().map(|r| r.div_v).collect();
    let cv: Vec<f64> = res.iter().map(|r| r.curl_v).collect();
    let omega = vec![1.0; n];
    let bins = vec![0u8; n];
    let mut g = c.benchmark_group("sph_density_force_3d_64ngb");
    g.throughput(Throughput::Elements(n as u64));
    g.sample_size(10);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("{n}_particles_{threads}_threads"), |bch| {
            bch.iter(|| {
                pool.install(|| {
                    let mut tree = Tree::build(&pos, &vec![0.0; n], None, b);
                    let d =
                        density(&par, &tree, &DensityInput { pos: &pos, vel: &vel, mass: &mass, h: &h }, &active, 0.05);
                    let st = GasState::compute(&par, &u, &rho, &h, &dv, &cv);
                    let supp: Vec<f64> = h.iter().map(|x| 2.0 * x).collect();
                    tree.set_radius(&supp);
                    let inp = ForceInput {
                        pos: &pos,
                        vel: &vel,
                        mass: &mass,
                        h: &h,
                        rho: &rho,
                        u: &u,
                        omega: &omega,
                        state: &st,
                        bin: &bins,
                        hubble: 0.0,
                    };
                    let f = force(&par, &tree, &inp, &active);
                    (d.len(), f.len())
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
