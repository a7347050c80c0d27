//! Warmed-up bootstrap-filter updates must not allocate: a counting global allocator (per
//! thread, so parallel tests do not interfere) checks updates with and without resampling
//! and through the recovery path.

use crate::counting::*;

use pomdp::Updater;
use pomdp::particle::{BootstrapFilter, FilterConfig, Recovery};
use pomdp::problems::{SimpleLightDark, Tiger, TigerAction, TigerObs};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn warmed_up_updates_do_not_allocate() {
    for threshold in [0.0, 0.5, 1.0] {
        let tiger = Tiger::new();
        let cfg = FilterConfig {
            n_particles: 500,
            resample_threshold: threshold,
            ..FilterConfig::default()
        };
        let mut f = BootstrapFilter::new(cfg).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut b = f.initial_belief(&tiger, &mut rng);
        let first = allocations_during(|| {
            f.update(
                &tiger,
                &mut b,
                &TigerAction::Listen,
                &TigerObs::HearLeft,
                &mut rng,
            );
            f.update(
                &tiger,
                &mut b,
                &TigerAction::Listen,
                &TigerObs::HearLeft,
                &mut rng,
            );
        });
        // The first updates grow the buffers (the counter must see that).
        assert!(first > 0, "threshold {threshold}: {first}");
        let later = allocations_during(|| {
            for k in 0..20 {
                let o = if k % 3 == 0 {
                    TigerObs::HearRight
                } else {
                    TigerObs::HearLeft
                };
                f.update(&tiger, &mut b, &TigerAction::Listen, &o, &mut rng);
            }
            f.update(
                &tiger,
                &mut b,
                &TigerAction::OpenLeft,
                &TigerObs::HearLeft,
                &mut rng,
            );
        });
        assert_eq!(later, 0, "threshold {threshold}");
        // (With two equally populated states, Tiger's ESS never drops below N/2, so only
        // the every-step setting is sure to resample here.)
        if threshold == 1.0 {
            assert!(f.stats().resamples > 0);
        }
    }
}

#[test]
fn recovery_does_not_allocate_either() {
    // An observation no particle can explain (LightDark at the light has sd 1e-4): every
    // likelihood underflows to 0 and the filter reinitialises.
    let ld = SimpleLightDark::new();
    let cfg = FilterConfig {
        n_particles: 300,
        resample_threshold: 0.5,
        recovery: Recovery::Reinitialize,
    };
    let mut f = BootstrapFilter::new(cfg).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut b = f.initial_belief(&ld, &mut rng);
    f.update(&ld, &mut b, &1, &0.0, &mut rng);
    let n = allocations_during(|| {
        for _ in 0..5 {
            f.update(&ld, &mut b, &1, &1e6, &mut rng);
        }
    });
    assert_eq!(n, 0);
    assert_eq!(f.stats().recoveries, 5);
    assert!(b.weights().iter().all(|w| w.is_finite()));
}
