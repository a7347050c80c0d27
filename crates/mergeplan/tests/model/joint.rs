//! The joint estimator of (c, theta) against exact references: the particle filter against
//! the exact grid filter on c x one driver parameter on recorded trials, the posterior of an
//! uninformed parameter under Liu and West's kernel on a long trace, the recovery of a known
//! driver from its own model's trajectory, the heavy-tailed likelihoods against statrs'
//! densities, and the planner's root states drawn jointly from the posterior.

use merge_planner::driver::{DriverPrior, Theta};
use merge_planner::estimator::{Estimator, JointGridEstimator, ParticleEstimator};
use merge_planner::model::{MergeObs, MergePomdp, MergeState, ResidualModel};
use merge_planner::strategy::{CSource, RootBelief};
use mergeplan::config::{
    Config, DriverSection, NoiseModel, ParamPrior, PriorShape, ThetaMove, YieldModelKind,
};
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trace::TraceRow;
use mergeplan::trial::run_trial;
use pomdp::Belief;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use statrs::distribution::{Continuous, Normal, StudentsT};
use traffic::scene::Scene;
use traffic::vehicle::Lon;

fn fixed(v: f64) -> ParamPrior {
    ParamPrior {
        min: v,
        max: v,
        shape: PriorShape::Uniform,
    }
}

/// The joint configuration of the grid comparison: only b_comf learned, uniform on
/// [1, 3] m/s^2, the grid's dither kernel on it (one cell of 21 points); the world draws
/// b_comf from +-40 % around the nominal 2 m/s^2 (so T's braking differs from trial to
/// trial), and the recording planner runs 100 queries per step (only the ego's path matters).
/// `shaped`: the shaped yield rule with the onset fixed at 3 s (strength 1) instead of C-IDM.
fn grid_config(shaped: bool) -> Config {
    let mut cfg = Config::default();
    cfg.world.driver_variation.b_comf_scale = Some([0.6, 1.4]);
    cfg.planner.search.max_queries = Some(100);
    let idm = cfg.scenario.trailing.idm;
    cfg.driver = DriverSection {
        learn: true,
        v0: fixed(idm.v0),
        time_headway: fixed(idm.time_headway),
        a_max: fixed(idm.a_max),
        b_comf: ParamPrior {
            min: 1.0,
            max: 3.0,
            shape: PriorShape::Uniform,
        },
        theta_move: ThetaMove::Dither,
        dither_fraction: 0.05,
        ..DriverSection::default()
    };
    if shaped {
        cfg.driver.yield_model = YieldModelKind::Shaped;
        cfg.driver.onset_time = fixed(3.0);
    }
    cfg.filter.grid_points = 501;
    cfg.filter.grid_theta_points = 21;
    cfg.filter.particles = 2000;
    cfg.validate().unwrap();
    cfg
}

fn record(cfg: &Config, c: f64, seed: u64) -> Vec<TraceRow> {
    let spec = TrialSpec {
        strategy: StrategyName::Fixed0,
        c_true: c,
        trial_id: seed,
        seed,
    };
    run_trial(cfg, &spec, true).unwrap().trace.unwrap()
}

fn total_variation(a: &[f64], b: &[f64]) -> f64 {
    0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>()
}

/// 10 recorded trials with c = 0 and 10 with c = 1 (T's b_comf drawn from [1.2, 2.8]):
/// the joint particle filter (K = 2000, b_comf on the grid's 21 points, the grid's kernels)
/// stays within 0.05 of the exact grid's posterior mean of c and within total variation
/// 0.1 of its c histogram on 20 bins at every step; its posterior mean
/// of b_comf within 0.3 m/s^2 (15 % of the prior's range) of the grid's. b_comf's posterior
/// is broad and, after T's first braking, split between a yielding driver and a
/// non-yielding one opening its gap (see `joint_filter_recovers_a_driver_of_its_own_model`),
/// so 2000 particles estimate its mean less closely than c's (worst seen 0.26).
#[test]
fn joint_particle_filter_agrees_with_joint_grid_on_recorded_trials() {
    particle_filter_agrees_with_grid(false);
}

/// The same on the shaped yield rule (the onset fixed at 3 s, c setting the braking).
#[test]
fn joint_particle_filter_agrees_with_joint_grid_under_the_shaped_yield_rule() {
    particle_filter_agrees_with_grid(true);
}

fn particle_filter_agrees_with_grid(shaped: bool) {
    let cfg = grid_config(shaped);
    let model = MergePomdp::for_filter(&cfg.agent())
        .unwrap()
        .with_driver::<Theta>();
    let prior = DriverPrior::new(&cfg.driver, &cfg.scenario.trailing.idm).unwrap();
    assert_eq!(prior.dims().len(), 1);
    let dim = prior.dims()[0];
    let cases: Vec<(f64, u64)> = (0..10u64)
        .flat_map(|k| [(0.0, 300 + k), (1.0, 400 + k)])
        .collect();
    let results: Vec<(f64, u64, f64, f64, f64, usize)> = cases
        .par_iter()
        .map(|&(c, seed)| {
            let rows = record(&cfg, c, seed);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let first = rows[0].observation();
            let n_t = cfg.filter.grid_theta_points;
            let scene = first.scene();
            let particles: Vec<MergeState<Theta>> = (0..cfg.filter.particles)
                .map(|_| {
                    let c = rng.random::<f64>();
                    let j = rng.random_range(0..n_t);
                    let mut theta = prior.fixed();
                    theta.set(dim.index, dim.from_unit(j as f64 / (n_t - 1) as f64));
                    MergeState {
                        scene,
                        c,
                        driver: theta,
                        beside: false,
                    }
                })
                .collect();
            let mut pf =
                ParticleEstimator::from_particles(&cfg.filter, Some(prior.clone()), particles)
                    .unwrap();
            let mut grid = JointGridEstimator::new(&cfg.filter, &prior, &first).unwrap();
            let (mut worst_mean, mut worst_tv, mut worst_b) = (0.0f64, 0.0f64, 0.0f64);
            let (mut hp, mut hg) = (Vec::new(), Vec::new());
            for t in 1..rows.len() {
                let o = rows[t].observation();
                let j = rows[t - 1].jerk;
                pf.update(&model, j, &o, &mut rng);
                grid.update(&model, j, &o);
                worst_mean = worst_mean.max((pf.estimate().mean - grid.estimate().mean).abs());
                pf.histogram(20, &mut hp);
                grid.histogram(20, &mut hg);
                worst_tv = worst_tv.max(total_variation(&hp, &hg));
                let bp = pf.driver_estimate().unwrap()[3].unwrap().mean;
                let bg = grid.driver_estimate().unwrap()[3].unwrap().mean;
                worst_b = worst_b.max((bp - bg).abs());
            }
            (c, seed, worst_mean, worst_tv, worst_b, rows.len())
        })
        .collect();
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for &(c, seed, m, tv, b, n) in &results {
        println!(
            "c = {c}, seed {seed}: {n} steps, worst |mean c diff| {m:.4}, TV {tv:.4}, \
             |mean b_comf diff| {b:.4}"
        );
        worst = (worst.0.max(m), worst.1.max(tv), worst.2.max(b));
    }
    println!(
        "worst over 20 traces: |mean c diff| {:.4}, TV {:.4}, |mean b_comf diff| {:.4}",
        worst.0, worst.1, worst.2
    );
    assert!(worst.0 <= 0.05, "mean difference {}", worst.0);
    assert!(worst.1 <= 0.1, "total variation {}", worst.1);
    assert!(worst.2 <= 0.3, "b_comf mean difference {}", worst.2);
}

/// A scene where no driver parameter but the headway and v0 matters: the ego is far past
/// the merge point, T follows L at L's speed at exactly its equilibrium gap, so T's IDM
/// acceleration is 0 whatever a_max and b_comf are (docs/model.md section 1.1).
fn steady_scene(model: &MergePomdp<Theta>) -> Scene {
    let idm = model.scene_model.trailing_idm;
    let v = 25.0;
    let gap = idm.equilibrium_gap(v).unwrap();
    Scene {
        ego: Lon {
            s: 5000.0,
            v: 20.0,
            a: 0.0,
        },
        trailing: Lon {
            s: -100.0,
            v,
            a: 0.0,
        },
        lead: Lon {
            s: -100.0 + gap + model.scene_model.length,
            v,
            a: 0.0,
        },
    }
}

/// 200 filter steps (40 s) of exact observations of a steady follower: a_max and b_comf
/// (log-uniform priors) stay where the prior put them. Under Liu and West's kernel the
/// posterior mean of each in the probit coordinate (prior N(0, 1)) is a random walk of step
/// variance h^2 / K; with K = 4000 the test allows 4 standard deviations of its endpoint
/// plus the initial draw's, and the spread within 0.1 of 1. The posterior of c, which the
/// data do not inform either, keeps its mean within 0.05 of 1/2.
#[test]
fn uninformed_parameters_do_not_drift_on_a_long_trace() {
    let mut cfg = Config::default();
    let idm = cfg.scenario.trailing.idm;
    cfg.driver = DriverSection {
        learn: true,
        v0: fixed(idm.v0),
        time_headway: fixed(idm.time_headway),
        ..DriverSection::default()
    };
    cfg.filter.particles = 4000;
    cfg.validate().unwrap();
    let model = MergePomdp::for_filter(&cfg.agent())
        .unwrap()
        .with_driver::<Theta>();
    let prior = DriverPrior::new(&cfg.driver, &idm).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(77);
    let mut s = MergeState {
        scene: steady_scene(&model),
        c: 0.5,
        driver: model.nominal_theta,
        beside: false,
    };
    let mut est = Estimator::with_driver(
        &cfg.filter,
        Some(prior.clone()),
        &model,
        &MergeObs::exact(&s.scene),
        &mut rng,
    )
    .unwrap();
    let steps = 200;
    for _ in 0..steps {
        s = model.transition(&s, 0.0);
        est.update(&model, 0.0, &MergeObs::exact(&s.scene), &mut rng);
    }
    let Estimator::Particle(pf) = &est else {
        panic!("particle filter")
    };
    let a = (3.0 * 0.98 - 1.0) / (2.0 * 0.98);
    let k = cfg.filter.particles as f64;
    let tol = 4.0 * (((steps as f64) * (1.0 - a * a) / k).sqrt() + k.sqrt().recip());
    for d in prior.dims() {
        let b = pf.belief();
        let x = |st: &MergeState<Theta>| {
            merge_planner::driver::probit(d.to_unit(st.driver.get(d.index)))
        };
        let m = b.mean(x);
        let sd = b.variance(x).sqrt();
        println!(
            "{}: probit mean {m:.4} (tolerance {tol:.4}), sd {sd:.4}",
            Theta::NAMES[d.index]
        );
        assert!(m.abs() < tol, "{} drifted: {m}", Theta::NAMES[d.index]);
        assert!(
            (sd - 1.0).abs() < 0.1,
            "{} spread {sd}",
            Theta::NAMES[d.index]
        );
    }
    let c = est.estimate().mean;
    assert!((c - 0.5).abs() < 0.05, "c drifted: {c}");
}

/// The filter learns a driver it can represent where the data identify it: T with
/// b_comf = 3.5 and headway 1.0 (far from the nominal 2.0 and 1.5) and c = 1 driven by the
/// filter's own model from the nominal scene, observed exactly, with v0 and a_max known
/// (with v0 free, a follower at its equilibrium gap shows only a curve of (headway, v0) pairs,
/// and a prior-wide band there is the right answer) and a likelihood as sharp as exact
/// observations allow (0.05 m, 0.02 m/s). After 30 steps the headway's 90 % band contains
/// the truth and is narrower than 0.2 s, with the mean within 0.15 s; c's mean is above 0.85
/// and its band above 0.5. b_comf's band only has to contain the truth: for the first 15
/// steps a non-yielding driver with a longer headway, opening its gap to L, explains T's
/// braking as well as a yielding one (c's mean stays near 0.4 meanwhile), so the braking
/// pins b_comf down only jointly with that alternative (the confusion of the two).
#[test]
fn joint_filter_recovers_a_driver_of_its_own_model() {
    let mut cfg = Config::default();
    let idm = cfg.scenario.trailing.idm;
    cfg.driver = DriverSection {
        learn: true,
        v0: fixed(idm.v0),
        a_max: fixed(idm.a_max),
        ..DriverSection::default()
    };
    cfg.filter.particles = 2000;
    cfg.filter.position_std = mergeplan::config::Derivable::Value(0.05);
    cfg.filter.speed_std = mergeplan::config::Derivable::Value(0.02);
    cfg.validate().unwrap();
    let model = MergePomdp::for_filter(&cfg.agent())
        .unwrap()
        .with_driver::<Theta>();
    let truth = Theta {
        b_comf: 3.5,
        time_headway: 1.0,
        ..model.nominal_theta
    };
    let mut s = MergeState {
        scene: model.initial_scene,
        c: 1.0,
        driver: truth,
        beside: false,
    };
    // L at the true driver's equilibrium gap, so the driver's headway shows in its
    // steady following too.
    let idm = truth.idm(&model.scene_model.trailing_idm);
    s.scene.lead.s = s.scene.trailing.s + idm.equilibrium_gap(25.0).unwrap() + 4.5;
    let prior = DriverPrior::new(&cfg.driver, &cfg.scenario.trailing.idm).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let mut est = Estimator::with_driver(
        &cfg.filter,
        Some(prior),
        &model,
        &MergeObs::exact(&s.scene),
        &mut rng,
    )
    .unwrap();
    for _ in 0..30 {
        s = model.transition(&s, 0.0);
        est.update(&model, 0.0, &MergeObs::exact(&s.scene), &mut rng);
    }
    let d = est.driver_estimate().unwrap();
    let (th, b) = (d[1].unwrap(), d[3].unwrap());
    println!("time_headway {th:?} (truth 1.0), b_comf {b:?} (truth 3.5)");
    assert!(
        th.q05 <= 1.0 && 1.0 <= th.q95 && (th.mean - 1.0).abs() < 0.15,
        "{th:?}"
    );
    assert!(th.q95 - th.q05 < 0.2, "headway band {th:?}");
    assert!(b.q05 <= 3.5 && 3.5 <= b.q95, "{b:?}");
    let c = est.estimate();
    assert!(c.mean > 0.85 && c.q05 > 0.5, "{c:?}");
}

/// The heavy-tailed residual models against statrs' densities (independent code).
#[test]
fn residual_models_match_reference_densities() {
    let t = ResidualModel::new(NoiseModel::StudentT, 4.0, 0.0, 1.0);
    let reference = StudentsT::new(0.0, 0.35, 4.0).unwrap();
    let (w, k) = (0.05, 10.0);
    let mix = ResidualModel::new(NoiseModel::Mixture, 4.0, w, k);
    let narrow = Normal::new(0.0, 0.35).unwrap();
    let broad = Normal::new(0.0, 3.5).unwrap();
    for i in 0..200 {
        let r = -20.0 + 0.2 * i as f64;
        let want = reference.pdf(r);
        let got = t.density(1.0 + r, 1.0, 0.35);
        assert!(
            (got - want).abs() <= 1e-12 * want.max(1e-300),
            "t at {r}: {got} vs {want}"
        );
        let want = (1.0 - w) * narrow.pdf(r) + w * broad.pdf(r);
        let got = mix.density(r, 0.0, 0.35);
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "mixture at {r}: {got} vs {want}"
        );
        assert!((mix.log_density(r, 0.0, 0.35) - want.ln()).abs() < 1e-10);
    }
    // Far out, where the Gaussian underflows, the logs stay finite.
    assert!(mix.log_density(500.0, 0.0, 0.35).is_finite());
    assert!(t.log_density(500.0, 0.0, 0.35).is_finite());
    let g = ResidualModel::GAUSSIAN;
    assert_eq!(
        g.density(0.3, 0.0, 0.45),
        merge_planner::model::gaussian_pdf(0.3, 0.0, 0.45)
    );
}

/// The planner's root states take (c, theta) from the same particle: every drawn theta is
/// a particle's, paired with that particle's c; a filter that does not learn gives the
/// root's own theta.
#[test]
fn root_states_take_c_and_theta_jointly_from_the_posterior() {
    let mut cfg = Config::default();
    cfg.driver.learn = true;
    cfg.driver.yield_model = YieldModelKind::Shaped;
    cfg.filter.particles = 50;
    cfg.validate().unwrap();
    let model = MergePomdp::for_filter(&cfg.agent())
        .unwrap()
        .with_driver::<Theta>();
    let prior = DriverPrior::new(&cfg.driver, &cfg.scenario.trailing.idm).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    let obs = MergeObs::exact(&model.initial_scene);
    let est = Estimator::with_driver(&cfg.filter, Some(prior), &model, &obs, &mut rng).unwrap();
    let Estimator::Particle(pf) = &est else {
        panic!("particle filter")
    };
    let particles: Vec<(f64, Theta)> = pf
        .belief()
        .particles()
        .iter()
        .map(|p| (p.c, p.driver))
        .collect();
    let marker = Theta {
        v0: -1.0,
        ..model.nominal_theta
    };
    let root = RootBelief {
        scene: obs.scene(),
        c: CSource::Estimator(&est),
        driver: marker,
        position_std: 0.0,
        speed_std: 0.0,
        beside: false,
    };
    for _ in 0..200 {
        let s = root.sample(&mut rng);
        assert!(particles.contains(&(s.c, s.driver)), "{s:?}");
    }
    let plain = Estimator::new(&cfg.filter, &model, &obs, &mut rng).unwrap();
    let root = RootBelief {
        c: CSource::Estimator(&plain),
        ..root
    };
    assert_eq!(root.sample(&mut rng).driver, marker);
}

/// `oracle_full` knows the drawn driver; with the driver draw off, the truth is the nominal
/// driver and it plans exactly as `oracle` (same trial, bit for bit).
#[test]
fn oracle_full_equals_oracle_when_the_driver_is_nominal() {
    let mut cfg = Config::default();
    cfg.world.driver_variation.enabled = false;
    cfg.planner.search.max_queries = Some(60);
    let run = |strategy| {
        let spec = TrialSpec {
            strategy,
            c_true: 0.0,
            trial_id: 1,
            seed: 17,
        };
        run_trial(&cfg, &spec, false).unwrap().record
    };
    let (a, mut b) = (run(StrategyName::Oracle), run(StrategyName::OracleFull));
    assert_eq!(b.strategy, StrategyName::OracleFull);
    b.strategy = StrategyName::Oracle;
    b.plan_ms_median = a.plan_ms_median;
    b.plan_ms_max = a.plan_ms_max;
    assert_eq!(a, b);
}

fn shipped(name: &str) -> Config {
    let path = format!("{}/configs/{name}", env!("CARGO_MANIFEST_DIR"));
    Config::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The shipped wide-driver configurations: +-40 % on headway, acceleration and deceleration
/// (the minimum), the same world and trials for today's and the joint estimator, and
/// no trial that fails for its draw: 2000 worlds (seeds of the experiment's plan) at each c
/// all build, at the extremes of the ranges too; a v0 range reaching down to the trailing
/// car's start is refused by the configuration check, naming the field.
#[test]
fn wide_driver_configurations_draw_only_consistent_drivers() {
    use traffic::config::TrafficConfig;
    use traffic::world::World;
    let (wide, today) = (
        shipped("wide-drivers.toml"),
        shipped("wide-drivers-today.toml"),
    );
    assert!(wide.driver.learn && !today.driver.learn);
    assert_eq!(wide.world, today.world);
    assert_eq!(wide.scenario, today.scenario);
    assert_eq!(
        (wide.experiment.seed, wide.experiment.trials),
        (today.experiment.seed, today.experiment.trials)
    );
    let ranges = wide.world.driver_variation.ranges();
    for (name, r) in &ranges[1..] {
        assert!(r[0] <= 0.6 && r[1] >= 1.4, "{name}: {r:?}");
    }
    let tc = TrafficConfig {
        scenario: wide.scenario,
        world: wide.world,
        reward: wide.reward,
    };
    for k in 0..2000 {
        let seed = mergeplan::experiment_config::splitmix64(wide.experiment.seed, k);
        for c in [0.0, 1.0] {
            World::new(&tc, c, seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        }
    }
    // The lowest and highest scale of every range at once.
    for pick in [0usize, 1] {
        let mut tc = tc;
        let dv = &mut tc.world.driver_variation;
        let [v0, th, am, bc] = dv.ranges().map(|r| [r.1[pick]; 2]);
        (
            dv.v0_scale,
            dv.time_headway_scale,
            dv.a_max_scale,
            dv.b_comf_scale,
        ) = (Some(v0), Some(th), Some(am), Some(bc));
        tc.validate().unwrap();
        World::new(&tc, 0.0, 1).unwrap();
    }
    // The wide configuration warns of nothing; a v0 range reaching below T's start would
    // make some trials fail, which the check refuses.
    assert!(wide.warnings().is_empty(), "{:?}", wide.warnings());
    let mut bad = wide.clone();
    bad.world.driver_variation.v0_scale = Some([0.6, 1.4]);
    let err = bad.validate().unwrap_err().to_string();
    assert!(
        err.contains("30 x 0.6 (world.driver_variation) = 18.0 m/s")
            && err.contains("scenario.trailing.idm.v0 to at least 43.4"),
        "{err}"
    );
}

/// The agent picks its states' driver slot once: T's parameters only where they are read
/// (`learned` with `[driver] learn = true`, and `oracle_full`), the paper's states otherwise,
/// the `learned` one's estimator then over c alone.
#[test]
fn agents_carry_theta_only_where_it_is_read() {
    use merge_planner::strategy::{Agent, AgentEstimator};
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(20);
    let carries = |cfg: &Config, s| Agent::new(&cfg.agent(), s, 1.0).unwrap().carries_theta();
    for learn in [false, true] {
        cfg.driver.learn = learn;
        assert_eq!(carries(&cfg, StrategyName::Learned), learn);
        assert!(carries(&cfg, StrategyName::OracleFull));
        for s in [
            StrategyName::Fixed0,
            StrategyName::Fixed1,
            StrategyName::Oracle,
            StrategyName::Sidm,
        ] {
            assert!(!carries(&cfg, s), "{s} with learn = {learn}");
        }
        let mut agent = Agent::new(&cfg.agent(), StrategyName::Learned, 1.0).unwrap();
        let obs = MergeObs::exact(&agent.planner_model().initial_scene);
        let d = agent.act(&obs, &mut Xoshiro256PlusPlus::seed_from_u64(1));
        assert_eq!(d.driver.is_some(), learn);
        match agent.estimator() {
            Some(AgentEstimator::Nominal(_)) => assert!(!learn),
            Some(AgentEstimator::Theta(_)) => assert!(learn),
            None => panic!("learned has an estimator after its first observation"),
        }
    }
}

/// The silent-step rule: a step in which the world's safety layer may have braked T (the
/// observed E-T distance at either end of it below `d_safety + 3 filter.position_std`) or in
/// which the ego changed lanes says nothing of T's driver, so the joint filter must not weigh
/// it: two agents fed the same observations but for T's position at that step (2 m apart)
/// end it with the same estimate, bit for bit. Far from T the same difference must be
/// weighed and changes the estimate. The paper's filter weighs every step.
#[test]
fn steps_the_safety_layer_or_a_lane_change_shaped_are_not_weighed() {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(20);
    let spec = TrialSpec {
        strategy: StrategyName::Learned,
        c_true: 1.0,
        trial_id: 0,
        seed: 5,
    };
    let rows: Vec<TraceRow> = run_trial(&cfg, &spec, true).unwrap().trace.unwrap();
    let obs: Vec<MergeObs> = rows[..12].iter().map(|r| r.observation()).collect();
    let silence = cfg.world.safety.d_safety + 3.0 * cfg.derived().filter_position_std;
    // The estimate after step k of an agent fed `obs` with step k's observation replaced by
    // `at_k`; `learn` picks the joint filter or the paper's.
    let estimate_after = |learn: bool, k: usize, at_k: MergeObs| -> (f64, f64) {
        let mut cfg = cfg.clone();
        cfg.driver.learn = learn;
        let mut agent =
            merge_planner::strategy::Agent::new(&cfg.agent(), StrategyName::Learned, 1.0).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let mut last = (f64::NAN, f64::NAN);
        for (i, o) in obs[..=k].iter().enumerate() {
            let o = if i == k { at_k } else { *o };
            let e = agent.act(&o, &mut rng).estimate.unwrap();
            last = (e.mean, e.q95);
        }
        last
    };
    let k = 8;
    let shifted = |o: MergeObs, ds: f64| MergeObs {
        trailing_s: o.trailing_s + ds,
        ..o
    };
    // Far apart (the trace's own step): the 2 m are weighed.
    let far = obs[k];
    assert!(
        (far.ego_s - far.trailing_s).abs() > silence + 5.0,
        "{far:?}"
    );
    assert_ne!(
        estimate_after(true, k, far),
        estimate_after(true, k, shifted(far, 2.0))
    );
    // The ego within the layer's reach of T at the step's end (2 m ahead of T's projection
    // on its ramp, 13.6 m from it): not weighed.
    let near = MergeObs {
        ego_s: far.trailing_s + 2.0,
        ..far
    };
    let m = MergePomdp::for_filter(&cfg.agent()).unwrap();
    assert!(m.scene_model.distance_et(&near.scene()) < silence);
    assert_eq!(
        estimate_after(true, k, near),
        estimate_after(true, k, shifted(near, 2.0))
    );
    // The paper's filter weighs it.
    assert_ne!(
        estimate_after(false, k, near),
        estimate_after(false, k, shifted(near, 2.0))
    );
    // The ego changed lanes in the step (beside T before it, in its lane after): not weighed,
    // although T is far.
    let beside_before: Vec<MergeObs> = obs
        .iter()
        .map(|o| MergeObs {
            ego_beside: true,
            ..*o
        })
        .collect();
    let estimate_lane = |at_k: MergeObs| -> (f64, f64) {
        let mut cfg = cfg.clone();
        cfg.driver.learn = true;
        let mut agent =
            merge_planner::strategy::Agent::new(&cfg.agent(), StrategyName::Learned, 1.0).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let mut last = (f64::NAN, f64::NAN);
        for (i, o) in beside_before[..=k].iter().enumerate() {
            let o = if i == k { at_k } else { *o };
            let e = agent.act(&o, &mut rng).estimate.unwrap();
            last = (e.mean, e.q95);
        }
        last
    };
    let changed = MergeObs {
        ego_beside: false,
        ..far
    };
    assert_eq!(estimate_lane(changed), estimate_lane(shifted(changed, 2.0)));
    let still_beside = MergeObs {
        ego_beside: true,
        ..far
    };
    assert_ne!(
        estimate_lane(still_beside),
        estimate_lane(shifted(still_beside, 2.0))
    );
}
