//! Online tree-search solvers.
