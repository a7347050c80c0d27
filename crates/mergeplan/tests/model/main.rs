//! One trial's pipeline against independent references: the merge POMDP (`pomdp`), the
//! cooperation filters (`filter`), the fast leaf rollout (`rollout`), whole trials of every strategy (`trial`), the
//! paper's story on a few hundred of them (`story`) and the text of `mergeplan config`
//! against the defaults in force (`commented_config`). One test
//! binary for the group: linking one binary instead of one per file.

mod commented_config;
mod filter;
mod joint;
mod pomdp;
mod rollout;
mod story;
mod trial;
