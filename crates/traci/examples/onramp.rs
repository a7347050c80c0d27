//! Writes the on-ramp network's plain XML from numbers and, with `--build`, runs `netconvert`
//! on it. The repository's `sumo/onramp/` is the default geometry:
//!
//! ```sh
//! cargo run -p traci --example onramp -- --out sumo/onramp
//! cargo run -p traci --example onramp -- --out /tmp/ramp --accel-lane 120 --build
//! ```

use std::path::PathBuf;

use clap::Parser;
use traci::onramp::OnRamp;

/// Writes onramp.nod.xml, onramp.edg.xml, onramp.con.xml (and onramp.net.xml with --build).
#[derive(Parser)]
struct Args {
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Main road before the ramp joins, m.
    #[arg(long, default_value_t = OnRamp::default().upstream)]
    upstream: f64,
    /// Acceleration lane length, m (0: the ramp joins the main lane itself).
    #[arg(long, default_value_t = OnRamp::default().accel_lane)]
    accel_lane: f64,
    /// Main road after the acceleration lane, m.
    #[arg(long, default_value_t = OnRamp::default().downstream)]
    downstream: f64,
    /// Arc length of the ramp, m.
    #[arg(long, default_value_t = OnRamp::default().ramp_length)]
    ramp_length: f64,
    /// Angle of the ramp's start to the main road, degrees.
    #[arg(long, default_value_t = OnRamp::default().ramp_angle_deg)]
    ramp_angle: f64,
    /// Also build onramp.net.xml with netconvert (SUMO_HOME or PATH).
    #[arg(long)]
    build: bool,
}

fn main() -> Result<(), traci::Error> {
    let a = Args::parse();
    let ramp = OnRamp {
        upstream: a.upstream,
        accel_lane: a.accel_lane,
        downstream: a.downstream,
        ramp_length: a.ramp_length,
        ramp_angle_deg: a.ramp_angle,
        ..OnRamp::default()
    };
    if a.build {
        let net = ramp.build(&a.out, "onramp", &traci::find_program("netconvert")?)?;
        println!("{}", net.display());
    } else {
        let files = ramp.write_plain(&a.out, "onramp")?;
        println!("{}\n{}", files.nodes.display(), files.edges.display());
        if let Some(c) = &files.connections {
            println!("{}", c.display());
        }
    }
    Ok(())
}
