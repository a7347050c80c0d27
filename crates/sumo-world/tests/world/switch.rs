//! A SUMO driver who changes its mind (`world.cooperation_switch`): T's `lcCooperative` is
//! set through TraCI at the step the switch process decides (the same process, on the same
//! stream, as the built-in world's), and the trial's run without the switch, the ego under
//! the same commands, is the trial itself up to the switch and says whether the switch
//! changed what T did.

use sumo_world::{SumoSection, SumoWorld, SumoWorldSetup, with_thread_session};
use traffic::cidm::ttm;
use traffic::config::{CooperationSwitch, SwitchMode, TrafficConfig};
use traffic::rng::TrialStreams;
use traffic::sim::{DriverTruth, EgoCommand, Sim};
use traffic::switch::CooperationProcess;

use crate::sumo::section;

/// The cooperation probe's scenario (T 1-2 s behind the ego at the merge point, where SUMO's
/// cooperative drivers give way) with T switching 1 -> 0 in the ego's last 3 s before the
/// merge point.
fn switching_traffic(mode: SwitchMode) -> TrafficConfig {
    let mut tc = TrafficConfig::default();
    tc.scenario.trailing.ttm_offset_min = 1.0;
    tc.scenario.trailing.ttm_offset_max = 2.0;
    tc.world.cooperation_switch = CooperationSwitch {
        enabled: true,
        mode,
        to: Some(0.0),
        ttm_min: 0.0,
        ttm_max: 3.0,
        rate: 2.0,
        ..CooperationSwitch::default()
    };
    tc
}

/// What one SUMO step started from and left: the ego's time to the merge point at its start,
/// T's c as the world says and as SUMO has it after it.
struct Step {
    time: f64,
    ego_ttm: f64,
    c_now: f64,
    lc_cooperative: f64,
}

#[test]
fn a_switch_sets_lc_cooperative_in_sumo_at_the_drawn_moment() {
    let t = require_sumo!("a_switch_sets_lc_cooperative_in_sumo_at_the_drawn_moment");
    for mode in [SwitchMode::Once, SwitchMode::Markov] {
        let tc = switching_traffic(mode);
        let sumo = SumoSection {
            replay: false,
            counterfactual: false,
            ..section(&t)
        };
        let setup = SumoWorldSetup::new(&tc, &sumo).unwrap();
        let dt = setup.step_length();
        for seed in [1u64, 2] {
            with_thread_session(setup.work_dir(), |session| {
                let mut w = SumoWorld::new(session, &setup, 1.0, seed).unwrap();
                let lc = |w: &mut SumoWorld| {
                    let c = w.trailing_lane_change_parameter("lcCooperative").unwrap();
                    let speed = w
                        .trailing_lane_change_parameter("lcCooperativeSpeed")
                        .unwrap();
                    assert_eq!(c, speed, "lcCooperativeSpeed follows lcCooperative");
                    c
                };
                assert_eq!(lc(&mut w), 1.0);
                let mut steps = Vec::new();
                while !w.is_done() {
                    let s = *w.snapshot();
                    w.step(EgoCommand::Accel(0.0)).unwrap();
                    if w.is_done() {
                        break;
                    }
                    steps.push(Step {
                        time: s.time,
                        ego_ttm: ttm(s.ego.s, s.ego.v),
                        c_now: w.cooperation_now().unwrap(),
                        lc_cooperative: lc(&mut w),
                    });
                }
                let truth = w.ground_truth();
                // SUMO has the c the world says, at every step.
                for s in &steps {
                    assert_eq!(s.lc_cooperative, s.c_now, "t = {}", s.time);
                }
                // The same process on the same stream (the built-in world's) switches at the
                // same steps.
                let mut p = CooperationProcess::new(
                    &tc.world.cooperation_switch,
                    1.0,
                    TrialStreams::new(seed).switch,
                );
                let mut c = 1.0;
                for s in &steps {
                    if let Some(new) = p.step(s.time, s.ego_ttm, dt) {
                        c = new;
                    }
                    assert_eq!(s.c_now, c, "{mode:?} seed {seed} t = {}", s.time);
                }
                assert_eq!(truth.switch_time, p.first_switch());
                assert_eq!(truth.cooperation, w.cooperation_now().unwrap());
                let at = truth.switch_time.expect("T switched");
                let k = steps.iter().position(|s| s.time == at).unwrap();
                match mode {
                    SwitchMode::Once => {
                        // The threshold drawn from the trial's switch stream: the ego's time
                        // to the merge point reached it at this step and not before.
                        let threshold =
                            3.0 * rand::RngExt::random::<f64>(&mut TrialStreams::new(seed).switch);
                        let ttm_at = steps[k].ego_ttm;
                        assert!(ttm_at <= threshold, "{ttm_at} > {threshold}");
                        assert!(k > 0 && steps[k - 1].ego_ttm > threshold);
                        assert!(ttm_at > threshold - 1.5 * dt, "{ttm_at} vs {threshold}");
                        assert_eq!((truth.switches, truth.cooperation), (1, 0.0));
                        eprintln!(
                            "seed {seed}: threshold {threshold:.3} s, switched at t = {at:.2} \
                             s with the ego {ttm_at:.3} s from the merge point"
                        );
                    }
                    SwitchMode::Markov => {
                        assert!(truth.switches >= 2, "{}", truth.switches);
                        eprintln!(
                            "seed {seed}: {} switches, first at {at:.2} s",
                            truth.switches
                        );
                    }
                }
                // Without the counterfactual there is no ground truth of a change.
                assert_eq!(truth.behaviour_changed, None);
            })
            .unwrap();
        }
    }
}

/// The ego's command at SUMO step `k`: accelerating and braking in turns, so that the run
/// without the switch replays a command sequence, not a constant.
fn command(k: usize) -> EgoCommand {
    EgoCommand::Jerk(if (k / 30).is_multiple_of(2) {
        0.6
    } else {
        -0.6
    })
}

/// T's speeds in trial `seed` (c = 1) of `setup` under [`command`], in its run without the
/// switch (if any), the step at whose start T switched (if it did), and the ground truth.
fn speeds(
    setup: &SumoWorldSetup,
    seed: u64,
) -> (Vec<f64>, Option<Vec<f64>>, Option<usize>, DriverTruth) {
    with_thread_session(setup.work_dir(), |session| {
        let mut w = SumoWorld::new(session, setup, 1.0, seed).unwrap();
        let (mut k, mut switch_step) = (0, None);
        while !w.is_done() {
            w.step(command(k)).unwrap();
            if w.ground_truth().switch_time.is_some() {
                switch_step.get_or_insert(k);
            }
            k += 1;
        }
        let cf = w.counterfactual_speeds().map(<[f64]>::to_vec);
        (
            w.trailing_speeds().to_vec(),
            cf,
            switch_step,
            w.ground_truth(),
        )
    })
    .unwrap()
}

/// The run without the switch is the trial itself up to the switch (T's speeds bit for bit
/// to the step at whose start it came) and the trial without the switch after it (the same
/// seed with the switch off, under the same commands); T's behaviour did not change where the
/// cooperative SUMO driver would not have given way anyway (seed 2: the two runs are equal)
/// and changed where it would have (seed 5: by up to 4.7 m/s).
#[test]
fn the_run_without_the_switch_is_the_trial_up_to_the_switch_and_shows_a_change() {
    let t = require_sumo!(
        "the_run_without_the_switch_is_the_trial_up_to_the_switch_and_shows_a_change"
    );
    let mut tc = switching_traffic(SwitchMode::Once);
    let setup = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    tc.world.cooperation_switch.enabled = false;
    let fixed = SumoWorldSetup::new(&tc, &section(&t)).unwrap();
    let threshold = setup.traffic().world.cooperation_switch.behaviour_threshold;
    let mut changed = Vec::new();
    for seed in [2u64, 5] {
        let (trial, cf, k, truth) = speeds(&setup, seed);
        let (cf, k) = (
            cf.expect("the run without the switch"),
            k.expect("T switched"),
        );
        assert_eq!(trial[..=k], cf[..=k], "seed {seed}: before the switch");
        let (without, no_cf, no_switch, no_truth) = speeds(&fixed, seed);
        assert_eq!((no_cf, no_switch), (None, None));
        assert_eq!(
            (no_truth.behaviour_changed, no_truth.switch_speed_difference),
            (None, None)
        );
        assert_eq!(
            cf, without,
            "seed {seed}: the run without the switch is that trial"
        );
        let largest = trial
            .iter()
            .zip(&cf)
            .skip(k + 1)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert_eq!(truth.switch_speed_difference, Some(largest));
        assert_eq!(truth.behaviour_changed, Some(largest > threshold));
        eprintln!(
            "seed {seed}: switch at step {k}, T's speed differs by up to {largest:.3} m/s \
             (gave way without the switch: {:?})",
            no_truth.gave_way
        );
        changed.push(truth.behaviour_changed.unwrap());
    }
    assert_eq!(changed, [false, true]);
}

/// A switch at the trial's first step makes T the driver whose type had the new
/// `lcCooperative` from the start: T's speeds are those of the trial with c = 0, bit for bit.
#[test]
fn a_switch_at_the_start_is_the_driver_of_the_new_c() {
    let t = require_sumo!("a_switch_at_the_start_is_the_driver_of_the_new_c");
    let mut tc = switching_traffic(SwitchMode::Once);
    tc.world.cooperation_switch.ttm_min = 60.0;
    tc.world.cooperation_switch.ttm_max = 60.0;
    let sumo = SumoSection {
        counterfactual: false,
        ..section(&t)
    };
    let setup = SumoWorldSetup::new(&tc, &sumo).unwrap();
    tc.world.cooperation_switch.enabled = false;
    let fixed = SumoWorldSetup::new(&tc, &sumo).unwrap();
    let speeds = |setup: &SumoWorldSetup, c: f64, seed: u64| {
        with_thread_session(setup.work_dir(), |session| {
            let mut w = SumoWorld::new(session, setup, c, seed).unwrap();
            while !w.is_done() {
                w.step(EgoCommand::Accel(0.0)).unwrap();
            }
            (w.trailing_speeds().to_vec(), w.ground_truth())
        })
        .unwrap()
    };
    for seed in 1..=3 {
        let (switched, truth) = speeds(&setup, 1.0, seed);
        assert_eq!(truth.switch_time, Some(0.0));
        let (zero, _) = speeds(&fixed, 0.0, seed);
        let (_, one) = speeds(&fixed, 1.0, seed);
        assert_eq!(
            switched, zero,
            "seed {seed} (gave way at c = 1: {:?})",
            one.gave_way
        );
    }
}
