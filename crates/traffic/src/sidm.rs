//! Stochastic IDM (Treiber & Kesting 2017): IDM plus acceleration noise, integrated by
//! Euler-Maruyama. Used for the SIDM ego baseline and for the trailing driver's noise in
//! the world.
//!
//! White noise of intensity `Q` (m^2/s^3): over a step `dt`,
//! `v <- v + a_IDM dt + sqrt(Q dt) xi`, `xi ~ N(0, 1)`, so the speed increment has variance
//! `Q dt`. The noise is switched off when the gap to the leader is below `s0` (a driver that
//! close does not wander). Optional correlated noise: an Ornstein-Uhlenbeck acceleration
//! `eta` with correlation time `tau` and stationary variance `Q / (2 tau)` (so that its
//! time integral has the same long-run diffusion `Q` as the white noise), advanced by the
//! exact OU transition `eta <- eta e^(-dt/tau) + sqrt(Q/(2 tau) (1 - e^(-2 dt/tau))) xi`
//! and added to the acceleration: `v <- v + (a_IDM + eta) dt`.

use bounds::{Interval, check_in};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::TrafficConfigError;

bounds::key_docs! {
    /// Acceleration-noise parameters of SIDM.
    ///
    /// # Example
    /// ```
    /// use rand::SeedableRng;
    /// use traffic::sidm::{NoiseParams, NoiseState};
    /// let p = NoiseParams { q: 0.05, correlation_time: 0.0 };
    /// p.validate("noise").unwrap();
    /// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    /// let mut state = NoiseState::default();
    /// let dv = state.speed_increment(&p, 0.05, true, &mut rng);
    /// assert!(dv.is_finite());
    /// ```
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(default, deny_unknown_fields)]
    pub struct NoiseParams {
        /// Acceleration noise intensity Q, m^2/s^3 (speed increments have variance Q dt for white
        /// noise); [0, 10].
        pub q: f64,
        /// Noise correlation time tau, s (0 = white noise); [0, 100].
        pub correlation_time: f64,
    }
}

impl Default for NoiseParams {
    fn default() -> Self {
        Self {
            q: 0.05,
            correlation_time: 0.0,
        }
    }
}

impl NoiseParams {
    /// Checks the fields; `path` is the dotted prefix.
    pub fn validate(&self, path: &str) -> Result<(), TrafficConfigError> {
        check_in(path, "q", self.q, Interval::closed(0.0, 10.0))?;
        check_in(
            path,
            "correlation_time",
            self.correlation_time,
            Interval::closed(0.0, 100.0),
        )?;
        Ok(())
    }
}

/// The noise process state: the current OU acceleration (unused for white noise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseState {
    /// Current correlated acceleration noise eta in m/s^2.
    pub eta: f64,
}

impl NoiseState {
    /// The noise part of the speed increment over `dt`. Exactly one normal draw is taken
    /// per call whether or not `active` (active = gap to the leader at least s0), so that
    /// the random stream stays aligned across runs (common random numbers).
    #[inline]
    pub fn speed_increment<R: Rng + ?Sized>(
        &mut self,
        p: &NoiseParams,
        dt: f64,
        active: bool,
        rng: &mut R,
    ) -> f64 {
        let xi: f64 = StandardNormal.sample(rng);
        if p.correlation_time > 0.0 {
            let rho = (-dt / p.correlation_time).exp();
            let var = p.q / (2.0 * p.correlation_time);
            self.eta = self.eta * rho + (var * (1.0 - rho * rho)).sqrt() * xi;
            if active { self.eta * dt } else { 0.0 }
        } else if active {
            (p.q * dt).sqrt() * xi
        } else {
            0.0
        }
    }

    /// The equivalent acceleration to hold over a step `h` for a controller that can only
    /// command accelerations (the SIDM ego in the world): `a_IDM + increment / h`, so that
    /// `v + a h` is the Euler-Maruyama update.
    #[inline]
    pub fn noisy_accel<R: Rng + ?Sized>(
        &mut self,
        p: &NoiseParams,
        a_idm: f64,
        h: f64,
        active: bool,
        rng: &mut R,
    ) -> f64 {
        a_idm + self.speed_increment(p, h, active, rng) / h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn variance(xs: &[f64]) -> f64 {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)
    }

    #[test]
    fn white_increments_have_variance_q_dt() {
        let p = NoiseParams {
            q: 0.05,
            correlation_time: 0.0,
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut st = NoiseState::default();
        for dt in [0.05, 0.2] {
            let xs: Vec<f64> = (0..100_000)
                .map(|_| st.speed_increment(&p, dt, true, &mut rng))
                .collect();
            let var = variance(&xs);
            // Sampling sd of a variance estimate over 1e5 normal draws: sqrt(2/1e5) = 0.45 %.
            assert!(
                (var / (p.q * dt) - 1.0).abs() < 0.05,
                "dt {dt}: {var} vs {}",
                p.q * dt
            );
            let mean = xs.iter().sum::<f64>() / xs.len() as f64;
            assert!(mean.abs() < 5.0 * (p.q * dt / 1e5).sqrt());
        }
        // Switched off: zero increments, but the stream still advances by one draw each.
        let mut a = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut b = a.clone();
        assert_eq!(st.speed_increment(&p, 0.05, false, &mut a), 0.0);
        let _: f64 = StandardNormal.sample(&mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn correlated_noise_has_stationary_variance_and_long_run_diffusion() {
        let p = NoiseParams {
            q: 0.05,
            correlation_time: 1.0,
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let dt = 0.05;
        let mut st = NoiseState::default();
        // Stationary variance Q / (2 tau) = 0.025: sample eta after burn-in.
        for _ in 0..1000 {
            st.speed_increment(&p, dt, true, &mut rng);
        }
        let mut etas = Vec::with_capacity(100_000);
        for _ in 0..100_000 {
            st.speed_increment(&p, dt, true, &mut rng);
            etas.push(st.eta);
        }
        // Correlated samples: tolerance set for ~ 1e5 * dt / (2 tau) = 2500 effective draws.
        let v = variance(&etas);
        assert!((v / 0.025 - 1.0).abs() < 0.1, "{v}");
        // Long run: increments over T = 20 tau have variance ~ Q T (1 - tau/T (1 - e^-T/tau)).
        let horizon = 20.0;
        let steps = (horizon / dt) as usize;
        let mut sums = Vec::with_capacity(2000);
        for _ in 0..2000 {
            let mut s = NoiseState::default();
            // Start from the stationary distribution.
            let z: f64 = StandardNormal.sample(&mut rng);
            s.eta = 0.025f64.sqrt() * z;
            let mut tot = 0.0;
            for _ in 0..steps {
                tot += s.speed_increment(&p, dt, true, &mut rng);
            }
            sums.push(tot);
        }
        let expect = p.q * horizon * (1.0 - (1.0 / horizon) * (1.0 - (-horizon).exp()));
        let v = variance(&sums);
        assert!((v / expect - 1.0).abs() < 0.12, "{v} vs {expect}");
    }
}
