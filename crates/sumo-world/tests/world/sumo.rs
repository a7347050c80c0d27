//! The SUMO world against a real SUMO 1.28: the path coordinates and poses it reports, the
//! cooperation of SUMO's drivers (the first check), SUMO's IDM against the project's
//! own IDM update (the second), the same trial bit for bit in a reused and a fresh process,
//! and a SUMO that dies or hangs mid-trial.
//!
//! SUMO is found through `SUMO_HOME` or `PATH`, else in the repository's `.venv-sumo`
//! (`scripts/install-sumo.sh`). Without it every test here prints one line naming itself and
//! how to enable it, and passes; `SUMO_REQUIRED=1` (set by `.ci/run`) makes that a failure.

use crate::common::{Tools, tools};

use std::time::{Duration, Instant};

use sumo_world::config::{DriverType, Param, StepMethod};
use sumo_world::driver::DrawnDriver;
use sumo_world::network::{
    LANE_DROP_CUT, LaneMap, Network, OnRampNumbers, SumoRoad, accel_lane_end, lane_shapes, lanes,
};
use sumo_world::{
    Error, SumoSection, SumoWorld, SumoWorldSetup, run_without_ego, with_thread_session,
};
use traffic::config::TrafficConfig;
use traffic::idm::{IdmParams, Leader};
use traffic::rng::TrialStreams;
use traffic::road::Lane;
use traffic::scene::Scene;
use traffic::sim::{EgoCommand, Sim};
use traffic::vehicle::{Lon, VehicleId, point_mass_step};

/// The `[sumo]` defaults with the found binaries and a work directory shared by the tests
/// of this process (networks are cached there; sessions make their own subdirectories).
pub(crate) fn section(t: &Tools) -> SumoSection {
    SumoSection {
        binary: Some(t.sumo.clone()),
        netconvert: Some(t.netconvert.clone()),
        work_dir: Some(
            std::env::temp_dir().join(format!("sumo-world-tests-{}", std::process::id())),
        ),
        ..SumoSection::default()
    }
}

/// The scenario of the cooperation probe: T 1-2 s behind the ego at the merge point, so that
/// it meets the ego on the acceleration lane rather than beside it at its start.
fn probe_traffic() -> TrafficConfig {
    let mut tc = TrafficConfig::default();
    tc.scenario.trailing.ttm_offset_min = 1.0;
    tc.scenario.trailing.ttm_offset_max = 2.0;
    tc
}

#[test]
fn path_coordinates_run_on_across_lanes_and_poses_match_sumo() {
    let t = require_sumo!("path_coordinates_run_on_across_lanes_and_poses_match_sumo");
    let mut tc = probe_traffic();
    tc.world.safety.enabled = false;
    tc.world.actuator_lag.enabled = false;
    // T far behind: the ego changes lanes on an empty main lane.
    tc.scenario.trailing.ttm_offset_min = 6.0;
    tc.scenario.trailing.ttm_offset_max = 6.0;
    for method in [StepMethod::Euler, StepMethod::Ballistic] {
        let sumo = SumoSection {
            step_method: method,
            replay: false,
            ..section(&t)
        };
        let setup = SumoWorldSetup::new(&tc, &sumo).unwrap();
        let road = SumoRoad::new(&tc.scenario, &sumo).unwrap();
        with_thread_session(setup.work_dir(), |session| {
            let mut w = SumoWorld::new(session, &setup, 0.0, 5).unwrap();
            let s0 = w.snapshot().ego.s;
            let v = w.snapshot().ego.v;
            assert!(s0 < -130.0 && w.snapshot().ego.lane == Lane::Merge, "{s0}");
            let (mut k, mut on_ramp, mut on_accel, mut on_main) = (0u32, 0, 0, 0);
            let mut max_ramp_pose_error: f64 = 0.0;
            while !w.is_done() {
                w.step(EgoCommand::Accel(0.0)).unwrap();
                w.finish_planner_step();
                k += 1;
                let e = w.snapshot().ego;
                // Constant speed: s advances by v dt exactly, whichever lane SUMO has the car
                // on (ramp, junction, acceleration lane, main lane).
                let want = s0 + v * setup.step_length() * f64::from(k);
                assert!(
                    (e.s - want).abs() < 1e-6,
                    "{method:?} step {k}: s {} want {want}",
                    e.s
                );
                assert_eq!(e.v, v);
                // SUMO's own front position against our pose of the front.
                let half = tc.scenario.vehicle.length / 2.0;
                let p = road.pose(e.lane, e.s + half);
                let (fx, fy) = w.sumo_fronts()[0];
                let err = (p.x - fx).hypot(p.y - fy);
                if e.s + half < 0.0 {
                    // The ramp: SUMO's polyline of about 5 m chords against the true arc, a
                    // sag of at most d^2 / 8R = 3 mm at R = 955 m.
                    on_ramp += 1;
                    max_ramp_pose_error = max_ramp_pose_error.max(err);
                    assert!(err < 0.01, "ramp pose off by {err} m at s = {}", e.s);
                } else {
                    assert!(
                        err < 1e-6,
                        "pose off by {err} m at s = {} on {:?}",
                        e.s,
                        e.lane
                    );
                    match e.lane {
                        Lane::Merge => on_accel += 1,
                        Lane::Main => on_main += 1,
                    }
                }
            }
            assert!(
                on_ramp > 100 && on_main > 10,
                "{on_ramp} {on_accel} {on_main}"
            );
            eprintln!(
                "{method:?}: {on_ramp} steps on the ramp (pose within {max_ramp_pose_error:.4} m), \
                 {on_accel} on the acceleration lane, {on_main} on the main lane"
            );
        })
        .unwrap();
    }
}

/// The first check: an ego at constant speed, SUMO's IDM as T (SUMO's own defaults),
/// 20 seeded starts per `lcCooperative` (seeds 1-20); T gave way when its speed fell more
/// than 1 m/s below the same start without the ego. Measured: 15 / 20 with lcCooperative 1,
/// 0 / 20 with 0.
#[test]
fn cooperative_sumo_driver_gives_way_and_a_non_cooperative_one_does_not() {
    let t = require_sumo!("cooperative_sumo_driver_gives_way_and_a_non_cooperative_one_does_not");
    let mut tc = probe_traffic();
    // Constant speed means no braking by the safety layer either: only SUMO's driver acts.
    tc.world.safety.enabled = false;
    let setup = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    let starts = 20;
    let mut gave = [0usize; 2];
    let mut losses = [Vec::new(), Vec::new()];
    for (i, c) in [0.0, 1.0].into_iter().enumerate() {
        for seed in 1..=starts {
            with_thread_session(setup.work_dir(), |session| {
                let mut w = SumoWorld::new(session, &setup, c, seed).unwrap();
                while !w.is_done() {
                    w.step_planner(EgoCommand::Accel(0.0)).unwrap();
                }
                let truth = w.ground_truth();
                gave[i] += usize::from(truth.gave_way.unwrap());
                losses[i].push(truth.speed_loss.unwrap());
            })
            .unwrap();
        }
    }
    eprintln!(
        "gave way: lcCooperative 0: {} / {starts}, 1: {} / {starts}; speed losses {losses:.2?}",
        gave[0], gave[1]
    );
    assert_eq!(gave[0], 0, "a non-cooperative driver gave way");
    assert!(
        gave[1] >= 12,
        "a cooperative driver gave way in only {} / {starts}",
        gave[1]
    );
}

/// On the acceleration lane the ego is beside T, not in its lane: the observation says so
/// from the start (on the ramp too) until the lane change, and T passing the ego there is
/// neither a close approach nor a reason for the safety layer to brake T. An ego at constant
/// speed against a non-cooperative SUMO IDM (seeds 1-5): T passes it on the acceleration
/// lane (lane change after T is ahead), and the layer fires and a close approach counts only
/// once the ego is in T's lane (the lane's end as the world read it from SUMO).
#[test]
fn beside_the_main_lane_until_the_lane_change_and_no_conflict_there() {
    let t = require_sumo!("beside_the_main_lane_until_the_lane_change_and_no_conflict_there");
    let tc = probe_traffic();
    assert!(tc.world.safety.enabled);
    let setup = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    let mut passed_beside = 0;
    for seed in 1..=5 {
        with_thread_session(setup.work_dir(), |session| {
            let mut w = SumoWorld::new(session, &setup, 0.0, seed).unwrap();
            let lane = w
                .acceleration_lane()
                .expect("the road has an acceleration lane");
            assert!(
                (lane.end_s - setup.sumo().accel_lane).abs() < 20.0,
                "{lane:?}"
            );
            let mut lane_change = None;
            let mut closest_beside = f64::INFINITY;
            while !w.is_done() {
                let before = *w.snapshot();
                // World step by world step, so that every snapshot the metrics see is seen.
                w.step(EgoCommand::Accel(0.0)).unwrap();
                let r = w.finish_planner_step();
                let s = w.snapshot();
                assert_eq!(
                    r.observation.ego_accel_lane,
                    (s.ego.lane == Lane::Merge).then_some(lane),
                    "t = {}: beside flag against lane {:?}",
                    s.time,
                    s.ego.lane
                );
                if s.ego.lane == Lane::Merge {
                    assert_eq!(s.safety, None, "t = {}: the layer fired beside T", s.time);
                }
                if s.ego.lane == Lane::Merge {
                    closest_beside = closest_beside.min(s.distance_et);
                } else if lane_change.is_none() {
                    lane_change = Some(s.time);
                    if before.trailing.s > before.ego.s {
                        passed_beside += 1;
                    }
                }
            }
            let lc = lane_change.expect("the ego changed lanes");
            let m = w.metrics();
            if let Some(t) = m.first_close_approach_time {
                assert!(t >= lc - 1e-9, "close approach at {t}, lane change at {lc}");
            }
            eprintln!(
                "seed {seed}: lane change at {lc:.2} s, closest beside {closest_beside:.1} m, \
                 close approach {:?}, hard brake {:?}, failed merge {}",
                m.first_close_approach_time, m.first_hard_brake_time, m.failed_merge
            );
        })
        .unwrap();
    }
    // The case the test is about: T came within d_safety of the ego beside it.
    assert!(
        passed_beside >= 3,
        "T passed the ego beside in only {passed_beside} of 5"
    );
}

/// The project's nominal IDM as a SUMO vehicle type (SUMO's IDM has no `sigma`).
fn nominal_idm() -> DriverType {
    let p = IdmParams::default();
    DriverType {
        name: "nominal".into(),
        model: "IDM".into(),
        max_speed: Param::Fixed(p.v0),
        accel: Param::Fixed(p.a_max),
        decel: Param::Fixed(p.b_comf),
        tau: Param::Fixed(p.time_headway),
        min_gap: Param::Fixed(p.s0),
        sigma: None,
        attrs: [("delta".to_string(), p.delta)].into_iter().collect(),
        ..DriverType::default()
    }
}

/// T behind L at constant speed in the project's world: the built-in world's update of T
/// with its noise off (IDM acceleration on the state at the step's start, then
/// [`point_mass_step`]: `v' = v + a dt`, `s' = s + v dt + a dt^2 / 2`).
fn project_follower(
    idm: &IdmParams,
    scene: &Scene,
    length: f64,
    dt: f64,
    steps: usize,
) -> Vec<Lon> {
    let mut t = scene.trailing;
    let mut l = scene.lead;
    let mut out = vec![t];
    for _ in 0..steps {
        let leader = Leader {
            gap: l.s - t.s - length,
            v: l.v,
        };
        let a = idm.accel(t.v, Some(leader));
        t = point_mass_step(t, a, dt);
        l = point_mass_step(l, 0.0, dt);
        out.push(t);
    }
    out
}

/// The second check: SUMO's IDM with the planner's nominal parameters, following a
/// lead car at constant speed without an ego, against the project's own update.
///
/// Tolerances, from the two integrators. SUMO's IDM (`MSCFModel_IDM::_v`, one iteration at
/// a 0.05 s step) is `v' = v + a(v, gap, v_L) dt` with IDM's acceleration on the state at the
/// step's start, as ours. With SUMO's ballistic update (`x' = x + (v + v') dt / 2`) the two
/// are the same recursion, so they agree to rounding: 400 steps of round-off on numbers
/// below 10^3 (about 10^3 * 400 * 2.2e-16 = 1e-10), 1e-6 m and m/s with margin for SUMO's
/// own order of operations. With SUMO's default Euler update (`x' = x + v' dt`) T's
/// position runs ahead of ours by exactly `dt (v_k - v_0) / 2` after k steps for equal
/// speeds (the sum of `a_j dt^2 / 2`); that offset changes the gap, to which the stable IDM
/// follower responds by pulling the gap back, so the position difference stays within the
/// largest offset so far, `dt max_j |v_j - v_0| / 2` (0.08 and 0.17 m in the two cases), and the speeds within
/// what that gap error's acceleration (`|da/dgap| = 2 a_max s*^2 / gap^3`, about 0.1 s^-2
/// per metre here) integrates to over the run: 0.05 m/s allowed.
#[test]
fn sumo_idm_follows_a_lead_as_the_project_idm_does() {
    let t = require_sumo!("sumo_idm_follows_a_lead_as_the_project_idm_does");
    let tc = probe_traffic();
    let idm = IdmParams::default();
    let length = tc.scenario.vehicle.length;
    // T faster than L and closer than its equilibrium gap: it brakes (up to 2.3 m/s^2),
    // then settles.
    let cases = [
        // (T speed, L speed, bumper gap)
        (25.0, 22.0, 45.0),
        // T slower and far behind: it accelerates and closes up.
        (18.0, 24.0, 60.0),
    ];
    for method in [StepMethod::Ballistic, StepMethod::Euler] {
        let sumo = SumoSection {
            step_method: method,
            drivers: vec![nominal_idm()],
            ..section(&t)
        };
        let setup = SumoWorldSetup::new(&tc, &sumo).unwrap();
        let dt = setup.step_length();
        let driver = DrawnDriver::draw(&sumo.drivers, 0.0, &mut TrialStreams::new(1).params);
        for (vt, vl, gap) in cases {
            let trailing = Lon {
                s: -250.0,
                v: vt,
                a: 0.0,
            };
            let lead = Lon {
                s: trailing.s + length + gap,
                v: vl,
                a: 0.0,
            };
            let scene = Scene {
                ego: Lon {
                    s: -140.0,
                    v: 20.0,
                    a: 0.0,
                },
                trailing,
                lead,
            };
            let got = with_thread_session(setup.work_dir(), |session| {
                run_without_ego(session, &setup, &driver, &scene, 1)
            })
            .unwrap()
            .unwrap();
            let steps = got.len() - 1;
            assert_eq!(steps as u64, setup.max_steps(), "T left the network early");
            let want = project_follower(&idm, &scene, length, dt, steps);
            let (mut ds, mut dv) = (0.0f64, 0.0f64);
            let mut max_shift: f64 = 0.0;
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                // Euler's lead over the ballistic position at equal speeds.
                let shift = dt * (w.v - vt) / 2.0;
                max_shift = max_shift.max(shift.abs());
                let (tol_s, tol_v) = match method {
                    StepMethod::Ballistic => (1e-6, 1e-6),
                    StepMethod::Euler => (max_shift + 1e-6, 0.05),
                };
                let (es, ev) = ((g.s - w.s).abs(), (g.v - w.v).abs());
                assert!(
                    es <= tol_s && ev <= tol_v,
                    "{method:?} case {vt}/{vl}/{gap} step {k}: SUMO s {} v {}, ours s {} v {} \
                     (shift {shift})",
                    g.s,
                    g.v,
                    w.s,
                    w.v
                );
                ds = ds.max(es);
                dv = dv.max(ev);
            }
            if method == StepMethod::Euler {
                // The offset is there (the two updates do differ), and of the size derived.
                assert!(ds > 0.3 * max_shift, "{ds} against a shift of {max_shift}");
            }
            // The case exercises the model: T's speed changes by metres per second.
            let swing = want.iter().map(|w| (w.v - vt).abs()).fold(0.0, f64::max);
            assert!(swing > 2.0, "T's speed hardly changes: {swing}");
            eprintln!(
                "{method:?} T {vt} L {vl} gap {gap}: {steps} steps, max |ds| {ds:.2e} m, max |dv| \
                 {dv:.2e} m/s"
            );
        }
    }
}

/// Runs trial (c, seed) at zero jerk to its end and returns its metrics and truth as text.
fn run_to_end(setup: &SumoWorldSetup, c: f64, seed: u64) -> Result<String, Error> {
    with_thread_session(setup.work_dir(), |session| {
        let mut w = SumoWorld::new(session, setup, c, seed)?;
        let mut trace = Vec::new();
        while !w.is_done() {
            let r = w.step_planner(EgoCommand::Jerk(0.3))?;
            trace.push(r.observation);
        }
        Ok(format!(
            "{:?} {:?} {:?}",
            w.metrics(),
            w.ground_truth(),
            trace
        ))
    })?
}

#[test]
fn same_seed_same_trial_in_a_reused_and_in_a_fresh_sumo() {
    let t = require_sumo!("same_seed_same_trial_in_a_reused_and_in_a_fresh_sumo");
    let tc = probe_traffic();
    // Krauss with sigma > 0: SUMO's own random numbers matter.
    let sumo = SumoSection {
        drivers: vec![DriverType {
            name: "krauss".into(),
            model: "Krauss".into(),
            sigma: Some(Param::Fixed(0.5)),
            tau: Param::Uniform(0.8, 1.5),
            ..DriverType::default()
        }],
        ..section(&t)
    };
    let setup = SumoWorldSetup::new(&tc, &sumo).unwrap();
    let first = run_to_end(&setup, 1.0, 3).unwrap();
    let other = run_to_end(&setup, 1.0, 4).unwrap();
    let again = run_to_end(&setup, 1.0, 3).unwrap();
    assert_ne!(first, other, "seeds 3 and 4 gave the same trial");
    assert_eq!(
        first, again,
        "the same trial differs when reloaded into the same SUMO"
    );
    // A fresh thread has a fresh session and a fresh SUMO process.
    let fresh = std::thread::spawn(move || run_to_end(&setup, 1.0, 3).unwrap())
        .join()
        .unwrap();
    assert_eq!(
        first, fresh,
        "the same trial differs in a fresh SUMO process"
    );
}

fn signal(pid: u32, sig: &str) {
    let ok = std::process::Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig} {pid}");
}

#[test]
fn a_sumo_killed_mid_trial_fails_that_trial_and_the_next_gets_a_new_one() {
    let t = require_sumo!("a_sumo_killed_mid_trial_fails_that_trial_and_the_next_gets_a_new_one");
    let setup = SumoWorldSetup::new(&probe_traffic(), &section(&t)).unwrap();
    let (err, took) = with_thread_session(setup.work_dir(), |session| {
        let mut w = SumoWorld::new(session, &setup, 1.0, 2).unwrap();
        for _ in 0..5 {
            w.step_planner(EgoCommand::Jerk(0.0)).unwrap();
        }
        signal(w.sumo_pid().unwrap(), "-KILL");
        let t0 = Instant::now();
        let mut err = None;
        for _ in 0..200 {
            if let Err(e) = w.step_planner(EgoCommand::Jerk(0.0)) {
                err = Some(e);
                break;
            }
        }
        (
            err.expect("stepping a killed SUMO never failed"),
            t0.elapsed(),
        )
    })
    .unwrap();
    let msg = err.to_string();
    assert!(
        msg.contains("SUMO world,") && msg.contains("SUMO exited"),
        "{msg}"
    );
    assert!(took < Duration::from_secs(5), "{took:?}");
    // The next trial on this thread starts a new process and runs.
    let (started_before, metrics) = with_thread_session(setup.work_dir(), |session| {
        let before = session.processes_started();
        let mut w = SumoWorld::new(session, &setup, 1.0, 2).unwrap();
        while !w.is_done() {
            w.step_planner(EgoCommand::Jerk(0.0)).unwrap();
        }
        (before, format!("{:?}", w.metrics()))
    })
    .unwrap();
    let started_after = with_thread_session(setup.work_dir(), |s| s.processes_started()).unwrap();
    assert_eq!(started_after, started_before + 1);
    assert_eq!(metrics, {
        // Same trial in another thread (a fresh SUMO): the same metrics.
        let setup = setup.clone();
        std::thread::spawn(move || {
            with_thread_session(setup.work_dir(), |session| {
                let mut w = SumoWorld::new(session, &setup, 1.0, 2).unwrap();
                while !w.is_done() {
                    w.step_planner(EgoCommand::Jerk(0.0)).unwrap();
                }
                format!("{:?}", w.metrics())
            })
            .unwrap()
        })
        .join()
        .unwrap()
    });
    eprintln!("killed SUMO: {msg} (after {took:?})");
}

#[test]
fn a_hung_sumo_fails_the_trial_after_the_timeout() {
    let t = require_sumo!("a_hung_sumo_fails_the_trial_after_the_timeout");
    let sumo = SumoSection {
        timeout: 1.0,
        ..section(&t)
    };
    let setup = SumoWorldSetup::new(&probe_traffic(), &sumo).unwrap();
    let (msg, took) = with_thread_session(setup.work_dir(), |session| {
        let mut w = SumoWorld::new(session, &setup, 0.0, 2).unwrap();
        w.step_planner(EgoCommand::Jerk(0.0)).unwrap();
        let pid = w.sumo_pid().unwrap();
        signal(pid, "-STOP");
        let t0 = Instant::now();
        let e = w.step_planner(EgoCommand::Jerk(0.0)).unwrap_err();
        let took = t0.elapsed();
        // Dropping the process (it is marked broken) kills it even while stopped.
        (e.to_string(), took)
    })
    .unwrap();
    assert!(
        msg.contains("SUMO world,") && msg.contains("did not answer"),
        "{msg}"
    );
    assert!(
        took >= Duration::from_millis(900) && took < Duration::from_secs(5),
        "{took:?}: {msg}"
    );
    let pid_after = with_thread_session(setup.work_dir(), |s| s.pid()).unwrap();
    assert_eq!(pid_after, None, "the hung process is still the session's");
    eprintln!("hung SUMO: {msg} (after {took:?})");
}

#[test]
fn missing_sumo_is_one_line_saying_how_to_install_it() {
    // Needs no SUMO: a binary that is not there.
    let tc = TrafficConfig::default();
    let dir = std::env::temp_dir().join(format!("sumo-world-missing-{}", std::process::id()));
    let sumo = SumoSection {
        netconvert: Some(dir.join("no-netconvert")),
        work_dir: Some(dir.clone()),
        ..SumoSection::default()
    };
    let e = SumoWorldSetup::new(&tc, &sumo).unwrap_err().to_string();
    assert!(
        !e.contains('\n') && e.contains("netconvert") && e.contains("scripts/install-sumo.sh"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(t) = tools("missing_sumo_is_one_line_saying_how_to_install_it (second half)") {
        let sumo = SumoSection {
            binary: Some(dir.join("no-sumo")),
            ..section(&t)
        };
        let setup = SumoWorldSetup::new(&tc, &sumo).unwrap();
        let e = setup.preflight().unwrap_err().to_string();
        assert!(
            !e.contains('\n') && e.contains("scripts/install-sumo.sh"),
            "{e}"
        );
    }
}

/// The trial runs on past the lane change until T's reaction to the ego in its lane has been
/// seen (`world.observe_after_merge`): an ego at constant speed against a cooperative SUMO
/// IDM (seeds 1-5) changes lanes, and the trial keeps going for at least that long after
/// it, with the TTC window open from the lane change and T's speed still changing in it.
/// Before, the trial ended at the lane-change step.
#[test]
fn the_trial_runs_past_the_lane_change_and_sees_t_react() {
    let t = require_sumo!("the_trial_runs_past_the_lane_change_and_sees_t_react");
    let tc = probe_traffic();
    let observe = tc.world.observe_after_merge;
    assert!(observe >= 1.0);
    let setup = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    let mut t_ahead_reacted = 0;
    for seed in 1..=5 {
        with_thread_session(setup.work_dir(), |session| {
            let mut w = SumoWorld::new(session, &setup, 1.0, seed).unwrap();
            let mut after: Vec<(f64, f64, bool)> = Vec::new();
            let mut lane_change = None;
            while !w.is_done() {
                w.step(EgoCommand::Accel(0.0)).unwrap();
                w.finish_planner_step();
                let s = *w.snapshot();
                if s.ego.lane == Lane::Main {
                    lane_change.get_or_insert(s.time);
                    after.push((s.time, s.trailing.v, s.trailing.s < s.ego.s));
                }
            }
            let lc = lane_change.expect("the ego changed lanes");
            let m = w.metrics();
            assert_eq!(
                w.termination(),
                Some(traffic::metrics::Termination::PastMerge)
            );
            assert_eq!(m.ttc_window_start, Some(lc));
            let end = w.time();
            assert!(end - lc >= observe - 1e-9, "ended {end}, lane change {lc}");
            assert_eq!(w.ground_truth().lane_change_time, Some(lc));
            // T behind the ego in its lane after the lane change: its speed is seen to change.
            let (lo, hi) = after
                .iter()
                .filter(|x| x.2)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(x.1), hi.max(x.1))
                });
            if hi - lo > 0.5 {
                t_ahead_reacted += 1;
            }
            eprintln!(
                "seed {seed}: lane change {lc:.2} s, end {end:.2} s, T's speed behind the \
                 ego {lo:.2}..{hi:.2} m/s, min TTC {:.2} s",
                m.min_ttc
            );
        })
        .unwrap();
    }
    assert!(t_ahead_reacted >= 2, "T reacted in {t_ahead_reacted} of 5");
}

/// The end of the acceleration lane is a wall: an ego that reaches the end of a short
/// acceleration lane (30 m) beside a slow queue (L and T at 4 m/s, no gap between them) is
/// braked by the lane-end guard (at b_hard or harder, at most 1 g), stands at the end (a
/// failed merge) with its front never past it, is not moved across, collides with nothing,
/// and changes lanes once T has gone by.
#[test]
fn an_ego_without_a_gap_stops_at_the_lane_end() {
    let t = require_sumo!("an_ego_without_a_gap_stops_at_the_lane_end");
    let mut tc = probe_traffic();
    tc.world.max_time = 30.0;
    let sumo = SumoSection {
        accel_lane: 30.0,
        ..section(&t)
    };
    let setup = SumoWorldSetup::new(&tc, &sumo).unwrap();
    let lon = |s: f64, v: f64| Lon { s, v, a: 0.0 };
    let driver = DrawnDriver::draw(
        &[DriverType::default()],
        0.0,
        &mut TrialStreams::new(1).params,
    );
    // A slow queue on the main lane that reaches the end of a short acceleration lane with
    // the ego: L at 4 m/s and T behind it at its equilibrium gap, 16 m ahead of the ego's
    // projection at the start. The ego (16 m/s, its command held) must stop at the end
    // beside them, with no gap between them, and waits until both have gone by.
    let v = 4.0;
    let gap = driver
        .gap_model(setup.sumo().speed_limit)
        .equilibrium_gap(v)
        .unwrap();
    let lead_s = -4.0;
    let scene = Scene {
        ego: lon(-100.0, 16.0),
        trailing: lon(lead_s - tc.scenario.vehicle.length - gap, v),
        lead: lon(lead_s, v),
    };
    with_thread_session(setup.work_dir(), |session| {
        let mut w =
            SumoWorld::with_initial(session, &setup, driver, scene, TrialStreams::new(1)).unwrap();
        let lane = w.acceleration_lane().unwrap();
        let half = tc.scenario.vehicle.length / 2.0;
        let b_hard = tc.world.safety.b_hard;
        let (mut hardest, mut stood, mut changed) = (0.0f64, None, None);
        while !w.is_done() {
            w.step(EgoCommand::Accel(0.0)).unwrap();
            w.finish_planner_step();
            let s = *w.snapshot();
            if s.ego.lane == Lane::Merge {
                assert!(
                    s.ego.s + half <= lane.end_s + 1e-6,
                    "t = {}: the ego's front at {} past the lane's end {}",
                    s.time,
                    s.ego.s + half,
                    lane.end_s
                );
                hardest = hardest.min(s.ego.a);
                if s.ego.v < 0.1 && stood.is_none() {
                    stood = Some(s.time);
                }
            } else {
                changed.get_or_insert(s.time);
            }
        }
        let m = w.metrics();
        let stood = stood.expect("the ego stood at the lane's end");
        assert!(m.failed_merge);
        assert!(m.collision.is_none(), "{:?}", m.collision);
        assert!(
            hardest <= -b_hard + 1e-9 && hardest >= -traffic::accel_lane::MAX_BRAKE - 1e-9,
            "hardest braking {hardest}"
        );
        assert!(m.max_abs_accel.is_finite());
        let changed = changed.expect("the ego changed lanes once T had gone");
        assert!(changed > stood);
        eprintln!(
            "stood at {stood:.2} s, lane change at {changed:.2} s, hardest braking \
             {hardest:.2} m/s^2, lane end {:.2} m",
            lane.end_s
        );
    })
    .unwrap();
}

/// Giving way is slowing for an ego not yet ahead in T's lane: an ego that changes lanes far
/// ahead of T on an empty main lane (L far ahead) and then slows to 14 m/s makes T slow
/// down behind it (following, more than the threshold below its no-ego replay), and that is
/// not recorded as giving way, whatever T's lcCooperative.
#[test]
fn following_a_merged_ego_is_not_giving_way() {
    let t = require_sumo!("following_a_merged_ego_is_not_giving_way");
    let mut tc = probe_traffic();
    tc.world.safety.enabled = false;
    tc.world.max_time = 40.0;
    tc.world.observe_after_merge = 40.0;
    let setup = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    let threshold = setup.sumo().gave_way_threshold;
    let lon = |s: f64, v: f64| Lon { s, v, a: 0.0 };
    let scene = Scene {
        ego: lon(-100.0, 19.5),
        trailing: lon(-270.0, 24.0),
        lead: lon(-10.0, 24.0),
    };
    for c in [0.0, 1.0] {
        let driver = DrawnDriver::draw(
            &[DriverType::default()],
            c,
            &mut TrialStreams::new(4).params,
        );
        with_thread_session(setup.work_dir(), |session| {
            let mut w =
                SumoWorld::with_initial(session, &setup, driver, scene, TrialStreams::new(4))
                    .unwrap();
            let mut followed = 0.0f64;
            let mut k = 0usize;
            while !w.is_done() {
                let s = *w.snapshot();
                let cmd = if s.ego.lane == Lane::Main && s.ego.v > 14.0 {
                    -1.0
                } else {
                    0.0
                };
                w.step(EgoCommand::Accel(cmd)).unwrap();
                w.finish_planner_step();
                k += 1;
                let s = *w.snapshot();
                let replay = w.replay().unwrap();
                let free = replay[k.min(replay.len() - 1)];
                if s.ego.lane == Lane::Main && s.ego.s > s.trailing.s {
                    followed = followed.max(free - s.trailing.v);
                }
            }
            assert!(
                w.metrics().collision.is_none(),
                "{:?}",
                w.metrics().collision
            );
            let truth = w.ground_truth();
            assert!(
                followed > threshold,
                "c = {c}: T slowed only {followed:.2} m/s behind the ego"
            );
            assert_eq!(truth.gave_way, Some(false), "c = {c}: {truth:?}");
            assert!(truth.speed_loss.unwrap() <= threshold);
            eprintln!(
                "c = {c}: T {followed:.2} m/s below its replay behind the merged ego, speed \
                 loss counted {:.2} m/s",
                truth.speed_loss.unwrap()
            );
        })
        .unwrap();
    }
}

/// The committed network of the default configuration, which the tests of the lane map and
/// lane predicates read without SUMO (`src/world.rs`, `src/network.rs`).
const DEFAULT_NET_FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/onramp-default.net.xml"
);

#[test]
fn lane_map_of_a_running_sumo_is_the_net_files_and_the_fixture_is_todays_network() {
    let t = require_sumo!(
        "lane_map_of_a_running_sumo_is_the_net_files_and_the_fixture_is_todays_network"
    );
    let tc = TrafficConfig::default();
    let setup = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    let net = &setup.network().net_file;
    with_thread_session(setup.work_dir(), |session| {
        let w = SumoWorld::new(session, &setup, 0.0, 1).unwrap();
        let from_sumo = w.lane_map().clone();
        assert_eq!(from_sumo, LaneMap::from_net_file(net).unwrap());
        let fixture = LaneMap::from_net_file(std::path::Path::new(DEFAULT_NET_FIXTURE));
        assert!(
            fixture.as_ref().is_ok_and(|f| *f == from_sumo),
            "the fixture is not the default network ({:?}): cp {} {DEFAULT_NET_FIXTURE}",
            fixture.err(),
            net.display()
        );
    })
    .unwrap();
}

/// The road drawn without SUMO is the road SUMO drives: for several lane widths, lengths of
/// the acceleration lane and ramps, netconvert's network ends the acceleration lane where
/// [`lane_shapes`] does ([`LANE_DROP_CUT`] before the lane drop: the world's wall), puts it
/// one lane width beside the main lane, and starts and ends the main road where the drawn
/// main lane does.
#[test]
fn lane_shapes_are_the_lanes_of_the_network_netconvert_builds() {
    let t = require_sumo!("lane_shapes_are_the_lanes_of_the_network_netconvert_builds");
    let sumo = section(&t);
    let work = sumo.work_dir.clone().unwrap();
    for (lane_width, accel_lane, merge_length) in [
        (3.2, 200.0, 200.0),
        (2.5, 50.0, 200.0),
        (3.75, 150.0, 250.0),
        (5.0, 400.0, 200.0),
    ] {
        let mut tc = TrafficConfig::default();
        tc.scenario.road.merge_length = merge_length;
        let sumo = SumoSection {
            lane_width,
            accel_lane,
            ..sumo.clone()
        };
        let numbers = OnRampNumbers::new(&tc.scenario, &sumo, tc.world.max_time);
        let net = Network::build(&numbers, &work, sumo.netconvert.as_deref()).unwrap();
        let map = LaneMap::from_net_file(&net.net_file).unwrap();
        let shapes = lane_shapes(&tc.scenario, &sumo, tc.world.max_time).unwrap();
        let shape = |name: &str| shapes.iter().find(|l| l.name == name).unwrap();
        let what = format!("lane width {lane_width}, acceleration lane {accel_lane}");
        let acc = shape("acceleration lane");
        let end = map.end_s(lanes::ACCEL).unwrap();
        assert_eq!(acc.centre.last().unwrap().0, end, "{what}");
        assert_eq!(accel_lane_end(&numbers), Some(end), "{what}");
        assert_eq!(end, accel_lane - LANE_DROP_CUT, "{what}");
        assert!(acc.centre.iter().all(|p| p.1 == -lane_width), "{what}");
        let main = &shape("main").centre;
        assert_eq!(main[0].0, map.front_s("main_up_0", 0.0).unwrap(), "{what}");
        assert_eq!(
            main.last().unwrap().0,
            map.end_s("main_down_0").unwrap(),
            "{what}"
        );
        // The ramp starts where SUMO's does (to the 1 cm the file rounds to) and ends at the
        // start of the acceleration lane.
        let ramp = &shape("ramp").centre;
        let start = map.front_s(lanes::RAMP, 0.0).unwrap();
        assert!(
            (start + merge_length).abs() < 0.01,
            "{what}: ramp from {start}"
        );
        let last = *ramp.last().unwrap();
        assert!(
            last.0.abs() < 1e-9 && (last.1 + lane_width).abs() < 1e-9,
            "{what}: {last:?}"
        );
    }
}

/// An ego that changes lanes just ahead of a slower T is left to T's driver: from the ramp
/// at 28 m/s, 6 m ahead of a T at 20 m/s that cannot go faster than 27 (its lcCooperative 1,
/// a short headway, so that SUMO lets the ego in at once), L well ahead, the ego enters T's
/// lane with the centres within `d_safety` while it pulls away. The safety layer never
/// brakes T while T does not close in on the ego, T does not brake hard of its own, and the
/// trial has no hard brake: before, the layer braked T at `b_hard` until the centres were
/// 15 m apart, a hard brake of the layer's making in a trial whose minimum TTC stayed
/// infinite.
#[test]
fn an_ego_that_pulls_away_ahead_of_t_is_no_hard_brake() {
    let t = require_sumo!("an_ego_that_pulls_away_ahead_of_t_is_no_hard_brake");
    let tc = probe_traffic();
    let setup = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    let d_safety = tc.world.safety.d_safety;
    let lon = |s: f64, v: f64| Lon { s, v, a: 0.0 };
    let scene = Scene {
        ego: lon(-30.0, 28.0),
        trailing: lon(-36.0, 20.0),
        lead: lon(-4.0, 32.0),
    };
    let driver_type = DriverType {
        max_speed: Param::Fixed(27.0),
        tau: Param::Fixed(0.5),
        ..DriverType::default()
    };
    let driver = DrawnDriver::draw(&[driver_type], 1.0, &mut TrialStreams::new(1).params);
    with_thread_session(setup.work_dir(), |session| {
        let mut w =
            SumoWorld::with_initial(session, &setup, driver, scene, TrialStreams::new(1)).unwrap();
        let mut entered = None;
        while !w.is_done() {
            let before = *w.snapshot();
            w.step(EgoCommand::Accel(0.0)).unwrap();
            w.finish_planner_step();
            let s = *w.snapshot();
            if s.ego.lane == Lane::Main && entered.is_none() {
                entered = Some((s.time, s.distance_et, s.trailing.v, s.ego.v));
            }
            let closing = before.trailing.v > before.ego.v;
            assert!(
                s.safety != Some(VehicleId::Trailing) || closing,
                "t = {}: the layer braked T ({:.2} m/s) behind an ego pulling away ({:.2} m/s)",
                s.time,
                before.trailing.v,
                before.ego.v
            );
        }
        let (at, d, v_t, v_e) = entered.expect("the ego changed lanes");
        // The case the test is about: in T's lane within d_safety of a slower T.
        assert!(
            d < d_safety && v_t < v_e,
            "entered at {at}: {d:.1} m, T {v_t:.2}, ego {v_e:.2}"
        );
        let m = w.metrics();
        assert!(m.collision.is_none(), "{:?}", m.collision);
        assert!(!m.hard_brake, "hard brake at {:?}", m.first_hard_brake_time);
        assert!(m.close_approach);
        assert_eq!(m.min_ttc, f64::INFINITY);
        eprintln!(
            "lane change at {at:.2} s, {d:.1} m ahead of T (T {v_t:.2} m/s, ego {v_e:.2} m/s), \
             close approach {:?}, no hard brake, min TTC {}",
            m.first_close_approach_time, m.min_ttc
        );
    })
    .unwrap();
}
