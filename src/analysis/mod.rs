//! Synthetic observations from snapshots: halos, projections, rotation measures, statistics.
//!
//! Pipeline (paper sections 5–7): [`halos`] finds the clusters (FOF + SO R200); [`gas`] turns
//! particles into n_e, T, B in µG; [`projection`] integrates SPH kernels along the line of sight
//! (and slices them); [`maps`] builds RM, X-ray, emission-measure and density maps and writes
//! FITS; [`stats`] has the KS test, excursion sets and beams; [`observe`] reads observed RM
//! tables and makes radial profiles; [`emission`] the synchrotron / inverse-Compton check;
//! [`growth`] the B–ρ relation; [`divb_table`] the paper's Table 1 (∇·B on a grid in R200); [`dm`] dark-matter maps; [`pipeline`] is what `frozenflux analyse` and `frozenflux rm` run.

pub mod divb_table;
pub mod dm;
pub mod emission;
pub mod gas;
pub mod growth;
pub mod halos;
pub mod kernel;
pub mod maps;
pub mod observe;
pub mod pipeline;
pub mod projection;
pub mod stats;
