//! mergeplan
