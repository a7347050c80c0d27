//! The merge POMDP as the toolkit's generative model ([`pomdp::Pomdp`]) and observation model
//! ([`pomdp::ObservationModel`]): [`MergePomdp`] over states [`MergeState`] (the three
//! vehicles, the cooperation level `c`, T's driver slot: the paper's [`Nominal`] or the joint
//! model's [`Theta`], a [`DriverSlot`]) and observations [`MergeObs`].
//!
//! Entry points: [`MergePomdp::for_planner`] builds the planner's instance (its reward uses
//! `d_safety + planner.safety_margin`), [`MergePomdp::for_filter`] the estimator's;
//! [`MergePomdp::nominal_state`], [`MergePomdp::transition`] (the deterministic step, on
//! [`traffic::scene::SceneModel`]), [`MergePomdp::observe`] and
//! [`MergePomdp::trailing_likelihood`] are what the estimators and the strategies call;
//! [`TrailingBound`] bounds T's reach for the planner's lazy leaf rollouts.
//!
//! The model itself (state, actions, transition, the acceleration lane, reward, terminal
//! states, observations and likelihood) and every deviation from the paper are written out
//! once, in `docs/model.md` section 3 (the paper's section III); the joint driver model is its
//! section 4.6.
//!
//! ```
//! use merge_planner::config::AgentConfig;
//! use merge_planner::model::{MergePomdp, MergeState};
//! use pomdp::Pomdp;
//! use rand::SeedableRng;
//!
//! let cfg = AgentConfig::default();
//! let m = MergePomdp::for_planner(&cfg).unwrap();
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
//! let s = MergeState { c: 1.0, ..m.nominal_state() };
//! let step = m.step(&s, &0.3, &mut rng);
//! assert_eq!(step.state.scene.ego.a, 0.3 * 0.2);
//! assert_eq!(step.state.c, 1.0);
//! ```

use crate::config::{AgentConfig, ConfigError, NoiseModel, TreeLikelihood};
use crate::driver::{DriverSlot, Nominal, Theta};
use pomdp::{ObservationModel, Pomdp, Step};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use std::marker::PhantomData;
use traffic::config::RewardConfig;
use traffic::road::{Lane, Pose};
use traffic::scene::{Scene, SceneModel};
use traffic::vehicle::{Lon, point_mass_step};

/// `1 / sqrt(2 pi)`.
const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;

/// A state of the merge POMDP: the three vehicles, T's cooperation level and T's driver
/// slot: nothing for the paper's model (`MergeState` is `MergeState<Nominal>`, T drives
/// by the nominal driver), T's parameters with `MergeState<Theta>` (the joint model).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MergeState<D = Nominal> {
    /// Ego, trailing and lead vehicle in path coordinates.
    pub scene: Scene,
    /// Cooperation level of the trailing driver, in [0, 1].
    pub c: f64,
    /// The trailing driver's parameters, where the state carries them ([`DriverSlot`]).
    pub driver: D,
    /// The ego is still on an acceleration lane beside T's (it has not changed lanes yet);
    /// always false on a road without one.
    pub beside: bool,
}

/// An observation: noisy path positions (m) and speeds (m/s) of the three vehicles, and the
/// ego's commanded acceleration (m/s^2, exact: the agent commands it).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MergeObs {
    /// Ego path coordinate.
    pub ego_s: f64,
    /// Ego speed.
    pub ego_v: f64,
    /// Ego commanded acceleration.
    pub ego_a: f64,
    /// Trailing vehicle path coordinate.
    pub trailing_s: f64,
    /// Trailing vehicle speed.
    pub trailing_v: f64,
    /// Lead vehicle path coordinate.
    pub lead_s: f64,
    /// Lead vehicle speed.
    pub lead_v: f64,
    /// The ego is on an acceleration lane beside T's, not yet in T's lane (exact: the ego
    /// knows its lane; never on the built-in road).
    pub ego_beside: bool,
}

impl From<&traffic::sensor::Observation> for MergeObs {
    fn from(o: &traffic::sensor::Observation) -> Self {
        MergeObs {
            ego_s: o.ego.s,
            ego_v: o.ego.v,
            ego_a: o.ego_accel_cmd,
            trailing_s: o.trailing.s,
            trailing_v: o.trailing.v,
            lead_s: o.lead.s,
            lead_v: o.lead.v,
            ego_beside: o.ego_accel_lane.is_some(),
        }
    }
}

impl MergeObs {
    /// The observation without noise of a scene whose ego is in T's lane (or before the
    /// merge point on a road without an acceleration lane).
    #[inline]
    pub fn exact(sc: &Scene) -> Self {
        MergeObs {
            ego_s: sc.ego.s,
            ego_v: sc.ego.v,
            ego_a: sc.ego.a,
            trailing_s: sc.trailing.s,
            trailing_v: sc.trailing.v,
            lead_s: sc.lead.s,
            lead_v: sc.lead.v,
            ego_beside: false,
        }
    }

    /// The scene the planner assumes from this observation: observed positions and speeds
    /// taken as true, the ego's commanded acceleration, zero acceleration for T and L (their
    /// stored acceleration is never read by the transition: C-IDM recomputes T's, L's is 0).
    #[inline]
    pub fn scene(&self) -> Scene {
        Scene {
            ego: Lon {
                s: self.ego_s,
                v: self.ego_v.max(0.0),
                a: self.ego_a,
            },
            trailing: Lon {
                s: self.trailing_s,
                v: self.trailing_v.max(0.0),
                a: 0.0,
            },
            lead: Lon {
                s: self.lead_s,
                v: self.lead_v.max(0.0),
                a: 0.0,
            },
        }
    }
}

/// Standard deviations of Gaussian noise on positions (m) and speeds (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Position standard deviation, m.
    pub position_std: f64,
    /// Speed standard deviation, m/s.
    pub speed_std: f64,
}

/// The shape of the likelihood of one residual (`[filter] noise_model` and its
/// parameters), with the normalising constants computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualModel {
    /// The shape.
    pub kind: NoiseModel,
    /// Student-t degrees of freedom.
    pub nu: f64,
    /// Mixture: weight of the outlier component.
    pub outlier_weight: f64,
    /// Mixture: the outlier component's scale, multiple of sigma.
    pub outlier_scale: f64,
    /// `ln` of the Student-t normalising constant `Gamma((nu+1)/2) / (Gamma(nu/2) sqrt(nu pi))`.
    ln_t_const: f64,
}

impl ResidualModel {
    /// The Gaussian of the paper.
    pub const GAUSSIAN: ResidualModel = ResidualModel {
        kind: NoiseModel::Gaussian,
        nu: 0.0,
        outlier_weight: 0.0,
        outlier_scale: 1.0,
        ln_t_const: 0.0,
    };

    /// A residual model of the given shape and parameters.
    pub fn new(kind: NoiseModel, nu: f64, outlier_weight: f64, outlier_scale: f64) -> Self {
        use statrs::function::gamma::ln_gamma;
        ResidualModel {
            kind,
            nu,
            outlier_weight,
            outlier_scale,
            ln_t_const: ln_gamma(0.5 * (nu + 1.0))
                - ln_gamma(0.5 * nu)
                - 0.5 * (nu * std::f64::consts::PI).ln(),
        }
    }

    /// The log-density of residual `x - mu` at scale `sigma > 0`.
    ///
    /// ```
    /// use merge_planner::config::NoiseModel;
    /// use merge_planner::model::ResidualModel;
    /// // nu = 1 is the Cauchy density 1 / (pi sigma (1 + z^2)).
    /// let t = ResidualModel::new(NoiseModel::StudentT, 1.0, 0.0, 1.0);
    /// let hand = (1.0 / (std::f64::consts::PI * 2.0 * (1.0 + 0.25))).ln();
    /// assert!((t.log_density(1.0, 0.0, 2.0) - hand).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn log_density(&self, x: f64, mu: f64, sigma: f64) -> f64 {
        let z = (x - mu) / sigma;
        match self.kind {
            NoiseModel::Gaussian => -0.5 * z * z - (sigma / INV_SQRT_2PI).ln(),
            NoiseModel::StudentT => {
                self.ln_t_const - sigma.ln() - 0.5 * (self.nu + 1.0) * (z * z / self.nu).ln_1p()
            }
            NoiseModel::Mixture => {
                let (w, k) = (self.outlier_weight, self.outlier_scale);
                let zk = z / k;
                // log((1 - w) phi(z) + (w / k) phi(z / k)) by log-sum-exp.
                let a = (1.0 - w).ln() - 0.5 * z * z;
                let b = (w / k).ln() - 0.5 * zk * zk;
                let m = a.max(b);
                let lse = if m == f64::NEG_INFINITY {
                    m
                } else {
                    m + ((a - m).exp() + (b - m).exp()).ln()
                };
                lse - (sigma / INV_SQRT_2PI).ln()
            }
        }
    }

    /// The density of residual `x - mu` at scale `sigma`.
    #[inline]
    pub fn density(&self, x: f64, mu: f64, sigma: f64) -> f64 {
        match self.kind {
            NoiseModel::Gaussian => gaussian_pdf(x, mu, sigma),
            _ => self.log_density(x, mu, sigma).exp(),
        }
    }
}

/// Gaussian density of `x` for mean `mu` and standard deviation `sigma > 0`.
///
/// ```
/// // At the mean: 1 / (sigma sqrt(2 pi)).
/// let d = merge_planner::model::gaussian_pdf(1.0, 1.0, 0.5);
/// assert!((d - 0.7978845608028654).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn gaussian_pdf(x: f64, mu: f64, sigma: f64) -> f64 {
    let z = (x - mu) / sigma;
    INV_SQRT_2PI / sigma * (-0.5 * z * z).exp()
}

/// Allowance for the rounding of [`TrailingReach`]'s bounds against the computed positions
/// (their errors are of order 1e-12 m over a rollout).
const REACH_SLACK: f64 = 1e-6;

/// Where the trailing car T can be some planner steps after a known state, whatever the
/// ego and the lead car do: between braking at `b_max` all the way and driving on a free
/// road (its IDM without a leader; see [`MergePomdp::trailing_reach`]). The leaf rollout
/// uses it to skip simulating T while the reward cannot depend on where T is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrailingReach {
    /// Lowest possible path coordinate, m.
    pub lo_s: f64,
    /// Lowest possible speed, m/s.
    pub lo_v: f64,
    /// Highest possible path coordinate, m.
    pub hi_s: f64,
    /// Highest possible speed, m/s.
    pub hi_v: f64,
    /// Whether the upper bound is the free-road car (else: accelerating at `a_max`).
    pub free_road: bool,
}

/// [`TrailingReach`] loosened into closed form in the time `t` since T's known state, so that
/// a rollout can test a step without stepping the bound through the steps before it
/// ([`MergePomdp::trailing_bound`]): the lower end is braking at `b_max` to a stop (as
/// [`TrailingReach`], in closed form); the upper end lets T's speed grow at most at the
/// free-road acceleration of its known speed (the highest it will see, as its speed only
/// grows towards `v0` and the free-road acceleration falls with speed), capped at
/// `max(v, v0)`; without the free-road bound, at `a_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrailingBound {
    /// T's known position, m.
    pub s: f64,
    /// T's known speed, m/s.
    pub v: f64,
    /// The upper end's acceleration, m/s^2 (>= 0).
    pub a_hi: f64,
    /// The upper end's speed cap, m/s (infinite without the free-road bound).
    pub v_cap: f64,
    /// When the upper end reaches `v_cap`, s after the known state.
    pub t_cap: f64,
    /// `b_max`, m/s^2.
    pub b_max: f64,
}

impl TrailingBound {
    /// Highest position T can have `t` seconds after its known state.
    #[inline(always)]
    pub fn hi_s(&self, t: f64) -> f64 {
        if t <= self.t_cap {
            self.s + t * (self.v + 0.5 * self.a_hi * t)
        } else {
            let tc = self.t_cap;
            self.s + tc * (self.v + 0.5 * self.a_hi * tc) + (t - tc) * self.v_cap
        }
    }

    /// Lowest position T can have `t` seconds after its known state.
    #[inline(always)]
    pub fn lo_s(&self, t: f64) -> f64 {
        let stop = self.v / self.b_max;
        let tb = t.min(stop);
        self.s + tb * (self.v - 0.5 * self.b_max * tb)
    }
}

/// The constants of [`MergePomdp::trailing_likelihood`] that do not depend on the states:
/// the Gaussian densities as `norm * exp(-0.5 ((x - mu) * inv)^2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LikelihoodTerms {
    /// `1 / position_std`.
    pos_inv: f64,
    /// The product of the densities' normalising factors, `1 / (sigma sqrt(2 pi))` each.
    norm: f64,
    /// `1 / speed_std`; 0 when the speed is not used.
    speed_inv: f64,
}

impl LikelihoodTerms {
    fn new(l: Noise) -> Self {
        let speed = l.speed_std > 0.0;
        let mut norm = INV_SQRT_2PI / l.position_std;
        if speed {
            norm *= INV_SQRT_2PI / l.speed_std;
        }
        LikelihoodTerms {
            pos_inv: 1.0 / l.position_std,
            norm,
            speed_inv: if speed { 1.0 / l.speed_std } else { 0.0 },
        }
    }
}

/// The highest speed `v` with `dt a_max delta v^(delta-1) <= v0^delta` (where the free-road
/// step `v -> v + dt a_free(v)` has a derivative `>= 0` on `[0, v]`), 1e-9 relative below
/// it for the rounding of the powers; infinite for `delta = 1` when `dt a_max <= v0`;
/// `-inf` when no speed qualifies (`delta < 1`, or `delta = 1` with `dt a_max > v0`).
fn free_road_speed(idm: &traffic::idm::IdmParams, dt: f64) -> f64 {
    let k = dt * idm.a_max * idm.delta;
    if idm.delta < 1.0 {
        return f64::NEG_INFINITY;
    }
    if idm.delta == 1.0 {
        return if k <= idm.v0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
    }
    let v = (idm.v0.powf(idm.delta) / k).powf(1.0 / (idm.delta - 1.0));
    v * (1.0 - 1e-9)
}

/// The merge POMDP over states [`MergeState<D>`]: `MergePomdp` is the paper's model
/// ([`Nominal`]), `MergePomdp<Theta>` the joint model whose states carry T's parameters
/// ([`MergePomdp::with_driver`] turns one into the other). Cheap to copy except for the
/// action list; holds only numbers.
#[derive(Clone, Debug)]
pub struct MergePomdp<D = Nominal> {
    /// The point-mass scene model shared with the world.
    pub scene_model: SceneModel,
    /// Reward weights and discount.
    pub reward: RewardConfig,
    /// Reference speed of the reward, m/s.
    pub v_ref: f64,
    /// Planner step, s.
    pub dt: f64,
    /// The episode ends when the ego is in T's lane this far past the merge point, m.
    pub end_past_merge: f64,
    /// Noise of generated observations (0 = exact, no random draw).
    pub obs_noise: Noise,
    /// Likelihood standard deviations (position must be > 0; speed 0 = not used).
    likelihood: Noise,
    /// The likelihood's constants, derived from `likelihood` once.
    lik: LikelihoodTerms,
    /// The likelihood's shape per residual (Gaussian unless `[filter] noise_model` says
    /// otherwise).
    pub residual: ResidualModel,
    /// T's nominal driver: `scenario.trailing.idm`, C-IDM.
    pub nominal_theta: Theta,
    /// This step's observation of T says nothing about its driver: the filter's likelihood
    /// is flat (1) and the particles only move. Set by the agent for a step in which the
    /// world's safety layer may have braked T (the ego within d_safety of it) or the ego
    /// changed lanes in front of it, braking the driver model does not explain and would
    /// otherwise read as cooperation. The planner's model never sets it.
    pub observation_silent: bool,
    /// Probability that T's c is redrawn from U(0, 1) after a generative step (`step`,
    /// `step_observing`): the planner's model of a driver who changes its mind, so that the
    /// search hedges in proportion to the hazard (`learned` with `[filter] switch_rate`).
    /// 0 (c fixed for the trial, the paper) draws nothing; the filter's model keeps 0, as
    /// its post-processing does the switching.
    pub switch_probability: f64,
    /// The nominal initial scene (used by [`Pomdp::initial_state`]).
    pub initial_scene: Scene,
    actions: Vec<f64>,
    arc_offset: f64,
    /// Highest speed up to which T's free-road step map increases (see
    /// [`MergePomdp::trailing_reach`]); `-inf` when no speed qualifies.
    free_road_speed: f64,
    jerk_min: f64,
    jerk_max: f64,
    driver: PhantomData<D>,
}

impl MergePomdp {
    /// The planner's model: observation noise and likelihood from `[planner]`.
    pub fn for_planner(cfg: &AgentConfig) -> Result<Self, ConfigError> {
        let d = cfg.widths;
        let obs_noise = Noise {
            position_std: d.obs_position_std,
            speed_std: d.obs_speed_std,
        };
        let mut m = match cfg.planner.tree_likelihood {
            TreeLikelihood::Planner => Self::build(
                cfg,
                obs_noise,
                Noise {
                    position_std: d.likelihood_position_std,
                    speed_std: cfg.planner.likelihood_speed_std,
                },
            )?,
            TreeLikelihood::Filter => {
                let mut m = Self::build(cfg, obs_noise, Self::filter_noise(cfg))?;
                m.residual = Self::filter_residual(cfg);
                m
            }
        };
        m.reward.d_safety += cfg.planner.safety_margin;
        Ok(m)
    }

    /// The estimator's model: no observation noise (the filter never uses generated
    /// observations), the likelihood from `[filter]`.
    pub fn for_filter(cfg: &AgentConfig) -> Result<Self, ConfigError> {
        let mut m = Self::build(
            cfg,
            Noise {
                position_std: 0.0,
                speed_std: 0.0,
            },
            Self::filter_noise(cfg),
        )?;
        m.residual = Self::filter_residual(cfg);
        Ok(m)
    }

    fn filter_noise(cfg: &AgentConfig) -> Noise {
        let d = cfg.widths;
        Noise {
            position_std: d.filter_position_std,
            speed_std: d.filter_speed_std,
        }
    }

    fn filter_residual(cfg: &AgentConfig) -> ResidualModel {
        let f = &cfg.filter;
        match f.noise_model {
            NoiseModel::Gaussian => ResidualModel::GAUSSIAN,
            k => ResidualModel::new(k, f.student_nu, f.outlier_weight, f.outlier_scale),
        }
    }

    fn build(cfg: &AgentConfig, obs_noise: Noise, likelihood: Noise) -> Result<Self, ConfigError> {
        let scene_model = SceneModel::from_config(&cfg.scenario)?;
        let sc = &cfg.scenario;
        // The nominal initial scene without jitter; T's TTM offset at the middle of its
        // range; L at T's equilibrium gap (or the configured gap) and speed.
        let ego = Lon {
            s: -sc.ego.distance_to_merge,
            v: sc.ego.speed,
            a: sc.ego.accel,
        };
        let ttm_e = sc.ego.distance_to_merge / sc.ego.speed.max(1e-9);
        let offset = 0.5 * (sc.trailing.ttm_offset_min + sc.trailing.ttm_offset_max);
        let t_s = -(ttm_e + offset) * sc.trailing.speed;
        let lead_v = sc.lead.speed.unwrap_or(sc.trailing.speed);
        let gap = sc
            .lead
            .gap
            .or_else(|| sc.trailing.idm.equilibrium_gap(sc.trailing.speed))
            .unwrap_or(100.0);
        let initial_scene = Scene {
            ego,
            trailing: Lon {
                s: t_s,
                v: sc.trailing.speed,
                a: 0.0,
            },
            lead: Lon {
                s: t_s + gap + sc.vehicle.length,
                v: lead_v,
                a: 0.0,
            },
        };
        Ok(MergePomdp {
            scene_model,
            reward: cfg.reward,
            v_ref: sc.ego.v_ref,
            dt: cfg.planner_dt,
            end_past_merge: cfg.planner.end_past_merge,
            obs_noise,
            likelihood,
            residual: ResidualModel::GAUSSIAN,
            nominal_theta: Theta::nominal(&sc.trailing.idm),
            observation_silent: false,
            switch_probability: 0.0,
            lik: LikelihoodTerms::new(likelihood),
            initial_scene,
            actions: cfg.planner.actions.clone(),
            arc_offset: {
                let road = &scene_model.road;
                let th = road.start_heading();
                road.radius() * (th - th.sin()) + 1e-6
            },
            jerk_min: sc.ego.jerk_min,
            jerk_max: sc.ego.jerk_max,
            free_road_speed: free_road_speed(&scene_model.trailing_idm, cfg.planner_dt),
            driver: PhantomData,
        })
    }
}

impl<D: DriverSlot> MergePomdp<D> {
    /// T changing its mind after a step: `c` redrawn from U(0, 1) with
    /// [`MergePomdp::switch_probability`]; no draw at 0. The reward and observation do not
    /// read c, so the switch takes effect from the next transition on, as in the filters.
    #[inline]
    fn switch<R: Rng + ?Sized>(&self, next: &mut MergeState<D>, rng: &mut R) {
        if self.switch_probability > 0.0 && rng.random::<f64>() < self.switch_probability {
            next.c = rng.random::<f64>();
        }
    }

    /// The same model over states with driver slot `E` (for the joint model,
    /// `MergePomdp::for_planner(cfg)?.with_driver::<Theta>()`).
    pub fn with_driver<E: DriverSlot>(self) -> MergePomdp<E> {
        MergePomdp {
            scene_model: self.scene_model,
            reward: self.reward,
            v_ref: self.v_ref,
            dt: self.dt,
            end_past_merge: self.end_past_merge,
            obs_noise: self.obs_noise,
            likelihood: self.likelihood,
            lik: self.lik,
            residual: self.residual,
            nominal_theta: self.nominal_theta,
            observation_silent: self.observation_silent,
            switch_probability: self.switch_probability,
            initial_scene: self.initial_scene,
            actions: self.actions,
            arc_offset: self.arc_offset,
            free_road_speed: self.free_road_speed,
            jerk_min: self.jerk_min,
            jerk_max: self.jerk_max,
            driver: PhantomData,
        }
    }

    /// The slot of T's nominal driver ([`MergePomdp::nominal_theta`]).
    #[inline]
    pub fn nominal_driver(&self) -> D {
        D::from_theta(self.nominal_theta)
    }

    /// The nominal initial state with `c = 0.5` and the nominal driver.
    pub fn nominal_state(&self) -> MergeState<D> {
        MergeState {
            scene: self.initial_scene,
            c: 0.5,
            driver: self.nominal_driver(),
            beside: false,
        }
    }

    /// The deterministic transition of the scene under jerk `jerk` (c and the driver
    /// unchanged): T driven by the state's driver slot ([`DriverSlot::step`]:
    /// [`SceneModel::step`] for [`Nominal`], [`SceneModel::step_with`] the state's own
    /// parameters for [`Theta`]; [`DriverSlot::step_beside`] while the ego is beside T).
    #[inline(always)]
    pub fn transition(&self, s: &MergeState<D>, jerk: f64) -> MergeState<D> {
        if s.beside {
            return self.transition_beside(s, jerk);
        }
        MergeState {
            scene: s
                .driver
                .step(&self.scene_model, &s.scene, s.c, jerk, self.dt),
            c: s.c,
            driver: s.driver,
            beside: false,
        }
    }

    /// [`MergePomdp::transition`] of a state whose ego is beside T: out of line, so that
    /// the search over the built-in road, where no state is, inlines only the paper's step.
    #[inline(never)]
    #[cold]
    fn transition_beside(&self, s: &MergeState<D>, jerk: f64) -> MergeState<D> {
        let (scene, beside) = s
            .driver
            .step_beside(&self.scene_model, &s.scene, s.c, jerk, self.dt);
        MergeState {
            scene,
            c: s.c,
            driver: s.driver,
            beside,
        }
    }

    /// The paper's reward `R(s)` of a state.
    ///
    /// The Euclidean distance (two sines and a hypot) is only needed for the indicator, so
    /// it is skipped when the path coordinates alone prove it above d_safety: on the arc
    /// (and after the merge point) the ego's x differs from its path coordinate by at most
    /// `R (theta0 - sin theta0)`, and the lateral offset only adds distance. The result is
    /// the same as with the distance computed.
    ///
    /// An ego beside T on an acceleration lane is in no conflict with it (the indicator is
    /// 0 there, as in the worlds' metric).
    #[inline(always)]
    pub fn state_reward(&self, s: &MergeState<D>) -> f64 {
        let sc = &s.scene;
        let far = s.beside
            || sc.ego.s >= -self.scene_model.road.merge_length()
                && (sc.ego.s - sc.trailing.s).abs() > self.reward.d_safety + self.arc_x_offset();
        let dist = if far {
            f64::INFINITY
        } else {
            self.scene_model.distance_et(sc)
        };
        self.reward.reward(sc.ego.v, sc.ego.a, dist, self.v_ref)
    }

    /// Bound on `|x - s|` of the ego on the arc, `R (theta0 - sin theta0)`, plus a rounding
    /// allowance.
    #[inline(always)]
    pub(crate) fn arc_x_offset(&self) -> f64 {
        self.arc_offset
    }

    /// The [`TrailingReach`] of a trailing car known to be at `t`, zero steps ahead.
    #[inline]
    pub fn trailing_reach(&self, t: &Lon) -> TrailingReach {
        let idm = &self.scene_model.trailing_idm;
        // T's acceleration never exceeds the free-road IDM's at its speed (the interaction
        // terms only subtract, C-IDM's minimum only lowers), and the free-road step
        // `v + dt a_free(v)` increases with v where `dt a_max delta v^(delta-1) <= v0^delta`
        // (delta >= 1), which covers every speed from here on (the free-road speed moves
        // towards v0). Then T is never ahead of the free-road car started from its state.
        // The condition, solved for the speed once (`free_road_speed`), costs no powf here.
        let free_road = t.v.max(idm.v0) <= self.free_road_speed;
        TrailingReach {
            lo_s: t.s,
            lo_v: t.v,
            hi_s: t.s,
            hi_v: t.v,
            free_road,
        }
    }

    /// The [`TrailingBound`] of a trailing car known to be at `t`. Its upper end is above
    /// [`TrailingReach`]'s at every step: with the free-road bound, the free-road step map
    /// `v -> v + dt a_free(v)` is increasing up to `max(v, v0)` (what `free_road` checks), so
    /// by induction T's speed after `k` steps is at most `min(max(v, v0), v + k dt
    /// a_free(v))`, and the point-mass step's distance, the trapezoid of two such speeds, is
    /// at most the integral of that concave bound.
    #[inline]
    pub fn trailing_bound(&self, t: &Lon) -> TrailingBound {
        let idm = &self.scene_model.trailing_idm;
        let free_road = t.v.max(idm.v0) <= self.free_road_speed;
        let (a_hi, v_cap) = if free_road {
            (idm.free_accel(t.v).max(0.0), t.v.max(idm.v0))
        } else {
            (idm.a_max, f64::INFINITY)
        };
        let t_cap = if a_hi > 0.0 && v_cap.is_finite() {
            (v_cap - t.v) / a_hi
        } else if v_cap.is_finite() {
            0.0
        } else {
            f64::INFINITY
        };
        TrailingBound {
            s: t.s,
            v: t.v,
            a_hi,
            v_cap,
            t_cap,
            b_max: idm.b_max,
        }
    }

    /// The distance in path coordinates beyond which [`MergePomdp::surely_apart`] proves E and
    /// T apart (d_safety, the arc's offset, the rounding allowance).
    #[inline(always)]
    pub fn apart_threshold(&self) -> f64 {
        self.reward.d_safety + self.arc_x_offset() + REACH_SLACK
    }

    /// Advances `r` by one planner step: T's acceleration is at least `-b_max` (the IDM's
    /// clamp, which C-IDM's minimum keeps) and at most the free-road IDM's (or `a_max`
    /// where that bound is not established), so the range is that of braking at `b_max`
    /// and of driving on a free road.
    #[inline(always)]
    pub fn advance_reach(&self, r: &mut TrailingReach) {
        let (dt, idm) = (self.dt, &self.scene_model.trailing_idm);
        let a_hi = if r.free_road {
            idm.free_accel(r.hi_v)
        } else {
            idm.a_max
        };
        let hi = point_mass_step(
            Lon {
                s: r.hi_s,
                v: r.hi_v,
                a: 0.0,
            },
            a_hi,
            dt,
        );
        (r.hi_s, r.hi_v) = (hi.s, hi.v);
        let lo_v = r.lo_v - idm.b_max * dt;
        if lo_v >= 0.0 {
            r.lo_s += 0.5 * dt * (r.lo_v + lo_v);
            r.lo_v = lo_v;
        } else {
            r.lo_s += r.lo_v * r.lo_v / (2.0 * idm.b_max);
            r.lo_v = 0.0;
        }
    }

    /// Whether an ego at path coordinate `ego_s` is surely at least the reward's d_safety
    /// from a trailing car anywhere in `r`, so that the hard-brake indicator is 0 whatever
    /// T's exact position (the path-coordinate argument of [`MergePomdp::state_reward`],
    /// with a margin for the rounding of the bounds).
    #[inline(always)]
    pub fn surely_apart(&self, ego_s: f64, r: &TrailingReach) -> bool {
        let thr = self.apart_threshold();
        ego_s >= -self.scene_model.road.merge_length()
            && (ego_s - r.hi_s > thr || r.lo_s - ego_s > thr)
    }

    /// Whether the episode is over in `s` (the ego in T's lane, far enough past the merge
    /// point).
    #[inline(always)]
    pub fn done(&self, s: &MergeState<D>) -> bool {
        !s.beside && s.scene.ego.s >= self.end_past_merge
    }

    /// The ego's pose `(x, y, heading)` derived from its path coordinate.
    pub fn pose(&self, s: &MergeState<D>) -> Pose {
        self.scene_model.road.pose(Lane::Merge, s.scene.ego.s)
    }

    /// The likelihood's standard deviations (position > 0; speed 0 = not used).
    pub fn likelihood(&self) -> Noise {
        self.likelihood
    }

    /// The likelihood of the observed trailing position (and speed, if configured) given a
    /// predicted trailing state: the product of the Gaussian densities ([`gaussian_pdf`]),
    /// with one exponential and the constant factors computed when the model was built.
    #[inline(always)]
    pub fn trailing_likelihood(&self, predicted: &Lon, o: &MergeObs) -> f64 {
        self.vehicle_likelihood(predicted, o.trailing_s, o.trailing_v)
    }

    /// The likelihood of a main-lane vehicle observed at position `s` and speed `v` where the
    /// model predicted `predicted` ([`MergePomdp::trailing_likelihood`] of any vehicle).
    #[inline(always)]
    pub fn vehicle_likelihood(&self, predicted: &Lon, s: f64, v: f64) -> f64 {
        if self.observation_silent {
            return 1.0;
        }
        if self.residual.kind != NoiseModel::Gaussian {
            return self.vehicle_log_likelihood(predicted, s, v).exp();
        }
        let t = &self.lik;
        let zs = (s - predicted.s) * t.pos_inv;
        let mut q = zs * zs;
        if self.likelihood.speed_std > 0.0 {
            let zv = (v - predicted.v) * t.speed_inv;
            q += zv * zv;
        }
        t.norm * (-0.5 * q).exp()
    }

    /// The natural log of [`MergePomdp::trailing_likelihood`], computed from the exponent
    /// (no underflow for far outliers).
    #[inline]
    pub fn trailing_log_likelihood(&self, predicted: &Lon, o: &MergeObs) -> f64 {
        self.vehicle_log_likelihood(predicted, o.trailing_s, o.trailing_v)
    }

    /// The log-likelihood of a main-lane vehicle observed at position `s` and speed `v`
    /// where the model predicted `predicted` ([`MergePomdp::trailing_log_likelihood`] of
    /// any vehicle: the same noise and residual shape).
    #[inline]
    pub fn vehicle_log_likelihood(&self, predicted: &Lon, s: f64, v: f64) -> f64 {
        if self.observation_silent {
            return 0.0;
        }
        let log_pdf = |x: f64, mu: f64, sigma: f64| self.residual.log_density(x, mu, sigma);
        let mut ll = log_pdf(s, predicted.s, self.likelihood.position_std);
        if self.likelihood.speed_std > 0.0 {
            ll += log_pdf(v, predicted.v, self.likelihood.speed_std);
        }
        ll
    }

    #[inline(always)]
    pub(crate) fn noisy<R: Rng + ?Sized>(x: f64, std: f64, rng: &mut R) -> f64 {
        if std > 0.0 {
            let z: f64 = StandardNormal.sample(rng);
            x + std * z
        } else {
            x
        }
    }

    /// A generated observation of `s`: noise per `obs_noise` on what the likelihood can
    /// read, T's position and speed (drawn in that order; the speed also when the likelihood
    /// leaves it out, so that the random stream does not depend on the likelihood's
    /// settings), every other component exact ([`MergeObs::exact`]).
    #[inline]
    pub fn observe<R: Rng + ?Sized>(&self, s: &MergeState<D>, rng: &mut R) -> MergeObs {
        let sc = &s.scene;
        let mut o = MergeObs::exact(sc);
        o.ego_beside = s.beside;
        o.trailing_s = Self::noisy(sc.trailing.s, self.obs_noise.position_std, rng);
        o.trailing_v = Self::noisy(sc.trailing.v, self.obs_noise.speed_std, rng);
        o
    }
}

impl<D: DriverSlot> Pomdp for MergePomdp<D> {
    type State = MergeState<D>;
    type Action = f64;
    type Obs = MergeObs;

    fn discount(&self) -> f64 {
        self.reward.discount
    }

    /// The nominal scene with `c ~ U(0, 1)` (the estimator's prior; its recovery draws
    /// from here and then re-anchors the vehicles on the observation).
    fn initial_state<R: Rng + ?Sized>(&self, rng: &mut R) -> MergeState<D> {
        MergeState {
            scene: self.initial_scene,
            c: rng.random::<f64>(),
            driver: self.nominal_driver(),
            beside: false,
        }
    }

    #[inline]
    fn step<R: Rng + ?Sized>(
        &self,
        s: &MergeState<D>,
        a: &f64,
        rng: &mut R,
    ) -> Step<MergeState<D>, MergeObs> {
        let mut next = self.transition(s, *a);
        self.switch(&mut next, rng);
        let reward = self.state_reward(&next);
        let obs = self.observe(&next, rng);
        Step {
            state: next,
            obs,
            reward,
        }
    }

    /// The deterministic transition and its reward; the observation drawn (after them, as
    /// [`Pomdp::step`] does) only when `observe` is true.
    #[inline]
    fn step_observing<R: Rng + ?Sized>(
        &self,
        s: &MergeState<D>,
        a: &f64,
        observe: bool,
        rng: &mut R,
    ) -> Step<MergeState<D>, Option<MergeObs>> {
        let mut next = self.transition(s, *a);
        self.switch(&mut next, rng);
        let reward = self.state_reward(&next);
        let obs = observe.then(|| self.observe(&next, rng));
        Step {
            state: next,
            obs,
            reward,
        }
    }

    #[inline]
    fn is_terminal(&self, s: &MergeState<D>) -> bool {
        self.done(s)
    }

    fn actions(&self) -> &[f64] {
        &self.actions
    }

    fn sample_action<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.jerk_min + (self.jerk_max - self.jerk_min) * rng.random::<f64>()
    }
}

impl<D: DriverSlot> ObservationModel for MergePomdp<D> {
    #[inline]
    fn obs_likelihood(
        &self,
        _s: &MergeState<D>,
        _a: &f64,
        sp: &MergeState<D>,
        o: &MergeObs,
    ) -> f64 {
        self.trailing_likelihood(&sp.scene.trailing, o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use traffic::idm::IdmParams;

    /// The planner's model of a driver who changes its mind: after a generative step c is
    /// redrawn from U(0, 1) with the switch probability (a binomial band of 4.5 standard
    /// errors, and the redrawn values' mean that of U(0, 1)); at probability 0 a step draws
    /// exactly what it drew before the switch existed.
    #[test]
    fn generative_steps_switch_c_with_the_switch_probability() {
        use rand::SeedableRng;
        let cfg = crate::config::AgentConfig::default();
        let mut m = MergePomdp::for_planner(&cfg).unwrap();
        let s = MergeState {
            scene: m.initial_scene,
            c: 1.0,
            driver: m.nominal_driver(),
            beside: false,
        };
        // Probability 0: the step's draws are the observation's alone.
        let mut a = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        let mut b = a.clone();
        let step = m.step(&s, &0.0, &mut a);
        let next = m.transition(&s, 0.0);
        assert_eq!(step.obs, m.observe(&next, &mut b));
        assert_eq!((step.state.c, a.random::<u64>()), (1.0, b.random::<u64>()));
        m.switch_probability = 0.3;
        let n = 20_000;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2);
        let redrawn: Vec<f64> = (0..n)
            .map(|i| {
                if i % 2 == 0 {
                    m.step(&s, &0.0, &mut rng).state.c
                } else {
                    m.step_observing(&s, &0.0, false, &mut rng).state.c
                }
            })
            .filter(|&c| c != 1.0)
            .collect();
        let f = redrawn.len() as f64 / n as f64;
        let se = (0.3 * 0.7 / n as f64).sqrt();
        assert!((f - 0.3).abs() < 4.5 * se, "switched in {f} of the steps");
        let mean = redrawn.iter().sum::<f64>() / redrawn.len() as f64;
        let se_mean = (1.0 / 12.0 / redrawn.len() as f64).sqrt();
        assert!((mean - 0.5).abs() < 4.5 * se_mean, "redrawn mean {mean}");
    }

    /// `free_road_speed` solves the condition it replaces: just below it the condition
    /// holds (computed with powf), just above it fails; delta = 1 and delta < 1 by hand.
    #[test]
    fn free_road_speed_solves_the_condition() {
        let holds = |idm: &IdmParams, dt: f64, v: f64| {
            dt * idm.a_max * idm.delta * v.powf(idm.delta - 1.0) <= idm.v0.powf(idm.delta)
        };
        for (delta, a_max, v0, dt) in [
            (4.0, 2.0, 30.0, 0.2),
            (2.0, 1.5, 25.0, 0.5),
            (6.0, 3.0, 33.0, 0.1),
            (1.5, 2.0, 10.0, 1.0),
        ] {
            let idm = IdmParams {
                delta,
                a_max,
                v0,
                ..IdmParams::default()
            };
            let v = free_road_speed(&idm, dt);
            assert!(v.is_finite() && v > v0, "{delta}: {v}");
            assert!(holds(&idm, dt, v), "{delta}: {v}");
            assert!(!holds(&idm, dt, v * (1.0 + 1e-6)), "{delta}: {v}");
        }
        // Default: (30^4 / (0.2 * 2 * 4))^(1/3) = 506250^(1/3) = 79.699... m/s.
        let v = free_road_speed(&IdmParams::default(), 0.2);
        assert!((v - 506_250f64.cbrt()).abs() < 1e-6, "{v}");
        let one = |a_max: f64| IdmParams {
            delta: 1.0,
            a_max,
            ..IdmParams::default()
        };
        // delta = 1: dt a_max <= v0 (0.2 * 2 <= 30) for every speed, else for none.
        assert_eq!(free_road_speed(&one(2.0), 0.2), f64::INFINITY);
        assert_eq!(free_road_speed(&one(200.0), 0.2), f64::NEG_INFINITY);
        let half = IdmParams {
            delta: 0.5,
            ..IdmParams::default()
        };
        assert_eq!(free_road_speed(&half, 0.2), f64::NEG_INFINITY);
    }
}
