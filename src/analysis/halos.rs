//! Halo finding: friends-of-friends groups, shrinking-sphere centres and spherical-overdensity
//! R200/M200 around the most massive groups (paper section 4; M200 = (800π/3) R200³ ρ_crit(z)).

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
///
/// The union–find keeps every parent at an index no larger than its child's (a set's root is its
/// smallest member), so one ascending pass turns the parent array into each particle's root, and
/// the groups are filled in ascending order without a map.
fn collect_groups(dsu: Dsu, n: usize, min_members: usize) -> Vec<Vec<usize>> {
    let mut root = dsu.0;
    for i in 0..n {
        root[i] = root[root[i]];
    }
    let mut size = vec![0u32; n];
    for &r in &root {
        size[r] += 1;
    }
    let mut slot = vec![u32::MAX; n];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, &r) in root.iter().enumerate() {
        if (size[r] as usize) < min_members {
            continue;
        }
        if slot[r] == u32::MAX {
            slot[r] = groups.len() as u32;
            groups.push(Vec::with_capacity(size[r] as usize));
        }
        groups[slot[r] as usize].push(i);
    }
    groups.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    groups
}

/// The cell grid of a friends-of-friends search: cells of side ≥ `link`, an integer number of
/// them per side in a periodic box (at least 3, so that the 27 neighbours of a cell are distinct).
struct CellGrid {
    ncell: [usize; 3],
    cell: [f64; 3],
    origin: [f64; 3],
    periodic: bool,
}

impl CellGrid {
    fn new(pos: &[[f64; 3]], link: f64, box_size: Option<f64>) -> Self {
        if let Some(l) = box_size.filter(|l| (l / link).floor() >= 3.0) {
            let nc = ((l / link).floor() as usize).min(512);
            return CellGrid { ncell: [nc; 3], cell: [l / nc as f64; 3], origin: [0.0; 3], periodic: true };
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in pos {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let ncell: [usize; 3] = std::array::from_fn(|c| (((hi[c] - lo[c]) / link).floor() as usize + 1).min(512));
        let cell = std::array::from_fn(|c| ((hi[c] - lo[c]) / ncell[c] as f64).max(link));
        CellGrid { ncell, cell, origin: lo, periodic: false }
    }

    /// Integer cell coordinates of `p` (wrapped when periodic, clamped to the grid otherwise).
    fn cell_of(&self, p: &[f64; 3]) -> [i64; 3] {
        std::array::from_fn(|k| {
            let x = ((p[k] - self.origin[k]) / self.cell[k]).floor() as i64;
            if self.periodic {
                x.rem_euclid(self.ncell[k] as i64)
            } else {
                x.clamp(0, self.ncell[k] as i64 - 1)
            }
        })
    }

    /// Key of the cell at `c` displaced by `d`, or `None` outside a non-periodic grid.
    fn key(&self, c: [i64; 3], d: [i64; 3]) -> Option<u64> {
        let mut key = 0u64;
        for k in 0..3 {
            let n = self.ncell[k] as i64;
            let mut x = c[k] + d[k];
            if self.periodic {
                x = x.rem_euclid(n);
            } else if !(0..n).contains(&x) {
                return None;
            }
            key = key * n as u64 + x as u64;
        }
        Some(key)
    }
}

/// Friends-of-friends groups with linking length `link` (absolute length): particles closer than
/// `link` are friends. Cell-list search, O(N log N): the particles are sorted by cell key, and
/// each occupied cell is tested against the runs of its 27 neighbours (binary searches in the
/// sorted keys), so the search needs two words per particle and no per-cell allocation.
/// Periodic when `box_size` is given.
pub fn fof(pos: &[[f64; 3]], link: f64, box_size: Option<f64>, min_members: usize) -> Vec<Vec<usize>> {
    let n = pos.len();
    let mut dsu = Dsu::new(n);
    if n == 0 || link <= 0.0 {
        return collect_groups(dsu, n, min_members);
    }
    let grid = CellGrid::new(pos, link, box_size);
    let mut sorted: Vec<(u64, u32)> =
        pos.iter().enumerate().map(|(i, p)| (grid.key(grid.cell_of(p), [0; 3]).unwrap_or(0), i as u32)).collect();
    sorted.sort_unstable();
    let run_of = |key: u64| {
        let a = sorted.partition_point(|e| e.0 < key);
        let b = a + sorted[a..].partition_point(|e| e.0 == key);
        &sorted[a..b]
    };
    let (link2, bs) = (link * link, box_size.filter(|_| grid.periodic));
    let mut start = 0;
    while start < n {
        let own = run_of(sorted[start].0);
        let c = grid.cell_of(&pos[own[0].1 as usize]);
        for d in (0..27).map(|k| [k / 9 - 1, k / 3 % 3 - 1, k % 3 - 1]) {
            let Some(key) = grid.key(c, d) else { continue };
            let other = run_of(key);
            for &(_, i) in own {
                for &(_, j) in other {
                    let (i, j) = (i as usize, j as usize);
                    if j > i && dist2(sep(&pos[i], &pos[j], bs)) < link2 {
                        dsu.union(i, j);
                    }
                }
            }
        }
        start += own.len();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_are_listed_by_size_then_first_member_each_ascending() {
        // On a line, link 1.5: {1, 4, 6} chained (x = 0, 1, 2), {0, 3} (x = 10, 11), {2, 5}
        // (x = 20, 21), 7 alone (x = 30).
        let x = [10.0, 0.0, 20.0, 11.0, 1.0, 21.0, 2.0, 30.0];
        let pos: Vec<[f64; 3]> = x.iter().map(|&x| [x, 0.0, 0.0]).collect();
        let want = vec![vec![1, 4, 6], vec![0, 3], vec![2, 5]];
        assert_eq!(fof(&pos, 1.5, None, 2), want);
        assert_eq!(fof_brute_force(&pos, 1.5, None, 2), want);
        assert_eq!(fof(&pos, 1.5, None, 3), vec![vec![1, 4, 6]]);
        // Periodic, side 31: x = 30 is 1 from x = 0 through the boundary and joins the chain.
        let want_periodic = vec![vec![1, 4, 6, 7], vec![0, 3], vec![2, 5]];
        let wrapped: Vec<[f64; 3]> = pos.iter().map(|p| [p[0], 5.0, 5.0]).collect();
        assert_eq!(fof(&wrapped, 1.5, Some(31.0), 2), want_periodic);
    }
}
