//! What SUMO costs through this client, on the repository's on-ramp:
//!
//! ```sh
//! cargo run --release -p traci --example costs
//! ```
//!
//! 1. A new SUMO process per run (start, connect, version check, close) against `load` of
//!    the same setup in one process.
//! 2. One step with three vehicles whose state (x, y, speed, acceleration, lane, lane
//!    position, angle) is read by one request per value, against variable subscriptions
//!    that return the same values with the step.

use std::time::{Duration, Instant};

use clap::Parser;
use traci::onramp::OnRamp;
use traci::routes::{Route, VehicleType, write_routes};
use traci::{NewVehicle, SimulationSetup, Sumo, SumoConfig, Value, var};

#[derive(Parser)]
struct Args {
    /// Runs of each way to begin a simulation.
    #[arg(long, default_value_t = 20)]
    runs: u32,
    /// Steps per way of reading the state (at most 200: then the first car leaves the road).
    #[arg(long, default_value_t = 200)]
    steps: u32,
}

const VARS: [u8; 6] = [
    var::POSITION,
    var::SPEED,
    var::ACCELERATION,
    var::LANE_ID,
    var::LANE_POSITION,
    var::ANGLE,
];

fn ms(d: Duration, n: u32) -> f64 {
    d.as_secs_f64() * 1e3 / f64::from(n)
}

fn add_three(sumo: &mut Sumo) -> Result<(), traci::Error> {
    let mut v = sumo.vehicle();
    // SUMO inserts in the order of adding; a car behind one already there fits more easily.
    v.add(&NewVehicle::new("L", "main", "car").pos(160.0).speed(25.0))?;
    v.add(&NewVehicle::new("T", "main", "car").pos(100.0).speed(25.0))?;
    v.add(&NewVehicle::new("E", "ramp", "car").pos(60.0).speed(20.0))?;
    sumo.step()?;
    let n = sumo.vehicle().ids()?.len();
    if n != 3 {
        return Err(traci::Error::Invalid {
            what: "benchmark scene",
            reason: format!("{n} of 3 vehicles inserted"),
        });
    }
    Ok(())
}

fn main() -> Result<(), traci::Error> {
    let args = Args::parse();
    let ramp = OnRamp::default();
    let dir = std::env::temp_dir().join(format!("traci-costs-{}", std::process::id()));
    let net = ramp.build(&dir, "onramp", &traci::find_program("netconvert")?)?;
    let routes = dir.join("costs.rou.xml");
    write_routes(
        &routes,
        &[VehicleType::new("car").attr("carFollowModel", "IDM")],
        &[
            Route::new("main", &ramp.main_route()),
            Route::new("ramp", &ramp.ramp_route()),
        ],
    )?;
    let mut setup = SimulationSetup::new(&net);
    setup.route_files.push(routes);
    let config = SumoConfig::new(setup.clone());

    let t = Instant::now();
    for _ in 0..args.runs {
        Sumo::start(&config)?.close()?;
    }
    let start = ms(t.elapsed(), args.runs);

    let mut sumo = Sumo::start(&config)?;
    let t = Instant::now();
    for k in 0..args.runs {
        setup.seed = k;
        sumo.load(&setup)?;
    }
    let load = ms(t.elapsed(), args.runs);
    println!(
        "begin a simulation ({} runs): new process {start:.1} ms, load {load:.1} ms",
        args.runs
    );

    let ids = ["T", "L", "E"];
    sumo.load(&setup)?;
    add_three(&mut sumo)?;
    let mut sink = 0.0;
    let t = Instant::now();
    for _ in 0..args.steps {
        sumo.step()?;
        for id in ids {
            let mut v = sumo.vehicle();
            let (x, y) = v.position(id)?;
            sink += x + y + v.speed(id)? + v.acceleration(id)? + v.lane_position(id)?;
            sink += v.angle(id)? + v.lane_id(id)?.len() as f64;
        }
    }
    let getters = ms(t.elapsed(), args.steps);

    sumo.load(&setup)?;
    add_three(&mut sumo)?;
    for id in ids {
        sumo.vehicle().subscribe(id, &VARS)?;
    }
    let t = Instant::now();
    for _ in 0..args.steps {
        for r in sumo.step()? {
            for (_, v) in r.values {
                if let Ok(Value::Double(d)) = v {
                    sink += d;
                }
            }
        }
    }
    let subscribed = ms(t.elapsed(), args.steps);

    sumo.load(&setup)?;
    add_three(&mut sumo)?;
    let t = Instant::now();
    for _ in 0..args.steps {
        sumo.step()?;
    }
    let bare = ms(t.elapsed(), args.steps);
    println!(
        "one step with 3 vehicles ({} steps): step alone {bare:.3} ms, with 18 getters \
         {getters:.3} ms, with subscriptions {subscribed:.3} ms (checksum {sink:.0})",
        args.steps
    );
    sumo.close()?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
