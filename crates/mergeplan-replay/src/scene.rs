//! A trial's trace as the renderer's frames: [`scene`] places the three vehicles at their
//! traced x, y and heading with their real size on the road of the trial's world (the
//! built-in road: the main lane and the merge lane with its curve converging on it, sampled
//! from its geometry; SUMO's: the network's main lane, ramp and acceleration lane at SUMO's
//! lane width, from the stored configuration without SUMO:
//! [`mergeplan::trial::sumo_lanes`]), with the trailing car's estimate, the planner's
//! command, the safety layer's alerts and the trailing driver's decision.
//!
//! ```
//! use mergeplan::config::Config;
//! use mergeplan::record::{StrategyName, TrialSpec};
//! use mergeplan_replay::scene::scene;
//! let mut cfg = Config::default();
//! cfg.planner.search.max_queries = Some(20);
//! let spec = TrialSpec { strategy: StrategyName::Learned, c_true: 0.0, trial_id: 0, seed: 3 };
//! let out = mergeplan::trial::run_trial(&cfg, &spec, true).unwrap();
//! let rows = out.trace.as_ref().unwrap();
//! let s = scene(&cfg, &spec, &out.record, rows);
//! assert_eq!(s.frames.len(), rows.len());
//! let ego = s.frames[5].vehicles.iter().find(|v| v.ego).unwrap();
//! assert_eq!((ego.x, ego.y), (rows[5].ego_x, rows[5].ego_y));
//! ```

use crate::render::{Animation, Band, Command, Event, Frame, Landmark, Lane, Vehicle};
use mergeplan::config::Config;
use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
use mergeplan::trace::{SafetyState, TraceRow, TrailingDecision};
use traffic::road::{Lane as RoadLane, Road};

/// Lane width drawn in replays of the built-in road, m (its model has no lateral dynamics; a
/// common lane width). A SUMO trial's lanes are drawn at SUMO's (`sumo.lane_width`).
pub const LANE_WIDTH: f64 = 3.5;

fn decision_note(d: TrailingDecision) -> &'static str {
    match d {
        TrailingDecision::Yield => "trailing car yields to the ego",
        TrailingDecision::NoYield => "trailing car does not yield",
        TrailingDecision::EgoMerged => "ego merged: the trailing car follows it",
        TrailingDecision::TrailingPassed => "trailing car passed the merge point",
        TrailingDecision::TrailingStopped => "trailing car stopped",
        TrailingDecision::EgoArrivesLater => "trailing car ignores the ego (it arrives later)",
    }
}

/// The road of `cfg` as the renderer's lanes, over x from `x_lo` to `x_hi` (m) and the merge
/// lane back to path coordinate `s_lo`: centre lines sampled every metre.
fn lanes(road: &Road, x_lo: f64, x_hi: f64, s_lo: f64) -> Vec<Lane> {
    let main = (x_lo.floor() as i64..=x_hi.ceil() as i64)
        .map(|x| (x as f64, 0.0))
        .collect();
    let merge = (s_lo.floor() as i64..=0)
        .map(|s| road.xy(RoadLane::Merge, s as f64))
        .collect();
    vec![
        Lane {
            name: "main".into(),
            centre: main,
            width: LANE_WIDTH,
        },
        Lane {
            name: "merge".into(),
            centre: merge,
            width: LANE_WIDTH,
        },
    ]
}

/// The replay scene of a trial from its trace: one frame per planner step.
pub fn scene(cfg: &Config, spec: &TrialSpec, record: &TrialRecord, rows: &[TraceRow]) -> Animation {
    let story = Story {
        title: format!(
            "{}, true c = {}, seed {}, trial #{}",
            spec.strategy, spec.c_true, spec.seed, spec.trial_id
        ),
        c_true: spec.c_true,
        sidm: spec.strategy == StrategyName::Sidm,
        events: events(
            record.time_to_merge,
            record.lane_change_time,
            record.close_approach_time,
            record.hard_brake_time,
        ),
    };
    scene_of(cfg, &story, rows)
}

/// What a replay shows of its trial besides the trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Story {
    /// One line naming what is replayed.
    pub title: String,
    /// The trailing driver's true cooperation, drawn as a red tick on its estimate.
    pub c_true: f64,
    /// The ego drives by SIDM (its command is an acceleration, not a jerk).
    pub sidm: bool,
    /// Moments marked on the timeline, in time order.
    pub events: Vec<Event>,
}

/// The timeline's events of a trial (each at the time it happened, if it did): merged, lane
/// change, close approach, hard brake; in time order.
pub fn events(
    merged: Option<f64>,
    lane_change: Option<f64>,
    close_approach: Option<f64>,
    hard_brake: Option<f64>,
) -> Vec<Event> {
    let mut out: Vec<Event> = [
        (merged, "merged"),
        (lane_change, "lane change"),
        (close_approach, "close approach"),
        (hard_brake, "hard brake"),
    ]
    .into_iter()
    .filter_map(|(t, label)| {
        t.map(|time| Event {
            time,
            label: label.into(),
        })
    })
    .collect();
    out.sort_by(|a, b| a.time.total_cmp(&b.time));
    out
}

/// The replay scene of a trace (one frame per row) told by `story`; [`scene`] for a trial
/// that is still running, such as an environment's.
pub fn scene_of(cfg: &Config, story: &Story, rows: &[TraceRow]) -> Animation {
    let size = cfg.scenario.vehicle;
    let (mut x_lo, mut x_hi, mut s_lo) = (0.0f64, 0.0f64, 0.0f64);
    for r in rows {
        x_lo = x_lo.min(r.ego_x).min(r.trailing_x).min(r.lead_x);
        x_hi = x_hi.max(r.ego_x).max(r.trailing_x).max(r.lead_x);
        s_lo = s_lo.min(r.ego_s);
    }
    let (lanes, landmarks) = match mergeplan::trial::sumo_lanes(cfg) {
        // SUMO's road is the network the trial drove, whole: the ego's poses lie on its
        // ramp and acceleration lane, which the built-in road does not have.
        Some(shapes) => {
            let acc = shapes.iter().find(|l| l.name == "acceleration lane");
            let mut landmarks = vec![Landmark {
                label: "merge point".into(),
                x: 0.0,
                y: acc.map_or(0.0, |l| l.centre[0].1),
            }];
            if let Some(&(x, y)) = acc.and_then(|l| l.centre.last()) {
                landmarks.push(Landmark {
                    label: "acceleration lane ends".into(),
                    x,
                    y,
                });
            }
            let lanes = shapes
                .into_iter()
                .map(|l| Lane {
                    name: l.name,
                    centre: l.centre,
                    width: l.width,
                })
                .collect();
            (lanes, landmarks)
        }
        None => {
            // The road reaches past the view on both sides at every frame.
            let margin = 200.0;
            let road = Road::new(&cfg.scenario.road).ok();
            let lanes = road.map_or_else(Vec::new, |road| {
                lanes(&road, x_lo - margin, x_hi + margin, s_lo - margin)
            });
            let merge_point = Landmark {
                label: "merge point".into(),
                x: 0.0,
                y: 0.0,
            };
            (lanes, vec![merge_point])
        }
    };
    let sidm = story.sidm;
    let ego_cfg = &cfg.scenario.ego;
    let command_max = if sidm {
        ego_cfg.idm.a_max
    } else {
        ego_cfg.jerk_max.max(-ego_cfg.jerk_min)
    };
    let frames = rows
        .iter()
        .map(|r| {
            let car = |id: &str, label: &str, x, y, heading, v, a| Vehicle {
                id: id.into(),
                label: label.into(),
                ego: id == "ego",
                x,
                y,
                heading,
                length: size.length,
                width: size.width,
                v,
                a,
                estimate: None,
                c_true: None,
                info: Vec::new(),
            };
            let mut ego = car(
                "ego",
                "E",
                r.ego_x,
                r.ego_y,
                r.ego_heading,
                r.ego_v,
                r.ego_a,
            );
            ego.info = vec![
                ("s".into(), format!("{:.2} m", r.ego_s)),
                ("a_cmd".into(), format!("{:.2} m/s²", r.ego_a_cmd)),
                ("reward".into(), format!("{:.2}", r.reward)),
            ];
            let mut t = car(
                "trailing",
                "T",
                r.trailing_x,
                r.trailing_y,
                r.trailing_heading,
                r.trailing_v,
                r.trailing_a,
            );
            t.estimate = r.c_mean.is_finite().then_some(Band {
                mean: r.c_mean,
                q05: r.c_q05,
                q95: r.c_q95,
            });
            t.c_true = Some(story.c_true);
            t.info = vec![
                ("s".into(), format!("{:.2} m", r.trailing_s)),
                ("decision".into(), r.trailing_decision.as_str().into()),
            ];
            // The lead drives at constant speed.
            let mut l = car(
                "lead",
                "L",
                r.lead_x,
                r.lead_y,
                r.lead_heading,
                r.lead_v,
                0.0,
            );
            l.info = vec![("s".into(), format!("{:.2} m", r.lead_s))];
            let command = if r.jerk.is_finite() {
                Some(Command {
                    symbol: "j".into(),
                    value: r.jerk,
                    unit: "m/s³".into(),
                })
            } else {
                r.accel_cmd.is_finite().then(|| Command {
                    symbol: "a_cmd".into(),
                    value: r.accel_cmd,
                    unit: "m/s²".into(),
                })
            };
            let alert = if r.collision {
                Some("COLLISION".to_string())
            } else {
                match r.safety {
                    SafetyState::Idle => None,
                    SafetyState::BrakingEgo => Some("safety layer brakes the ego".to_string()),
                    SafetyState::BrakingTrailing => {
                        Some("safety layer brakes the trailing car".to_string())
                    }
                }
            };
            Frame {
                time: r.time,
                vehicles: vec![t, l, ego],
                command,
                alert,
                notes: vec![decision_note(r.trailing_decision).to_string()],
            }
        })
        .collect();
    Animation {
        title: story.title.clone(),
        frame_dt: cfg.world.planner_dt,
        d_safety: cfg.world.safety.d_safety,
        command_max,
        lanes,
        landmarks,
        events: story.events.clone(),
        frames,
    }
}
