//! Uncertainty-aware online merge planning: the freeway-merge POMDP of Kruse et al. solved
//! online by POMCPOW, with the trailing driver's cooperation level estimated by a particle
//! filter, the five strategies of the paper's experiment, and the experiment itself with its
//! table and plots. Built on the generic [`pomdp`] toolkit and the [`traffic`] world.

#![warn(missing_docs)]

pub mod config;
pub mod estimator;
pub mod experiment;
pub mod merge_dirs;
pub mod model;
pub mod plot;
pub mod record;
pub mod strategy;
pub mod summary;
pub mod trace;
pub mod trial;
