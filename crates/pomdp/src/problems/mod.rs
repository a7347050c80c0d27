//! Classic test problems.
