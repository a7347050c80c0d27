//! Does a SUMO main-lane driver give way to a car on the acceleration lane, depending on its
//! `lcCooperative`? A probe of the observation in the issue "SUMO as an independent evaluation
//! world", on the repository's on-ramp (`sumo/onramp`, built by `traci::onramp`):
//!
//! ```sh
//! cargo run --release -p traci --example cooperation_probe -- --starts 15
//! ```
//!
//! Each seeded start places a car E on the ramp 140 m (+-3 m) before the point where the ramp
//! meets the main road (x = 0, the merge point here), at 20 (+-1) m/s held constant with
//! SUMO's speed checks off (its lane change onto the main lane is left to SUMO's lane-change
//! model); a main-lane IDM driver T at 25 (+-1) m/s, placed (+-3 m) so that at that speed it
//! would reach x = 0 between `--lag-min` and `--lag-max` s after E (default 1 to 2 s); and a
//! lead car L at T's speed, held constant, at T's IDM equilibrium gap ahead of T. These are
//! the project's initial conditions (docs/model.md) except the lag, which is 0 to 0.5 s there:
//! SUMO's T is then beside E at the start of the acceleration lane and passes it whatever its
//! lcCooperative. T's desired speed is 30 m/s (the nominal v0); without L it would overtake E
//! before x = 0.
//!
//! The same start is run again without E (the replay). T *gave way* when its speed fell more
//! than 1 m/s below the replay's at some step; the probe also reports who entered the main
//! lane first. Two IDM parameter sets: SUMO's defaults (accel 2.6, decel 4.5, tau 1,
//! minGap 2.5) and the project's nominal ones (accel 2, decel 2, tau 1.5, minGap 2), each with
//! lcCooperative 0 and 1. One SUMO process serves every run through `load`.

use clap::Parser;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use traci::onramp::OnRamp;
use traci::routes::{Route, VehicleType, write_routes};
use traci::{NewVehicle, SimulationSetup, SpeedMode, Sumo, SumoConfig};

#[derive(Parser)]
struct Args {
    /// Seeded starts per cell.
    #[arg(long, default_value_t = 15)]
    starts: u64,
    /// First seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Earliest time, s, by which T would reach x = 0 after E (at its start speed).
    #[arg(long, default_value_t = 1.0)]
    lag_min: f64,
    /// Latest such time, s.
    #[arg(long, default_value_t = 2.0)]
    lag_max: f64,
    /// Print one line per run.
    #[arg(long)]
    verbose: bool,
}

const DT: f64 = 0.1;
const LENGTH: f64 = 4.5;

struct Start {
    e_dist: f64,
    e_speed: f64,
    t_dist: f64,
    t_speed: f64,
}

fn draw(seed: u64, lag: (f64, f64)) -> Start {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let e_speed = 20.0 + rng.random_range(-1.0..1.0);
    let e_dist = 140.0 + rng.random_range(-3.0..3.0);
    let t_speed = 25.0 + rng.random_range(-1.0..1.0);
    let lag: f64 = lag.0 + (lag.1 - lag.0) * rng.random::<f64>();
    let t_dist = t_speed * (e_dist / e_speed + lag) + rng.random_range(-3.0..3.0);
    Start {
        e_dist,
        e_speed,
        t_dist,
        t_speed,
    }
}

/// What one run gives: T's speed at every step, and E's and T's x when E first drove on the
/// main lane (`None`: E never got there).
struct Run {
    t_speed: Vec<f64>,
    merge: Option<(f64, f64)>,
}

/// IDM parameters of a T type: accel, decel, tau, minGap.
#[derive(Clone, Copy)]
struct Idm {
    accel: f64,
    decel: f64,
    tau: f64,
    min_gap: f64,
}

impl Idm {
    /// Bumper-to-bumper gap at which IDM keeps speed `v` behind a leader at `v`:
    /// (s0 + v T) / sqrt(1 - (v / v0)^4), v0 = 30.
    fn equilibrium_gap(self, v: f64) -> f64 {
        (self.min_gap + v * self.tau) / (1.0 - (v / 30.0).powi(4)).sqrt()
    }
}

fn run(
    sumo: &mut Sumo,
    (t_type, idm): (&str, Idm),
    s: &Start,
    with_ego: bool,
    ramp: &OnRamp,
) -> Run {
    // Lane positions: main_up_0 starts at x = -upstream; ramp_0 ends 1.5 m before x = 0
    // (netconvert's junction), so the ramp position of a front d m before x = 0 is
    // ramp_length - d up to that 1.5 m, which the arc's geometry keeps (see the README).
    let t_pos = ramp.upstream - s.t_dist;
    let l_pos = t_pos + idm.equilibrium_gap(s.t_speed) + LENGTH;
    // SUMO inserts in the order of adding, and a car behind one already there fits where one
    // in front of it may be refused: L first.
    sumo.vehicle()
        .add(
            &NewVehicle::new("L", "main", "ego")
                .pos(l_pos)
                .speed(s.t_speed),
        )
        .unwrap();
    sumo.vehicle()
        .add(
            &NewVehicle::new("T", "main", t_type)
                .pos(t_pos)
                .speed(s.t_speed),
        )
        .unwrap();
    if with_ego {
        sumo.vehicle()
            .add(
                &NewVehicle::new("E", "ramp", "ego")
                    .pos(ramp.ramp_length - s.e_dist)
                    .speed(s.e_speed),
            )
            .unwrap();
    }
    let mut out = Run {
        t_speed: Vec::new(),
        merge: None,
    };
    let mut ego_set = false;
    let mut lead_set = false;
    for step in 0..400 {
        sumo.step().unwrap();
        let ids = sumo.vehicle().ids().unwrap();
        if step == 0 {
            let want = if with_ego { 3 } else { 2 };
            assert_eq!(ids.len(), want, "not every car was inserted: {ids:?}");
        }
        if !lead_set && ids.iter().any(|v| v == "L") {
            sumo.vehicle()
                .set_speed_mode("L", SpeedMode::UNCHECKED)
                .unwrap();
            sumo.vehicle().set_speed("L", s.t_speed).unwrap();
            lead_set = true;
        }
        if !ids.iter().any(|v| v == "T") {
            if out.t_speed.is_empty() {
                continue;
            }
            break;
        }
        if with_ego && ids.iter().any(|v| v == "E") {
            if !ego_set {
                sumo.vehicle()
                    .set_speed_mode("E", SpeedMode::UNCHECKED)
                    .unwrap();
                sumo.vehicle().set_speed("E", s.e_speed).unwrap();
                ego_set = true;
            }
            let lane = sumo.vehicle().lane_id("E").unwrap();
            if out.merge.is_none() && (lane == "main_acc_1" || lane.starts_with("main_down")) {
                let e = sumo.vehicle().position("E").unwrap().0;
                let t = sumo.vehicle().position("T").unwrap().0;
                out.merge = Some((e, t));
            }
        }
        let (x, _) = sumo.vehicle().position("T").unwrap();
        out.t_speed.push(sumo.vehicle().speed("T").unwrap());
        if x > ramp.accel_lane + 50.0 {
            break;
        }
    }
    out
}

fn main() -> Result<(), traci::Error> {
    let args = Args::parse();
    let ramp = OnRamp::default();
    let dir = std::env::temp_dir().join(format!("traci-probe-{}", std::process::id()));
    let net = ramp.build(&dir, "onramp", &traci::find_program("netconvert")?)?;
    let routes = dir.join("probe.rou.xml");
    let idm = |id: &str, p: Idm, coop: f64| {
        VehicleType::new(id)
            .attr("carFollowModel", "IDM")
            .attr("accel", p.accel)
            .attr("decel", p.decel)
            .attr("tau", p.tau)
            .attr("minGap", p.min_gap)
            .attr("delta", 4)
            .attr("maxSpeed", 30)
            .attr("speedDev", 0)
            .attr("length", LENGTH)
            .attr("width", 1.8)
            .attr("lcCooperative", coop)
    };
    let sumo_idm = Idm {
        accel: 2.6,
        decel: 4.5,
        tau: 1.0,
        min_gap: 2.5,
    };
    let nominal = Idm {
        accel: 2.0,
        decel: 2.0,
        tau: 1.5,
        min_gap: 2.0,
    };
    let cells = [
        ("SUMO default IDM", "sumo_c0", sumo_idm, 0.0),
        ("SUMO default IDM", "sumo_c1", sumo_idm, 1.0),
        ("nominal IDM", "nominal_c0", nominal, 0.0),
        ("nominal IDM", "nominal_c1", nominal, 1.0),
    ];
    let types = vec![
        VehicleType::new("ego")
            .attr("speedDev", 0)
            .attr("length", LENGTH)
            .attr("width", 1.8),
        idm("sumo_c0", sumo_idm, 0.0),
        idm("sumo_c1", sumo_idm, 1.0),
        idm("nominal_c0", nominal, 0.0),
        idm("nominal_c1", nominal, 1.0),
    ];
    write_routes(
        &routes,
        &types,
        &[
            Route::new("main", &ramp.main_route()),
            Route::new("ramp", &ramp.ramp_route()),
        ],
    )?;
    let mut setup = SimulationSetup::new(&net);
    setup.route_files.push(routes);
    setup.step_length = DT;
    let mut sumo = Sumo::start(&SumoConfig::new(setup.clone()))?;
    println!(
        "{} starts per cell, seeds {}..{}, T {}..{} s behind E at x = 0; gave way: T's speed \
         more than 1 m/s below its no-ego replay",
        args.starts,
        args.seed,
        args.seed + args.starts - 1,
        args.lag_min,
        args.lag_max
    );
    println!(
        "| T's parameters | lcCooperative | gave way | E merged ahead of T | E never merged | median max speed loss (m/s) |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    for (label, t_type, params, coop) in cells {
        let (mut gave, mut ahead, mut never) = (0, 0, 0);
        let mut losses = Vec::new();
        for k in 0..args.starts {
            let seed = args.seed + k;
            let s = draw(seed, (args.lag_min, args.lag_max));
            setup.seed = seed as u32;
            sumo.load(&setup)?;
            let with = run(&mut sumo, (t_type, params), &s, true, &ramp);
            sumo.load(&setup)?;
            let without = run(&mut sumo, (t_type, params), &s, false, &ramp);
            let loss = with
                .t_speed
                .iter()
                .zip(&without.t_speed)
                .map(|(a, b)| b - a)
                .fold(0.0_f64, f64::max);
            losses.push(loss);
            if loss > 1.0 {
                gave += 1;
            }
            match with.merge {
                Some((e, t)) if e > t => ahead += 1,
                Some(_) => {}
                None => never += 1,
            }
            if args.verbose {
                println!(
                    "  {t_type} seed {seed}: max speed loss {loss:.2} m/s, merge (x_E, x_T) {:?}",
                    with.merge
                );
            }
        }
        losses.sort_by(f64::total_cmp);
        let median = losses[losses.len() / 2];
        println!(
            "| {label} | {coop} | {gave} / {n} | {ahead} / {n} | {never} / {n} | {median:.2} |",
            n = args.starts
        );
    }
    sumo.close()?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
