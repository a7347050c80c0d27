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
//! Both report the posterior mean and the 5 % / 95 % quantiles ([`Estimate`]), and both
//! serve planners root values of c ([`Estimator::sample_c`]). No allocation per update once
//! constructed (quantile buffers are reused).
//!
//! ```
//! use mergeplan::config::Config;
//! use mergeplan::estimator::Estimator;
//! use mergeplan::model::{MergeObs, MergePomdp};
//! use rand::SeedableRng;
//!
//! let cfg = Config::default();
//! let model = MergePomdp::for_filter(&cfg).unwrap();
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
//! let obs = MergeObs::exact(&model.initial_scene);
//! let mut est = Estimator::new(&cfg.filter, &model, &obs, &mut rng).unwrap();
//! let e = est.estimate();
//! assert!((e.mean - 0.5).abs() < 0.1); // uniform prior
//! ```

use crate::config::{ConfigError, EstimatorKind, FilterSection, RecoveryKind};
use crate::model::{MergeObs, MergePomdp, MergeState};
use pomdp::particle::{BootstrapFilter, FilterConfig, ParticleBelief, PostProcess, Recovery};
use pomdp::{Belief, Updater};
use rand::{Rng, RngExt};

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
/// observation, then dither c.
#[derive(Clone, Copy, Debug)]
pub struct DitherHook {
    /// Dithering step d.
    pub step: f64,
}

impl PostProcess<MergePomdp> for DitherHook {
    fn post_process<R: Rng + ?Sized>(
        &mut self,
        _model: &MergePomdp,
        belief: &mut ParticleBelief<MergeState>,
        _action: &f64,
        obs: &MergeObs,
        rng: &mut R,
    ) {
        let scene = obs.scene();
        for p in belief.particles_mut() {
            p.scene = scene;
            p.c = dither(p.c, self.step, rng);
        }
    }
}

/// The particle filter of Algorithm 1 (see the module documentation).
#[derive(Clone, Debug)]
pub struct ParticleEstimator {
    filter: BootstrapFilter<MergeState, DitherHook>,
    belief: ParticleBelief<MergeState>,
    scratch: Vec<(f64, f64)>,
}

impl ParticleEstimator {
    /// K particles with c ~ U(0, 1) anchored on the first observation.
    pub fn new<R: Rng + ?Sized>(
        cfg: &FilterSection,
        first: &MergeObs,
        rng: &mut R,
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
        let filter = BootstrapFilter::with_post_process(fc, DitherHook { step: cfg.dither })
            .map_err(|e| {
                ConfigError::OutOfRange(bounds::RangeError::new(
                    "filter",
                    e,
                    "a valid particle filter",
                ))
            })?;
        let scene = first.scene();
        let particles = (0..cfg.particles)
            .map(|_| MergeState {
                scene,
                c: rng.random::<f64>(),
            })
            .collect();
        let belief = ParticleBelief::new(particles).expect("particles >= 1 is validated");
        Ok(ParticleEstimator {
            filter,
            belief,
            scratch: Vec::with_capacity(cfg.particles),
        })
    }

    /// Conditions on having applied `jerk` and then observed `obs`.
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        model: &MergePomdp,
        jerk: f64,
        obs: &MergeObs,
        rng: &mut R,
    ) {
        self.filter.update(model, &mut self.belief, &jerk, obs, rng);
    }

    /// Mean and 5 % / 95 % quantiles of c.
    pub fn estimate(&mut self) -> Estimate {
        let mean = self.belief.mean(|s| s.c);
        let q05 = self.belief.quantile_with(|s| s.c, 0.05, &mut self.scratch);
        let q95 = self.belief.quantile_with(|s| s.c, 0.95, &mut self.scratch);
        Estimate { mean, q05, q95 }
    }

    /// The particle belief (all particles share the last observed scene).
    pub fn belief(&self) -> &ParticleBelief<MergeState> {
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
    recovery: RecoveryKind,
    /// Normalised probabilities of the grid points.
    p: Vec<f64>,
    /// Scratch: log-likelihoods, then the dithered mass.
    buf: Vec<f64>,
    /// Cumulative probabilities (for quantiles and sampling).
    cum: Vec<f64>,
    scene: traffic::scene::Scene,
    recoveries: u64,
}

impl GridEstimator {
    /// The uniform prior on `grid_points` points, anchored on the first observation.
    pub fn new(cfg: &FilterSection, first: &MergeObs) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let n = cfg.grid_points;
        let mut g = GridEstimator {
            dither_cells: cfg.dither_cells(),
            recovery: cfg.recovery,
            p: vec![1.0 / n as f64; n],
            buf: vec![0.0; n],
            cum: vec![0.0; n],
            scene: first.scene(),
            recoveries: 0,
        };
        g.rebuild_cum();
        Ok(g)
    }

    /// The grid value of point `i`.
    #[inline]
    pub fn point(&self, i: usize) -> f64 {
        i as f64 / (self.p.len() - 1) as f64
    }

    /// The posterior probabilities of the grid points.
    pub fn probabilities(&self) -> &[f64] {
        &self.p
    }

    /// Degenerate updates (all likelihoods zero or not finite) so far.
    pub fn recoveries(&self) -> u64 {
        self.recoveries
    }

    fn rebuild_cum(&mut self) {
        let mut acc = 0.0;
        for (c, &p) in self.cum.iter_mut().zip(&self.p) {
            acc += p;
            *c = acc;
        }
    }

    /// Bayes update with the likelihood of `obs`, then the dithering transition.
    pub fn update(&mut self, model: &MergePomdp, jerk: f64, obs: &MergeObs) {
        let n = self.p.len();
        let mut max_ll = f64::NEG_INFINITY;
        for i in 0..n {
            let s = MergeState {
                scene: self.scene,
                c: self.point(i),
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
        let mut total = 0.0;
        if max_ll.is_finite() {
            for v in self.buf.iter_mut() {
                *v = (*v - max_ll).exp();
                total += *v;
            }
        }
        if total > 0.0 && total.is_finite() {
            for (p, v) in self.p.iter_mut().zip(&self.buf) {
                *p = v / total;
            }
        } else {
            self.recoveries += 1;
            if self.recovery == RecoveryKind::Reinitialize {
                self.p.fill(1.0 / n as f64);
            }
        }
        // Dithering kernel: 1/3 stays, 1/3 to i - m, 1/3 to i + m, clamped to the ends.
        let m = self.dither_cells;
        if m > 0 {
            self.buf.fill(0.0);
            for i in 0..n {
                let third = self.p[i] / 3.0;
                self.buf[i] += third;
                self.buf[i.saturating_sub(m)] += third;
                self.buf[(i + m).min(n - 1)] += third;
            }
            std::mem::swap(&mut self.p, &mut self.buf);
        }
        self.scene = obs.scene();
        self.rebuild_cum();
    }

    /// Mean and 5 % / 95 % quantiles (smallest grid value with cumulative >= q).
    pub fn estimate(&self) -> Estimate {
        let mean = self
            .p
            .iter()
            .enumerate()
            .map(|(i, &p)| p * self.point(i))
            .sum();
        Estimate {
            mean,
            q05: self.quantile(0.05),
            q95: self.quantile(0.95),
        }
    }

    /// The `q`-quantile: the smallest grid value whose cumulative probability is >= q.
    pub fn quantile(&self, q: f64) -> f64 {
        let target = q * (1.0 - 1e-12);
        let i = self.cum.partition_point(|&c| c < target);
        self.point(i.min(self.p.len() - 1))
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
        let u = rng.random::<f64>() * self.cum[self.cum.len() - 1];
        let i = self.cum.partition_point(|&c| c <= u);
        self.point(i.min(self.p.len() - 1))
    }
}

/// The estimator selected by `[filter] kind`.
#[derive(Clone, Debug)]
pub enum Estimator {
    /// The particle filter.
    Particle(ParticleEstimator),
    /// The grid filter.
    Grid(GridEstimator),
}

impl Estimator {
    /// The configured estimator, with the uniform prior, anchored on the first observation.
    pub fn new<R: Rng + ?Sized>(
        cfg: &FilterSection,
        _model: &MergePomdp,
        first: &MergeObs,
        rng: &mut R,
    ) -> Result<Self, ConfigError> {
        Ok(match cfg.kind {
            EstimatorKind::Particle => {
                Estimator::Particle(ParticleEstimator::new(cfg, first, rng)?)
            }
            EstimatorKind::Grid => Estimator::Grid(GridEstimator::new(cfg, first)?),
        })
    }

    /// Conditions on having applied `jerk` and then observed `obs`.
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        model: &MergePomdp,
        jerk: f64,
        obs: &MergeObs,
        rng: &mut R,
    ) {
        match self {
            Estimator::Particle(p) => p.update(model, jerk, obs, rng),
            Estimator::Grid(g) => g.update(model, jerk, obs),
        }
    }

    /// Mean and 90 % band.
    pub fn estimate(&mut self) -> Estimate {
        match self {
            Estimator::Particle(p) => p.estimate(),
            Estimator::Grid(g) => g.estimate(),
        }
    }

    /// Draws a value of c from the current posterior.
    #[inline]
    pub fn sample_c<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self {
            Estimator::Particle(p) => p.belief.sample(rng).c,
            Estimator::Grid(g) => g.sample(rng),
        }
    }

    /// Degenerate-weight recoveries so far.
    pub fn recoveries(&self) -> u64 {
        match self {
            Estimator::Particle(p) => p.stats().recoveries,
            Estimator::Grid(g) => g.recoveries(),
        }
    }
}
