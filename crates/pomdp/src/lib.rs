//! A generic, allocation-free-in-the-hot-loop toolkit for partially observable Markov decision
//! processes: small separate interfaces for the problem ([`Pomdp`], [`ObservationModel`]), the
//! belief ([`Belief`], [`Updater`]), the planner ([`Planner`], [`Policy`]) and the simulation
//! loop ([`simulate()`]), with particle filters, the online solvers POMCP and POMCPOW, and
//! the classic test problems Tiger, RockSample and SimpleLightDark to check them on. It knows
//! nothing of driving; `mergeplan` builds its merge planner on it.
//!
//! # Layering
//!
//! Each module imports only the modules after its colon (checked by `cargo test -p tidy`):
//!
//! ```text
//! model:                     # the interfaces: problem, belief, updater, planner, policy
//! particle: model            # particle beliefs and filters
//! simulate: model            # the simulation loop
//! problems: model particle   # Tiger, RockSample, SimpleLightDark
//! solvers: model particle    # search configuration, trees, POMCP, POMCPOW
//! ```

#![warn(missing_docs)]

pub mod model;
pub mod particle;
pub mod problems;
pub mod simulate;
pub mod solvers;

pub use model::{Belief, ObservationModel, Planner, Policy, Pomdp, RandomPolicy, Step, Updater};
pub use simulate::{History, HistoryStep, simulate};

// Particle filters and classic problems.
pub use particle::{
    BootstrapFilter, FilterConfig, FilterError, FilterStats, NoPostProcess, ParticleBelief,
    ParticleSet, PostProcess, Recovery,
};
// Online solvers.
pub use solvers::{
    ActionPrior, ActionStat, FinalAction, LeafEstimator, NoPrior, PlanInfo, PolicyRollout, Pomcp,
    PomcpConfig, Pomcpow, PomcpowConfig, RandomRollout, SearchConfig, SolverConfigError,
    StopReason, ValueFunction, Widening,
};
