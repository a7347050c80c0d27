//! The SUMO world against SUMO (`sumo`: the road, the lane map, closed-loop trials) and the
//! vehicle types it writes against SUMO's own reading of them (`vtype`). Skipped without
//! SUMO unless `SUMO_REQUIRED=1`. One test binary for the group; `common` finds SUMO.

#[macro_use]
mod common;
mod sumo;
mod switch;
mod vtype;
