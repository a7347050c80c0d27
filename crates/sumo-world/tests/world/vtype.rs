//! The vType attributes of the SUMO world's drivers against the table of SUMO's
//! car-following models (`sumo_world::config::CAR_FOLLOWING_MODELS`), and that table against a
//! real SUMO 1.28.
//!
//! SUMO itself ignores a vType attribute its car-following model does not read, an unknown
//! name as much as another model's parameter, without a word: so the configuration refuses
//! them, and these tests hold the table to what SUMO reads. An unparsable value (`"x"`) makes
//! SUMO fail on exactly the attributes it reads for the model, which tells them apart.
//!
//! The tests that need SUMO find it through `SUMO_HOME` or `PATH`, else in the repository's
//! `.venv-sumo` (`scripts/install-sumo.sh`); without it each prints one line naming itself
//! and how to enable it, and passes; `SUMO_REQUIRED=1` makes that a failure.

use crate::common::Tools;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use sumo_world::config::{
    CAR_FOLLOWING_MODELS, CarFollowingModel, DriverType, GENERAL_VTYPE_ATTRS, JUNCTION_ATTRS,
    LANE_CHANGE_ATTRS, Param, RESERVED_ATTRS,
};
use sumo_world::driver::DrawnDriver;
use sumo_world::{SumoConfigError, SumoSection, SumoWorldSetup};
use traci::onramp::OnRamp;
use traci::routes::{Route, VehicleType, routes_xml};
use traffic::config::TrafficConfig;

/// The vType each shipped configuration wrote for its first three drivers (seed 7, c = 1)
/// before the attribute check: the check must not change a bit of them.
const GOLDEN: &[(&str, [&str; 3])] = &[
    (
        "builtin-same-scenario.toml",
        [
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="1" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="1" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="1" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
        ],
    ),
    (
        "experiment-idm.toml",
        [
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="1.0217576128358659" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="0.9614241237687874" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="0.9609939803031252" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
        ],
    ),
    (
        "experiment-krauss.toml",
        [
            r#"<vType id="T" carFollowModel="Krauss" maxSpeed="30" speedFactor="1.0217576128358659" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1" sigma="0.5"/>"#,
            r#"<vType id="T" carFollowModel="Krauss" maxSpeed="30" speedFactor="0.9614241237687874" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1" sigma="0.5"/>"#,
            r#"<vType id="T" carFollowModel="Krauss" maxSpeed="30" speedFactor="0.9609939803031252" speedDev="0" accel="2.6" decel="4.5" tau="1" minGap="2.5" length="4.5" width="1.8" lcCooperative="1" sigma="0.5"/>"#,
        ],
    ),
    (
        "learn-idm.toml",
        [
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="1.0217576128358659" speedDev="0" accel="2.2816294578745158" decel="5.818297609406148" tau="1.3451259026247655" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="0.9614241237687874" speedDev="0" accel="1.5159044219874325" decel="4.669118590396763" tau="0.7809372296388238" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
            r#"<vType id="T" carFollowModel="IDM" maxSpeed="30" speedFactor="0.9609939803031252" speedDev="0" accel="3.369812839645718" decel="4.378098942043225" tau="1.266641084614582" minGap="2.5" length="4.5" width="1.8" lcCooperative="1"/>"#,
        ],
    ),
    (
        "learn-krauss.toml",
        [
            r#"<vType id="T" carFollowModel="Krauss" maxSpeed="30" speedFactor="1.0217576128358659" speedDev="0" accel="2.2816294578745158" decel="5.818297609406148" tau="1.3451259026247655" minGap="2.5" length="4.5" width="1.8" lcCooperative="1" sigma="0.5"/>"#,
            r#"<vType id="T" carFollowModel="Krauss" maxSpeed="30" speedFactor="0.9614241237687874" speedDev="0" accel="1.5159044219874325" decel="4.669118590396763" tau="0.7809372296388238" minGap="2.5" length="4.5" width="1.8" lcCooperative="1" sigma="0.5"/>"#,
            r#"<vType id="T" carFollowModel="Krauss" maxSpeed="30" speedFactor="0.9609939803031252" speedDev="0" accel="3.369812839645718" decel="4.378098942043225" tau="1.266641084614582" minGap="2.5" length="4.5" width="1.8" lcCooperative="1" sigma="0.5"/>"#,
        ],
    ),
];

/// The repository's `sumo/` folder.
fn shipped_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sumo")
}

/// The `[sumo]` section of a project configuration file (absent: its defaults, as the SUMO
/// world takes it).
fn sumo_section(text: &str) -> SumoSection {
    let table: toml::Table = toml::from_str(text).unwrap();
    match table.get("sumo") {
        Some(s) => s.clone().try_into().unwrap(),
        None => SumoSection::default(),
    }
}

/// The `<vType .../>` line of `t` in a route file.
fn vtype_line(t: &VehicleType) -> String {
    routes_xml(std::slice::from_ref(t), &[])
        .lines()
        .find(|l| l.trim_start().starts_with("<vType"))
        .unwrap()
        .trim()
        .to_string()
}

#[test]
fn every_shipped_configuration_validates_and_draws_as_before() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(shipped_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= GOLDEN.len(), "{files:?}");
    for path in &files {
        let s = sumo_section(&std::fs::read_to_string(path).unwrap());
        s.validate()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
    for (name, want) in GOLDEN {
        let text = std::fs::read_to_string(shipped_dir().join(name)).unwrap();
        let s = sumo_section(&text);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut twin = rng.clone();
        for (k, want) in want.iter().enumerate() {
            let d = DrawnDriver::draw(&s.drivers, 1.0, &mut rng);
            assert_eq!(
                vtype_line(&d.vtype("T", 4.5, 1.8)),
                *want,
                "{name}, draw {k}"
            );
        }
        // Eight uniforms a draw, as before.
        for _ in 0..24 {
            twin.random::<f64>();
        }
        assert_eq!(rng.random::<u64>(), twin.random::<u64>(), "{name}");
    }
}

#[test]
fn the_worlds_own_attributes_keep_their_refusal() {
    for k in RESERVED_ATTRS {
        let sumo = SumoSection {
            drivers: vec![DriverType {
                attrs: [(k.to_string(), 1.0)].into_iter().collect(),
                ..DriverType::default()
            }],
            ..SumoSection::default()
        };
        let e = SumoWorldSetup::check(&TrafficConfig::default(), &sumo).unwrap_err();
        assert_eq!(
            e,
            SumoConfigError::Inconsistent {
                field: format!("sumo.drivers[0].attrs.{k}"),
                value: k.to_string(),
                reason: "set by its own key or by the world; remove it from attrs".into(),
            }
        );
    }
}

#[test]
fn a_refused_attribute_is_named_through_the_world_setup_too() {
    let sumo = SumoSection {
        drivers: vec![DriverType {
            model: "Krauss".into(),
            attrs: [("delta".to_string(), 4.0)].into_iter().collect(),
            ..DriverType::default()
        }],
        ..SumoSection::default()
    };
    let e = SumoWorldSetup::check(&TrafficConfig::default(), &sumo)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(
            "sumo.drivers[0].attrs.delta: \"delta\" is not a parameter of SUMO's Krauss \
             car-following model"
        ),
        "{e}"
    );
}

/// This process's scratch directory, with the on-ramp network built once.
fn scratch(t: &Tools) -> &'static (PathBuf, PathBuf) {
    static DIR: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("sumo-world-vtype-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let net = OnRamp::default()
            .build(&dir, "onramp", &t.netconvert)
            .unwrap();
        (dir, net)
    })
}

/// SUMO's verdict on vehicle type `T` (one car of it departs at 0 on the main road; one
/// second simulated): whether it ran, and everything it printed.
fn run_sumo(t: &Tools, file: &str, vtype: &VehicleType) -> (bool, String) {
    let (dir, net) = scratch(t);
    let route = Route::new("r", &OnRamp::default().main_route());
    let xml = routes_xml(std::slice::from_ref(vtype), &[route]).replace(
        "</routes>",
        "    <vehicle id=\"v\" type=\"T\" route=\"r\" depart=\"0\"/>\n</routes>",
    );
    let path = dir.join(format!("{file}.rou.xml"));
    std::fs::write(&path, xml).unwrap();
    let mut cmd = Command::new(&t.sumo);
    cmd.arg("--net-file")
        .arg(net)
        .arg("--route-files")
        .arg(&path)
        .args(["--end", "1", "--no-step-log", "--duration-log.disable"]);
    // Without SUMO_HOME SUMO warns that it cannot validate XML.
    if std::env::var_os("SUMO_HOME").is_none()
        && let Some(home) = t.sumo.parent().and_then(Path::parent)
    {
        cmd.env("SUMO_HOME", home);
    }
    let out = cmd.output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text.trim().to_string())
}

/// Runs `jobs` on a few threads, in order of the results.
fn in_parallel<T: Send, R: Send>(jobs: Vec<T>, f: impl Fn(T) -> R + Sync) -> Vec<R> {
    let n = std::thread::available_parallelism().map_or(2, |n| n.get().min(8));
    let queue = std::sync::Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>());
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..n {
            s.spawn(|| {
                loop {
                    let Some((i, job)) = queue.lock().unwrap().pop() else {
                        break;
                    };
                    let r = f(job);
                    results.lock().unwrap().push((i, r));
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}

/// Every general attribute: the vType's, the lane-change model's, the junction model's.
fn general_attrs() -> Vec<&'static str> {
    GENERAL_VTYPE_ATTRS
        .iter()
        .chain(LANE_CHANGE_ATTRS)
        .chain(JUNCTION_ATTRS)
        .copied()
        .collect()
}

/// A value SUMO takes for `attr` without a warning (with the world's own `decel` 4.5 and a
/// 30 m/s road).
fn quiet_value(attr: &str) -> f64 {
    match attr {
        "emergencyDecel" => 9.0,
        "stepping" => 0.25,
        "desiredMaxSpeed" => 40.0,
        _ => 1.0,
    }
}

/// A bare vType `T` of `model` as SUMO reads it (CC needs its number of lanes).
fn bare(model: &CarFollowingModel) -> VehicleType {
    let t = VehicleType::new("T").attr("carFollowModel", model.name);
    if model.name == "CC" {
        t.attr("lanesCount", 1)
    } else {
        t
    }
}

#[test]
fn sumo_ignores_unknown_and_misplaced_attributes_without_a_word() {
    let t = require_sumo!("sumo_ignores_unknown_and_misplaced_attributes_without_a_word");
    // What the check is for: SUMO 1.28 runs each of these as its default driver, silently.
    for (model, attr) in [
        ("Krauss", "bogus"),
        ("Krauss", "delta"),
        ("IDM", "sigma"),
        ("IDM", "detla"),
        ("EIDM", "sigma"),
        ("BKerner", "sigma"),
    ] {
        let vt = VehicleType::new("T")
            .attr("carFollowModel", model)
            .attr(attr, "x");
        let (ok, out) = run_sumo(&t, &format!("ignored-{model}-{attr}"), &vt);
        assert!(ok && out.is_empty(), "{model} {attr}: {out}");
    }
    // An unknown model is an error, though.
    let (ok, out) = run_sumo(
        &t,
        "unknown-model",
        &VehicleType::new("T").attr("carFollowModel", "IDMX"),
    );
    assert!(
        !ok && out.contains("Unknown car following model 'IDMX'"),
        "{out}"
    );
}

#[test]
fn every_model_runs_with_each_of_its_listed_parameters_without_a_word() {
    let t = require_sumo!("every_model_runs_with_each_of_its_listed_parameters_without_a_word");
    let failures: Vec<String> = in_parallel(CAR_FOLLOWING_MODELS.to_vec(), |m| {
        // Through the configuration: the driver type validates and is written by the world.
        let attrs: BTreeMap<String, f64> = m
            .params
            .iter()
            .copied()
            .filter(|a| !RESERVED_ATTRS.contains(a))
            .chain(general_attrs())
            .map(|a| (a.to_string(), quiet_value(a)))
            .collect();
        let d = DriverType {
            name: m.name.into(),
            model: m.name.into(),
            sigma: m.uses_sigma().then_some(Param::Fixed(0.3)),
            attrs,
            ..DriverType::default()
        };
        let sumo = SumoSection {
            drivers: vec![d],
            ..SumoSection::default()
        };
        if let Err(e) = sumo.validate() {
            return Some(format!("{}: refused by the configuration: {e}", m.name));
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let vt = DrawnDriver::draw(&sumo.drivers, 1.0, &mut rng).vtype("T", 4.5, 1.8);
        let (ok, out) = run_sumo(&t, &format!("all-{}", m.name), &vt);
        (!ok || !out.is_empty()).then(|| format!("{}: {out}", m.name))
    })
    .into_iter()
    .flatten()
    .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn sumo_reads_every_listed_parameter() {
    let t = require_sumo!("sumo_reads_every_listed_parameter");
    // Each model's own parameters, and the general ones with a model of either family.
    let mut jobs: Vec<(&CarFollowingModel, &str)> = Vec::new();
    for m in CAR_FOLLOWING_MODELS {
        jobs.extend(m.params.iter().map(|a| (m, *a)));
    }
    for name in ["Krauss", "IDM"] {
        let m = CAR_FOLLOWING_MODELS
            .iter()
            .find(|m| m.name == name)
            .unwrap();
        jobs.extend(general_attrs().into_iter().map(|a| (m, a)));
    }
    let failures: Vec<String> = in_parallel(jobs, |(m, a)| {
        let (ok, out) = run_sumo(&t, &format!("reads-{}-{a}", m.name), &bare(m).attr(a, "x"));
        let named = out.contains(&format!("Attribute {a}.")) || out.contains(&format!("'{a}'"));
        (ok || !named).then(|| format!("{} {a}: SUMO does not read it ({out:?})", m.name))
    })
    .into_iter()
    .flatten()
    .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn sumo_ignores_the_parameters_of_the_other_models() {
    let t = require_sumo!("sumo_ignores_the_parameters_of_the_other_models");
    // So the table refuses nothing SUMO reads for a model (among the names it knows).
    let failures: Vec<String> = in_parallel(CAR_FOLLOWING_MODELS.to_vec(), |m| {
        let mut vt = bare(&m);
        for other in CAR_FOLLOWING_MODELS {
            for a in other.params {
                if !m.reads(a) {
                    vt = vt.attr(a, "x");
                }
            }
        }
        let (ok, out) = run_sumo(&t, &format!("others-{}", m.name), &vt);
        (!ok || !out.is_empty())
            .then(|| format!("{} reads another model's parameter: {out}", m.name))
    })
    .into_iter()
    .flatten()
    .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
