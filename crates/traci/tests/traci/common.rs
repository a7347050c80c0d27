//! Shared by the tests that need a real SUMO: finding it (or skipping visibly), temporary
//! directories, a straight test road.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use traci::onramp::{PlainFiles, netconvert};
use traci::routes::{Route, VehicleType, write_routes};

/// The SUMO binaries a test uses.
pub struct Tools {
    pub sumo: PathBuf,
    pub netconvert: PathBuf,
}

/// The skip line the README and CI look for.
pub const SKIP_LINE: &str = "skipped: SUMO not found (install: scripts/install-sumo.sh)";

/// SUMO through `SUMO_HOME` or `PATH`, else the repository's `.venv-sumo` that
/// `scripts/install-sumo.sh` makes. Without SUMO: prints [`SKIP_LINE`] (once per test
/// binary, uncaptured) and returns `None`,
/// unless `SUMO_REQUIRED=1`, which turns the skip into a failure.
pub fn tools() -> Option<Tools> {
    let venv_bin = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv-sumo/sumo-home/bin");
    let find = |name: &'static str| {
        traci::find_program(name)
            .ok()
            .or_else(|| Some(venv_bin.join(name)).filter(|p| p.is_file()))
    };
    match (find("sumo"), find("netconvert")) {
        (Some(sumo), Some(netconvert)) => Some(Tools { sumo, netconvert }),
        _ => {
            if std::env::var("SUMO_REQUIRED").is_ok_and(|v| v == "1") {
                panic!("SUMO_REQUIRED=1 but SUMO was not found (install: scripts/install-sumo.sh)");
            }
            // Straight to the stderr stream: libtest captures `eprintln!` of passing tests,
            // which would hide the skip. Once per test binary is enough.
            static ONCE: std::sync::Once = std::sync::Once::new();
            ONCE.call_once(|| {
                use std::io::Write;
                let _ = writeln!(std::io::stderr(), "{SKIP_LINE}");
            });
            None
        }
    }
}

/// Returns the tools, or returns from the test after printing the skip line.
#[macro_export]
macro_rules! require_sumo {
    () => {
        match $crate::common::tools() {
            Some(t) => t,
            None => return,
        }
    };
}

/// A fresh directory under the system's temporary directory, unique per process and name.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("traci-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Lane width of the test road, m.
pub const LANE_WIDTH: f64 = 3.2;

/// A straight two-lane edge `e` from (0, 0) to (1000, 0), speed limit 30 m/s, with a route
/// `r` over it, a vehicle type `car` (IDM, 5 m x 1.8 m, accel 2, decel 3) and a type
/// `krauss` (Krauss, sigma 0.3).
/// Returns the network and route file.
pub fn straight_road(dir: &Path, tools: &Tools) -> (PathBuf, PathBuf) {
    let nodes = dir.join("straight.nod.xml");
    let edges = dir.join("straight.edg.xml");
    std::fs::write(
        &nodes,
        "<nodes>\n    <node id=\"a\" x=\"0\" y=\"0\"/>\n    <node id=\"b\" x=\"1000\" y=\"0\"/>\n</nodes>\n",
    )
    .unwrap();
    std::fs::write(
        &edges,
        format!(
            "<edges>\n    <edge id=\"e\" from=\"a\" to=\"b\" numLanes=\"2\" speed=\"30\" width=\"{LANE_WIDTH}\"/>\n</edges>\n"
        ),
    )
    .unwrap();
    let net = dir.join("straight.net.xml");
    netconvert(
        &tools.netconvert,
        &PlainFiles {
            nodes,
            edges,
            connections: None,
        },
        &net,
    )
    .unwrap();
    let routes = dir.join("straight.rou.xml");
    let car = VehicleType::new("car")
        .attr("carFollowModel", "IDM")
        .attr("sigma", 0)
        .attr("length", 5)
        .attr("width", 1.8)
        .attr("accel", 2)
        .attr("decel", 3);
    let krauss = VehicleType::new("krauss")
        .attr("carFollowModel", "Krauss")
        .attr("sigma", 0.3);
    write_routes(&routes, &[car, krauss], &[Route::new("r", &["e"])]).unwrap();
    (net, routes)
}
