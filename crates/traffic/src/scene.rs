//! The planner's point-mass model of the merge (docs/model.md section 3) as cheap pure
//! functions: a [`Scene`] of three longitudinal states and a [`SceneModel`] that steps it.
//! The world with every fidelity feature off reproduces [`SceneModel::step`] exactly, so a
//! planner built on this model plans in the same dynamics as the ideal world.
//!
//! One step of length `dt` with jerk `j` and cooperation level `c`:
//! T's acceleration is C-IDM at the start of the step (leader: the nearest main-lane
//! vehicle ahead of T, i.e. L, or E once it has merged ahead of T), then point mass;
//! L at constant speed; E by the explicit-Euler jerk step ([`crate::vehicle`]).

use crate::cidm::{Cidm, Decision, YieldShape, decide};
use crate::config::ScenarioConfig;
use crate::error::TrafficConfigError;
use crate::idm::{IdmParams, Leader};
use crate::road::Road;
use crate::vehicle::{EgoLimits, Lon, ego_jerk_step, point_mass_step};

/// The longitudinal state of the three vehicles in path coordinates (merge point at 0;
/// the ego's `s` is its projection onto the main lane, its `a` the commanded acceleration).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Scene {
    /// The merging ego E.
    pub ego: Lon,
    /// The trailing main-lane vehicle T.
    pub trailing: Lon,
    /// The lead main-lane vehicle L.
    pub lead: Lon,
}

/// Everything the point-mass step needs besides the scene and c: T's IDM, the road, the
/// vehicle length (bumper gap = centre distance - length) and the ego's limits.
///
/// # Example
/// ```
/// use traffic::config::ScenarioConfig;
/// use traffic::scene::{Scene, SceneModel};
/// use traffic::vehicle::Lon;
/// let m = SceneModel::from_config(&ScenarioConfig::default()).unwrap();
/// let s = Scene {
///     ego: Lon { s: -140.0, v: 20.0, a: 0.0 },
///     trailing: Lon { s: -181.25, v: 25.0, a: 0.0 },
///     lead: Lon { s: -181.25 + 4.5 + 54.9, v: 25.0, a: 0.0 },
/// };
/// let next = m.step(&s, 0.0, 0.6, 0.2);
/// assert_eq!(next.ego.s, -136.0);
/// assert!(m.trailing_accel(&s, 1.0) < m.trailing_accel(&s, 0.0)); // c = 1 yields
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneModel {
    /// The road (for Euclidean E-T distances).
    pub road: Road,
    /// T's IDM parameters.
    pub trailing_idm: IdmParams,
    /// Vehicle length in m.
    pub length: f64,
    /// Ego jerk and acceleration limits.
    pub limits: EgoLimits,
    /// The ego's lane runs on beside T's past the merge point (an acceleration lane) and the
    /// ego has not changed into T's lane yet: read by the `_with` steps only, where T then
    /// treats an ego past the merge point as [`Cidm::accel_beside`] says and not as its
    /// leader. The built-in road has no
    /// acceleration lane (the ego is in T's lane from the merge point on), so the world
    /// never sets it; an estimator sets it from what it observes of the ego's lane.
    pub ego_beside: bool,
}

impl SceneModel {
    /// The nominal model of a scenario (T's nominal IDM parameters).
    pub fn from_config(cfg: &ScenarioConfig) -> Result<Self, TrafficConfigError> {
        cfg.validate()?;
        Ok(Self {
            road: Road::new(&cfg.road)?,
            trailing_idm: cfg.trailing.idm,
            length: cfg.vehicle.length,
            limits: cfg.ego.limits(),
            ego_beside: false,
        })
    }

    /// T's real leader: the nearest main-lane vehicle ahead of T (L, or E once merged).
    #[inline(always)]
    pub fn trailing_leader(&self, sc: &Scene) -> Option<Leader> {
        self.leader_in_lane(sc, sc.ego.s >= 0.0)
    }

    /// T's nearest leader on its lane, the ego counted only when `ego_in_lane`.
    #[inline(always)]
    fn leader_in_lane(&self, sc: &Scene, ego_in_lane: bool) -> Option<Leader> {
        let t = sc.trailing.s;
        let mut best: Option<Lon> = None;
        if sc.lead.s > t {
            best = Some(sc.lead);
        }
        if ego_in_lane && sc.ego.s > t && best.is_none_or(|b| sc.ego.s < b.s) {
            best = Some(sc.ego);
        }
        best.map(|b| Leader {
            gap: b.s - t - self.length,
            v: b.v,
        })
    }

    /// The ego's leader for an IDM/SIDM ego: the nearest of T and L ahead of the ego's
    /// projection on the main lane.
    #[inline]
    pub fn ego_leader(&self, sc: &Scene) -> Option<Leader> {
        let e = sc.ego.s;
        let mut best: Option<Lon> = None;
        for cand in [sc.trailing, sc.lead] {
            if cand.s > e && best.is_none_or(|b| cand.s < b.s) {
                best = Some(cand);
            }
        }
        best.map(|b| Leader {
            gap: b.s - e - self.length,
            v: b.v,
        })
    }

    /// The C-IDM decision of T with cooperation level `c`.
    #[inline]
    pub fn decision(&self, sc: &Scene, c: f64) -> Decision {
        decide(c, sc.ego.s, sc.ego.v, sc.trailing.s, sc.trailing.v)
    }

    /// T's C-IDM acceleration with cooperation level `c`.
    #[inline(always)]
    pub fn trailing_accel(&self, sc: &Scene, c: f64) -> f64 {
        Cidm {
            idm: self.trailing_idm,
            c,
        }
        .accel(
            sc.trailing.s,
            sc.trailing.v,
            sc.ego.s,
            sc.ego.v,
            self.trailing_leader(sc),
            self.length,
        )
    }

    /// T's acceleration with cooperation level `c`, T's IDM parameters `idm` (instead of the
    /// model's) and the yield reaction `shape` ([`Cidm::accel_shaped`]). With
    /// `idm == self.trailing_idm`, [`YieldShape::CIDM`] and `ego_beside` false it equals
    /// [`SceneModel::trailing_accel`] bit for bit. With [`SceneModel::ego_beside`] and the
    /// ego past the merge point, T's leader is L alone and the ego is yielded to as
    /// [`Cidm::accel_beside`] says.
    #[inline]
    pub fn trailing_accel_with(
        &self,
        sc: &Scene,
        c: f64,
        idm: &IdmParams,
        shape: &YieldShape,
    ) -> f64 {
        let t = Cidm { idm: *idm, c };
        if self.ego_beside && sc.ego.s >= 0.0 {
            return t.accel_beside(
                sc.trailing.s,
                sc.trailing.v,
                sc.ego.s,
                sc.ego.v,
                self.leader_in_lane(sc, false),
                self.length,
                shape,
            );
        }
        t.accel_shaped(
            sc.trailing.s,
            sc.trailing.v,
            sc.ego.s,
            sc.ego.v,
            self.trailing_leader(sc),
            self.length,
            shape,
        )
    }

    /// One step of the point-mass model with jerk `jerk` over `dt`.
    #[inline(always)]
    pub fn step(&self, sc: &Scene, c: f64, jerk: f64, dt: f64) -> Scene {
        let a_t = self.trailing_accel(sc, c);
        self.step_given(sc, a_t, jerk, dt)
    }

    /// [`SceneModel::step`] with T driven by `idm` and `shape`
    /// ([`SceneModel::trailing_accel_with`]): a driver whose parameters differ from the
    /// model's nominal ones.
    #[inline]
    pub fn step_with(
        &self,
        sc: &Scene,
        c: f64,
        idm: &IdmParams,
        shape: &YieldShape,
        jerk: f64,
        dt: f64,
    ) -> Scene {
        let a_t = self.trailing_accel_with(sc, c, idm, shape);
        self.step_given(sc, a_t, jerk, dt)
    }

    #[inline(always)]
    fn step_given(&self, sc: &Scene, a_t: f64, jerk: f64, dt: f64) -> Scene {
        Scene {
            ego: ego_jerk_step(sc.ego, jerk, dt, &self.limits),
            trailing: point_mass_step(sc.trailing, a_t, dt),
            lead: point_mass_step(sc.lead, 0.0, dt),
        }
    }

    /// Euclidean distance between the centres of E and T (the reward's indicator).
    #[inline]
    pub fn distance_et(&self, sc: &Scene) -> f64 {
        self.road.merge_main_distance(sc.ego.s, sc.trailing.s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> SceneModel {
        SceneModel::from_config(&ScenarioConfig::default()).unwrap()
    }

    #[test]
    fn leaders() {
        let m = model();
        let mut sc = Scene {
            ego: Lon {
                s: -10.0,
                v: 20.0,
                a: 0.0,
            },
            trailing: Lon {
                s: -30.0,
                v: 25.0,
                a: 0.0,
            },
            lead: Lon {
                s: 40.0,
                v: 25.0,
                a: 0.0,
            },
        };
        // Ego not merged: T follows L.
        assert_eq!(
            m.trailing_leader(&sc),
            Some(Leader {
                gap: 70.0 - 4.5,
                v: 25.0
            })
        );
        // Ego's leader: L (T behind the projection).
        assert_eq!(
            m.ego_leader(&sc),
            Some(Leader {
                gap: 50.0 - 4.5,
                v: 25.0
            })
        );
        // Ego merged ahead of T: T follows the ego.
        sc.ego.s = 2.0;
        assert_eq!(
            m.trailing_leader(&sc),
            Some(Leader {
                gap: 32.0 - 4.5,
                v: 20.0
            })
        );
        // T ahead of the ego's projection: the ego follows T.
        sc.ego.s = -50.0;
        assert_eq!(
            m.ego_leader(&sc),
            Some(Leader {
                gap: 20.0 - 4.5,
                v: 25.0
            })
        );
        sc.lead.s = -40.0;
        assert_eq!(
            m.ego_leader(&sc),
            Some(Leader {
                gap: 10.0 - 4.5,
                v: 25.0
            })
        );
        sc.lead.s = -31.0;
        assert_eq!(m.trailing_leader(&sc), None);
    }

    #[test]
    fn step_matches_hand_formulas() {
        let m = model();
        let sc = Scene {
            ego: Lon {
                s: -140.0,
                v: 20.0,
                a: 0.5,
            },
            trailing: Lon {
                s: -181.0,
                v: 25.0,
                a: 0.0,
            },
            lead: Lon {
                s: -120.0,
                v: 25.0,
                a: 0.0,
            },
        };
        let dt = 0.2;
        for c in [0.0, 1.0] {
            let n = m.step(&sc, c, -0.3, dt);
            let a_t = m.trailing_accel(&sc, c);
            assert_eq!(n.trailing.v, 25.0 + a_t * dt);
            assert_eq!(n.trailing.s, -181.0 + 25.0 * dt + 0.5 * a_t * dt * dt);
            assert_eq!(n.lead.s, -120.0 + 25.0 * dt);
            assert_eq!(
                n.ego,
                Lon {
                    s: -140.0 + 20.0 * dt,
                    v: 20.0 + 0.5 * dt,
                    a: 0.5 - 0.3 * dt
                }
            );
        }
    }

    #[test]
    fn step_with_nominal_driver_is_step() {
        let m = model();
        let idm = m.trailing_idm;
        for i in 0..30 {
            for k in 0..30 {
                let sc = Scene {
                    ego: Lon {
                        s: -150.0 + 5.0 * i as f64,
                        v: 18.0 + 0.1 * k as f64,
                        a: 0.3,
                    },
                    trailing: Lon {
                        s: -190.0 + 6.0 * k as f64,
                        v: 25.0,
                        a: 0.0,
                    },
                    lead: Lon {
                        s: -120.0 + 6.0 * k as f64,
                        v: 25.0,
                        a: 0.0,
                    },
                };
                for c in [0.0, 0.4, 1.0] {
                    let a = m.step(&sc, c, 0.3, 0.2);
                    let b = m.step_with(&sc, c, &idm, &YieldShape::CIDM, 0.3, 0.2);
                    assert_eq!(a, b);
                    // A different driver changes T only.
                    let soft = IdmParams { b_comf: 1.0, ..idm };
                    let d = m.step_with(&sc, c, &soft, &YieldShape::CIDM, 0.3, 0.2);
                    assert_eq!((d.ego, d.lead), (a.ego, a.lead));
                }
            }
        }
    }

    /// On an acceleration lane the ego past the merge point is not T's leader: T follows L
    /// and, with c > 0, gives way to the ego ahead as `Cidm::accel_beside` says; the
    /// nominal step (the paper's model) never reads the flag.
    #[test]
    fn ego_beside_is_not_the_leader() {
        let mut m = model();
        let sc = Scene {
            ego: Lon {
                s: 10.0,
                v: 20.0,
                a: 0.0,
            },
            trailing: Lon {
                s: -15.0,
                v: 25.0,
                a: 0.0,
            },
            lead: Lon {
                s: 50.0,
                v: 25.0,
                a: 0.0,
            },
        };
        let idm = m.trailing_idm;
        let shape = YieldShape {
            onset_time: 0.0,
            strength: 1.0,
        };
        let lead_gap = 50.0 + 15.0 - m.length;
        let follow_l = idm.accel(
            25.0,
            Some(Leader {
                gap: lead_gap,
                v: 25.0,
            }),
        );
        let in_lane = m.trailing_accel_with(&sc, 0.0, &idm, &shape);
        // In T's lane the ego (25 m ahead) is T's leader, for every c.
        let follow_e = idm.accel(
            25.0,
            Some(Leader {
                gap: 25.0 - m.length,
                v: 20.0,
            }),
        );
        assert_eq!(in_lane, follow_e);
        m.ego_beside = true;
        assert_eq!(m.trailing_accel_with(&sc, 0.0, &idm, &shape), follow_l);
        // c = 0.5: braking for the ego bounded by 0.5 b_comf = 1 m/s^2.
        assert!(follow_e < -1.0);
        assert_eq!(m.trailing_accel_with(&sc, 0.5, &idm, &shape), -1.0);
        // The paper's step ignores the flag.
        let mut plain = m;
        plain.ego_beside = false;
        assert_eq!(m.step(&sc, 0.5, 0.0, 0.2), plain.step(&sc, 0.5, 0.0, 0.2));
    }
}
