//! SimpleLightDark (POMDPModels.jl / the POMCPOW paper, Sunberg & Kochenderfer 2018).
//!
//! A one-dimensional integer position s in -60..=60 (clamped), actions {-10, -1, 0, 1, 10}.
//! Moving costs 1. Action 0 ends the episode: +100 if s = 0, else -100 (reward from the state
//! before the transition), and moves to the terminal state 61. The observation after each
//! step is continuous, o ~ N(s', sigma(s')) with standard deviation
//! sigma(s') = |s' - 10| + 1e-4: precise near the light at s = 10, poor far from it.
//! s0 is uniform on -30..=30; gamma 0.95.
//!
//! [`SimpleLightDark::mdp_value`] is the fully observable optimal value (value iteration on
//! the 121 states), the leaf estimate the POMCPOW paper uses for this problem (`FOValue`).

use super::ProblemError;
use crate::model::{ObservationModel, Pomdp, Step};
use bounds::{Interval, check, check_int};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

const ACTIONS: [i32; 5] = [-10, -1, 0, 1, 10];

/// The SimpleLightDark POMDP.
///
/// # Example
/// ```
/// use pomdp::problems::lightdark::SimpleLightDark;
/// use pomdp::{ObservationModel, Pomdp};
/// use rand::SeedableRng;
///
/// let ld = SimpleLightDark::new();
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let st = ld.step(&0, &0, &mut rng);
/// assert_eq!((st.state, st.reward), (61, 100.0));
/// assert!(ld.is_terminal(&st.state));
/// // At the light the observation is nearly exact.
/// assert!(ld.obs_likelihood(&9, &1, &10, &10.0) > 1e3);
/// ```
#[derive(Clone, Debug)]
pub struct SimpleLightDark {
    radius: i32,
    light: i32,
    discount: f64,
    init_radius: i32,
    /// Fully observable optimal values, index s + radius.
    values: Vec<f64>,
}

impl Default for SimpleLightDark {
    fn default() -> Self {
        Self::new()
    }
}

impl SimpleLightDark {
    /// Reward of action 0 at s = 0.
    pub const CORRECT_REWARD: f64 = 100.0;
    /// Reward of action 0 elsewhere.
    pub const INCORRECT_REWARD: f64 = -100.0;
    /// Reward of every move.
    pub const MOVE_REWARD: f64 = -1.0;
    /// Minimum observation standard deviation (at the light).
    pub const MIN_STD: f64 = 1e-4;

    /// The standard problem: radius 60, light at 10, s0 uniform on -30..=30, gamma 0.95.
    pub fn new() -> Self {
        Self::with_params(60, 10, 0.95).expect("valid defaults")
    }

    /// Custom radius (>= 1), light position (within the radius) and discount (in (0, 1)).
    /// s0 is uniform on -radius/2..=radius/2.
    pub fn with_params(radius: i32, light: i32, discount: f64) -> Result<Self, ProblemError> {
        check_int("radius", radius, 1, 100_000)?;
        check_int("light", light, -radius, radius).map_err(|e| e.note("within the radius"))?;
        check("discount", discount, Interval::open(0.0, 1.0))?;
        let mut ld = Self {
            radius,
            light,
            discount,
            init_radius: radius / 2,
            values: Vec::new(),
        };
        ld.values = ld.value_iteration();
        Ok(ld)
    }

    /// The terminal state (radius + 1).
    pub fn terminal_state(&self) -> i32 {
        self.radius + 1
    }

    /// Position of the light.
    pub fn light(&self) -> i32 {
        self.light
    }

    /// Observation standard deviation in state `sp`: |sp - light| + 1e-4.
    pub fn obs_std(&self, sp: i32) -> f64 {
        f64::from((sp - self.light).abs()) + Self::MIN_STD
    }

    /// Reward of `a` in `s`.
    pub fn reward(&self, s: i32, a: i32) -> f64 {
        if s > self.radius {
            0.0
        } else if a == 0 {
            if s == 0 {
                Self::CORRECT_REWARD
            } else {
                Self::INCORRECT_REWARD
            }
        } else {
            Self::MOVE_REWARD
        }
    }

    /// Deterministic next state.
    pub fn next_state(&self, s: i32, a: i32) -> i32 {
        if s > self.radius || a == 0 {
            self.terminal_state()
        } else {
            (s + a).clamp(-self.radius, self.radius)
        }
    }

    /// Optimal value of the fully observable problem from `s` (0 at the terminal state).
    pub fn mdp_value(&self, s: i32) -> f64 {
        if s > self.radius {
            0.0
        } else {
            self.values[(s.clamp(-self.radius, self.radius) + self.radius) as usize]
        }
    }

    fn value_iteration(&self) -> Vec<f64> {
        let n = (2 * self.radius + 1) as usize;
        let mut v = vec![0.0; n];
        let mut next = vec![0.0; n];
        // Contraction by gamma: stop when a sweep changes nothing beyond round-off.
        for _ in 0..100_000 {
            let mut delta: f64 = 0.0;
            for (i, slot) in next.iter_mut().enumerate() {
                let s = i as i32 - self.radius;
                let mut best = self.reward(s, 0);
                for a in ACTIONS {
                    if a != 0 {
                        let sp = self.next_state(s, a);
                        let q = self.reward(s, a) + self.discount * v[(sp + self.radius) as usize];
                        best = best.max(q);
                    }
                }
                delta = delta.max((best - v[i]).abs());
                *slot = best;
            }
            std::mem::swap(&mut v, &mut next);
            if delta < 1e-12 {
                break;
            }
        }
        v
    }
}

impl Pomdp for SimpleLightDark {
    type State = i32;
    type Action = i32;
    type Obs = f64;

    fn discount(&self) -> f64 {
        self.discount
    }

    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> i32 {
        rng.random_range(-self.init_radius..=self.init_radius)
    }

    fn step<R: Rng + ?Sized>(&self, s: &i32, a: &i32, rng: &mut R) -> Step<i32, f64> {
        let reward = self.reward(*s, *a);
        let sp = self.next_state(*s, *a);
        let z: f64 = rng.sample(StandardNormal);
        Step {
            state: sp,
            obs: f64::from(sp) + self.obs_std(sp) * z,
            reward,
        }
    }

    fn is_terminal(&self, s: &i32) -> bool {
        *s > self.radius
    }

    fn actions(&self) -> &[i32] {
        &ACTIONS
    }
}

impl ObservationModel for SimpleLightDark {
    fn obs_likelihood(&self, _s: &i32, _a: &i32, sp: &i32, o: &f64) -> f64 {
        let sd = self.obs_std(*sp);
        let z = (o - f64::from(*sp)) / sd;
        (-0.5 * z * z).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn observation_density_is_the_stated_gaussian() {
        let ld = SimpleLightDark::new();
        // sp = 0: sd = 10.0001; density at o = 3 by hand.
        let sd = 10.0001f64;
        let want =
            (-0.5 * (3.0 / sd) * (3.0 / sd)).exp() / (sd * (2.0 * std::f64::consts::PI).sqrt());
        assert!((ld.obs_likelihood(&1, &-1, &0, &3.0) - want).abs() < 1e-15);
        // The density integrates to one (trapezoid over +-8 sd).
        for sp in [-60, 0, 9, 10, 30] {
            let sd = ld.obs_std(sp);
            let (lo, hi, m) = (f64::from(sp) - 8.0 * sd, f64::from(sp) + 8.0 * sd, 20_000);
            let h = (hi - lo) / m as f64;
            let total: f64 = (0..=m)
                .map(|i| {
                    let w = if i == 0 || i == m { 0.5 } else { 1.0 };
                    w * ld.obs_likelihood(&0, &1, &sp, &(lo + i as f64 * h))
                })
                .sum::<f64>()
                * h;
            assert!((total - 1.0).abs() < 1e-6, "sp={sp}: {total}");
        }
        // Sampled observations have the stated mean and spread.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let n = 100_000;
        let obs: Vec<f64> = (0..n).map(|_| ld.step(&-1, &1, &mut rng).obs).collect();
        let mean = obs.iter().sum::<f64>() / n as f64;
        let var = obs.iter().map(|o| (o - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!(mean.abs() < 5.0 * sd / (n as f64).sqrt());
        assert!((var.sqrt() - sd).abs() < 0.02 * sd);
    }

    #[test]
    fn transitions_rewards_and_termination() {
        let ld = SimpleLightDark::new();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        assert_eq!(ld.step(&55, &10, &mut rng).state, 60);
        assert_eq!(ld.step(&-60, &-1, &mut rng).state, -60);
        assert_eq!(ld.step(&5, &-10, &mut rng).reward, -1.0);
        let st = ld.step(&3, &0, &mut rng);
        assert_eq!((st.state, st.reward), (61, -100.0));
        assert!(ld.is_terminal(&61) && !ld.is_terminal(&60));
        let counts = (0..61_000).fold([0u32; 61], |mut c, _| {
            let s = ld.initial_state(&mut rng);
            assert!((-30..=30).contains(&s));
            c[(s + 30) as usize] += 1;
            c
        });
        assert!(counts.iter().all(|&c| (800..1200).contains(&c)));
    }

    #[test]
    fn mdp_value_matches_closed_form() {
        // Known state: walk to 0 by the fewest moves (tens first), then stop:
        // V(s) = -sum_{t<m} gamma^t + gamma^m * 100, m the minimum number of moves.
        let ld = SimpleLightDark::new();
        let g: f64 = 0.95;
        for s in [-60i32, -37, -1, 0, 4, 6, 15, 60] {
            let a = s.abs();
            let m = (a / 10 + (a % 10)).min(a / 10 + 1 + (10 - a % 10));
            let v = -(1.0 - g.powi(m)) / (1.0 - g) + g.powi(m) * 100.0;
            assert!(
                (ld.mdp_value(s) - v).abs() < 1e-9,
                "s={s}: {} vs {v}",
                ld.mdp_value(s)
            );
        }
        assert_eq!(ld.mdp_value(61), 0.0);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(SimpleLightDark::with_params(0, 0, 0.95).is_err());
        assert!(SimpleLightDark::with_params(60, 70, 0.95).is_err());
        assert!(SimpleLightDark::with_params(60, 10, f64::NAN).is_err());
    }
}
