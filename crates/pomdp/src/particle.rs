//! Particle beliefs and the bootstrap particle filter.
//!
//! [`ParticleSet`] is an unweighted set of states, the belief POMCP carries across tree
//! reuse. [`ParticleBelief`] is a weighted set of states (weights normalised to sum to one) that
//! planners sample root states from, with helpers for scalar projections (mean, variance,
//! quantiles) and the effective sample size. [`BootstrapFilter`] updates it: each particle is
//! propagated through the generative model and its weight is **multiplied** by the
//! observation likelihood `Z(o | s, a, s')` (prior weights are kept when no resampling
//! happens, unlike ParticleFilters.jl); systematic resampling runs when the effective sample
//! size falls below a configured fraction of the particle count; a user hook
//! ([`PostProcess`]) runs after each update; degenerate weights (all zero or not finite)
//! trigger a documented [`Recovery`] and are counted in [`FilterStats`]. Once its buffers have
//! grown to the particle count, an update allocates nothing.

use crate::model::{Belief, ObservationModel, Pomdp, Updater};
use bounds::{Interval, RangeError, check, check_int};
use rand::{Rng, RngExt};

/// Invalid filter configuration or particle set.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// A setting out of range: `n_particles` must be at least 1, `resample_threshold` in
    /// [0, 1].
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// A belief needs at least one particle.
    #[error("a particle belief needs at least one particle")]
    Empty,
    /// Particles and weights differ in length.
    #[error("{particles} particles but {weights} weights")]
    LengthMismatch {
        /// Number of particles given.
        particles: usize,
        /// Number of weights given.
        weights: usize,
    },
    /// A weight is negative or not finite, or all weights are zero.
    #[error("weight[{index}] = {value} is invalid (allowed: finite, >= 0, not all zero)")]
    Weight {
        /// Index of the offending weight (0 when they are all zero).
        index: usize,
        /// Its value.
        value: f64,
    },
}

/// A weighted particle approximation of a belief.
///
/// Weights are kept normalised (they sum to one). Sampling costs O(1) while the weights are
/// uniform (right after resampling) and O(log N) otherwise, through a cumulative table that is
/// rebuilt on every change of weights.
///
/// # Example
/// ```
/// use pomdp::particle::ParticleBelief;
///
/// let b = ParticleBelief::from_weighted(vec![1.0, 2.0, 4.0], vec![1.0, 1.0, 2.0]).unwrap();
/// assert!((b.mean(|&x| x) - 2.75).abs() < 1e-12);
/// assert!((b.effective_sample_size() - 16.0 / 6.0).abs() < 1e-12);
/// assert_eq!(b.quantile(|&x| x, 0.5), 2.0);
/// ```
#[derive(Clone, Debug)]
pub struct ParticleBelief<S> {
    particles: Vec<S>,
    weights: Vec<f64>,
    cumulative: Vec<f64>,
    uniform: bool,
}

impl<S> ParticleBelief<S> {
    /// Equally weighted particles. Errors if `particles` is empty.
    pub fn new(particles: Vec<S>) -> Result<Self, FilterError> {
        if particles.is_empty() {
            return Err(FilterError::Empty);
        }
        let n = particles.len();
        let mut b = Self {
            particles,
            weights: vec![1.0 / n as f64; n],
            cumulative: Vec::with_capacity(n),
            uniform: true,
        };
        b.rebuild_cumulative();
        Ok(b)
    }

    /// Particles with (unnormalised) weights; the weights must be finite, non-negative and
    /// not all zero.
    pub fn from_weighted(particles: Vec<S>, weights: Vec<f64>) -> Result<Self, FilterError> {
        if particles.is_empty() {
            return Err(FilterError::Empty);
        }
        if particles.len() != weights.len() {
            return Err(FilterError::LengthMismatch {
                particles: particles.len(),
                weights: weights.len(),
            });
        }
        if let Some((index, &value)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(FilterError::Weight { index, value });
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Err(FilterError::Weight {
                index: 0,
                value: total,
            });
        }
        let n = particles.len();
        let mut b = Self {
            particles,
            weights,
            cumulative: Vec::with_capacity(n),
            uniform: false,
        };
        b.weights.iter_mut().for_each(|w| *w /= total);
        b.rebuild_cumulative();
        Ok(b)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Always false: a belief holds at least one particle.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// The particles.
    pub fn particles(&self) -> &[S] {
        &self.particles
    }

    /// Mutable access to the particles (weights unchanged), e.g. for a post-processing step
    /// that overwrites observed components or jitters parameters.
    pub fn particles_mut(&mut self) -> &mut [S] {
        &mut self.particles
    }

    /// The normalised weights (sum one).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// True when all weights are equal (right after construction or resampling).
    pub fn is_uniform(&self) -> bool {
        self.uniform
    }

    /// Particles paired with their weights.
    pub fn iter(&self) -> impl Iterator<Item = (&S, f64)> {
        self.particles.iter().zip(self.weights.iter().copied())
    }

    /// Effective sample size 1 / sum w_i^2, between 1 and N.
    pub fn effective_sample_size(&self) -> f64 {
        1.0 / self.weights.iter().map(|w| w * w).sum::<f64>()
    }

    /// Weighted mean of a scalar projection.
    pub fn mean<F: Fn(&S) -> f64>(&self, f: F) -> f64 {
        self.iter().map(|(s, w)| w * f(s)).sum()
    }

    /// Weighted (population) variance of a scalar projection.
    pub fn variance<F: Fn(&S) -> f64>(&self, f: F) -> f64 {
        let m = self.mean(&f);
        self.iter()
            .map(|(s, w)| {
                let d = f(s) - m;
                w * d * d
            })
            .sum()
    }

    /// Weighted `q`-quantile of a scalar projection: the smallest value v such that the
    /// weight of particles with projection <= v is at least q (`q` clamped to [0, 1]).
    /// Allocates a sorting buffer; use [`ParticleBelief::quantile_with`] to reuse one.
    pub fn quantile<F: Fn(&S) -> f64>(&self, f: F, q: f64) -> f64 {
        let mut scratch = Vec::with_capacity(self.len());
        self.quantile_with(f, q, &mut scratch)
    }

    /// [`ParticleBelief::quantile`] with a caller-provided buffer (no allocation once it
    /// has grown to N).
    pub fn quantile_with<F: Fn(&S) -> f64>(
        &self,
        f: F,
        q: f64,
        scratch: &mut Vec<(f64, f64)>,
    ) -> f64 {
        scratch.clear();
        scratch.extend(self.iter().map(|(s, w)| (f(s), w)));
        scratch.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let q = if q.is_nan() { 0.5 } else { q.clamp(0.0, 1.0) };
        let mut acc = 0.0;
        for &(v, w) in scratch.iter() {
            acc += w;
            // A relative tolerance so that q = 1 reaches the largest value despite rounding.
            if acc >= q * (1.0 - 1e-12) {
                return v;
            }
        }
        scratch.last().map_or(f64::NAN, |p| p.0)
    }

    fn rebuild_cumulative(&mut self) {
        self.cumulative.clear();
        let mut acc = 0.0;
        for &w in &self.weights {
            acc += w;
            self.cumulative.push(acc);
        }
        // Rounding may leave the total a hair below one; make the last bin close the table.
        if let Some(last) = self.cumulative.last_mut() {
            *last = f64::INFINITY;
        }
    }

    fn set_uniform(&mut self) {
        let w = 1.0 / self.particles.len() as f64;
        self.weights.clear();
        self.weights.resize(self.particles.len(), w);
        self.uniform = true;
        self.rebuild_cumulative();
    }
}

impl<S: Clone> Belief<S> for ParticleBelief<S> {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> S {
        let i = if self.uniform {
            rng.random_range(0..self.particles.len())
        } else {
            let u: f64 = rng.random();
            self.cumulative.partition_point(|&c| c <= u)
        };
        self.particles[i].clone()
    }
}

/// Systematic (low-variance) resampling: one uniform offset `u0 ~ U[0, 1/N)` and the N
/// points `u0 + j/N`; particle i is copied once for every point falling in its cumulative
/// weight interval, so it gets floor(N w_i) or ceil(N w_i) copies.
///
/// `weights` must be normalised. Writes the chosen indices into `out` (cleared first, no
/// allocation once its capacity reaches `n`).
///
/// # Example
/// ```
/// use pomdp::particle::systematic_resample_indices;
/// use rand::SeedableRng;
///
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let mut idx = Vec::new();
/// systematic_resample_indices(&[0.5, 0.25, 0.25], 4, &mut rng, &mut idx);
/// assert_eq!(idx, vec![0, 0, 1, 2]);
/// ```
pub fn systematic_resample_indices<R: Rng + ?Sized>(
    weights: &[f64],
    n: usize,
    rng: &mut R,
    out: &mut Vec<usize>,
) {
    out.clear();
    if weights.is_empty() || n == 0 {
        return;
    }
    let step = 1.0 / n as f64;
    let u0: f64 = rng.random::<f64>() * step;
    let last = weights.len() - 1;
    let mut i = 0;
    let mut cum = weights[0];
    for j in 0..n {
        let u = u0 + j as f64 * step;
        while u >= cum && i < last {
            i += 1;
            cum += weights[i];
        }
        out.push(i);
    }
}

/// What the filter does when the updated weights are unusable (all zero, or a likelihood
/// was NaN or infinite).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Recovery {
    /// Default. Discard the particles and draw a fresh set of the same size from the
    /// model's initial distribution, equally weighted: every particle was found incompatible
    /// with the observation, so the filter admits it is lost and restarts from the prior
    /// (the post-processing hook still runs afterwards and can re-anchor observed parts).
    #[default]
    Reinitialize,
    /// Keep the propagated particles with their prior weights, i.e. treat the offending
    /// observation as uninformative.
    KeepPrevious,
}

/// Bootstrap filter settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterConfig {
    /// Number of particles of the initial belief (and of reinitialisations through
    /// [`Updater::initial_belief`]); updates keep the belief's own size. At least 1.
    pub n_particles: usize,
    /// Resample when ESS < `resample_threshold * N`. In [0, 1]: 1 resamples every step,
    /// 0 never. Default 0.5.
    pub resample_threshold: f64,
    /// What to do with degenerate weights. Default [`Recovery::Reinitialize`].
    pub recovery: Recovery,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            n_particles: 1000,
            resample_threshold: 0.5,
            recovery: Recovery::Reinitialize,
        }
    }
}

impl FilterConfig {
    /// Checks the ranges of the fields.
    pub fn validate(&self) -> Result<(), FilterError> {
        check_int("n_particles", self.n_particles, 1, usize::MAX)?;
        check(
            "resample_threshold",
            self.resample_threshold,
            Interval::closed(0.0, 1.0),
        )?;
        Ok(())
    }
}

/// Counters kept by a [`BootstrapFilter`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FilterStats {
    /// Calls to [`Updater::update`].
    pub updates: u64,
    /// Updates that resampled.
    pub resamples: u64,
    /// Updates whose weights were degenerate and that ran the [`Recovery`].
    pub recoveries: u64,
}

/// A step run after every filter update, with the updated belief, the action and the
/// observation; the default does nothing. `mergeplan` uses it to overwrite the observed
/// vehicle states and to dither the cooperation level.
pub trait PostProcess<M: Pomdp> {
    /// Adjusts `belief` after an update.
    fn post_process<R: Rng + ?Sized>(
        &mut self,
        _model: &M,
        _belief: &mut ParticleBelief<M::State>,
        _action: &M::Action,
        _obs: &M::Obs,
        _rng: &mut R,
    ) {
    }
}

/// The do-nothing [`PostProcess`].
#[derive(Clone, Copy, Debug, Default)]
pub struct NoPostProcess;

impl<M: Pomdp> PostProcess<M> for NoPostProcess {}

/// The bootstrap (sequential importance resampling) particle filter.
///
/// Per update: s'_i ~ T(. | s_i, a) through `model.step`; w_i <- w_i * Z(o | s_i, a, s'_i);
/// normalise; if the weights are degenerate run the [`Recovery`]; if ESS < threshold * N,
/// systematic resampling to equal weights; then the [`PostProcess`] hook.
///
/// # Example
/// ```
/// use pomdp::particle::{BootstrapFilter, FilterConfig};
/// use pomdp::problems::tiger::{Tiger, TigerAction, TigerObs, TigerState};
/// use pomdp::Updater;
/// use rand::SeedableRng;
///
/// let tiger = Tiger::new();
/// let cfg = FilterConfig { n_particles: 2000, ..FilterConfig::default() };
/// let mut filter = BootstrapFilter::new(cfg).unwrap();
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
/// let mut b = filter.initial_belief(&tiger, &mut rng);
/// filter.update(&tiger, &mut b, &TigerAction::Listen, &TigerObs::HearLeft, &mut rng);
/// let p_left = b.mean(|s| f64::from(*s == TigerState::TigerLeft));
/// assert!((p_left - 0.85).abs() < 0.05);
/// assert_eq!(filter.stats().updates, 1);
/// ```
#[derive(Clone, Debug)]
pub struct BootstrapFilter<S, H = NoPostProcess> {
    config: FilterConfig,
    hook: H,
    stats: FilterStats,
    buf_particles: Vec<S>,
    buf_weights: Vec<f64>,
    buf_indices: Vec<usize>,
}

impl<S> BootstrapFilter<S, NoPostProcess> {
    /// A filter without post-processing. Errors on an invalid configuration.
    pub fn new(config: FilterConfig) -> Result<Self, FilterError> {
        Self::with_post_process(config, NoPostProcess)
    }
}

impl<S, H> BootstrapFilter<S, H> {
    /// A filter with the post-processing hook `hook`. Errors on an invalid configuration.
    pub fn with_post_process(config: FilterConfig, hook: H) -> Result<Self, FilterError> {
        config.validate()?;
        Ok(Self {
            config,
            hook,
            stats: FilterStats::default(),
            buf_particles: Vec::new(),
            buf_weights: Vec::new(),
            buf_indices: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// Update, resample and recovery counts so far.
    pub fn stats(&self) -> FilterStats {
        self.stats
    }

    /// The post-processing hook.
    pub fn hook(&self) -> &H {
        &self.hook
    }

    /// Mutable access to the post-processing hook (e.g. to change its parameters).
    pub fn hook_mut(&mut self) -> &mut H {
        &mut self.hook
    }
}

impl<M, H> Updater<M> for BootstrapFilter<M::State, H>
where
    M: ObservationModel,
    H: PostProcess<M>,
{
    type Belief = ParticleBelief<M::State>;

    fn initial_belief<R: Rng + ?Sized>(&mut self, model: &M, rng: &mut R) -> Self::Belief {
        let n = self.config.n_particles;
        let particles = (0..n).map(|_| model.initial_state(rng)).collect();
        ParticleBelief::new(particles).expect("n_particles >= 1 is validated at construction")
    }

    fn update<R: Rng + ?Sized>(
        &mut self,
        model: &M,
        belief: &mut Self::Belief,
        a: &M::Action,
        o: &M::Obs,
        rng: &mut R,
    ) {
        self.stats.updates += 1;
        let n = belief.particles.len();
        self.buf_particles.clear();
        self.buf_weights.clear();
        let mut total = 0.0;
        for (s, &w) in belief.particles.iter().zip(&belief.weights) {
            let step = model.step(s, a, rng);
            let wp = w * model.obs_likelihood(s, a, &step.state, o);
            total += wp;
            self.buf_particles.push(step.state);
            self.buf_weights.push(wp);
        }
        std::mem::swap(&mut belief.particles, &mut self.buf_particles);
        // A NaN or infinite likelihood makes the total non-finite; negatives are a model bug
        // that the `total > 0` test catches only when they dominate, so check each weight.
        let degenerate =
            !(total > 0.0 && total.is_finite()) || self.buf_weights.iter().any(|w| *w < 0.0);
        if degenerate {
            self.stats.recoveries += 1;
            match self.config.recovery {
                Recovery::Reinitialize => {
                    for p in belief.particles.iter_mut() {
                        *p = model.initial_state(rng);
                    }
                    belief.set_uniform();
                }
                // The prior weights are still in `belief.weights`; the propagated particles
                // are already in place.
                Recovery::KeepPrevious => {}
            }
        } else {
            std::mem::swap(&mut belief.weights, &mut self.buf_weights);
            belief.weights.iter_mut().for_each(|w| *w /= total);
            belief.uniform = false;
            belief.rebuild_cumulative();
        }

        let threshold = self.config.resample_threshold;
        let resample = threshold >= 1.0
            || (threshold > 0.0 && belief.effective_sample_size() < threshold * n as f64);
        if resample && !belief.uniform {
            self.stats.resamples += 1;
            systematic_resample_indices(&belief.weights, n, rng, &mut self.buf_indices);
            self.buf_particles.clear();
            self.buf_particles.extend(
                self.buf_indices
                    .iter()
                    .map(|&i| belief.particles[i].clone()),
            );
            std::mem::swap(&mut belief.particles, &mut self.buf_particles);
            belief.set_uniform();
        } else if resample {
            // Equal weights: resampling would only shuffle copies; count it as done.
            self.stats.resamples += 1;
        }

        self.hook.post_process(model, belief, a, o, rng);
    }
}

/// An unweighted particle belief: uniform over a list of states, duplicates allowed.
///
/// This is the belief POMCP carries from its tree (Silver & Veness 2010; pomdp-py's
/// `Particles`): after a real step the states of the simulations that passed through the new
/// root ([`Pomcp::root_particles`](crate::solvers::Pomcp::root_particles)) are samples of
/// the posterior by rejection, and [`ParticleSet::reinvigorate`] tops them up to the wanted
/// count with copies of uniformly drawn survivors.
///
/// # Example
/// ```
/// use pomdp::particle::ParticleSet;
/// use pomdp::Belief;
/// use rand::SeedableRng;
///
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let mut b = ParticleSet::new(vec![0u8; 10]).unwrap();
/// assert!(b.reinvigorate(&[1, 2], 5, &mut rng));
/// assert_eq!(b.len(), 5);
/// assert_eq!(&b.particles()[..2], &[1, 2]);
/// assert!(b.particles().iter().all(|&s| s == 1 || s == 2));
/// assert!(!b.reinvigorate(&[], 5, &mut rng)); // nothing survived: unchanged
/// assert_eq!(b.len(), 5);
/// let s = b.sample(&mut rng);
/// assert!(s == 1 || s == 2);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSet<S> {
    particles: Vec<S>,
}

impl<S: Clone> ParticleSet<S> {
    /// A belief uniform over `particles`. Errors if `particles` is empty.
    pub fn new(particles: Vec<S>) -> Result<Self, FilterError> {
        if particles.is_empty() {
            return Err(FilterError::Empty);
        }
        Ok(ParticleSet { particles })
    }

    /// The particles.
    pub fn particles(&self) -> &[S] {
        &self.particles
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Always false: a set is created non-empty and [`ParticleSet::reinvigorate`] never
    /// empties it.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Replaces the particles with `survivors` and, while there are fewer than `n`, adds
    /// copies of survivors drawn uniformly (pomdp-py's `particle_reinvigoration` without a
    /// state transform; more than `n` survivors are all kept). Returns false and leaves the
    /// belief unchanged when `survivors` is empty (particle deprivation). Reuses the
    /// buffer: no allocation once its capacity suffices.
    pub fn reinvigorate<R: Rng + ?Sized>(
        &mut self,
        survivors: &[S],
        n: usize,
        rng: &mut R,
    ) -> bool {
        if survivors.is_empty() {
            return false;
        }
        self.particles.clear();
        self.particles.extend_from_slice(survivors);
        while self.particles.len() < n {
            let i = rng.random_range(0..survivors.len());
            self.particles.push(survivors[i].clone());
        }
        true
    }
}

impl<S: Clone> Belief<S> for ParticleSet<S> {
    /// A uniformly drawn particle.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> S {
        self.particles[rng.random_range(0..self.particles.len())].clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Step;
    use crate::problems::tiger::{Tiger, TigerAction, TigerObs, TigerState};
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn std_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
        // Box-Muller; 1 - u keeps the logarithm finite.
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// x' = A x + N(0, Q), o = x' + N(0, R), x0 ~ N(M0, P0).
    struct LinearGaussian;
    const A: f64 = 0.9;
    const Q: f64 = 0.5;
    const R_OBS: f64 = 0.8;
    const M0: f64 = 1.0;
    const P0: f64 = 2.0;

    impl Pomdp for LinearGaussian {
        type State = f64;
        type Action = ();
        type Obs = f64;
        fn discount(&self) -> f64 {
            1.0
        }
        fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
            M0 + P0.sqrt() * std_normal(rng)
        }
        fn step<R: Rng + ?Sized>(&self, s: &f64, _a: &(), rng: &mut R) -> Step<f64, f64> {
            let x = A * s + Q.sqrt() * std_normal(rng);
            Step {
                state: x,
                obs: x + R_OBS.sqrt() * std_normal(rng),
                reward: 0.0,
            }
        }
        fn actions(&self) -> &[()] {
            &[()]
        }
    }
    impl ObservationModel for LinearGaussian {
        fn obs_likelihood(&self, _s: &f64, _a: &(), sp: &f64, o: &f64) -> f64 {
            let d = o - sp;
            (-0.5 * d * d / R_OBS).exp() / (std::f64::consts::TAU * R_OBS).sqrt()
        }
    }

    #[test]
    fn matches_kalman_filter_on_linear_gaussian_model() {
        let model = LinearGaussian;
        let n = 10_000;
        let mut filter = BootstrapFilter::new(FilterConfig {
            n_particles: n,
            resample_threshold: 0.5,
            recovery: Recovery::Reinitialize,
        })
        .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024);
        let mut world = Xoshiro256PlusPlus::seed_from_u64(99);
        let mut b = filter.initial_belief(&model, &mut rng);
        let (mut m, mut p) = (M0, P0);
        let mut x = model.initial_state(&mut world);
        for _ in 0..20 {
            let st = model.step(&x, &(), &mut world);
            x = st.state;
            filter.update(&model, &mut b, &(), &st.obs, &mut rng);
            // Kalman predict and correct.
            let (mp, pp) = (A * m, A * A * p + Q);
            let k = pp / (pp + R_OBS);
            m = mp + k * (st.obs - mp);
            p = (1.0 - k) * pp;
            let pm = b.mean(|&s| s);
            let pv = b.variance(|&s| s);
            let ess = b.effective_sample_size();
            // Monte Carlo error of a weighted mean ~ sqrt(P / ESS); resampling adds variance
            // of its own, so count at most N/2 effective samples; 4 standard errors.
            let n_eff = ess.min(n as f64 / 2.0);
            let tol_m = 4.0 * (p / n_eff).sqrt();
            assert!(
                (pm - m).abs() < tol_m,
                "mean {pm} vs Kalman {m} (tol {tol_m})"
            );
            // Var of a sample variance ~ 2 P^2 / n_eff.
            let tol_v = 4.0 * p * (2.0 / n_eff).sqrt();
            assert!(
                (pv - p).abs() < tol_v,
                "var {pv} vs Kalman {p} (tol {tol_v})"
            );
        }
        assert!(filter.stats().resamples > 0);
        assert_eq!(filter.stats().recoveries, 0);
    }

    #[test]
    fn tiger_particle_belief_matches_closed_form_bayes() {
        let tiger = Tiger::new();
        let n = 20_000;
        let mut filter = BootstrapFilter::new(FilterConfig {
            n_particles: n,
            resample_threshold: 0.5,
            ..FilterConfig::default()
        })
        .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut b = filter.initial_belief(&tiger, &mut rng);
        let obs = [
            TigerObs::HearLeft,
            TigerObs::HearLeft,
            TigerObs::HearRight,
            TigerObs::HearLeft,
        ];
        let mut d = 0;
        for o in obs {
            filter.update(&tiger, &mut b, &TigerAction::Listen, &o, &mut rng);
            d += if o == TigerObs::HearLeft { 1 } else { -1 };
            let exact = 1.0 / (1.0 + (0.15f64 / 0.85).powi(d));
            let est = b.mean(|s| f64::from(*s == TigerState::TigerLeft));
            // Error dominated by the initial draw of n particles, sqrt(p(1-p)/n) scaled by
            // the likelihood ratio; 0.02 is > 5 standard errors here.
            assert!((est - exact).abs() < 0.02, "d={d}: {est} vs {exact}");
        }
        filter.update(
            &tiger,
            &mut b,
            &TigerAction::OpenLeft,
            &TigerObs::HearLeft,
            &mut rng,
        );
        let est = b.mean(|s| f64::from(*s == TigerState::TigerLeft));
        assert!((est - 0.5).abs() < 0.02);
    }

    #[test]
    fn systematic_copy_counts_are_floor_or_ceil() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut idx = Vec::new();
        for trial in 0..200 {
            let k = 1 + trial % 17;
            let raw: Vec<f64> = (0..k).map(|_| rng.random::<f64>().powi(3)).collect();
            let tot: f64 = raw.iter().sum();
            let w: Vec<f64> = raw.iter().map(|x| x / tot).collect();
            let n = 1 + (trial * 7) % 50;
            systematic_resample_indices(&w, n, &mut rng, &mut idx);
            assert_eq!(idx.len(), n);
            let mut counts = vec![0usize; k];
            idx.iter().for_each(|&i| counts[i] += 1);
            for i in 0..k {
                let e = n as f64 * w[i];
                let (lo, hi) = (e.floor() as usize, e.ceil() as usize);
                // Allow for e sitting within rounding of an integer.
                let ok = (lo..=hi).contains(&counts[i])
                    || ((e - e.round()).abs() < 1e-9
                        && counts[i].abs_diff(e.round() as usize) <= 1);
                assert!(
                    ok,
                    "w={} n={n}: count {} not in [{lo}, {hi}]",
                    w[i], counts[i]
                );
            }
        }
    }

    /// Deterministic model: the state is a label that never changes; the likelihood is a
    /// fixed table so the weight products can be computed by hand.
    struct Table {
        lik: [[f64; 2]; 3],
        init: std::cell::Cell<usize>,
    }
    impl Pomdp for Table {
        type State = usize;
        type Action = ();
        type Obs = usize;
        fn discount(&self) -> f64 {
            1.0
        }
        fn initial_state<R: Rng + ?Sized>(&self, _rng: &mut R) -> usize {
            let i = self.init.get();
            self.init.set((i + 1) % 3);
            i
        }
        fn step<R: Rng + ?Sized>(&self, s: &usize, _a: &(), _rng: &mut R) -> Step<usize, usize> {
            Step {
                state: *s,
                obs: 0,
                reward: 0.0,
            }
        }
        fn actions(&self) -> &[()] {
            &[()]
        }
    }
    impl ObservationModel for Table {
        fn obs_likelihood(&self, _s: &usize, _a: &(), sp: &usize, o: &usize) -> f64 {
            self.lik[*sp][*o]
        }
    }

    #[test]
    fn prior_weights_are_multiplied_when_not_resampling() {
        let model = Table {
            lik: [[0.5, 0.1], [0.2, 0.6], [0.3, 0.3]],
            init: std::cell::Cell::new(0),
        };
        let mut filter = BootstrapFilter::new(FilterConfig {
            n_particles: 3,
            resample_threshold: 0.0,
            ..FilterConfig::default()
        })
        .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut b = filter.initial_belief(&model, &mut rng);
        assert_eq!(b.particles(), &[0, 1, 2]);
        filter.update(&model, &mut b, &(), &0, &mut rng);
        // Step 1: (1/3)(0.5, 0.2, 0.3) normalised = (0.5, 0.2, 0.3).
        for (w, e) in b.weights().iter().zip([0.5, 0.2, 0.3]) {
            assert!((w - e).abs() < 1e-12);
        }
        filter.update(&model, &mut b, &(), &1, &mut rng);
        // Step 2: (0.5*0.1, 0.2*0.6, 0.3*0.3) = (0.05, 0.12, 0.09), total 0.26.
        for (w, e) in b
            .weights()
            .iter()
            .zip([0.05 / 0.26, 0.12 / 0.26, 0.09 / 0.26])
        {
            assert!((w - e).abs() < 1e-12, "{w} vs {e}");
        }
        assert_eq!(filter.stats().resamples, 0);
    }

    #[test]
    fn degenerate_weights_recover_without_nan() {
        for (lik, recovery) in [
            (0.0, Recovery::Reinitialize),
            (f64::NAN, Recovery::Reinitialize),
            (0.0, Recovery::KeepPrevious),
            (f64::INFINITY, Recovery::KeepPrevious),
        ] {
            let model = Table {
                lik: [[0.5, lik], [0.2, lik], [0.3, lik]],
                init: std::cell::Cell::new(0),
            };
            let mut filter = BootstrapFilter::new(FilterConfig {
                n_particles: 3,
                resample_threshold: 0.0,
                recovery,
            })
            .unwrap();
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
            let mut b = filter.initial_belief(&model, &mut rng);
            filter.update(&model, &mut b, &(), &0, &mut rng);
            filter.update(&model, &mut b, &(), &1, &mut rng);
            assert!(b.weights().iter().all(|w| w.is_finite()));
            assert!((b.weights().iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert_eq!(filter.stats().recoveries, 1);
            assert_eq!(filter.stats().updates, 2);
            match recovery {
                // Fresh particles from the initial distribution, equal weights.
                Recovery::Reinitialize => assert!(b.is_uniform()),
                // The weights after the first (informative) update survive.
                Recovery::KeepPrevious => {
                    for (w, e) in b.weights().iter().zip([0.5, 0.2, 0.3]) {
                        assert!((w - e).abs() < 1e-12);
                    }
                }
            }
            let _ = b.sample(&mut rng);
        }
    }

    #[test]
    fn resampling_policy_follows_threshold() {
        let model = Table {
            lik: [[0.98, 0.0], [0.01, 0.0], [0.01, 0.0]],
            init: std::cell::Cell::new(0),
        };
        for (threshold, expect) in [(1.0, 1), (0.0, 0), (0.5, 1), (0.3, 0)] {
            // ESS after the update = 1 / (0.98^2 + 2 * 0.01^2) = 1.041, i.e. 0.347 N.
            model.init.set(0);
            let mut filter = BootstrapFilter::new(FilterConfig {
                n_particles: 3,
                resample_threshold: threshold,
                ..FilterConfig::default()
            })
            .unwrap();
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
            let mut b = filter.initial_belief(&model, &mut rng);
            filter.update(&model, &mut b, &(), &0, &mut rng);
            assert_eq!(filter.stats().resamples, expect, "threshold {threshold}");
            assert_eq!(b.is_uniform(), expect == 1);
        }
    }

    #[test]
    fn post_process_hook_runs_after_each_update() {
        struct Shift(usize);
        impl PostProcess<Table> for Shift {
            fn post_process<R: Rng + ?Sized>(
                &mut self,
                _m: &Table,
                b: &mut ParticleBelief<usize>,
                _a: &(),
                o: &usize,
                _rng: &mut R,
            ) {
                self.0 += 1;
                b.particles_mut().iter_mut().for_each(|p| *p = *o);
            }
        }
        let model = Table {
            lik: [[1.0, 1.0]; 3],
            init: std::cell::Cell::new(0),
        };
        let cfg = FilterConfig {
            n_particles: 3,
            ..FilterConfig::default()
        };
        let mut filter = BootstrapFilter::with_post_process(cfg, Shift(0)).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut b = filter.initial_belief(&model, &mut rng);
        filter.update(&model, &mut b, &(), &1, &mut rng);
        filter.update(&model, &mut b, &(), &1, &mut rng);
        assert_eq!(filter.hook().0, 2);
        assert_eq!(b.particles(), &[1, 1, 1]);
    }

    #[test]
    fn weighted_sampling_and_quantiles() {
        let b = ParticleBelief::from_weighted(vec![10.0, 20.0, 30.0], vec![0.2, 0.5, 0.3]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
        let mut counts = [0usize; 3];
        let n = 100_000;
        for _ in 0..n {
            let s: f64 = b.sample(&mut rng);
            counts[(s / 10.0) as usize - 1] += 1;
        }
        for (c, p) in counts.iter().zip([0.2, 0.5, 0.3]) {
            let f = *c as f64 / n as f64;
            assert!((f - p).abs() < 5.0 * (p * (1.0 - p) / n as f64).sqrt());
        }
        assert_eq!(b.quantile(|&x| x, 0.0), 10.0);
        assert_eq!(b.quantile(|&x| x, 0.2), 10.0);
        assert_eq!(b.quantile(|&x| x, 0.21), 20.0);
        assert_eq!(b.quantile(|&x| x, 0.7), 20.0);
        assert_eq!(b.quantile(|&x| x, 1.0), 30.0);
        // 0.2*100 + 0.5*400 + 0.3*900 - 21^2
        assert!((b.variance(|&x| x) - (20.0 + 200.0 + 270.0 - 441.0)).abs() < 1e-9);
    }

    #[test]
    fn invalid_configuration_and_weights_are_rejected() {
        let bad_n = FilterConfig {
            n_particles: 0,
            ..FilterConfig::default()
        };
        assert_eq!(
            BootstrapFilter::<f64>::new(bad_n).unwrap_err().to_string(),
            "n_particles = 0 is out of range; allowed: 1 ..= 18446744073709551615"
        );
        for (t, shown) in [(-0.1, "-0.1"), (1.5, "1.5"), (f64::NAN, "NaN")] {
            let cfg = FilterConfig {
                resample_threshold: t,
                ..FilterConfig::default()
            };
            assert_eq!(
                BootstrapFilter::<f64>::new(cfg).unwrap_err().to_string(),
                format!("resample_threshold = {shown} is out of range; allowed: [0, 1]")
            );
        }
        assert!(ParticleBelief::<f64>::new(vec![]).is_err());
        assert!(ParticleBelief::from_weighted(vec![1.0], vec![f64::NAN]).is_err());
        assert!(ParticleBelief::from_weighted(vec![1.0, 2.0], vec![0.0, 0.0]).is_err());
        assert!(ParticleBelief::from_weighted(vec![1.0, 2.0], vec![1.0]).is_err());
    }
}
