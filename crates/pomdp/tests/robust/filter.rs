//! Degenerate inputs to the particle filter: an observation far from every particle (all
//! weights underflow to 0), NaN and infinite observations, and invalid settings. The
//! documented outcome of degenerate weights is the configured [`Recovery`]: `Reinitialize`
//! draws a fresh, equally weighted set from the model's initial distribution;
//! `KeepPrevious` keeps the propagated particles with their prior weights. Either way no
//! weight is NaN, the weights sum to 1 and the recovery is counted.

use pomdp::particle::{BootstrapFilter, FilterConfig, FilterError, ParticleBelief, Recovery};
use pomdp::{Belief, ObservationModel, Pomdp, Step, Updater};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A 1-D random walk observed with Gaussian noise: s' = s + 0.1 z, o ~ N(s', 0.1^2), prior
/// s0 ~ N(0, 1) (Box-Muller, so the test has its own reference of the prior's draws).
struct Walk;

fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

impl Pomdp for Walk {
    type State = f64;
    type Action = ();
    type Obs = f64;
    fn discount(&self) -> f64 {
        0.9
    }
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        normal(rng)
    }
    fn step<R: Rng + ?Sized>(&self, s: &f64, _a: &(), rng: &mut R) -> Step<f64, f64> {
        let state = s + 0.1 * normal(rng);
        Step {
            state,
            obs: state,
            reward: 0.0,
        }
    }
    fn actions(&self) -> &[()] {
        &[()]
    }
}

impl ObservationModel for Walk {
    fn obs_likelihood(&self, _s: &f64, _a: &(), sp: &f64, o: &f64) -> f64 {
        let z = (o - sp) / 0.1;
        (-0.5 * z * z).exp() / (0.1 * (2.0 * std::f64::consts::PI).sqrt())
    }
}

const N: usize = 2000;

fn filter(recovery: Recovery) -> BootstrapFilter<f64> {
    BootstrapFilter::new(FilterConfig {
        n_particles: N,
        resample_threshold: 0.0,
        recovery,
    })
    .unwrap()
}

fn check_weights(b: &ParticleBelief<f64>) {
    assert!(b.weights().iter().all(|w| w.is_finite() && *w >= 0.0));
    assert!((b.weights().iter().sum::<f64>() - 1.0).abs() < 1e-9);
    assert!(b.particles().iter().all(|p| p.is_finite()));
}

/// The observations that leave no usable weight: far away (every density underflows to
/// exactly 0: z = 1e7 gives exp(-5e13)), NaN, and +-inf (density 0).
const BAD: [f64; 5] = [1e6, -1e6, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

#[test]
fn far_or_non_finite_observation_reinitialises_from_the_prior() {
    for o in BAD {
        let mut f = filter(Recovery::Reinitialize);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let mut b = f.initial_belief(&Walk, &mut rng);
        // An informative first update pulls the belief to 3 (far from the prior mean 0).
        f.update(&Walk, &mut b, &(), &3.0, &mut rng);
        assert!((b.mean(|s| *s) - 3.0).abs() < 0.2);
        assert_eq!(f.stats().recoveries, 0);
        f.update(&Walk, &mut b, &(), &o, &mut rng);
        assert_eq!(f.stats().recoveries, 1, "o = {o}");
        check_weights(&b);
        assert!(b.is_uniform());
        // A fresh prior N(0, 1): the mean of N draws is within 5 standard errors of 0,
        // the variance near 1 (its standard error is sqrt(2/N) = 0.032).
        let m = b.mean(|s| *s);
        let v = b.variance(|s| *s);
        assert!(m.abs() < 5.0 / (N as f64).sqrt(), "mean {m}");
        assert!((v - 1.0).abs() < 0.16, "variance {v}");
        // And the filter recovers: a good observation afterwards is used normally.
        f.update(&Walk, &mut b, &(), &0.5, &mut rng);
        assert_eq!(f.stats().recoveries, 1);
        check_weights(&b);
        assert!(b.mean(|s| *s).is_finite());
    }
}

#[test]
fn far_or_non_finite_observation_with_keep_previous_keeps_the_propagated_particles() {
    for o in BAD {
        let mut f = filter(Recovery::KeepPrevious);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
        let mut b = f.initial_belief(&Walk, &mut rng);
        f.update(&Walk, &mut b, &(), &0.7, &mut rng);
        let before_w = b.weights().to_vec();
        // Reference: propagate the same particles with a copy of the generator; the
        // likelihood draws nothing, so the filter's propagation is exactly this.
        let mut rng_ref = rng.clone();
        let expected: Vec<f64> = b
            .particles()
            .iter()
            .map(|s| Walk.step(s, &(), &mut rng_ref).state)
            .collect();
        f.update(&Walk, &mut b, &(), &o, &mut rng);
        assert_eq!(f.stats().recoveries, 1);
        assert_eq!(b.particles(), expected.as_slice(), "o = {o}");
        assert_eq!(b.weights(), before_w.as_slice());
        check_weights(&b);
    }
}

#[test]
fn invalid_settings_and_beliefs_are_refused() {
    assert!(matches!(
        BootstrapFilter::<f64>::new(FilterConfig {
            n_particles: 0,
            ..FilterConfig::default()
        }),
        Err(FilterError::OutOfRange(e)) if e.field == "n_particles" && e.value == "0"
    ));
    for t in [f64::NAN, -0.1, 1.5, f64::INFINITY] {
        let r = BootstrapFilter::<f64>::new(FilterConfig {
            resample_threshold: t,
            ..FilterConfig::default()
        });
        assert!(r.is_err(), "resample_threshold = {t} accepted");
    }
    // One particle is the smallest valid filter, and it survives a degenerate update.
    let mut f = BootstrapFilter::new(FilterConfig {
        n_particles: 1,
        resample_threshold: 1.0,
        recovery: Recovery::Reinitialize,
    })
    .unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut b: ParticleBelief<f64> = f.initial_belief(&Walk, &mut rng);
    f.update(&Walk, &mut b, &(), &f64::NAN, &mut rng);
    f.update(&Walk, &mut b, &(), &0.0, &mut rng);
    assert_eq!(b.len(), 1);
    assert_eq!(b.weights(), &[1.0]);
    assert!(b.sample(&mut rng).is_finite());

    assert!(ParticleBelief::<f64>::new(Vec::new()).is_err());
    for w in [f64::NAN, -1.0, f64::INFINITY] {
        let e = ParticleBelief::from_weighted(vec![0.0, 1.0], vec![0.5, w]).unwrap_err();
        assert!(e.to_string().contains("weight[1]"), "{e}");
    }
    assert!(ParticleBelief::from_weighted(vec![0.0, 1.0], vec![0.0, 0.0]).is_err());
}

#[test]
fn quantiles_and_moments_of_a_belief_never_return_nan_for_nan_levels() {
    let b =
        ParticleBelief::from_weighted(vec![1.0, 2.0, 3.0, 4.0], vec![1.0, 1.0, 1.0, 1.0]).unwrap();
    // A NaN level is documented to mean the median.
    let q = b.quantile(|s| *s, f64::NAN);
    assert_eq!(q, b.quantile(|s| *s, 0.5));
    assert!(b.quantile(|s| *s, -3.0).is_finite());
    assert!(b.quantile(|s| *s, 7.0).is_finite());
    assert_eq!(b.mean(|s| *s), 2.5);
}
