//! Against a real SUMO (skipped, visibly, when SUMO is not installed; `SUMO_REQUIRED=1` makes
//! that a failure): physics of commanded vehicles against hand calculations, the version
//! check, lane changes, collisions, subscriptions, reloading, and a SUMO that dies or hangs.

use std::process::Command;
use std::time::{Duration, Instant};

use crate::common::{LANE_WIDTH, Tools};
use approx::assert_abs_diff_eq;
use traci::{
    Error, LaneChangeMode, NewVehicle, SimulationSetup, SpeedMode, Sumo, SumoConfig, TESTED_API,
    TESTED_SUMO, TypeParam, Value, var,
};

const DT: f64 = 0.1;

fn start(tools: &Tools, name: &str, extra: &[&str]) -> Sumo {
    let dir = crate::common::temp_dir(name);
    let (net, routes) = crate::common::straight_road(&dir, tools);
    let mut setup = SimulationSetup::new(net);
    setup.route_files.push(routes);
    setup.step_length = DT;
    setup.seed = 1;
    setup.extra_args = extra.iter().map(|s| s.to_string()).collect();
    let mut config = SumoConfig::new(setup);
    config.binary = Some(tools.sumo.clone());
    Sumo::start(&config).unwrap()
}

/// Adds `id` and steps until SUMO has inserted it.
fn insert(sumo: &mut Sumo, v: &NewVehicle) {
    sumo.vehicle().add(v).unwrap();
    for _ in 0..10 {
        sumo.step().unwrap();
        if sumo.vehicle().ids().unwrap().contains(&v.id) {
            return;
        }
    }
    panic!("{} was not inserted", v.id);
}

fn signal(sumo: &Sumo, sig: &str) {
    let pid = sumo.pid().unwrap().to_string();
    let ok = Command::new("kill").args([sig, &pid]).status().unwrap();
    assert!(ok.success());
}

#[test]
fn version_on_connect_is_the_tested_one() {
    let tools = require_sumo!();
    let sumo = start(&tools, "version", &[]);
    let (api, ident) = sumo.version();
    assert_eq!(api, TESTED_API);
    assert!(ident.contains(TESTED_SUMO), "{ident}");
    sumo.close().unwrap();
}

#[test]
fn commanded_acceleration_and_speed_follow_the_euler_update() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "physics", &[]);
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(10.0),
    );
    let mut veh = sumo.vehicle();
    assert_eq!(veh.road_id("v").unwrap(), "e");
    assert_eq!(veh.lane_id("v").unwrap(), "e_0");
    assert_eq!(veh.lane_index("v").unwrap(), 0);
    assert_eq!(veh.length("v").unwrap(), 5.0);
    assert_eq!(veh.width("v").unwrap(), 1.8);
    // Heading +x is 90 navigational degrees; lane 0 of two, spread to the right of the edge
    // line y = 0, has its centre 1.5 lane widths below it.
    assert_abs_diff_eq!(veh.angle("v").unwrap(), 90.0, epsilon = 1e-9);
    let (x0, y0) = veh.position("v").unwrap();
    assert_abs_diff_eq!(y0, -1.5 * LANE_WIDTH, epsilon = 1e-9);
    let p0 = veh.lane_position("v").unwrap();
    assert_abs_diff_eq!(x0, p0, epsilon = 1e-9);
    let v0 = veh.speed("v").unwrap();
    assert_abs_diff_eq!(v0, 10.0, epsilon = 1e-12);

    // SUMO's default (Euler) update: v_k = v_{k-1} + a dt, x_k = x_{k-1} + v_k dt, so after
    // k steps v_k = v0 + a dt k and x_k = x0 + dt (k v0 + a dt k (k + 1) / 2).
    let a = 1.0;
    veh.set_speed_mode("v", SpeedMode::UNCHECKED).unwrap();
    assert_eq!(veh.speed_mode("v").unwrap(), SpeedMode::UNCHECKED);
    veh.set_acceleration("v", a, 100.0).unwrap();
    for k in 1..=30 {
        sumo.step().unwrap();
        let kf = f64::from(k);
        let mut veh = sumo.vehicle();
        assert_abs_diff_eq!(veh.speed("v").unwrap(), v0 + a * DT * kf, epsilon = 1e-9);
        assert_abs_diff_eq!(veh.acceleration("v").unwrap(), a, epsilon = 1e-9);
        let x = p0 + DT * (kf * v0 + a * DT * kf * (kf + 1.0) / 2.0);
        assert_abs_diff_eq!(veh.lane_position("v").unwrap(), x, epsilon = 1e-9);
    }
    assert_abs_diff_eq!(sumo.simulation().time().unwrap(), 3.1, epsilon = 1e-9);

    // With the checks off, a commanded speed holds from the next step: 13 -> 5 m/s is
    // -80 m/s^2 in one step, far beyond the type's deceleration of 3.
    let (p, v) = (
        sumo.vehicle().lane_position("v").unwrap(),
        sumo.vehicle().speed("v").unwrap(),
    );
    sumo.vehicle().set_speed("v", 5.0).unwrap();
    sumo.step().unwrap();
    let mut veh = sumo.vehicle();
    assert_abs_diff_eq!(veh.speed("v").unwrap(), 5.0, epsilon = 1e-12);
    assert_abs_diff_eq!(
        veh.acceleration("v").unwrap(),
        (5.0 - v) / DT,
        epsilon = 1e-9
    );
    assert_abs_diff_eq!(
        veh.lane_position("v").unwrap(),
        p + 5.0 * DT,
        epsilon = 1e-9
    );
    sumo.close().unwrap();
}

#[test]
fn with_the_default_checks_a_speed_command_is_limited_by_the_deceleration() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "checked", &[]);
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(20.0),
    );
    sumo.vehicle().set_speed("v", 0.0).unwrap();
    sumo.step().unwrap();
    // Type decel = 3 m/s^2: one step brakes 0.3 m/s, not 20.
    assert_abs_diff_eq!(
        sumo.vehicle().speed("v").unwrap(),
        20.0 - 3.0 * DT,
        epsilon = 1e-9
    );
    sumo.close().unwrap();
}

#[test]
fn lane_change_and_move_to() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "lanes", &[]);
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(10.0),
    );
    sumo.vehicle().change_lane("v", 1, 5.0).unwrap();
    let mut changed_after = None;
    for k in 1..=20 {
        sumo.step().unwrap();
        if sumo.vehicle().lane_index("v").unwrap() == 1 {
            changed_after = Some(k);
            break;
        }
    }
    assert!(changed_after.is_some(), "no lane change within 2 s");
    assert_eq!(sumo.vehicle().lane_id("v").unwrap(), "e_1");
    let (_, y) = sumo.vehicle().position("v").unwrap();
    assert_abs_diff_eq!(y, -0.5 * LANE_WIDTH, epsilon = 1e-9);
    // moveTo places the front at the given lane position, which the next step then advances
    // (on lane 1, which the lane change request above keeps it on for 5 s).
    sumo.vehicle().move_to("v", "e_1", 500.0).unwrap();
    let v = sumo.vehicle().speed("v").unwrap();
    sumo.step().unwrap();
    assert_eq!(sumo.vehicle().lane_id("v").unwrap(), "e_1");
    let p = sumo.vehicle().lane_position("v").unwrap();
    assert!(
        (500.0..=500.0 + (v + 2.0 * DT) * DT + 1e-9).contains(&p),
        "{p}"
    );
    sumo.close().unwrap();
}

#[test]
fn type_parameters_and_lane_change_attributes() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "params", &[]);
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(10.0),
    );
    let mut types = sumo.vehicle_type();
    assert!(types.ids().unwrap().contains(&"car".to_string()));
    assert_eq!(types.param("car", TypeParam::Accel).unwrap(), 2.0);
    assert_eq!(types.param("car", TypeParam::Decel).unwrap(), 3.0);
    // SUMO's IDM has no driver imperfection: it reports -1 whatever the route file says.
    assert_eq!(types.param("car", TypeParam::Imperfection).unwrap(), -1.0);
    assert_eq!(types.param("krauss", TypeParam::Imperfection).unwrap(), 0.3);
    types.set_param("car", TypeParam::MinGap, 3.5).unwrap();
    assert_eq!(types.param("car", TypeParam::MinGap).unwrap(), 3.5);
    let mut veh = sumo.vehicle();
    veh.set_type_param("v", TypeParam::Tau, 1.7).unwrap();
    assert_eq!(veh.type_param("v", TypeParam::Tau).unwrap(), 1.7);
    // The vehicle now has a copy of its type; the type itself is unchanged.
    assert_eq!(veh.type_id("v").unwrap(), "car@v");
    veh.set_parameter("v", "laneChangeModel.lcCooperative", "0.25")
        .unwrap();
    let c: f64 = veh
        .parameter("v", "laneChangeModel.lcCooperative")
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(c, 0.25);
    assert_ne!(
        sumo.vehicle_type().param("car", TypeParam::Tau).unwrap(),
        1.7
    );
    // A refused command names what was asked and SUMO's reason, and the connection goes on.
    let e = sumo.vehicle().speed("nobody").unwrap_err();
    assert!(matches!(e, Error::Refused { .. }), "{e}");
    assert!(e.to_string().contains("\"nobody\""), "{e}");
    assert_eq!(sumo.vehicle().ids().unwrap(), vec!["v".to_string()]);
    sumo.close().unwrap();
}

#[test]
fn collisions_are_reported() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "collide", &["--collision.action", "warn"]);
    // Far enough apart for SUMO's insertion check (b could still stop: 15^2 / (2 * 3) m).
    insert(
        &mut sumo,
        &NewVehicle::new("a", "r", "car").pos(300.0).speed(0.0),
    );
    sumo.vehicle().set_speed("a", 0.0).unwrap();
    insert(
        &mut sumo,
        &NewVehicle::new("b", "r", "car").pos(200.0).speed(15.0),
    );
    // No checks, and no overtaking on the free lane 1.
    sumo.vehicle()
        .set_speed_mode("b", SpeedMode::UNCHECKED)
        .unwrap();
    sumo.vehicle()
        .set_lane_change_mode("b", LaneChangeMode::ONLY_TRACI_UNCHECKED)
        .unwrap();
    sumo.vehicle().set_speed("b", 15.0).unwrap();
    let mut seen = None;
    for _ in 0..100 {
        sumo.step().unwrap();
        let ids = sumo.simulation().colliding_ids().unwrap();
        if !ids.is_empty() {
            seen = Some((ids, sumo.simulation().collisions().unwrap()));
            break;
        }
    }
    let (mut ids, collisions) = seen.expect("no collision within 10 s");
    ids.sort();
    assert_eq!(ids, vec!["a".to_string(), "b".to_string()]);
    assert_eq!(collisions.len(), 1);
    assert_eq!(collisions[0].collider, "b");
    assert_eq!(collisions[0].victim, "a");
    assert_eq!(collisions[0].lane, "e_0");
    assert_abs_diff_eq!(collisions[0].collider_speed, 15.0, epsilon = 1e-9);
    sumo.close().unwrap();
}

#[test]
fn subscriptions_return_what_the_getters_return() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "subscribe", &[]);
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(10.0),
    );
    let first = sumo
        .vehicle()
        .subscribe("v", &[var::SPEED, var::POSITION, var::LANE_ID])
        .unwrap();
    assert_eq!(first.object, "v");
    assert_eq!(first.values.len(), 3);
    for _ in 0..5 {
        let results = sumo.step().unwrap();
        assert_eq!(results.len(), 1);
        let r = &results[0];
        let speed = sumo.vehicle().speed("v").unwrap();
        let (x, y) = sumo.vehicle().position("v").unwrap();
        assert_eq!(r.values[0], (var::SPEED, Ok(Value::Double(speed))));
        assert_eq!(r.values[1], (var::POSITION, Ok(Value::Position2D { x, y })));
        assert_eq!(r.values[2], (var::LANE_ID, Ok(Value::String("e_0".into()))));
    }
    sumo.close().unwrap();
}

#[test]
fn load_restarts_the_simulation_in_the_same_process() {
    let tools = require_sumo!();
    let dir = crate::common::temp_dir("load");
    let (net, routes) = crate::common::straight_road(&dir, &tools);
    let mut setup = SimulationSetup::new(net);
    setup.route_files.push(routes);
    let mut config = SumoConfig::new(setup.clone());
    config.binary = Some(tools.sumo.clone());
    let mut sumo = Sumo::start(&config).unwrap();
    let pid = sumo.pid();
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(10.0),
    );
    for _ in 0..10 {
        sumo.step().unwrap();
    }
    setup.seed = 2;
    setup.step_length = 0.05;
    sumo.load(&setup).unwrap();
    assert_eq!(sumo.pid(), pid);
    assert_eq!(sumo.simulation().time().unwrap(), 0.0);
    assert_abs_diff_eq!(sumo.simulation().delta_t().unwrap(), 0.05, epsilon = 1e-12);
    assert!(sumo.vehicle().ids().unwrap().is_empty());
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(10.0),
    );
    sumo.close().unwrap();
}

#[test]
fn a_killed_sumo_is_an_error_not_a_hang() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "killed", &[]);
    insert(
        &mut sumo,
        &NewVehicle::new("v", "r", "car").pos(50.0).speed(10.0),
    );
    signal(&sumo, "-KILL");
    let t = Instant::now();
    let e = loop {
        // The first request may still be written into the socket buffer of a dying process.
        match sumo.step() {
            Ok(_) => assert!(t.elapsed() < Duration::from_secs(5), "SUMO still answers"),
            Err(e) => break e,
        }
    };
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "took {:?}",
        t.elapsed()
    );
    assert!(matches!(e, Error::Exited { .. }), "{e}");
    assert!(
        e.to_string().contains("SIGKILL") || e.to_string().contains("signal"),
        "{e}"
    );
    // Every later request fails too.
    assert!(sumo.vehicle().speed("v").is_err());
}

#[test]
fn a_hung_sumo_times_out() {
    let tools = require_sumo!();
    let dir = crate::common::temp_dir("hung");
    let (net, routes) = crate::common::straight_road(&dir, &tools);
    let mut setup = SimulationSetup::new(net);
    setup.route_files.push(routes);
    let mut config = SumoConfig::new(setup);
    config.binary = Some(tools.sumo.clone());
    config.io_timeout = Duration::from_millis(500);
    let mut sumo = Sumo::start(&config).unwrap();
    sumo.step().unwrap();
    signal(&sumo, "-STOP");
    let t = Instant::now();
    let e = sumo.step().unwrap_err();
    let waited = t.elapsed();
    assert!(matches!(e, Error::Timeout { .. }), "{e}");
    assert!(waited >= Duration::from_millis(450), "{waited:?}");
    assert!(waited < Duration::from_secs(3), "{waited:?}");
    signal(&sumo, "-CONT");
    // Dropping kills the process.
    let pid = sumo.pid().unwrap();
    drop(sumo);
    assert!(!std::path::Path::new(&format!("/proc/{pid}")).exists());
}

#[test]
fn move_to_xy_leader_routes_and_removal() {
    let tools = require_sumo!();
    let mut sumo = start(&tools, "misc", &[]);
    // A route added over TraCI, then a leader and a follower on it.
    sumo.route().add("r2", &["e"]).unwrap();
    assert!(sumo.route().ids().unwrap().contains(&"r2".to_string()));
    insert(
        &mut sumo,
        &NewVehicle::new("lead", "r2", "car").pos(200.0).speed(10.0),
    );
    insert(
        &mut sumo,
        &NewVehicle::new("f", "r2", "car").pos(100.0).speed(10.0),
    );
    // Gap: the leader's back minus the follower's front and its minGap (SUMO default 2.5 m).
    let gap = {
        let mut v = sumo.vehicle();
        v.lane_position("lead").unwrap() - 5.0 - v.lane_position("f").unwrap() - 2.5
    };
    let leader = sumo.vehicle().leader("f", 200.0).unwrap().unwrap();
    assert_eq!(leader.id, "lead");
    assert_abs_diff_eq!(leader.gap, gap, epsilon = 1e-9);
    assert_eq!(sumo.vehicle().leader("lead", 100.0).unwrap(), None);
    assert_abs_diff_eq!(sumo.vehicle().lateral_lane_position("f").unwrap(), 0.0);
    assert_abs_diff_eq!(sumo.lane().width("e_0").unwrap(), LANE_WIDTH);

    // moveToXY takes effect after this step's movement: the front is where it was put.
    sumo.vehicle()
        .move_to_xy("f", "e", 0, 700.0, -1.5 * LANE_WIDTH, 90.0, 1)
        .unwrap();
    sumo.step().unwrap();
    let (x, y) = sumo.vehicle().position("f").unwrap();
    assert_abs_diff_eq!(x, 700.0, epsilon = 1e-6);
    assert_abs_diff_eq!(y, -1.5 * LANE_WIDTH, epsilon = 1e-6);

    // slowDown: 1.5 m/s less over 1 s, linearly (1.5 m/s^2, within the type's decel of 3,
    // which the default checks would impose), reached when step_to has advanced 1 s.
    let target = sumo.vehicle().speed("lead").unwrap() - 1.5;
    sumo.vehicle().slow_down("lead", target, 1.0).unwrap();
    let t0 = sumo.simulation().time().unwrap();
    sumo.step_to(t0 + 1.0).unwrap();
    assert_abs_diff_eq!(sumo.simulation().time().unwrap(), t0 + 1.0, epsilon = 1e-9);
    assert_abs_diff_eq!(
        sumo.vehicle().speed("lead").unwrap(),
        target,
        epsilon = 1e-6
    );
    sumo.vehicle().remove("f").unwrap();
    sumo.step().unwrap();
    assert_eq!(sumo.vehicle().ids().unwrap(), vec!["lead".to_string()]);
    assert!(sumo.simulation().min_expected_number().unwrap() >= 1);
    sumo.close().unwrap();
}
