//! The trailing driver's parameters that the estimator can learn jointly with c
//! ([`Theta`]), their prior ([`DriverPrior`], from `[driver]`) and the move step that keeps a
//! particle cloud of them diverse after resampling (docs/model.md section 4.6).
//!
//! - [`Theta`]: T's desired speed, time headway, maximum acceleration and comfortable
//!   deceleration (the IDM parameters that shape T's reaction; `s0`, `delta` and `b_max`
//!   stay those of `scenario.trailing.idm`) and the yield reaction's onset time and strength
//!   ([`traffic::cidm::YieldShape`]). [`Theta::nominal`] is the paper's driver:
//!   `scenario.trailing.idm` and C-IDM (infinite onset and strength); a state with it
//!   steps exactly as before the parameters were learnable.
//! - [`DriverSlot`]: what a state of the merge POMDP carries of T's driver, as a type:
//!   [`Nominal`] (nothing, zero-sized; the paper's model, T driven by the scene model's
//!   nominal driver) or [`Theta`] (T driven by the state's own parameters).
//! - [`DriverPrior`]: each learned parameter (prior `min < max`) is drawn uniformly or
//!   log-uniformly on its range; a parameter with `min == max` is fixed there. Moves work
//!   in *unit coordinates* `u in [0, 1]` (the prior's CDF: linear, or linear in `ln`), where
//!   the prior is uniform.
//! - Moves ([`ThetaMove`]): Liu and West's shrinkage kernel
//!   `x <- a x + (1 - a) m + h s z`, `z ~ N(0, 1)`, `a = (3 delta - 1) / (2 delta)`,
//!   `h^2 = 1 - a^2`, `m` and `s^2` the cloud's weighted mean and variance, in the probit
//!   coordinate `x = Phi^-1(u)` where the prior is exactly `N(0, 1)`: the kernel keeps the
//!   cloud's mean and variance in expectation and leaves a Gaussian cloud Gaussian, so the
//!   posterior of a parameter the data say nothing about does not drift (in `u` itself a
//!   Gaussian kernel must be folded at the ends, which narrows a uniform cloud step by
//!   step). `dither` is the grid filter's kernel `u <- clamp(u + U{-d, 0, +d}, 0, 1)`.
//!
//! ```
//! use merge_planner::config::DriverSection;
//! use merge_planner::driver::{DriverPrior, Theta};
//! use rand::SeedableRng;
//! use traffic::idm::IdmParams;
//!
//! let nominal = IdmParams::default();
//! let section = DriverSection { learn: true, ..DriverSection::default() };
//! let prior = DriverPrior::new(&section, &nominal).unwrap();
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
//! let th = prior.sample(&mut rng);
//! assert!((0.5..=2.5).contains(&th.time_headway));
//! assert_eq!(th.onset_time, f64::INFINITY); // C-IDM: no onset gate
//! assert_eq!(Theta::nominal(&nominal).idm(&nominal), nominal);
//! ```

use crate::config::{DriverSection, ParamPrior, PriorShape, ThetaMove, YieldModelKind};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use traffic::cidm::YieldShape;
use traffic::idm::IdmParams;
use traffic::scene::{Scene, SceneModel};

/// Number of driver parameters in [`Theta`].
pub const N_THETA: usize = DRIVER_PARAMS;

/// Number of driver parameters a [`DriverPoint`] holds.
pub const DRIVER_PARAMS: usize = 6;

/// The trailing driver's parameter names, in the order of [`DriverPoint`]'s arrays (the
/// column prefixes of `estimates.csv` and `trace.csv`).
pub const DRIVER_PARAM_NAMES: [&str; DRIVER_PARAMS] = [
    "v0",
    "time_headway",
    "a_max",
    "b_comf",
    "onset_time",
    "strength",
];

/// The estimates of the trailing driver's parameters at one step and their true values:
/// per parameter (order of [`DRIVER_PARAM_NAMES`]) posterior mean, 5 % and 95 % quantile
/// (NaN where the parameter is not learned) and the truth (NaN where the world does not know
/// it, e.g. C-IDM's infinite onset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriverPoint {
    /// Posterior means.
    pub mean: [f64; DRIVER_PARAMS],
    /// 5 % quantiles.
    pub q05: [f64; DRIVER_PARAMS],
    /// 95 % quantiles.
    pub q95: [f64; DRIVER_PARAMS],
    /// True values.
    pub truth: [f64; DRIVER_PARAMS],
}

impl Default for DriverPoint {
    fn default() -> Self {
        DriverPoint {
            mean: [f64::NAN; DRIVER_PARAMS],
            q05: [f64::NAN; DRIVER_PARAMS],
            q95: [f64::NAN; DRIVER_PARAMS],
            truth: [f64::NAN; DRIVER_PARAMS],
        }
    }
}

/// The trailing driver's learnable parameters (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Theta {
    /// Desired speed v0, m/s.
    pub v0: f64,
    /// Desired time headway, s.
    pub time_headway: f64,
    /// Maximum acceleration, m/s^2.
    pub a_max: f64,
    /// Comfortable deceleration, m/s^2.
    pub b_comf: f64,
    /// Largest gap to the ego's projection at which T reacts, m (infinite: C-IDM).
    pub onset_time: f64,
    /// Bound on the yielding deceleration, multiple of `b_comf` (infinite: C-IDM).
    pub strength: f64,
}

impl Default for Theta {
    /// The nominal driver of the default scenario.
    fn default() -> Self {
        Theta::nominal(&IdmParams::default())
    }
}

impl Theta {
    /// The parameter names, in index order (also the `[driver]` keys and the column
    /// prefixes of `trace.csv` and `estimates.csv`).
    pub const NAMES: [&'static str; N_THETA] = DRIVER_PARAM_NAMES;

    /// The paper's driver: the IDM parameters of `idm`, C-IDM's yield reaction.
    pub fn nominal(idm: &IdmParams) -> Self {
        Theta {
            v0: idm.v0,
            time_headway: idm.time_headway,
            a_max: idm.a_max,
            b_comf: idm.b_comf,
            onset_time: f64::INFINITY,
            strength: f64::INFINITY,
        }
    }

    /// The parameter of index `i` (the order of [`Theta::NAMES`]).
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        match i {
            0 => self.v0,
            1 => self.time_headway,
            2 => self.a_max,
            3 => self.b_comf,
            4 => self.onset_time,
            _ => self.strength,
        }
    }

    /// Sets the parameter of index `i`.
    #[inline]
    pub fn set(&mut self, i: usize, v: f64) {
        match i {
            0 => self.v0 = v,
            1 => self.time_headway = v,
            2 => self.a_max = v,
            3 => self.b_comf = v,
            4 => self.onset_time = v,
            _ => self.strength = v,
        }
    }

    /// T's IDM: these four parameters, the others (`s0`, `b_max`, `delta`) from `base`.
    #[inline(always)]
    pub fn idm(&self, base: &IdmParams) -> IdmParams {
        IdmParams {
            v0: self.v0,
            time_headway: self.time_headway,
            a_max: self.a_max,
            b_comf: self.b_comf,
            ..*base
        }
    }

    /// The yield reaction.
    #[inline(always)]
    pub fn shape(&self) -> YieldShape {
        YieldShape {
            onset_time: self.onset_time,
            strength: self.strength,
        }
    }
}

/// What of the trailing driver a state of the merge POMDP carries
/// ([`crate::model::MergeState`]'s `driver`), and how T is stepped with it: the paper's
/// model carries nothing ([`Nominal`], zero-sized, T driven by the scene model's nominal
/// driver), the joint model carries each state's own parameters ([`Theta`]). The choice is
/// a type, so the paper's states keep their size (80 bytes) and its transition its
/// arithmetic, and no state asks at run time which driver it has.
///
/// ```
/// use merge_planner::driver::{DriverSlot, Nominal, Theta};
/// use traffic::config::ScenarioConfig;
/// use traffic::scene::SceneModel;
///
/// let m = SceneModel::from_config(&ScenarioConfig::default()).unwrap();
/// let nominal = Theta::nominal(&m.trailing_idm);
/// let lon = |s: f64| traffic::vehicle::Lon { s, v: 25.0, a: 0.0 };
/// // E on the ramp behind T, L 60 m ahead of T.
/// let sc = traffic::scene::Scene { ego: lon(-80.0), trailing: lon(-45.0), lead: lon(15.0) };
/// // The nominal parameters step T as the scene model's own driver does.
/// assert_eq!(Nominal.step(&m, &sc, 1.0, 0.3, 0.2), nominal.step(&m, &sc, 1.0, 0.3, 0.2));
/// // A slot without parameters keeps nothing and takes no room.
/// assert_eq!(Nominal::from_theta(nominal).theta(), None);
/// assert_eq!(std::mem::size_of::<Nominal>(), 0);
/// let soft = Theta { time_headway: 0.8, ..nominal };
/// assert_eq!(Theta::from_theta(soft).theta(), Some(&soft));
/// assert_ne!(soft.step(&m, &sc, 1.0, 0.3, 0.2), Nominal.step(&m, &sc, 1.0, 0.3, 0.2));
/// ```
pub trait DriverSlot: Copy + std::fmt::Debug + PartialEq + Default + Send + Sync + 'static {
    /// Whether the slot carries parameters of its own (else the nominal driver applies).
    const CARRIES_THETA: bool;

    /// The slot of a state whose driver is `theta`; a slot without parameters ignores it
    /// (its states are driven by the nominal driver).
    fn from_theta(theta: Theta) -> Self;

    /// The slot's own parameters (`None` without: T drives by the nominal driver).
    fn theta(&self) -> Option<&Theta>;

    /// The slot's own parameters, to change them (`None` without parameters).
    fn theta_mut(&mut self) -> Option<&mut Theta>;

    /// One deterministic step of `sc` under the ego's `jerk` with T of cooperation `c`
    /// driven by this slot's driver.
    fn step(&self, model: &SceneModel, sc: &Scene, c: f64, jerk: f64, dt: f64) -> Scene;

    /// [`DriverSlot::step`] of a scene whose ego is still beside T on an acceleration lane
    /// ([`SceneModel::step_beside`]), and whether it still is after the step.
    fn step_beside(
        &self,
        model: &SceneModel,
        sc: &Scene,
        c: f64,
        jerk: f64,
        dt: f64,
    ) -> (Scene, bool);
}

/// The paper's driver slot: no parameters, T driven by [`SceneModel::step`] (the scene
/// model's nominal driver, C-IDM).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Nominal;

impl DriverSlot for Nominal {
    const CARRIES_THETA: bool = false;

    #[inline(always)]
    fn from_theta(_theta: Theta) -> Self {
        Nominal
    }

    #[inline(always)]
    fn theta(&self) -> Option<&Theta> {
        None
    }

    #[inline(always)]
    fn theta_mut(&mut self) -> Option<&mut Theta> {
        None
    }

    #[inline(always)]
    fn step(&self, model: &SceneModel, sc: &Scene, c: f64, jerk: f64, dt: f64) -> Scene {
        model.step(sc, c, jerk, dt)
    }

    #[inline]
    fn step_beside(
        &self,
        model: &SceneModel,
        sc: &Scene,
        c: f64,
        jerk: f64,
        dt: f64,
    ) -> (Scene, bool) {
        let idm = model.trailing_idm;
        model.step_beside(sc, c, &idm, &YieldShape::CIDM, jerk, dt)
    }
}

/// The joint model's driver slot: T driven by these parameters
/// ([`SceneModel::step_with`]; with [`Theta::nominal`] the same numbers as [`Nominal`]).
impl DriverSlot for Theta {
    const CARRIES_THETA: bool = true;

    #[inline(always)]
    fn from_theta(theta: Theta) -> Self {
        theta
    }

    #[inline(always)]
    fn theta(&self) -> Option<&Theta> {
        Some(self)
    }

    #[inline(always)]
    fn theta_mut(&mut self) -> Option<&mut Theta> {
        Some(self)
    }

    #[inline(always)]
    fn step(&self, model: &SceneModel, sc: &Scene, c: f64, jerk: f64, dt: f64) -> Scene {
        let idm = self.idm(&model.trailing_idm);
        model.step_with(sc, c, &idm, &self.shape(), jerk, dt)
    }

    #[inline]
    fn step_beside(
        &self,
        model: &SceneModel,
        sc: &Scene,
        c: f64,
        jerk: f64,
        dt: f64,
    ) -> (Scene, bool) {
        let idm = self.idm(&model.trailing_idm);
        model.step_beside(sc, c, &idm, &self.shape(), jerk, dt)
    }
}

/// One learned parameter: its index in [`Theta`] and its prior.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LearnedDim {
    /// Index in [`Theta`].
    pub index: usize,
    /// The prior.
    pub prior: ParamPrior,
}

impl LearnedDim {
    /// The prior's coordinate of a value: itself or its log.
    #[inline]
    fn warp(&self, x: f64) -> f64 {
        match self.prior.shape {
            PriorShape::Uniform => x,
            PriorShape::LogUniform => x.ln(),
        }
    }

    /// Unit coordinate `u in [0, 1]` of a value (the prior's CDF).
    #[inline]
    pub fn to_unit(&self, x: f64) -> f64 {
        let (lo, hi) = (self.warp(self.prior.min), self.warp(self.prior.max));
        ((self.warp(x) - lo) / (hi - lo)).clamp(0.0, 1.0)
    }

    /// The value of unit coordinate `u`; the ends map exactly to `min` and `max`.
    #[inline]
    pub fn from_unit(&self, u: f64) -> f64 {
        if u <= 0.0 {
            return self.prior.min;
        }
        if u >= 1.0 {
            return self.prior.max;
        }
        let (lo, hi) = (self.warp(self.prior.min), self.warp(self.prior.max));
        let w = lo + u * (hi - lo);
        match self.prior.shape {
            PriorShape::Uniform => w,
            PriorShape::LogUniform => w.exp(),
        }
    }
}

/// The prior over [`Theta`] and the move step (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct DriverPrior {
    fixed: Theta,
    dims: Vec<LearnedDim>,
    theta_move: ThetaMove,
    shrink: f64,
    spread: f64,
    dither: f64,
    steady_start_std: f64,
    base: IdmParams,
    // Scratch: per learned dimension, the cloud's mean and standard deviation.
    moments: Vec<(f64, f64)>,
}

impl DriverPrior {
    /// The prior of `section` around T's nominal `idm`; `None` when `section.learn` is off
    /// (the filter then uses [`Theta::nominal`] and draws nothing). Assumes a validated
    /// section.
    pub fn new(section: &DriverSection, idm: &IdmParams) -> Option<Self> {
        if !section.learn {
            return None;
        }
        let shaped = section.yield_model == YieldModelKind::Shaped;
        let mut fixed = Theta::nominal(idm);
        let mut dims = Vec::new();
        for (i, (_, p)) in section.priors().into_iter().enumerate() {
            if i >= 4 && !shaped {
                continue; // C-IDM: onset and strength stay infinite
            }
            fixed.set(i, p.min);
            if !p.is_fixed() {
                dims.push(LearnedDim { index: i, prior: p });
            }
        }
        let delta = section.liu_west_delta;
        let a = (3.0 * delta - 1.0) / (2.0 * delta);
        Some(DriverPrior {
            fixed,
            moments: vec![(0.0, 0.0); dims.len()],
            dims,
            theta_move: section.theta_move,
            shrink: a,
            spread: (1.0 - a * a).max(0.0).sqrt(),
            dither: section.dither_fraction,
            steady_start_std: section.steady_start_std,
            base: *idm,
        })
    }

    /// The weight of the assumption that T was in steady following before the trial
    /// (`[driver] steady_start_std`): the normal density (unnormalised, 1 at zero) of the
    /// IDM acceleration that driver `theta` has at speed `v` behind a leader at bumper gap
    /// `gap` with speed `v_lead`; 1 when the assumption is off or there is no leader ahead.
    ///
    /// ```
    /// use merge_planner::config::DriverSection;
    /// use merge_planner::driver::{DriverPrior, Theta};
    /// use traffic::idm::IdmParams;
    /// let idm = IdmParams::default();
    /// let prior = DriverPrior::new(&DriverSection { learn: true, ..Default::default() }, &idm).unwrap();
    /// // The nominal driver at 25 m/s sits still at its own equilibrium gap ...
    /// let gap = idm.equilibrium_gap(25.0).unwrap();
    /// let nominal = Theta::nominal(&idm);
    /// assert!((prior.steady_weight(&nominal, 25.0, Some(gap), 25.0) - 1.0).abs() < 1e-9);
    /// // ... while a driver with twice the headway would brake hard there.
    /// let long = Theta { time_headway: 3.0, ..nominal };
    /// assert!(prior.steady_weight(&long, 25.0, Some(gap), 25.0) < 1e-6);
    /// ```
    pub fn steady_weight(&self, theta: &Theta, v: f64, gap: Option<f64>, v_lead: f64) -> f64 {
        match gap {
            Some(gap) if self.steady_start_std > 0.0 => {
                let a = theta
                    .idm(&self.base)
                    .accel(v, Some(traffic::idm::Leader { gap, v: v_lead }));
                let z = a / self.steady_start_std;
                (-0.5 * z * z).exp()
            }
            _ => 1.0,
        }
    }

    /// The learned parameters (prior `min < max`), in index order.
    pub fn dims(&self) -> &[LearnedDim] {
        &self.dims
    }

    /// The values of the parameters that are not learned (the learned ones hold their
    /// prior's `min` here).
    pub fn fixed(&self) -> Theta {
        self.fixed
    }

    /// The move step.
    pub fn theta_move(&self) -> ThetaMove {
        self.theta_move
    }

    /// The dithering step in cells of a grid of `points` points on [0, 1].
    pub fn dither_fraction_cells(&self, points: usize) -> usize {
        (self.dither * (points - 1) as f64).round() as usize
    }

    /// A draw from the prior: one uniform number per learned parameter, in index order.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Theta {
        let mut th = self.fixed;
        for d in &self.dims {
            let u = rng.random::<f64>();
            th.set(d.index, d.from_unit(u));
        }
        th
    }

    /// The move step on a weighted particle cloud: `theta(p)` gives a particle's
    /// parameters, `weights` are the normalised weights. Liu and West first computes the
    /// cloud's weighted moments in unit coordinates, then moves every particle (one normal
    /// number per learned parameter and particle); dither draws one `U{-1, 0, 1}` per
    /// learned parameter and particle. Draws nothing with `none` or no learned parameter.
    pub fn apply_move<P, F, R>(
        &mut self,
        particles: &mut [P],
        weights: &[f64],
        theta: F,
        rng: &mut R,
    ) where
        F: Fn(&mut P) -> &mut Theta,
        R: Rng + ?Sized,
    {
        if self.dims.is_empty() {
            return;
        }
        match self.theta_move {
            ThetaMove::None => {}
            ThetaMove::Dither => {
                let d = self.dither;
                for p in particles.iter_mut() {
                    let th = theta(p);
                    for dim in &self.dims {
                        let u = dim.to_unit(th.get(dim.index));
                        let moved = match rng.random_range(0..3u32) {
                            0 => u - d,
                            1 => u,
                            _ => u + d,
                        };
                        th.set(dim.index, dim.from_unit(moved.clamp(0.0, 1.0)));
                    }
                }
            }
            ThetaMove::LiuWest => {
                for (k, dim) in self.dims.iter().enumerate() {
                    let (mut m, mut m2) = (0.0, 0.0);
                    for (p, &w) in particles.iter_mut().zip(weights) {
                        let x = probit(dim.to_unit(theta(p).get(dim.index)));
                        m += w * x;
                        m2 += w * x * x;
                    }
                    self.moments[k] = (m, (m2 - m * m).max(0.0).sqrt());
                }
                let (a, h) = (self.shrink, self.spread);
                for p in particles.iter_mut() {
                    let th = theta(p);
                    for (dim, &(m, sd)) in self.dims.iter().zip(&self.moments) {
                        let x = probit(dim.to_unit(th.get(dim.index)));
                        let z: f64 = StandardNormal.sample(rng);
                        let moved = a * x + (1.0 - a) * m + h * sd * z;
                        th.set(dim.index, dim.from_unit(normal_cdf(moved)));
                    }
                }
            }
        }
    }
}

/// Unit coordinates closer than this to 0 or 1 are moved in from the ends before the probit
/// transform (whose ends are infinite).
const UNIT_EDGE: f64 = 1e-12;

/// The standard normal quantile `Phi^-1(u)`, `u` clamped into `[1e-12, 1 - 1e-12]`: the
/// coordinate in which the prior is exactly `N(0, 1)`, so that Liu and West's Gaussian
/// kernel leaves an uninformed parameter's prior unchanged.
#[inline]
pub fn probit(u: f64) -> f64 {
    let u = u.clamp(UNIT_EDGE, 1.0 - UNIT_EDGE);
    -std::f64::consts::SQRT_2 * statrs::function::erf::erfc_inv(2.0 * u)
}

/// The standard normal CDF `Phi(x)`.
#[inline]
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * statrs::function::erf::erfc(-x / std::f64::consts::SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn learned() -> DriverSection {
        DriverSection {
            learn: true,
            ..DriverSection::default()
        }
    }

    #[test]
    fn unit_coordinates_round_trip_and_hit_the_ends() {
        let p = DriverPrior::new(&learned(), &IdmParams::default()).unwrap();
        assert_eq!(p.dims().len(), 4);
        for d in p.dims() {
            assert_eq!(d.from_unit(0.0), d.prior.min);
            assert_eq!(d.from_unit(1.0), d.prior.max);
            for k in 1..10 {
                let u = k as f64 / 10.0;
                assert!((d.to_unit(d.from_unit(u)) - u).abs() < 1e-12);
            }
            // Log-uniform: the geometric mean sits at u = 1/2.
            let g = (d.prior.min * d.prior.max).sqrt();
            assert!((d.to_unit(g) - 0.5).abs() < 1e-12);
        }
        // Probit against tabulated normal quantiles.
        assert!((probit(0.975) - 1.959_963_984_540_054).abs() < 1e-9);
        assert!((probit(0.5)).abs() < 1e-12);
        assert!((normal_cdf(1.959_963_984_540_054) - 0.975).abs() < 1e-10);
        assert!(probit(0.0).is_finite() && probit(1.0).is_finite());
    }

    #[test]
    fn fixed_parameters_and_yield_model() {
        let mut s = learned();
        s.a_max.max = s.a_max.min; // fixed at 0.8
        let p = DriverPrior::new(&s, &IdmParams::default()).unwrap();
        assert_eq!(
            p.dims().iter().map(|d| d.index).collect::<Vec<_>>(),
            [0, 1, 3]
        );
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let th = p.sample(&mut rng);
        assert_eq!(th.a_max, 0.8);
        assert_eq!(th.shape(), YieldShape::CIDM);
        s.yield_model = YieldModelKind::Shaped;
        let p = DriverPrior::new(&s, &IdmParams::default()).unwrap();
        // The onset is learned, the strength fixed at 1 by default.
        assert_eq!(p.dims().len(), 4);
        assert_eq!(p.dims()[3].index, 4);
        let th = p.sample(&mut rng);
        assert!((0.0..=8.0).contains(&th.onset_time) && th.strength == 1.0);
        assert!(DriverPrior::new(&DriverSection::default(), &IdmParams::default()).is_none());
    }

    /// With no data the Liu-West kernel keeps the cloud's distribution: in the probit
    /// coordinate the prior is N(0, 1), and each move changes the cloud's mean by a normal
    /// of variance h^2 / K (h^2 = 1 - a^2 = 0.0203 at delta = 0.98), a random walk. With
    /// K = 20000 particles and 100 moves the mean's standard deviation is
    /// sqrt(100 h^2 / K) + 1 / sqrt(K) (the initial draw) = 0.0171; the test allows 4 of
    /// them, and the standard deviation within 0.05 of 1 (its sampling error is 0.005).
    #[test]
    fn liu_west_does_not_drift_without_data() {
        let mut p = DriverPrior::new(&learned(), &IdmParams::default()).unwrap();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let n = 20_000;
        let mut cloud: Vec<Theta> = (0..n).map(|_| p.sample(&mut rng)).collect();
        let w = vec![1.0 / n as f64; n];
        let steps = 100;
        for _ in 0..steps {
            p.apply_move(&mut cloud, &w, |t| t, &mut rng);
        }
        let h2 = 1.0 - p.shrink * p.shrink;
        let tol = 4.0 * ((steps as f64 * h2 / n as f64).sqrt() + (n as f64).sqrt().recip());
        for d in p.dims().to_vec() {
            let xs: Vec<f64> = cloud
                .iter()
                .map(|t| probit(d.to_unit(t.get(d.index))))
                .collect();
            let m = xs.iter().sum::<f64>() / n as f64;
            let sd = (xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64).sqrt();
            assert!(
                m.abs() < tol,
                "{}: mean {m} (tolerance {tol})",
                Theta::NAMES[d.index]
            );
            assert!(
                (sd - 1.0).abs() < 0.05,
                "{}: sd {sd}",
                Theta::NAMES[d.index]
            );
        }
    }
}
