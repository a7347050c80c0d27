//! What the world looks like at one instant: the three vehicles' states, the E-T distance,
//! the safety layer's and T's decisions and any collision, with its CSV row for traces.
//!
//! A type of its own, beside the simulator, because it is what flows *out* of a world: the
//! metrics recorder ([`crate::metrics`]) and the trial loop's traces read snapshots and
//! nothing else of the world, so any world that fills one in (this crate's
//! [`crate::world::World`], or another simulator) is measured the same way.

use crate::cidm::YieldDecision;
use crate::vehicle::{VehicleId, VehicleState};

/// Everything about the world at one instant (cheap to copy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    /// Time in s.
    pub time: f64,
    /// The ego (its `a` is the actual acceleration).
    pub ego: VehicleState,
    /// The ego's commanded acceleration.
    pub ego_accel_cmd: f64,
    /// The trailing vehicle (its `a` is the acceleration it drove at during the step that
    /// led here).
    pub trailing: VehicleState,
    /// T's acceleration during that step had the ego not been there, m/s^2: the built-in
    /// world's IDM toward T's own leader without the ego, SUMO's no-ego replay of the trial
    /// (0 where the world cannot tell). Braking T does only because of the ego is the
    /// difference (the hard-brake metric, [`crate::metrics`]).
    pub trailing_accel_free: f64,
    /// The lead vehicle.
    pub lead: VehicleState,
    /// E-T centre distance in m.
    pub distance_et: f64,
    /// The vehicle the safety layer braked during the step that led here.
    pub safety: Option<VehicleId>,
    /// T's C-IDM decision during the step that led here (at the initial state: for it).
    pub decision: YieldDecision,
    /// A colliding pair at this instant, if any.
    pub collision: Option<(VehicleId, VehicleId)>,
}

impl Snapshot {
    /// Header of [`Snapshot::csv_row`].
    pub const CSV_HEADER: &'static str = "t,ego_s,ego_x,ego_y,ego_heading,ego_v,ego_a,ego_a_cmd,\
trailing_s,trailing_x,trailing_v,trailing_a,lead_s,lead_x,lead_v,distance_et,safety,yielding,collision";

    /// The snapshot as one CSV line (no newline), columns as in [`Snapshot::CSV_HEADER`].
    pub fn csv_row(&self) -> String {
        let safety = self.safety.map_or("", VehicleId::name);
        let coll = self
            .collision
            .map_or(String::new(), |(a, b)| format!("{}-{}", a.name(), b.name()));
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.time,
            self.ego.s,
            self.ego.x,
            self.ego.y,
            self.ego.heading,
            self.ego.v,
            self.ego.a,
            self.ego_accel_cmd,
            self.trailing.s,
            self.trailing.x,
            self.trailing.v,
            self.trailing.a,
            self.lead.s,
            self.lead.x,
            self.lead.v,
            self.distance_et,
            safety,
            u8::from(self.decision.yields()),
            coll
        )
    }
}
