//! Degenerate inputs: planner budgets of 0 and 1 queries (and none), and particle-filter
//! observations that no particle explains, NaN and infinite likelihoods, invalid settings.

mod budget;
mod filter;
