//! Halo finding: friends-of-friends groups, shrinking-sphere centres and spherical-overdensity
//! R200/M200 around the most massive groups (paper section 4; M200 = (800π/3) R200³ ρ_crit(z)).

use std::collections::HashMap;

/// Union–find with path halving; the representative of a set is its smallest index.
struct Dsu(Vec<usize>);

impl Dsu {
    fn new(n: usize) -> Self {
        Self((0..n).collect())
    }
    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.0[hi] = lo;
        }
    }
}

/// Minimum-image separation vector (periodic when `box_size` is `Some`).
fn sep(a: &[f64; 3], b: &[f64; 3], box_size: Option<f64>) -> [f64; 3] {
    let mut d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    if let Some(l) = box_size {
        for c in d.iter_mut() {
            *c -= l * (*c / l).round();
        }
    }
    d
}

fn dist2(d: [f64; 3]) -> f64 {
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Groups as lists of particle indices, each list ascending, groups ordered by size (largest
/// first; ties by smallest member), singletons below `min_members` dropped.
fn collect_groups(mut dsu: Dsu, n: usize, min_members: usize) -> Vec<Vec<usize>> {
    let mut by_root: HashMap<usize, Vec<usize>> = HashMap::new();
    for i in 0..n {
        let r = dsu.find(i);
        by_root.entry(r).or_default().push(i);
    }
    let mut groups: Vec<Vec<usize>> = by_root.into_values().filter(|g| g.len() >= min_members).collect();
    groups.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    groups
}

/// Friends-of-friends groups with linking length `link` (absolute length): particles closer than
/// `link` are friends. Cell-list search, O(N). Periodic when `box_size` is given.
pub fn fof(pos: &[[f64; 3]], link: f64, box_size: Option<f64>, min_members: usize) -> Vec<Vec<usize>> {
    let n = pos.len();
    let mut dsu = Dsu::new(n);
    if n == 0 || link <= 0.0 {
        return collect_groups(dsu, n, min_members);
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in pos {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    // cell grid: periodic boxes use an integer number of cells ≥ link per side
    let (ncell, cell, origin, periodic) = match box_size {
        Some(l) if (l / link).floor() >= 3.0 => {
            let nc = ((l / link).floor() as usize).min(512);
            ([nc; 3], [l / nc as f64; 3], [0.0; 3], true)
        }
        _ => {
            let mut nc = [1usize; 3];
            for c in 0..3 {
                nc[c] = (((hi[c] - lo[c]) / link).floor() as usize + 1).min(512);
            }
            let cs = [
                ((hi[0] - lo[0]) / nc[0] as f64).max(link),
                ((hi[1] - lo[1]) / nc[1] as f64).max(link),
                ((hi[2] - lo[2]) / nc[2] as f64).max(link),
            ];
            (nc, cs, lo, false)
        }
    };
    let cell_of = |p: &[f64; 3]| -> [i64; 3] {
        let mut c = [0i64; 3];
        for k in 0..3 {
            let mut x = ((p[k] - origin[k]) / cell[k]).floor() as i64;
            if periodic {
                x = x.rem_euclid(ncell[k] as i64);
            } else {
                x = x.clamp(0, ncell[k] as i64 - 1);
            }
            c[k] = x;
        }
        c
    };
    let key = |c: [i64; 3]| (c[0] as usize * ncell[1] + c[1] as usize) * ncell[2] + c[2] as usize;
    let mut cells: HashMap<usize, Vec<usize>> = HashMap::new();
    for (i, p) in pos.iter().enumerate() {
        cells.entry(key(cell_of(p))).or_default().push(i);
    }
    let link2 = link * link;
    let bs = if periodic { box_size } else { None };
    for (i, p) in pos.iter().enumerate() {
        let c = cell_of(p);
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let mut nb = [c[0] + dx, c[1] + dy, c[2] + dz];
                    let mut ok = true;
                    for k in 0..3 {
                        if periodic {
                            nb[k] = nb[k].rem_euclid(ncell[k] as i64);
                        } else if nb[k] < 0 || nb[k] >= ncell[k] as i64 {
                            ok = false;
                        }
                    }
                    if !ok {
                        continue;
                    }
                    if let Some(list) = cells.get(&key(nb)) {
                        for &j in list {
                            if j > i && dist2(sep(p, &pos[j], bs)) < link2 {
                                dsu.union(i, j);
                            }
                        }
                    }
                }
            }
        }
    }
    collect_groups(dsu, n, min_members)
}

/// Reference O(N²) friends-of-friends (for tests and tiny sets).
pub fn fof_brute_force(pos: &[[f64; 3]], link: f64, box_size: Option<f64>, min_members: usize) -> Vec<Vec<usize>> {
    let n = pos.len();
    let mut dsu = Dsu::new(n);
    for i in 0..n {
        for j in i + 1..n {
            if dist2(sep(&pos[i], &pos[j], box_size)) < link * link {
                dsu.union(i, j);
            }
        }
    }
    collect_groups(dsu, n, min_members)
}

/// Centre by shrinking spheres (Power et al. 2003): start from the centre of mass of `members`
/// with the radius enclosing all of them, shrink the radius by 2.5% per step, recentre on the
/// mass inside, stop when fewer than `max(min_n, 1% of members)` remain.
pub fn shrinking_sphere(pos: &[[f64; 3]], mass: &[f64], members: &[usize], min_n: usize) -> [f64; 3] {
    if members.is_empty() {
        return [0.0; 3];
    }
    let com = |set: &[usize]| -> [f64; 3] {
        let mut c = [0.0; 3];
        let mut m = 0.0;
        for &i in set {
            for k in 0..3 {
                c[k] += mass[i] * pos[i][k];
            }
            m += mass[i];
        }
        [c[0] / m, c[1] / m, c[2] / m]
    };
    let mut centre = com(members);
    let mut r = members.iter().map(|&i| dist2(sep(&pos[i], &centre, None))).fold(0.0, f64::max).sqrt();
    let stop = min_n.max(members.len() / 100).max(1);
    let mut inside: Vec<usize> = members.to_vec();
    loop {
        r *= 0.975;
        let next: Vec<usize> = inside.iter().copied().filter(|&i| dist2(sep(&pos[i], &centre, None)) < r * r).collect();
        if next.len() < stop {
            break;
        }
        centre = com(&next);
        inside = next;
    }
    centre
}

/// Spherical overdensity radius: the largest r at which the mean enclosed density of all
/// particles, M(<r)/(4π r³/3), still equals `delta_rho` (linear interpolation in log density
/// between particle radii). Returns (R, M(<R), N(<R)), or `None` when even the innermost
/// particle's sphere is below the threshold.
pub fn so_radius(pos: &[[f64; 3]], mass: &[f64], centre: [f64; 3], delta_rho: f64) -> Option<(f64, f64, usize)> {
    let mut rm: Vec<(f64, f64)> =
        pos.iter().zip(mass).map(|(p, &m)| (dist2(sep(p, &centre, None)).sqrt(), m)).collect();
    rm.sort_by(|a, b| a.0.total_cmp(&b.0));
    let four_pi_3 = 4.0 * std::f64::consts::PI / 3.0;
    let mut m = 0.0;
    let mut rho_bar = Vec::with_capacity(rm.len());
    for &(r, dm) in &rm {
        m += dm;
        rho_bar.push(if r > 0.0 { m / (four_pi_3 * r * r * r) } else { f64::INFINITY });
    }
    let k = rho_bar.iter().rposition(|&d| d >= delta_rho)?;
    if k + 1 == rm.len() || rm[k].0 <= 0.0 {
        return Some((rm[k].0, rm[..=k].iter().map(|x| x.1).sum(), k + 1));
    }
    let (r0, r1, d0, d1) = (rm[k].0, rm[k + 1].0, rho_bar[k], rho_bar[k + 1]);
    let t = if d0 > d1 { (d0 / delta_rho).ln() / (d0 / d1).ln() } else { 0.0 };
    let r = (r0.ln() + t * (r1.ln() - r0.ln())).exp();
    Some((r, delta_rho * four_pi_3 * r * r * r, k + 1))
}

/// Hubble rate E(z) = H(z)/H0 for matter, curvature and Λ.
pub fn e_of_z(z: f64, omega_m: f64, omega_lambda: f64) -> f64 {
    let a = 1.0 + z;
    (omega_m * a * a * a + (1.0 - omega_m - omega_lambda) * a * a + omega_lambda).sqrt()
}

/// One halo of the catalogue (code units of the snapshot).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Halo {
    /// Rank (0 = most high-resolution mass inside R200; the most massive without boundary particles).
    pub id: usize,
    /// Shrinking-sphere centre.
    pub centre: [f64; 3],
    /// R200.
    pub r200: f64,
    /// M200 = (800π/3) R200³ ρ_crit.
    pub m200: f64,
    /// Particles inside R200.
    pub n_particles: usize,
    /// Members of the FOF group it was found from.
    pub fof_members: usize,
    /// Fraction of the particle mass inside R200 carried by boundary (low-resolution) particles.
    pub boundary_frac: f64,
}

/// The most massive FOF groups (up to `max_halos`) with SO R200/M200 at `200 ρ_crit`, sorted by
/// their high-resolution mass M200 (1 − boundary fraction) — M200 itself when there are no
/// boundary particles. In a zoom the first halo is thus the object made of the most
/// high-resolution matter (the zoom's target), not a halo of heavy boundary particles forming
/// outside the high-resolution region; a target that is itself contaminated still comes first
/// and carries its fraction. Groups whose centre lies inside the R200 of a halo ranked before
/// are dropped (substructure). FOF links the first `n_fof` particles (the high-resolution ones); the
/// centres and SO masses use all particles, and the particles from `n_fof` on count as boundary
/// mass in [`Halo::boundary_frac`]. When FOF finds no group, the shrinking-sphere centre
/// of all FOF particles is the single candidate. `link` is absolute; `rho_crit` in code units.
#[allow(clippy::too_many_arguments)]
pub fn find_halos(
    pos: &[[f64; 3]],
    mass: &[f64],
    n_fof: usize,
    link: f64,
    box_size: Option<f64>,
    rho_crit: f64,
    max_halos: usize,
) -> Vec<Halo> {
    let mut groups = fof(&pos[..n_fof.min(pos.len())], link, box_size, 20);
    if groups.is_empty() && n_fof > 0 {
        // no FOF group (e.g. a lattice of unequal masses): one candidate, all linked particles
        log::info!("FOF found no group of 20+ particles; using the shrinking-sphere centre of all particles");
        groups.push((0..n_fof.min(pos.len())).collect());
    }
    let mut halos: Vec<Halo> = Vec::new();
    let mut cand: Vec<(f64, &Vec<usize>)> =
        groups.iter().map(|g| (g.iter().map(|&i| mass[i]).sum::<f64>(), g)).collect();
    cand.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, g) in cand.into_iter().take(2 * max_halos + 2) {
        let centre = shrinking_sphere(pos, mass, g, 50);
        if let Some((r200, m200, n)) = so_radius(pos, mass, centre, 200.0 * rho_crit) {
            let boundary_frac = boundary_fraction(pos, mass, n_fof, centre, r200);
            halos.push(Halo { id: 0, centre, r200, m200, n_particles: n, fof_members: g.len(), boundary_frac });
        }
    }
    let high_res_mass = |h: &Halo| h.m200 * (1.0 - h.boundary_frac);
    halos.sort_by(|a, b| high_res_mass(b).total_cmp(&high_res_mass(a)));
    let mut kept: Vec<Halo> = Vec::new();
    for h in halos {
        if kept.iter().any(|k| dist2(sep(&k.centre, &h.centre, None)) < k.r200 * k.r200) {
            continue;
        }
        kept.push(h);
        if kept.len() == max_halos {
            break;
        }
    }
    for (i, h) in kept.iter_mut().enumerate() {
        h.id = i;
    }
    kept
}

/// Fraction of the particle mass within `r` of `centre` carried by the particles with index
/// ≥ `n_high_res` (the boundary particles, stored after gas and dark matter); 0 for an empty sphere.
pub fn boundary_fraction(pos: &[[f64; 3]], mass: &[f64], n_high_res: usize, centre: [f64; 3], r: f64) -> f64 {
    let (mut all, mut bnd) = (0.0, 0.0);
    for (i, (p, &m)) in pos.iter().zip(mass).enumerate() {
        if dist2(sep(p, &centre, None)) < r * r {
            all += m;
            if i >= n_high_res {
                bnd += m;
            }
        }
    }
    if all > 0.0 {
        bnd / all
    } else {
        0.0
    }
}

/// The warning `run` and `analyse` log when the main halo (the first of `halos`) holds more than
/// `max_frac` of its M200 in boundary particles: the zoom region did not contain the object's
/// Lagrangian volume, and its properties are set by the heavy boundary particles.
pub fn contamination_warning(halos: &[Halo], max_frac: f64, mass_msun: f64) -> Option<String> {
    let h = halos.first()?;
    (h.boundary_frac > max_frac).then(|| {
        format!(
            "main halo contaminated: {:.1}% of its M200 = {:.3e} Msun is boundary mass (allowed: \
             analysis.max_boundary_frac = {max_frac}); the high-resolution region did not hold its Lagrangian volume",
            100.0 * h.boundary_frac,
            h.m200 * mass_msun
        )
    })
}

/// Header of `halos.csv` (DESIGN.md contract; new columns are appended at the end).
pub const HALOS_CSV_HEADER: &str = "id,x_kpc,y_kpc,z_kpc,r200_kpc,m200_msun,n_particles,m200_boundary_frac";

/// The `halos.csv` text: [`HALOS_CSV_HEADER`] (physical kpc and M☉, no h), in the order of
/// [`find_halos`] (most massive first, by high-resolution mass in a zoom);
/// `length_kpc`/`mass_msun` convert one code unit.
pub fn halos_csv(halos: &[Halo], length_kpc: f64, mass_msun: f64) -> String {
    let mut s = format!("{HALOS_CSV_HEADER}\n");
    for h in halos {
        s.push_str(&format!(
            "{},{:.6},{:.6},{:.6},{:.6},{:.6e},{},{:.6e}\n",
            h.id,
            h.centre[0] * length_kpc,
            h.centre[1] * length_kpc,
            h.centre[2] * length_kpc,
            h.r200 * length_kpc,
            h.m200 * mass_msun,
            h.n_particles,
            h.boundary_frac
        ));
    }
    s
}

/// Abell radius 1.5 h⁻¹ Mpc in physical kpc.
pub fn abell_radius_kpc(hubble: f64) -> f64 {
    1500.0 / hubble
}
