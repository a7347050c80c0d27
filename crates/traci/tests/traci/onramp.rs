//! The on-ramp network: the committed plain XML is the default geometry, netconvert builds
//! it, its lanes lie where the numbers say, and a car drives from the ramp onto the main lane.

use std::path::Path;

use crate::common::Tools;
use approx::assert_abs_diff_eq;
use traci::onramp::{OnRamp, ids};
use traci::routes::{Route, VehicleType, write_routes};
use traci::{NewVehicle, SimulationSetup, Sumo, SumoConfig};

fn committed(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../sumo/onramp")
        .join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn committed_plain_xml_is_the_default_geometry() {
    // Regenerate with: cargo run -p traci --example onramp -- --out sumo/onramp
    let r = OnRamp::default();
    assert_eq!(committed("onramp.nod.xml"), r.nodes_xml());
    assert_eq!(committed("onramp.edg.xml"), r.edges_xml());
    assert_eq!(committed("onramp.con.xml"), r.connections_xml());
}

fn start(tools: &Tools, ramp: &OnRamp, name: &str) -> Sumo {
    let dir = crate::common::temp_dir(name);
    let net = ramp.build(&dir, "onramp", &tools.netconvert).unwrap();
    let routes = dir.join("onramp.rou.xml");
    let car = VehicleType::new("car")
        .attr("carFollowModel", "IDM")
        .attr("speedDev", 0);
    write_routes(
        &routes,
        &[car],
        &[
            Route::new("main", &ramp.main_route()),
            Route::new("ramp", &ramp.ramp_route()),
        ],
    )
    .unwrap();
    let mut setup = SimulationSetup::new(net);
    setup.route_files.push(routes);
    let mut config = SumoConfig::new(setup);
    config.binary = Some(tools.sumo.clone());
    Sumo::start(&config).unwrap()
}

/// Drives `id` until it leaves the network; returns the lanes it was on, in order, each with
/// the network x of the front bumper when first seen there.
fn drive(sumo: &mut Sumo, id: &str) -> Vec<(String, f64)> {
    let mut lanes: Vec<(String, f64)> = Vec::new();
    for _ in 0..1200 {
        sumo.step().unwrap();
        if !sumo.vehicle().ids().unwrap().iter().any(|v| v == id) {
            if lanes.is_empty() {
                continue;
            }
            return lanes;
        }
        let lane = sumo.vehicle().lane_id(id).unwrap();
        if lanes.last().is_none_or(|(l, _)| *l != lane) {
            let (x, _) = sumo.vehicle().position(id).unwrap();
            lanes.push((lane, x));
        }
    }
    panic!("{id} still driving after 120 s: {lanes:?}");
}

fn lane_x_range(sumo: &mut Sumo, lane: &str) -> (f64, f64, f64) {
    let shape = sumo.lane().shape(lane).unwrap();
    let ys: Vec<f64> = shape.iter().map(|p| p.1).collect();
    assert!(
        ys.windows(2).all(|w| (w[0] - w[1]).abs() < 0.02),
        "{lane}: {shape:?}"
    );
    (shape[0].0, shape[shape.len() - 1].0, ys[0])
}

#[test]
fn a_car_drives_from_the_ramp_onto_the_main_lane() {
    let tools = require_sumo!();
    let ramp = OnRamp::default();
    let mut sumo = start(&tools, &ramp, "ramp-accel");

    // Where the lanes are: the main lane on y = 0 all along, the acceleration lane one lane
    // width to the right; along the straight main road, lane length equals the x extent.
    let w = ramp.lane_width;
    let mut main_x = Vec::new();
    for lane in [
        "main_up_0",
        ":join_1_0",
        "main_acc_1",
        ":acc_end_0_0",
        "main_down_0",
    ] {
        let (x0, x1, y) = lane_x_range(&mut sumo, lane);
        assert_abs_diff_eq!(y, 0.0, epsilon = 0.01);
        assert_abs_diff_eq!(sumo.lane().length(lane).unwrap(), x1 - x0, epsilon = 0.01);
        main_x.push((lane, x0, x1));
    }
    for pair in main_x.windows(2) {
        assert_abs_diff_eq!(pair[0].2, pair[1].1, epsilon = 0.01);
    }
    assert_abs_diff_eq!(main_x[0].1, -ramp.upstream, epsilon = 0.01);
    assert_abs_diff_eq!(
        main_x[4].2,
        ramp.accel_lane + ramp.downstream,
        epsilon = 0.01
    );
    let (acc_x0, acc_x1, acc_y) = lane_x_range(&mut sumo, "main_acc_0");
    assert_abs_diff_eq!(acc_y, -w, epsilon = 0.01);
    assert!(
        acc_x0 > 0.0 && acc_x1 < ramp.accel_lane,
        "{acc_x0} {acc_x1}"
    );
    // The ramp lane ends short of x = 0 where the junction begins; its length plus the rest
    // of the way to x = 0 is the arc length (up to the polyline's chord error).
    let ramp_shape = sumo.lane().shape("ramp_0").unwrap();
    let (rx, ry) = ramp_shape[ramp_shape.len() - 1];
    assert!(rx < 0.0 && (ry + w).abs() < 0.05, "{rx} {ry}");
    let ramp_len = sumo.lane().length("ramp_0").unwrap();
    assert_abs_diff_eq!(ramp_len - rx, ramp.ramp_length, epsilon = 0.1);
    eprintln!(
        "mapping: ramp_0 length {ramp_len:.2} ends at x = {rx:.2}; main_acc_0 (acceleration \
         lane) x in [{acc_x0:.2}, {acc_x1:.2}]; main lane pieces {main_x:?}"
    );

    sumo.vehicle()
        .add(&NewVehicle::new("m", "ramp", "car").speed(20.0))
        .unwrap();
    let lanes = drive(&mut sumo, "m");
    let names: Vec<&str> = lanes.iter().map(|(l, _)| l.as_str()).collect();
    // Ramp, the junction lane onto the acceleration lane, then (on an empty road SUMO changes
    // lanes in the very step the car enters main_acc, so main_acc_0 may never show) the main
    // lane, and the main road after the acceleration lane.
    assert_eq!(&names[..2], &["ramp_0", ":join_0_0"], "{lanes:?}");
    let a1 = names
        .iter()
        .position(|n| *n == "main_acc_1")
        .expect("never on the main lane");
    assert!(names[2..a1].iter().all(|n| *n == "main_acc_0"), "{lanes:?}");
    assert_eq!(
        &names[a1 + 1..],
        &[":acc_end_0_0", "main_down_0"],
        "{lanes:?}"
    );
    // The lane change onto the main lane happened beside the acceleration lane.
    let change_x = lanes[a1].1;
    assert!(change_x >= acc_x0 && change_x < acc_x1, "{lanes:?}");
    eprintln!("the car changed onto the main lane at x = {change_x:.2}");
    sumo.close().unwrap();
}

#[test]
fn without_an_acceleration_lane_the_ramp_feeds_the_main_lane() {
    let tools = require_sumo!();
    let ramp = OnRamp {
        accel_lane: 0.0,
        ..OnRamp::default()
    };
    let mut sumo = start(&tools, &ramp, "ramp-direct");
    assert!(
        !sumo
            .lane()
            .ids()
            .unwrap()
            .iter()
            .any(|l| l.starts_with(ids::MAIN_ACC))
    );
    sumo.vehicle()
        .add(&NewVehicle::new("m", "ramp", "car").speed(20.0))
        .unwrap();
    let lanes = drive(&mut sumo, "m");
    let names: Vec<&str> = lanes.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(names.first(), Some(&"ramp_0"), "{lanes:?}");
    assert_eq!(names.last(), Some(&"main_down_0"), "{lanes:?}");
    sumo.close().unwrap();
}
