//! # frozenflux
//!
//! Cosmological smoothed-particle magnetohydrodynamics after Dolag, Bartelmann & Lesch (1999,
//! A&A 348, 351): SPH gas + collisionless dark matter under Plummer-softened gravity, ideal MHD in
//! the SPH form of the paper's eqs. (12)–(13), and the synthetic Faraday-rotation observations of
//! its sections 5–7.
//!
//! Where to start reading: [`config`] (what a run can be told), [`particles`] (the data),
//! [`units`] (what the numbers mean), then `integrate` (one step), `sph`, `mhd`, `gravity`,
//! and [`io`] for files. `docs/ARCHITECTURE.md` has the map.
#![warn(missing_docs)]
// Numerical kernels index several parallel arrays by particle; iterator rewrites obscure them.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod config;
pub mod cosmology;
pub mod gravity;
pub mod ic;
pub mod integrate;
pub mod io;
pub mod kernel;
pub mod mhd;
pub mod parallel;
pub mod particles;
pub mod plot;
pub mod problems;
pub mod progress;
pub mod run;
pub mod sph;
pub mod tree;
pub mod units;
