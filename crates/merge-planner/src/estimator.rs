//! Online estimation of the trailing driver's cooperation level c (the paper's Algorithm 1)
//! and the exact reference it is checked against.
//!
//! - [`ParticleEstimator`]: the toolkit's [`BootstrapFilter`] over [`MergeState`] particles
//!   with the [`DitherHook`] post-processing step. Each update propagates every particle's T
//!   under its own c from the last observed scene (the hook put it there), multiplies its
//!   weight by the Gaussian likelihood of the newly observed T position, resamples
//!   (systematic; every step by default, the paper), then the hook re-anchors all particles
//!   on the new observation and dithers c by U{-d, 0, +d}, clamped to [0, 1]. Initialised
//!   with K draws of c ~ U(0, 1).
//! - [`GridEstimator`]: the exact Bayes filter on the grid `c_i = i / (n - 1)`. The same
//!   likelihood (C-IDM propagation under `c_i` from the same observed scene), computed in log
//!   space, then the dithering kernel as the transition: each point sends 1/3 of its mass to
//!   itself and 1/3 to each of `i +- m` (`m = d (n - 1)` cells), clamped to the end points.
//!   The clamping makes point masses at c = 0 and c = 1 in both filters; the grid has them
//!   as its end points, the particle filter as particles sitting exactly on 0 or 1, so
//!   histograms on common bins (each end point in its adjacent bin) compare like with like.
//!   The grid's prior gives each point 1/n (the particles' continuous uniform prior gives
//!   the end points no mass): a discretisation error of order 1/n.
//!
//! With `filter.switch_rate` > 0 both filters model a driver who may change its mind: at
//! each update c is redrawn from its prior U(0, 1) with probability h = 1 - exp(-rate dt)
//! and dithered otherwise ([`switch_or_dither`]); the grid mixes its posterior with the
//! uniform grid prior in the same proportion (a hidden Markov model over c, exact on the
//! grid). Rate 0 draws exactly the paper's filter.
//!
//! Both report the posterior mean and the 5 % / 95 % quantiles ([`Estimate`]), and both
//! serve planners root values of c ([`Estimator::sample_c`]). No allocation per update once
//! constructed (quantile buffers are reused).
//!
//! ```
//! use merge_planner::config::AgentConfig;
//! use merge_planner::estimator::Estimator;
//! use merge_planner::model::{MergeObs, MergePomdp};
//! use rand::SeedableRng;
//!
//! let cfg = AgentConfig::default();
//! let model = MergePomdp::for_filter(&cfg).unwrap();
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
//! let obs = MergeObs::exact(&model.initial_scene);
//! let mut est = Estimator::new(&cfg.filter, &model, &obs, &mut rng).unwrap();
//! let e = est.estimate();
//! assert!((e.mean - 0.5).abs() < 0.1); // uniform prior
//! ```

use crate::config::{ConfigError, EstimatorKind, FilterSection, RecoveryKind, ThetaMove};
use crate::driver::{DriverPrior, DriverSlot, N_THETA, Nominal, Theta};
use crate::model::{MergeObs, MergePomdp, MergeState};
use pomdp::particle::{BootstrapFilter, FilterConfig, ParticleBelief, PostProcess, Recovery};
use pomdp::{Belief, Updater};
use rand::{Rng, RngExt};
use traffic::scene::Scene;

/// Per driver parameter (the order of [`Theta::NAMES`]) its posterior mean and 90 % band,
/// `None` where the parameter is not learned.
pub type DriverEstimate = [Option<Estimate>; N_THETA];

/// Posterior mean of c and its 90 % band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Posterior mean.
    pub mean: f64,
    /// 5 % quantile.
    pub q05: f64,
    /// 95 % quantile.
    pub q95: f64,
}

/// One dithering move: `clamp(c + U{-d, 0, +d}, 0, 1)`.
#[inline]
pub fn dither<R: Rng + ?Sized>(c: f64, d: f64, rng: &mut R) -> f64 {
    let k = rng.random_range(0..3u32);
    let moved = match k {
        0 => c - d,
        1 => c,
        _ => c + d,
    };
    moved.clamp(0.0, 1.0)
}

/// The post-processing of Algorithm 1: re-anchor every particle's vehicles on the newest
/// observation, then dither c (or, with a switch rate, redraw it from U(0, 1) with the
/// step's switch probability); with a driver prior, then the move step of the driver
/// parameters ([`DriverPrior::apply_move`]) in a second pass over the particles.
#[derive(Clone, Debug)]
pub struct DitherHook {
    /// Dithering step d.
    pub step: f64,
    /// Rate at which c switches, 1/s (`filter.switch_rate`; 0: never, the paper).
    pub switch_rate: f64,
    /// The learned driver parameters' prior and move (`None`: c only, the paper).
    pub prior: Option<DriverPrior>,
    weights: Vec<f64>,
}

impl DitherHook {
    /// The hook with dithering step `step`, no switching and an optional driver prior.
    pub fn new(step: f64, prior: Option<DriverPrior>) -> Self {
        DitherHook {
            step,
            switch_rate: 0.0,
            prior,
            weights: Vec::new(),
        }
    }
}

/// One move of c in a filter that allows switches: with probability `h` a fresh draw from
/// the prior U(0, 1), else [`dither`]. `h = 0` draws exactly what [`dither`] draws.
#[inline]
pub fn switch_or_dither<R: Rng + ?Sized>(c: f64, d: f64, h: f64, rng: &mut R) -> f64 {
    if h > 0.0 && rng.random::<f64>() < h {
        rng.random::<f64>()
    } else {
        dither(c, d, rng)
    }
}

impl<D: DriverSlot> PostProcess<MergePomdp<D>> for DitherHook {
    fn post_process<R: Rng + ?Sized>(
        &mut self,
        model: &MergePomdp<D>,
        belief: &mut ParticleBelief<MergeState<D>>,
        _action: &f64,
        obs: &MergeObs,
        rng: &mut R,
    ) {
        let scene = obs.scene();
        let h = crate::config::switch_probability(self.switch_rate, model.dt);
        for p in belief.particles_mut() {
            p.scene = scene;
            p.beside = obs.ego_beside;
            p.c = switch_or_dither(p.c, self.step, h, rng);
        }
        if let Some(prior) = self.prior.as_mut() {
            self.weights.clear();
            self.weights.extend_from_slice(belief.weights());
            // Only filters over states that carry theta are built with a prior.
            prior.apply_move(
                belief.particles_mut(),
                &self.weights,
                |p| {
                    p.driver
                        .theta_mut()
                        .expect("a filter with a driver prior has states with theta")
                },
                rng,
            );
        }
    }
}

/// The particle filter of Algorithm 1 (see the module documentation) over
/// [`MergeState<D>`] particles: over c for the paper's [`Nominal`] states, optionally over
/// (c, theta) for [`Theta`] states with a driver prior ([`ParticleEstimator::with_prior`]).
#[derive(Clone, Debug)]
pub struct ParticleEstimator<D = Nominal> {
    filter: BootstrapFilter<MergeState<D>, DitherHook>,
    belief: ParticleBelief<MergeState<D>>,
    scratch: Vec<(f64, f64)>,
}

impl ParticleEstimator {
    /// K particles with c ~ U(0, 1) anchored on the first observation (the paper's filter).
    pub fn new<R: Rng + ?Sized>(
        cfg: &FilterSection,
        first: &MergeObs,
        rng: &mut R,
    ) -> Result<Self, ConfigError> {
        Self::with_driver(cfg, first, Nominal, rng)
    }
}

impl ParticleEstimator<Theta> {
    /// K particles anchored on the first observation: c ~ U(0, 1), then (with a driver
    /// prior) theta from the prior, per particle; without a prior every particle has
    /// `theta`.
    pub fn with_prior<R: Rng + ?Sized>(
        cfg: &FilterSection,
        prior: Option<DriverPrior>,
        first: &MergeObs,
        theta: Theta,
        rng: &mut R,
    ) -> Result<Self, ConfigError> {
        let scene = first.scene();
        let particles = (0..cfg.particles)
            .map(|_| {
                let c = rng.random::<f64>();
                let driver = prior.as_ref().map_or(theta, |p| p.sample(rng));
                MergeState {
                    scene,
                    c,
                    driver,
                    beside: first.ego_beside,
                }
            })
            .collect();
        Self::from_particles(cfg, prior, particles)
    }

    /// Weights each particle by the filter's [`DriverPrior::steady_weight`] at the first
    /// observation `first` (T steady behind L before the trial); unchanged when every weight
    /// is 0 or the filter has no driver prior.
    pub fn condition_on_steady_start(&mut self, first: &MergeObs, length: f64) {
        let Some(prior) = self.filter.hook().prior.as_ref() else {
            return;
        };
        let gap =
            (first.lead_s > first.trailing_s).then_some(first.lead_s - first.trailing_s - length);
        let weights: Vec<f64> = self
            .belief
            .particles()
            .iter()
            .map(|p| prior.steady_weight(&p.driver, first.trailing_v, gap, first.lead_v))
            .collect();
        if let Ok(b) = ParticleBelief::from_weighted(self.belief.particles().to_vec(), weights) {
            self.belief = b;
        }
    }

    /// The filter from given particles (equal weights), e.g. a prior on a grid of theta
    /// for the comparison with [`JointGridEstimator`]. `particles` must not be empty.
    pub fn from_particles(
        cfg: &FilterSection,
        prior: Option<DriverPrior>,
        particles: Vec<MergeState<Theta>>,
    ) -> Result<Self, ConfigError> {
        Self::build(cfg, prior, particles)
    }
}

impl<D: DriverSlot> ParticleEstimator<D> {
    /// K particles with c ~ U(0, 1) anchored on the first observation, every one with the
    /// driver slot `driver` (c alone is learned).
    pub fn with_driver<R: Rng + ?Sized>(
        cfg: &FilterSection,
        first: &MergeObs,
        driver: D,
        rng: &mut R,
    ) -> Result<Self, ConfigError> {
        let scene = first.scene();
        let particles = (0..cfg.particles)
            .map(|_| MergeState {
                scene,
                c: rng.random::<f64>(),
                driver,
                beside: first.ego_beside,
            })
            .collect();
        Self::build(cfg, None, particles)
    }

    /// The filter from given particles; a prior only with states that carry theta (the
    /// public constructors see to it).
    fn build(
        cfg: &FilterSection,
        prior: Option<DriverPrior>,
        particles: Vec<MergeState<D>>,
    ) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let fc = FilterConfig {
            n_particles: cfg.particles,
            resample_threshold: cfg.resample_threshold,
            recovery: match cfg.recovery {
                RecoveryKind::Reinitialize => Recovery::Reinitialize,
                RecoveryKind::KeepPrevious => Recovery::KeepPrevious,
            },
        };
        let n = particles.len();
        let hook = DitherHook {
            switch_rate: cfg.switch_rate,
            ..DitherHook::new(cfg.dither, prior)
        };
        let filter = BootstrapFilter::with_post_process(fc, hook).map_err(|e| {
            ConfigError::OutOfRange(bounds::RangeError::new(
                "filter",
                e,
                "a valid particle filter",
            ))
        })?;
        let belief = ParticleBelief::new(particles).map_err(|e| {
            ConfigError::OutOfRange(bounds::RangeError::new(
                "filter.particles",
                e,
                "at least one particle",
            ))
        })?;
        Ok(ParticleEstimator {
            filter,
            belief,
            scratch: Vec::with_capacity(n),
        })
    }

    /// Conditions on having applied `jerk` and then observed `obs`. A recovery from
    /// degenerate weights restarts c from its prior (the toolkit's `Reinitialize`), and
    /// with a driver prior also draws theta afresh from it.
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        model: &MergePomdp<D>,
        jerk: f64,
        obs: &MergeObs,
        rng: &mut R,
    ) {
        let before = self.filter.stats().recoveries;
        self.filter.update(model, &mut self.belief, &jerk, obs, rng);
        let reinit = self.filter.config().recovery == Recovery::Reinitialize;
        if reinit
            && self.filter.stats().recoveries > before
            && let Some(prior) = self.filter.hook().prior.as_ref()
        {
            for p in self.belief.particles_mut() {
                if let Some(theta) = p.driver.theta_mut() {
                    *theta = prior.sample(rng);
                }
            }
        }
    }

    /// Mean and 5 % / 95 % quantiles of c.
    pub fn estimate(&mut self) -> Estimate {
        self.estimate_of(|s| s.c)
    }

    fn estimate_of<F: Fn(&MergeState<D>) -> f64 + Copy>(&mut self, f: F) -> Estimate {
        let mean = self.belief.mean(f);
        let q05 = self.belief.quantile_with(f, 0.05, &mut self.scratch);
        let q95 = self.belief.quantile_with(f, 0.95, &mut self.scratch);
        Estimate { mean, q05, q95 }
    }

    /// Mean and 90 % band of each learned driver parameter (`None` for the fixed ones, and
    /// `None` overall without a driver prior).
    pub fn driver_estimate(&mut self) -> Option<DriverEstimate> {
        let n = self.filter.hook().prior.as_ref()?.dims().len();
        let mut out = [None; N_THETA];
        for k in 0..n {
            let d = self.filter.hook().prior.as_ref()?.dims()[k];
            // With a prior the states carry theta.
            let value =
                move |s: &MergeState<D>| s.driver.theta().map_or(f64::NAN, |t| t.get(d.index));
            out[d.index] = Some(self.estimate_of(value));
        }
        Some(out)
    }

    /// The particle belief (all particles share the last observed scene).
    pub fn belief(&self) -> &ParticleBelief<MergeState<D>> {
        &self.belief
    }

    /// Updates, resamples and recoveries so far.
    pub fn stats(&self) -> pomdp::FilterStats {
        self.filter.stats()
    }

    /// Histogram of the weighted particles on `bins` equal bins of [0, 1] (c = 1 in the last
    /// bin), written into `out` (cleared first).
    pub fn histogram(&self, bins: usize, out: &mut Vec<f64>) {
        out.clear();
        out.resize(bins, 0.0);
        for (s, w) in self.belief.iter() {
            out[bin_of(s.c, bins)] += w;
        }
    }
}

/// The bin of `c` among `bins` equal bins of [0, 1]; c = 1 goes to the last. A value
/// within 1e-9 below a bin edge counts as on the edge: particles dithered down from a
/// clamped end point carry rounding (1 - 0.05 - 0.05 = 0.8999999999999999) and must land
/// in the same bin as the grid point 0.9 they stand for.
#[inline]
pub fn bin_of(c: f64, bins: usize) -> usize {
    ((c * bins as f64 + 1e-9) as usize).min(bins - 1)
}

/// The exact Bayes filter on a grid of c (see the module documentation).
#[derive(Clone, Debug)]
pub struct GridEstimator {
    dither_cells: usize,
    switch_rate: f64,
    recovery: RecoveryKind,
    /// Normalised probabilities of the grid points.
    p: Vec<f64>,
    /// Scratch: log-likelihoods, then the dithered mass.
    buf: Vec<f64>,
    /// Cumulative probabilities (for quantiles and sampling).
    cum: Vec<f64>,
    scene: Scene,
    beside: bool,
    recoveries: u64,
}

impl GridEstimator {
    /// The uniform prior on `grid_points` points, anchored on the first observation.
    pub fn new(cfg: &FilterSection, first: &MergeObs) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let n = cfg.grid_points;
        let mut g = GridEstimator {
            dither_cells: cfg.dither_cells(),
            switch_rate: cfg.switch_rate,
            recovery: cfg.recovery,
            p: vec![1.0 / n as f64; n],
            buf: vec![0.0; n],
            cum: vec![0.0; n],
            scene: first.scene(),
            beside: first.ego_beside,
            recoveries: 0,
        };
        cumulate(&g.p, &mut g.cum);
        Ok(g)
    }

    /// The grid value of point `i`.
    #[inline]
    pub fn point(&self, i: usize) -> f64 {
        grid_point(i, self.p.len())
    }

    /// The posterior probabilities of the grid points.
    pub fn probabilities(&self) -> &[f64] {
        &self.p
    }

    /// Degenerate updates (all likelihoods zero or not finite) so far.
    pub fn recoveries(&self) -> u64 {
        self.recoveries
    }

    /// Bayes update with the likelihood of `obs`, then the dithering transition (T driven
    /// by the model's nominal driver).
    pub fn update<D: DriverSlot>(&mut self, model: &MergePomdp<D>, jerk: f64, obs: &MergeObs) {
        let n = self.p.len();
        let mut max_ll = f64::NEG_INFINITY;
        for i in 0..n {
            let s = MergeState {
                scene: self.scene,
                c: self.point(i),
                driver: model.nominal_driver(),
                beside: self.beside,
            };
            let next = model.transition(&s, jerk);
            // Log space: the grid is the exact reference and must not underflow where the
            // particle filter's plain weights would.
            let ll = if self.p[i] > 0.0 {
                self.p[i].ln() + model.trailing_log_likelihood(&next.scene.trailing, obs)
            } else {
                f64::NEG_INFINITY
            };
            self.buf[i] = ll;
            if ll > max_ll {
                max_ll = ll;
            }
        }
        if !normalise_log_weights(&mut self.buf, max_ll, &mut self.p) {
            self.recoveries += 1;
            if self.recovery == RecoveryKind::Reinitialize {
                self.p.fill(1.0 / n as f64);
            }
        }
        dither_kernel(
            &mut self.p,
            &mut self.buf,
            n,
            1,
            Axis::Outer,
            self.dither_cells,
        );
        switch_kernel(
            &mut self.p,
            n,
            1,
            crate::config::switch_probability(self.switch_rate, model.dt),
        );
        self.scene = obs.scene();
        self.beside = obs.ego_beside;
        cumulate(&self.p, &mut self.cum);
    }

    /// Mean and 5 % / 95 % quantiles (smallest grid value with cumulative >= q).
    pub fn estimate(&self) -> Estimate {
        grid_estimate(&self.p, &self.cum)
    }

    /// The `q`-quantile: the smallest grid value whose cumulative probability is >= q.
    pub fn quantile(&self, q: f64) -> f64 {
        grid_quantile(&self.cum, q)
    }

    /// Histogram on `bins` equal bins of [0, 1] (a grid point on a bin edge belongs to the
    /// bin it starts, c = 1 to the last), written into `out`.
    pub fn histogram(&self, bins: usize, out: &mut Vec<f64>) {
        out.clear();
        out.resize(bins, 0.0);
        for (i, &p) in self.p.iter().enumerate() {
            out[bin_of(self.point(i), bins)] += p;
        }
    }

    /// Draws c from the posterior (inverse CDF).
    #[inline]
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        grid_sample(&self.cum, rng)
    }
}

/// Grid point `i` of `n` equally spaced on [0, 1].
#[inline]
pub(crate) fn grid_point(i: usize, n: usize) -> f64 {
    i as f64 / (n - 1) as f64
}

/// Mean and 5 % / 95 % quantiles of the grid posterior `p` with cumulative `cum`.
pub(crate) fn grid_estimate(p: &[f64], cum: &[f64]) -> Estimate {
    let mean = p
        .iter()
        .enumerate()
        .map(|(i, &x)| x * grid_point(i, p.len()))
        .sum();
    Estimate {
        mean,
        q05: grid_quantile(cum, 0.05),
        q95: grid_quantile(cum, 0.95),
    }
}

/// The smallest grid value whose cumulative probability (`cum`) is >= `q`.
pub(crate) fn grid_quantile(cum: &[f64], q: f64) -> f64 {
    let target = q * (1.0 - 1e-12);
    let i = cum.partition_point(|&c| c < target);
    grid_point(i.min(cum.len() - 1), cum.len())
}

/// A grid value drawn from the posterior of cumulative `cum` (inverse CDF).
#[inline]
pub(crate) fn grid_sample<R: Rng + ?Sized>(cum: &[f64], rng: &mut R) -> f64 {
    let u = rng.random::<f64>() * cum[cum.len() - 1];
    let i = cum.partition_point(|&c| c <= u);
    grid_point(i.min(cum.len() - 1), cum.len())
}

/// `cum[i] = p[0] + ... + p[i]`, summed left to right (the grids' inverse-CDF table).
pub(crate) fn cumulate(p: &[f64], cum: &mut [f64]) {
    let mut acc = 0.0;
    for (c, &p) in cum.iter_mut().zip(p) {
        acc += p;
        *c = acc;
    }
}

/// Turns the log weights in `logw` (largest `max_ll`) into probabilities in `p`, by
/// subtracting the largest before exponentiating; `false` (and `p` unchanged) when they are
/// degenerate: all zero, or not finite.
pub(crate) fn normalise_log_weights(logw: &mut [f64], max_ll: f64, p: &mut [f64]) -> bool {
    let mut total = 0.0;
    if max_ll.is_finite() {
        for v in logw.iter_mut() {
            *v = (*v - max_ll).exp();
            total += *v;
        }
    }
    if !(total > 0.0 && total.is_finite()) {
        return false;
    }
    for (p, v) in p.iter_mut().zip(logw.iter()) {
        *p = v / total;
    }
    true
}

/// Which index of a grid `p[i * n_inner + j]` a [`dither_kernel`] moves along.
#[derive(Clone, Copy)]
pub(crate) enum Axis {
    /// `i` (c in both grids).
    Outer,
    /// `j` (theta in the joint grid).
    Inner,
}

/// The grids' dithering kernel along `axis`: of each point's mass 1/3 stays, 1/3 moves
/// `m` cells down and 1/3 `m` cells up, clamped to the ends; `buf` is scratch of `p`'s
/// length. `m = 0`: no move.
pub(crate) fn dither_kernel(
    p: &mut Vec<f64>,
    buf: &mut Vec<f64>,
    n_outer: usize,
    n_inner: usize,
    axis: Axis,
    m: usize,
) {
    if m == 0 {
        return;
    }
    buf.fill(0.0);
    for i in 0..n_outer {
        for j in 0..n_inner {
            let k = i * n_inner + j;
            let (down, up) = match axis {
                Axis::Outer => (
                    i.saturating_sub(m) * n_inner + j,
                    (i + m).min(n_outer - 1) * n_inner + j,
                ),
                Axis::Inner => (
                    i * n_inner + j.saturating_sub(m),
                    i * n_inner + (j + m).min(n_inner - 1),
                ),
            };
            let third = p[k] / 3.0;
            buf[k] += third;
            buf[down] += third;
            buf[up] += third;
        }
    }
    std::mem::swap(p, buf);
}

/// The grids' switch kernel along c: with probability `h` the mass of each theta column is
/// spread uniformly over the c points (the prior on the grid), else it stays; the driver's
/// parameters do not switch with its cooperation. `h = 0`: no change.
pub(crate) fn switch_kernel(p: &mut [f64], n_c: usize, n_t: usize, h: f64) {
    if h <= 0.0 {
        return;
    }
    for j in 0..n_t {
        let column: f64 = (0..n_c).map(|i| p[i * n_t + j]).sum();
        let spread = h * column / n_c as f64;
        for i in 0..n_c {
            let k = i * n_t + j;
            p[k] = (1.0 - h) * p[k] + spread;
        }
    }
}

/// The exact Bayes filter on the joint grid of c (`filter.grid_points`) and the one learned
/// driver parameter (`filter.grid_theta_points` points `u_j = j / (n - 1)` in its prior's
/// unit coordinates; with no learned parameter a single point at the fixed values). The
/// prior is uniform on the grid; each update weights every grid point by the likelihood of
/// the observation after the transition under its own (c, theta) from the same observed
/// scene (log space), then applies the c-dithering kernel of [`GridEstimator`] and, with
/// `driver.theta_move = "dither"`, the same kernel on the theta index (`dither_fraction`
/// in cells); `none` keeps theta static.
#[derive(Clone, Debug)]
pub struct JointGridEstimator {
    n_c: usize,
    n_t: usize,
    c_cells: usize,
    switch_rate: f64,
    t_cells: usize,
    recovery: RecoveryKind,
    thetas: Vec<Theta>,
    dim: Option<usize>,
    /// Probabilities, index `i * n_t + j` for c_i and theta_j.
    p: Vec<f64>,
    buf: Vec<f64>,
    cum: Vec<f64>,
    scene: Scene,
    beside: bool,
    recoveries: u64,
}

impl JointGridEstimator {
    /// The uniform prior on the joint grid, anchored on the first observation. Assumes a
    /// validated configuration (`prior` has at most one learned parameter).
    pub fn new(
        cfg: &FilterSection,
        prior: &DriverPrior,
        first: &MergeObs,
    ) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let (thetas, dim, t_cells) = match prior.dims().first() {
            Some(d) => {
                let n = cfg.grid_theta_points;
                let thetas = (0..n)
                    .map(|j| {
                        let mut th = prior.fixed();
                        th.set(d.index, d.from_unit(j as f64 / (n - 1) as f64));
                        th
                    })
                    .collect();
                let cells = match prior.theta_move() {
                    ThetaMove::Dither => prior.dither_fraction_cells(n),
                    _ => 0,
                };
                (thetas, Some(d.index), cells)
            }
            None => (vec![prior.fixed()], None, 0),
        };
        let (n_c, n_t) = (cfg.grid_points, thetas.len());
        let total = n_c * n_t;
        let mut g = JointGridEstimator {
            n_c,
            n_t,
            c_cells: cfg.dither_cells(),
            switch_rate: cfg.switch_rate,
            t_cells,
            recovery: cfg.recovery,
            thetas,
            dim,
            p: vec![1.0 / total as f64; total],
            buf: vec![0.0; total],
            cum: vec![0.0; total],
            scene: first.scene(),
            beside: first.ego_beside,
            recoveries: 0,
        };
        cumulate(&g.p, &mut g.cum);
        Ok(g)
    }

    /// The grid value of c of index `i`.
    #[inline]
    pub fn c_point(&self, i: usize) -> f64 {
        i as f64 / (self.n_c - 1) as f64
    }

    /// The driver parameters of theta index `j`.
    pub fn theta_point(&self, j: usize) -> Theta {
        self.thetas[j]
    }

    /// The joint probabilities, index `i * n_theta + j`.
    pub fn probabilities(&self) -> &[f64] {
        &self.p
    }

    /// Degenerate updates so far.
    pub fn recoveries(&self) -> u64 {
        self.recoveries
    }

    /// Bayes update with the likelihood of `obs`, then the transition kernels. T is driven
    /// by each grid point's theta whatever the model's driver slot (the model gives the
    /// scene model, the step and the likelihood).
    pub fn update<D: DriverSlot>(&mut self, model: &MergePomdp<D>, jerk: f64, obs: &MergeObs) {
        let (n_c, n_t) = (self.n_c, self.n_t);
        let mut max_ll = f64::NEG_INFINITY;
        for i in 0..n_c {
            for j in 0..n_t {
                let k = i * n_t + j;
                let ll = if self.p[k] > 0.0 {
                    let (theta, sm, c) = (&self.thetas[j], &model.scene_model, self.c_point(i));
                    let next = if self.beside {
                        theta.step_beside(sm, &self.scene, c, jerk, model.dt).0
                    } else {
                        theta.step(sm, &self.scene, c, jerk, model.dt)
                    };
                    self.p[k].ln() + model.trailing_log_likelihood(&next.trailing, obs)
                } else {
                    f64::NEG_INFINITY
                };
                self.buf[k] = ll;
                max_ll = max_ll.max(ll);
            }
        }
        if !normalise_log_weights(&mut self.buf, max_ll, &mut self.p) {
            self.recoveries += 1;
            if self.recovery == RecoveryKind::Reinitialize {
                self.p.fill(1.0 / (n_c * n_t) as f64);
            }
        }
        // c kernel along i, then theta kernel along j.
        dither_kernel(
            &mut self.p,
            &mut self.buf,
            n_c,
            n_t,
            Axis::Outer,
            self.c_cells,
        );
        dither_kernel(
            &mut self.p,
            &mut self.buf,
            n_c,
            n_t,
            Axis::Inner,
            self.t_cells,
        );
        switch_kernel(
            &mut self.p,
            n_c,
            n_t,
            crate::config::switch_probability(self.switch_rate, model.dt),
        );
        self.scene = obs.scene();
        self.beside = obs.ego_beside;
        cumulate(&self.p, &mut self.cum);
    }

    /// The marginal of c on its grid, written into `out`.
    pub fn c_marginal(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.p.chunks(self.n_t).map(|row| row.iter().sum::<f64>()));
    }

    /// The marginal of theta on its grid, written into `out`.
    pub fn theta_marginal(&self, out: &mut Vec<f64>) {
        out.clear();
        out.resize(self.n_t, 0.0);
        for row in self.p.chunks(self.n_t) {
            for (o, &p) in out.iter_mut().zip(row) {
                *o += p;
            }
        }
    }

    fn estimate_on(values: impl Iterator<Item = f64>, probs: &[f64]) -> Estimate {
        let vals: Vec<f64> = values.collect();
        let mean = vals.iter().zip(probs).map(|(v, p)| v * p).sum();
        let quantile = |q: f64| {
            let target = q * (1.0 - 1e-12);
            let mut acc = 0.0;
            for (v, p) in vals.iter().zip(probs) {
                acc += p;
                if acc >= target {
                    return *v;
                }
            }
            *vals.last().expect("a grid has points")
        };
        Estimate {
            mean,
            q05: quantile(0.05),
            q95: quantile(0.95),
        }
    }

    /// Mean and 90 % band of c.
    pub fn estimate(&self) -> Estimate {
        let mut m = Vec::with_capacity(self.n_c);
        self.c_marginal(&mut m);
        Self::estimate_on((0..self.n_c).map(|i| self.c_point(i)), &m)
    }

    /// Mean and 90 % band of the learned driver parameter.
    pub fn driver_estimate(&self) -> Option<DriverEstimate> {
        let d = self.dim?;
        let mut m = Vec::with_capacity(self.n_t);
        self.theta_marginal(&mut m);
        let mut out = [None; N_THETA];
        out[d] = Some(Self::estimate_on(self.thetas.iter().map(|t| t.get(d)), &m));
        Some(out)
    }

    /// Histogram of c on `bins` equal bins of [0, 1] ([`bin_of`]), written into `out`.
    pub fn histogram(&self, bins: usize, out: &mut Vec<f64>) {
        let mut m = Vec::with_capacity(self.n_c);
        self.c_marginal(&mut m);
        out.clear();
        out.resize(bins, 0.0);
        for (i, &p) in m.iter().enumerate() {
            out[bin_of(self.c_point(i), bins)] += p;
        }
    }

    /// Draws (c, theta) from the posterior (inverse CDF).
    #[inline]
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (f64, Theta) {
        let u = rng.random::<f64>() * self.cum[self.cum.len() - 1];
        let k = self.cum.partition_point(|&c| c <= u).min(self.p.len() - 1);
        (self.c_point(k / self.n_t), self.thetas[k % self.n_t])
    }
}

/// The estimator selected by `[filter] kind` and `[driver] learn`, over states with driver
/// slot `D` (`Estimator` is the paper's, over c; `Estimator<Theta>` can learn the driver).
#[derive(Clone, Debug)]
pub enum Estimator<D = Nominal> {
    /// The particle filter (over c, or over (c, theta) with a driver prior).
    Particle(Box<ParticleEstimator<D>>),
    /// The grid filter over c.
    Grid(GridEstimator),
    /// The grid filter over c and one driver parameter.
    JointGrid(JointGridEstimator),
}

impl<D: DriverSlot> Estimator<D> {
    /// The configured estimator of c alone (the paper's), with the uniform prior, anchored
    /// on the first observation; particles carry the model's nominal driver.
    pub fn new<R: Rng + ?Sized>(
        cfg: &FilterSection,
        model: &MergePomdp<D>,
        first: &MergeObs,
        rng: &mut R,
    ) -> Result<Self, ConfigError> {
        Ok(match cfg.kind {
            EstimatorKind::Particle => Estimator::Particle(Box::new(
                ParticleEstimator::with_driver(cfg, first, model.nominal_driver(), rng)?,
            )),
            EstimatorKind::Grid => Estimator::Grid(GridEstimator::new(cfg, first)?),
        })
    }
}

impl Estimator<Theta> {
    /// The configured estimator; with a driver prior (`[driver] learn = true`) over
    /// (c, theta).
    pub fn with_driver<R: Rng + ?Sized>(
        cfg: &FilterSection,
        prior: Option<DriverPrior>,
        model: &MergePomdp<Theta>,
        first: &MergeObs,
        rng: &mut R,
    ) -> Result<Self, ConfigError> {
        Ok(match (cfg.kind, prior) {
            (EstimatorKind::Particle, prior) => {
                let mut p =
                    ParticleEstimator::with_prior(cfg, prior, first, model.nominal_theta, rng)?;
                p.condition_on_steady_start(first, model.scene_model.length);
                Estimator::Particle(Box::new(p))
            }
            (EstimatorKind::Grid, None) => Estimator::Grid(GridEstimator::new(cfg, first)?),
            (EstimatorKind::Grid, Some(p)) => {
                Estimator::JointGrid(JointGridEstimator::new(cfg, &p, first)?)
            }
        })
    }
}

impl<D: DriverSlot> Estimator<D> {
    /// Conditions on having applied `jerk` and then observed `obs`.
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        model: &MergePomdp<D>,
        jerk: f64,
        obs: &MergeObs,
        rng: &mut R,
    ) {
        match self {
            Estimator::Particle(p) => p.update(model, jerk, obs, rng),
            Estimator::Grid(g) => g.update(model, jerk, obs),
            Estimator::JointGrid(g) => g.update(model, jerk, obs),
        }
    }

    /// Mean and 90 % band.
    pub fn estimate(&mut self) -> Estimate {
        match self {
            Estimator::Particle(p) => p.estimate(),
            Estimator::Grid(g) => g.estimate(),
            Estimator::JointGrid(g) => g.estimate(),
        }
    }

    /// Mean and 90 % band of each learned driver parameter (`None` without learning).
    pub fn driver_estimate(&mut self) -> Option<DriverEstimate> {
        match self {
            Estimator::Particle(p) => p.driver_estimate(),
            Estimator::Grid(_) => None,
            Estimator::JointGrid(g) => g.driver_estimate(),
        }
    }

    /// Draws (c, theta) from the current posterior; theta is `None` where the estimator
    /// does not learn it (the caller's nominal driver applies). One draw of the stream for
    /// the particle filter and the grids, as [`Estimator::sample_c`].
    #[inline]
    pub fn sample_driver<R: Rng + ?Sized>(&self, rng: &mut R) -> (f64, Option<Theta>) {
        match self {
            Estimator::Particle(p) => {
                let s = p.belief.sample(rng);
                let learned = p.filter.hook().prior.is_some();
                (
                    s.c,
                    if learned {
                        s.driver.theta().copied()
                    } else {
                        None
                    },
                )
            }
            Estimator::Grid(g) => (g.sample(rng), None),
            Estimator::JointGrid(g) => {
                let (c, th) = g.sample(rng);
                (c, Some(th))
            }
        }
    }

    /// Draws a value of c from the current posterior.
    #[inline]
    pub fn sample_c<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self {
            Estimator::Particle(p) => p.belief.sample(rng).c,
            Estimator::Grid(g) => g.sample(rng),
            Estimator::JointGrid(g) => g.sample(rng).0,
        }
    }

    /// Degenerate-weight recoveries so far.
    pub fn recoveries(&self) -> u64 {
        match self {
            Estimator::Particle(p) => p.stats().recoveries,
            Estimator::Grid(g) => g.recoveries(),
            Estimator::JointGrid(g) => g.recoveries(),
        }
    }
}
