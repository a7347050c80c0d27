//! Per-trial random streams. One trial seed gives independent Xoshiro256++ streams
//! (separated by `jump()`, 2^128 draws apart) for initial-condition jitter, driver
//! parameter draws, world noise, sensor noise and the ego strategy, so that trial `k` sees
//! the same jitter and the same noise for every strategy (common random numbers) however
//! many draws the strategy itself takes.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The random streams of one trial.
///
/// # Example
/// ```
/// use rand::Rng;
/// use traffic::rng::TrialStreams;
/// let mut a = TrialStreams::new(7);
/// let mut b = TrialStreams::new(7);
/// assert_eq!(a.world.next_u64(), b.world.next_u64());
/// assert_ne!(a.jitter.next_u64(), a.sensor.next_u64());
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrialStreams {
    /// Initial-condition jitter.
    pub jitter: Xoshiro256PlusPlus,
    /// Per-trial driver parameter draws.
    pub params: Xoshiro256PlusPlus,
    /// World noise (trailing driver's acceleration noise).
    pub world: Xoshiro256PlusPlus,
    /// Sensor noise.
    pub sensor: Xoshiro256PlusPlus,
    /// For the ego strategy (e.g. the SIDM ego's noise); the world never draws from it.
    pub strategy: Xoshiro256PlusPlus,
    /// The moment T changes its mind (`world.cooperation_switch`); last, so that adding it
    /// changed none of the others.
    pub switch: Xoshiro256PlusPlus,
}

impl TrialStreams {
    /// The streams of trial seed `seed`.
    pub fn new(seed: u64) -> Self {
        let mut base = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut next = || {
            let s = base.clone();
            base.jump();
            s
        };
        Self {
            jitter: next(),
            params: next(),
            world: next(),
            sensor: next(),
            strategy: next(),
            switch: next(),
        }
    }
}
