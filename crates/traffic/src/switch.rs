//! A driver who changes its mind: the process that moves T's cooperation level during a
//! trial (`[world.cooperation_switch]`), shared by every world so that the built-in world and
//! SUMO switch at the same moments for the same trial seed.
//!
//! The process draws only from its own stream ([`crate::rng::TrialStreams::switch`]), so a
//! trial with the switch off and the same trial with it on see the same jitter, drivers and
//! noise up to the first switch.

use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::config::{CooperationSwitch, SwitchMode};

/// T's cooperation over one trial: the current c, and when it changed.
///
/// Call [`CooperationProcess::step`] once at the start of each world step, before the driver
/// acts; it returns the new c on the steps where c changes.
///
/// # Example
/// ```
/// use rand::SeedableRng;
/// use rand_xoshiro::Xoshiro256PlusPlus;
/// use traffic::config::CooperationSwitch;
/// use traffic::switch::CooperationProcess;
///
/// let cfg = CooperationSwitch { enabled: true, ttm_min: 2.0, ttm_max: 2.0, ..Default::default() };
/// let mut p = CooperationProcess::new(&cfg, 1.0, Xoshiro256PlusPlus::seed_from_u64(1));
/// assert_eq!(p.step(0.0, 5.0, 0.1), None); // the ego is 5 s from the merge point
/// assert_eq!(p.step(3.0, 2.0, 0.1), Some(0.0)); // 2 s away: the driver stops yielding
/// assert_eq!((p.c(), p.first_switch(), p.switches()), (0.0, Some(3.0), 1));
/// ```
#[derive(Debug, Clone)]
pub struct CooperationProcess {
    mode: Option<SwitchMode>,
    /// The two regimes: the trial's c and the other one.
    regimes: [f64; 2],
    /// Which regime holds now.
    regime: usize,
    /// Mode "once": the ego's time to the merge point at which the switch comes; `None` once
    /// it has come.
    pending_at: Option<f64>,
    rate: f64,
    rng: Xoshiro256PlusPlus,
    first_switch: Option<f64>,
    switches: u32,
}

impl CooperationProcess {
    /// The process of a trial whose c is `c`, drawing from `rng` (the trial's `switch`
    /// stream). With the switch disabled c stays `c` and nothing is drawn.
    pub fn new(cfg: &CooperationSwitch, c: f64, mut rng: Xoshiro256PlusPlus) -> Self {
        let pending_at = (cfg.enabled && cfg.mode == SwitchMode::Once)
            .then(|| cfg.ttm_min + (cfg.ttm_max - cfg.ttm_min) * rng.random::<f64>());
        Self {
            mode: cfg.enabled.then_some(cfg.mode),
            regimes: [c, cfg.target(c)],
            regime: 0,
            pending_at,
            rate: cfg.rate,
            rng,
            first_switch: None,
            switches: 0,
        }
    }

    /// A process that keeps `c` for the whole trial (draws nothing).
    pub fn constant(c: f64) -> Self {
        Self {
            mode: None,
            regimes: [c, c],
            regime: 0,
            pending_at: None,
            rate: 0.0,
            rng: rand::SeedableRng::seed_from_u64(0),
            first_switch: None,
            switches: 0,
        }
    }

    /// One world step starting at `time`, with the ego `ego_ttm` seconds from the merge point
    /// at its current speed, lasting `dt`: the new c if T changes its mind at this step.
    pub fn step(&mut self, time: f64, ego_ttm: f64, dt: f64) -> Option<f64> {
        let switch = match self.mode? {
            SwitchMode::Once => match self.pending_at {
                Some(at) if ego_ttm <= at => {
                    self.pending_at = None;
                    true
                }
                _ => false,
            },
            // `1 - exp(-rate dt)` as `-expm1(-rate dt)`, exact for small rates.
            SwitchMode::Markov => self.rng.random::<f64>() < -(-self.rate * dt).exp_m1(),
        };
        if !switch {
            return None;
        }
        self.regime = 1 - self.regime;
        self.switches += 1;
        self.first_switch.get_or_insert(time);
        Some(self.c())
    }

    /// T's cooperation now.
    pub fn c(&self) -> f64 {
        self.regimes[self.regime]
    }

    /// When c first changed, s; `None` before.
    pub fn first_switch(&self) -> Option<f64> {
        self.first_switch
    }

    /// How many times c has changed.
    pub fn switches(&self) -> u32 {
        self.switches
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn process(cfg: CooperationSwitch, seed: u64) -> CooperationProcess {
        CooperationProcess::new(&cfg, 1.0, Xoshiro256PlusPlus::seed_from_u64(seed))
    }

    #[test]
    fn a_disabled_process_never_switches_and_draws_nothing() {
        let mut p = process(CooperationSwitch::default(), 3);
        let before = p.rng.clone();
        for k in 0..1000 {
            assert_eq!(p.step(k as f64 * 0.1, -1.0, 0.1), None);
        }
        assert_eq!((p.c(), p.switches(), p.first_switch()), (1.0, 0, None));
        assert_eq!(p.rng, before);
    }

    #[test]
    fn the_once_threshold_is_uniform_on_its_window_and_comes_once() {
        let cfg = CooperationSwitch {
            enabled: true,
            ttm_min: 1.0,
            ttm_max: 3.0,
            ..Default::default()
        };
        let n = 4000;
        let mut below_2 = 0;
        for seed in 0..n {
            let mut p = process(cfg, seed);
            let at = p.pending_at.unwrap();
            assert!((1.0..=3.0).contains(&at));
            below_2 += usize::from(at < 2.0);
            // The ego closes in from 10 s away at 0.1 s per step.
            let mut switched_at = None;
            for k in 0..150 {
                let ttm = 10.0 - 0.1 * k as f64;
                if p.step(k as f64, ttm, 0.1).is_some() {
                    assert!(switched_at.is_none(), "a second switch");
                    switched_at = Some(ttm);
                }
            }
            let ttm = switched_at.expect("no switch");
            assert!(ttm <= at && ttm > at - 0.1 - 1e-9, "{ttm} against {at}");
            assert_eq!((p.c(), p.switches()), (0.0, 1));
        }
        // Binomial(4000, 1/2): sd 31.6; 4 sd.
        assert!((below_2 as f64 - 2000.0).abs() < 127.0, "{below_2}");
    }

    #[test]
    fn markov_switch_counts_match_the_poisson_rate_and_alternate() {
        // Rate 0.5/s over 20 s in steps of 0.05 s: the number of switches is binomial with
        // p = 1 - exp(-0.025) per step, mean 400 p = 9.88; over 2000 trials the mean count
        // has sd sqrt(400 p (1 - p) / 2000) = 0.069.
        let cfg = CooperationSwitch {
            enabled: true,
            mode: SwitchMode::Markov,
            to: Some(0.2),
            rate: 0.5,
            ..Default::default()
        };
        let p_step = 1.0 - (-0.025f64).exp();
        let (trials, steps) = (2000, 400);
        let mut total = 0u64;
        for seed in 0..trials {
            let mut p = process(cfg, seed);
            let mut c = 1.0;
            for k in 0..steps {
                if let Some(new) = p.step(k as f64 * 0.05, 5.0, 0.05) {
                    assert_eq!(new, if c == 1.0 { 0.2 } else { 1.0 });
                    c = new;
                }
            }
            assert_eq!(p.c(), c);
            total += u64::from(p.switches());
        }
        let mean = total as f64 / trials as f64;
        let expected = steps as f64 * p_step;
        let sd = (steps as f64 * p_step * (1.0 - p_step) / trials as f64).sqrt();
        assert!(
            (mean - expected).abs() < 4.0 * sd,
            "{mean} against {expected}"
        );
    }
}
