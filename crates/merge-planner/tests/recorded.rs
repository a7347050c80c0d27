//! The planner alone reproduces a recorded trial: fed the observations a `learned` trial of
//! the study recorded (`mergeplan run --strategy learned --c 0 --seed 3`), an agent built
//! from this crate's default settings, drawing from the trial's strategy stream, plans the
//! same jerks and reaches the same estimates of c, bit for bit. This is the planner's whole
//! contract with a world: an observation in, a command out, nothing else shared.

#[allow(dead_code)]
#[path = "../examples/plan_one_step.rs"]
mod example;

use merge_planner::config::AgentConfig;
use merge_planner::strategy::Agent;
use merge_planner::strategy_name::StrategyName;

#[test]
fn the_core_alone_plans_the_recorded_steps_of_a_study_trial() {
    let steps = example::read_recorded(&example::default_recording()).unwrap();
    assert_eq!(steps.len(), 15);
    let mut agent = Agent::new(&AgentConfig::default(), StrategyName::Learned, f64::NAN).unwrap();
    let mut rng = traffic::rng::TrialStreams::new(3).strategy;
    for s in &steps {
        let d = agent.act(&s.obs, &mut rng);
        assert!(d.planned, "t = {}", s.time);
        assert_eq!(d.jerk.to_bits(), s.jerk.to_bits(), "jerk at t = {}", s.time);
        let e = d.estimate.expect("learned estimates c");
        assert_eq!(
            [e.mean, e.q05, e.q95].map(f64::to_bits),
            s.c.map(f64::to_bits),
            "estimate of c at t = {}",
            s.time
        );
    }
    // Another seed draws other numbers: the check above is not one that any run passes.
    let mut agent = Agent::new(&AgentConfig::default(), StrategyName::Learned, f64::NAN).unwrap();
    let mut rng = traffic::rng::TrialStreams::new(4).strategy;
    let differs = steps.iter().any(|s| {
        let d = agent.act(&s.obs, &mut rng);
        d.estimate.unwrap().mean != s.c[0]
    });
    assert!(differs);
}

#[test]
fn a_malformed_recording_is_an_error_naming_the_row() {
    let dir = std::env::temp_dir().join(format!("planner-recorded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(example::default_recording()).unwrap();
    let bad = text.replacen(",false,", ",false,x,", 2);
    let f = dir.join("bad.csv");
    std::fs::write(&f, bad).unwrap();
    let err = example::read_recorded(&f).err().unwrap();
    assert!(err.contains("is malformed"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}
