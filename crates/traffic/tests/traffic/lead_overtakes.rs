//! Why our world on the SUMO experiment's scenario (T 1-2 s behind the ego at the merge
//! point, `sumo/builtin-same-scenario.toml`) ends about 40 % of the trials in a collision:
//! the lead car L, placed at T's equilibrium gap ahead of T, then starts level with or
//! behind the ego's projection, drives at constant speed 5 m/s faster than the ego and
//! overtakes it. Where it passes in the last ~60 m of the merge lane (the arc converges onto
//! the main lane's centre line, |y| < a car width) or after the merge point, the footprints
//! overlap: L runs into the ego. Nothing in the paper's model stops it (L never reacts, the
//! safety layer and the planner's reward look at E-T only), and on SUMO's road the ego is
//! still on its acceleration lane, one lane to the side, when L passes.
//!
//! Checked against a closed form: with the ego and L at constant speed, L's centre passes
//! the ego's at `t* = (s_E - s_L) / (v_L - v_E)`; at that moment the two overlap when the
//! ego's lateral offset `R (1 - cos(s*/R))` is clearly below a car width and cannot when
//! it is clearly above it plus the reach of the ego's tilted corners.

use traffic::config::{TrafficConfig, WorldConfig};
use traffic::vehicle::VehicleId;
use traffic::world::{EgoCommand, World};

/// The built-in world with T `offset` s behind the ego at the merge point, safety layer off
/// so that a constant-speed ego stays at constant speed whatever T does.
fn config(offset: (f64, f64)) -> TrafficConfig {
    let mut cfg = TrafficConfig::default();
    cfg.scenario.trailing.ttm_offset_min = offset.0;
    cfg.scenario.trailing.ttm_offset_max = offset.1;
    cfg.world = WorldConfig {
        safety: traffic::config::SafetyConfig {
            enabled: false,
            ..cfg.world.safety
        },
        ..cfg.world
    };
    cfg
}

/// What one constant-speed trial did and what the closed form predicts for it.
struct Outcome {
    /// L started behind the ego's projection.
    lead_behind: bool,
    /// The first collision's pair, if any.
    collision: Option<(VehicleId, VehicleId)>,
    /// Where the ego was when it happened.
    collision_s: f64,
    /// Closed form: Some(true) L must overlap the ego, Some(false) it cannot, None: too
    /// close to a car width to say without the rectangles.
    predicted: Option<bool>,
}

fn run(cfg: &TrafficConfig, c: f64, seed: u64) -> Outcome {
    let mut w = World::new(cfg, c, seed).unwrap();
    let s0 = *w.snapshot();
    let (se, ve, sl, vl) = (s0.ego.s, s0.ego.v, s0.lead.s, s0.lead.v);
    let road = &cfg.scenario.road;
    let radius = road.merge_length / road.start_heading_deg.to_radians();
    let (length, width) = (cfg.scenario.vehicle.length, cfg.scenario.vehicle.width);
    // The trial ends when the ego is end_past_merge past the merge point.
    let t_end = (cfg.world.end_past_merge - se) / ve;
    let predicted = if sl >= se + length || vl <= ve {
        // L ahead of the ego and faster, or never catching up from behind.
        Some(false)
    } else {
        // L's centre passes the ego's at t*; the two are within a car length of each other
        // along x until `length / (v_L - v_E)` later, when the ego is furthest along (its
        // x differs from s by under 5 cm on the arc's last 100 m).
        let t_star = (se - sl) / (vl - ve);
        let t_last = t_star + length / (vl - ve);
        let offset = |t: f64| {
            let theta = (-(se + ve * t) / radius).max(0.0);
            (radius * (1.0 - theta.cos()), theta)
        };
        let (at_pass, _) = offset(t_star);
        let (at_last, theta_last) = offset(t_last.min(t_end));
        if t_star > t_end {
            Some(false)
        } else if at_pass < width - 0.1 {
            // Centres level and less than a car width apart sideways.
            Some(true)
        } else if at_last > width + length * theta_last.sin() + 0.1 {
            // Even the ego's tilted front corner stays clear of L's side.
            Some(false)
        } else {
            None
        }
    };
    while !w.is_done() {
        w.step_planner(EgoCommand::Accel(0.0));
    }

    let m = w.metrics();
    Outcome {
        lead_behind: sl < se,
        collision: m.collision.map(|c| (c.first, c.second)),
        collision_s: m.collision.map_or(f64::NAN, |_| w.snapshot().ego.s),
        predicted,
    }
}

#[test]
fn the_lead_car_started_behind_the_ego_runs_into_it_where_the_paths_converge() {
    let n = 200;
    let cfg = config((1.0, 2.0));
    let mut collided = 0;
    let mut decided = 0;
    for seed in 0..n {
        for c in [0.0, 1.0] {
            let o = run(&cfg, c, seed);
            if let Some(pair) = o.collision {
                collided += 1;
                assert_eq!(
                    pair,
                    (VehicleId::Ego, VehicleId::Lead),
                    "seed {seed}, c {c}"
                );
                assert!(o.lead_behind, "seed {seed}, c {c}: L started ahead");
                // Where the footprints can touch: the arc within a car width (plus the
                // corners' reach) of the main lane's centre line, or the main lane.
                assert!(
                    o.collision_s > -65.0,
                    "seed {seed}, c {c}: at {}",
                    o.collision_s
                );
            }
            if let Some(p) = o.predicted {
                decided += 1;
                assert_eq!(o.collision.is_some(), p, "seed {seed}, c {c}");
            }
        }
    }
    // The closed form decides most trials; the count is of the size the experiments show
    // (37-43 % of every strategy's trials in sumo/builtin-same-scenario.toml).
    // Measured: 180 collisions in 400, 314 trials decided, all as predicted.
    assert!(decided >= 2 * n * 3 / 4, "decided {decided} of {}", 2 * n);
    let rate = collided as f64 / (2 * n) as f64;
    assert!((0.2..0.6).contains(&rate), "{collided} of {}", 2 * n);
}

#[test]
fn with_the_default_offsets_the_lead_car_starts_ahead_and_never_collides() {
    let cfg = config((0.0, 0.5));
    for seed in 0..200 {
        for c in [0.0, 1.0] {
            let o = run(&cfg, c, seed);
            assert_eq!(o.predicted, Some(false), "seed {seed}");
            assert!(
                o.collision.is_none_or(|p| p.1 != VehicleId::Lead),
                "seed {seed}, c {c}"
            );
        }
    }
}
