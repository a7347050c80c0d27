//! The merge planner alone: the freeway-merge POMDP of Kruse et al. on the generic [`pomdp`]
//! toolkit ([`model`]), the trailing driver's parameters and their prior ([`driver`]), the
//! filters that learn its cooperation level c and parameters ([`estimator`]), the strategies
//! that turn an observation into the ego's command ([`strategy`], with [`strategy::Agent`]
//! as the entry point), and the configuration sections they are built from ([`config`]).
//! For a stream of main-lane drivers: one filter per driver ([`stream_belief`]), the POMDP
//! over the k nearest ([`stream_model`]) and the ego's strategies there ([`stream_agent`]),
//! each equal to the three-car code on the paper's scene.
//! It knows no experiment, no file format, no plot, no SUMO and no command line: give it an
//! observation ([`model::MergeObs`]) and it gives a command, in any world.
//!
//! ```
//! use merge_planner::config::AgentConfig;
//! use merge_planner::model::MergeObs;
//! use merge_planner::strategy::Agent;
//! use merge_planner::strategy_name::StrategyName;
//! use rand::SeedableRng;
//!
//! let mut cfg = AgentConfig::default();
//! cfg.planner.search.max_queries = Some(100);
//! let mut agent = Agent::new(&cfg, StrategyName::Learned, f64::NAN).unwrap();
//! let obs = MergeObs { ego_s: -150.0, ego_v: 25.0, ego_a: 0.0, trailing_s: -170.0,
//!     trailing_v: 25.0, lead_s: -120.0, lead_v: 25.0, ego_beside: false };
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
//! let decision = agent.act(&obs, &mut rng);
//! assert!(decision.planned && decision.iterations == 100);
//! ```
//!
//! # Layering
//!
//! Each module (`name:`) may import the modules listed after it and nothing else of the
//! crate; rows name only modules of earlier rows (`cargo test -p tidy` checks it):
//!
//! ```text
//! config:                                   # [planner], [filter], [driver] and the agent's composed settings
//! strategy_name:                            # the strategies' names
//! driver: config                            # the driver parameters theta, state slots, prior, moves
//! model: config driver                      # the merge POMDP
//! estimator: config driver model            # the cooperation filters
//! stream_belief: config driver estimator model  # one grid filter per driver of a stream
//! stream_model: driver model                 # the merge POMDP over a stream of k drivers
//! stream_agent: model stream_belief stream_model  # the ego's strategies in a stream
//! strategy: config driver estimator model strategy_name  # the strategies, the agent
//! ```

#![warn(missing_docs)]

pub mod config;
pub mod driver;
pub mod estimator;
pub mod model;
pub mod strategy;
pub mod strategy_name;
pub mod stream_agent;
pub mod stream_belief;
pub mod stream_model;
