//! The planner's point-mass model of the merge (docs/model.md section 3) as cheap pure
//! functions: a [`Scene`] of three longitudinal states and a [`SceneModel`] that steps it.
//! The world with every fidelity feature off reproduces [`SceneModel::step`] exactly, so a
//! planner built on this model plans in the same dynamics as the ideal world.
//!
//! One step of length `dt` with jerk `j` and cooperation level `c`:
//! T's acceleration is C-IDM at the start of the step (leader: the nearest main-lane
//! vehicle ahead of T, i.e. L, or E once it has merged ahead of T), then point mass;
//! L at constant speed; E by the explicit-Euler jerk step ([`crate::vehicle`]).
//!
//! On a road with an acceleration lane ([`SceneModel::accel_lane`]) a scene whose ego is
//! still on that lane is stepped by [`SceneModel::step_beside`]: the ego changes into T's
//! lane at the start of a step when the gap is safe ([`crate::accel_lane::gap_accepted`]),
//! T does not follow an ego beside it (it gives way as [`Cidm::accel_beside`] says), and
//! the lane's end is a wall with the lane-end guard before it.

use crate::accel_lane::{AccelerationLane, gap_accepted};
use crate::cidm::{Cidm, YieldDecision, YieldShape, decide};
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
    /// The acceleration lane the ego merges from, if the road has one (the built-in road
    /// has none: the merge lane joins T's lane at the merge point). Read only for scenes
    /// whose ego is still on it ([`SceneModel::step_beside`]).
    pub accel_lane: Option<LaneModel>,
}

/// The planner's model of an acceleration lane: where it ends, when the ego takes a gap in
/// T's lane, and the guard that stops it before the end (the rules of
/// [`crate::accel_lane`], which the worlds apply too).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneModel {
    /// The lane and its end.
    pub lane: AccelerationLane,
    /// MOBIL's safe deceleration: the ego changes lanes when neither its new follower nor
    /// itself would brake harder than this, m/s^2.
    pub b_safe: f64,
    /// The lane-end guard's (and the safety layer's) hard deceleration, m/s^2.
    pub b_hard: f64,
    /// The IDM by which the gap ahead of the ego is judged (the ego behind its new leader),
    /// and that of a main-lane car other than T that would follow the ego (L).
    pub ego_idm: IdmParams,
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
            accel_lane: None,
        })
    }

    /// T's real leader: the nearest main-lane vehicle ahead of T (L, or E once merged).
    #[inline(always)]
    pub fn trailing_leader(&self, sc: &Scene) -> Option<Leader> {
        self.leader_in_lane(sc, sc.ego.s >= 0.0)
    }

    /// T's nearest leader on its lane, the ego counted only when `ego_in_lane` (without it:
    /// T's leader had the ego not been there).
    #[inline(always)]
    pub fn leader_in_lane(&self, sc: &Scene, ego_in_lane: bool) -> Option<Leader> {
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
    pub fn decision(&self, sc: &Scene, c: f64) -> YieldDecision {
        decide(c, sc.ego.path_state(), sc.trailing.path_state())
    }

    /// T's C-IDM acceleration with cooperation level `c`.
    #[inline(always)]
    pub fn trailing_accel(&self, sc: &Scene, c: f64) -> f64 {
        // T is read before the ego: in this order LLVM schedules the planner's inlined step
        // best (the other costs the planner about 0.05 % more instructions).
        let (trailing, ego) = (sc.trailing.path_state(), sc.ego.path_state());
        Cidm {
            idm: self.trailing_idm,
            c,
        }
        .accel(ego, trailing, self.trailing_leader(sc), self.length)
    }

    /// T's acceleration with cooperation level `c`, T's IDM parameters `idm` (instead of the
    /// model's) and the yield reaction `shape` ([`Cidm::accel_shaped`]). With
    /// `idm == self.trailing_idm` and [`YieldShape::CIDM`] it equals
    /// [`SceneModel::trailing_accel`] bit for bit.
    #[inline]
    pub fn trailing_accel_with(
        &self,
        sc: &Scene,
        c: f64,
        idm: &IdmParams,
        shape: &YieldShape,
    ) -> f64 {
        let t = Cidm { idm: *idm, c };
        // T before the ego, as in `trailing_accel`.
        let (trailing, ego) = (sc.trailing.path_state(), sc.ego.path_state());
        t.accel_shaped(ego, trailing, self.trailing_leader(sc), self.length, shape)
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

    /// T's acceleration while the ego is beside it on the acceleration lane: past the
    /// merge point T's leader is L alone and the ego is given way to as
    /// [`Cidm::accel_beside`] says; before it (the ego still on its ramp) as in T's lane
    /// ([`SceneModel::trailing_accel_with`]).
    #[inline]
    pub fn trailing_accel_beside(
        &self,
        sc: &Scene,
        c: f64,
        idm: &IdmParams,
        shape: &YieldShape,
    ) -> f64 {
        if sc.ego.s < 0.0 {
            return self.trailing_accel_with(sc, c, idm, shape);
        }
        // T before the ego, as in `trailing_accel`.
        let (trailing, ego) = (sc.trailing.path_state(), sc.ego.path_state());
        Cidm { idm: *idm, c }.accel_beside(
            ego,
            trailing,
            self.leader_in_lane(sc, false),
            self.length,
            shape,
        )
    }

    /// Whether an ego beside T on the acceleration lane takes the gap into T's lane now:
    /// past the merge point, by [`gap_accepted`] between its neighbours in T's lane (the
    /// nearest of T and L behind it, driven by `idm` for T and the lane's `ego_idm` for L,
    /// and the nearest ahead). Never without an acceleration lane.
    #[inline]
    pub fn changes_lane(&self, sc: &Scene, idm: &IdmParams) -> bool {
        let Some(l) = &self.accel_lane else {
            return false;
        };
        let e = sc.ego;
        if e.s < 0.0 {
            return false;
        }
        let (t, lead) = (sc.trailing, sc.lead);
        let behind = |x: &Lon| x.s <= e.s;
        // T is always behind L (its lane's order), so each side's nearest is known.
        let follower = if behind(&lead) {
            Some((lead, &l.ego_idm))
        } else if behind(&t) {
            Some((t, idm))
        } else {
            None
        };
        let leader = if !behind(&t) {
            Some(t)
        } else if !behind(&lead) {
            Some(lead)
        } else {
            None
        };
        gap_accepted(&e, follower, leader, &l.ego_idm, self.length, l.b_safe)
    }

    /// One step of a scene whose ego is still beside T on the acceleration lane, T driven
    /// by `idm` and `shape` (the paper's driver: the model's nominal IDM and
    /// [`YieldShape::CIDM`]); also whether the ego is still beside T after it.
    ///
    /// At the step's start the ego changes into T's lane if [`SceneModel::changes_lane`]
    /// says so (the step is then [`SceneModel::step_with`]). Otherwise T drives by
    /// [`SceneModel::trailing_accel_beside`] and the ego by its jerk step, with the speed
    /// it gains braked by the lane-end guard
    /// ([`AccelerationLane::guard_decel`]) and its front held at the lane's end: no step ends past it, and the speed reached is at most
    /// what the next step can cover before it ([`AccelerationLane::wall_speed`]). The guard brakes
    /// the speed only: the commanded acceleration the jerk integrates is the planner's, as
    /// the worlds keep it. Without an acceleration lane in the model, only T's rule
    /// changes.
    ///
    /// # Example
    /// ```
    /// use traffic::accel_lane::AccelerationLane;
    /// use traffic::cidm::YieldShape;
    /// use traffic::config::ScenarioConfig;
    /// use traffic::scene::{LaneModel, Scene, SceneModel};
    /// use traffic::vehicle::Lon;
    /// let mut m = SceneModel::from_config(&ScenarioConfig::default()).unwrap();
    /// m.accel_lane = Some(LaneModel {
    ///     lane: AccelerationLane { end_s: 200.0 },
    ///     b_safe: 4.0,
    ///     b_hard: 6.0,
    ///     ego_idm: m.trailing_idm,
    /// });
    /// let lon = |s: f64, v: f64| Lon { s, v, a: 0.0 };
    /// let idm = m.trailing_idm;
    /// // Beside T, 10 m ahead of it at its speed: no gap, still beside.
    /// let sc = Scene { ego: lon(50.0, 25.0), trailing: lon(40.0, 25.0), lead: lon(120.0, 25.0) };
    /// assert!(m.step_beside(&sc, 0.0, &idm, &YieldShape::CIDM, 0.0, 0.2).1);
    /// // T 60 m behind: the ego takes the gap.
    /// let sc = Scene { trailing: lon(-10.0, 25.0), ..sc };
    /// assert!(!m.step_beside(&sc, 0.0, &idm, &YieldShape::CIDM, 0.0, 0.2).1);
    /// // At the wall: an ego 1 m from the end at 10 m/s stops there.
    /// let sc = Scene { ego: lon(196.75, 10.0), trailing: lon(190.0, 25.0), ..sc };
    /// let (next, beside) = m.step_beside(&sc, 0.0, &idm, &YieldShape::CIDM, 0.0, 0.2);
    /// assert!(beside && next.ego.v == 0.0 && next.ego.s == 200.0 - 2.25);
    /// ```
    #[inline]
    pub fn step_beside(
        &self,
        sc: &Scene,
        c: f64,
        idm: &IdmParams,
        shape: &YieldShape,
        jerk: f64,
        dt: f64,
    ) -> (Scene, bool) {
        if self.changes_lane(sc, idm) {
            return (self.step_with(sc, c, idm, shape, jerk, dt), false);
        }
        let a_t = self.trailing_accel_beside(sc, c, idm, shape);
        let mut next = self.step_given(sc, a_t, jerk, dt);
        if let Some(l) = &self.accel_lane {
            let half = 0.5 * self.length;
            let e = sc.ego;
            if let Some(b) = l.lane.guard_decel(e.s, e.v, half, l.b_hard) {
                next.ego.v = (e.v + e.a.min(-b) * dt).max(0.0);
            }
            // The wall: no step carries the front past the end, and no speed is kept that
            // would carry it there in the next.
            let max_s = l.lane.end_s - half;
            if next.ego.s > max_s {
                next.ego.s = e.s.max(max_s);
            }
            next.ego.v = next.ego.v.min(l.lane.wall_speed(next.ego.s, half, dt));
        }
        (next, true)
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
    /// and, with c > 0, gives way to the ego ahead as `Cidm::accel_beside` says; in T's
    /// lane the ego is T's leader whatever c.
    #[test]
    fn ego_beside_is_not_the_leader() {
        let m = model();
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
        assert_eq!(m.trailing_accel_beside(&sc, 0.0, &idm, &shape), follow_l);
        // c = 0.5: braking for the ego bounded by 0.5 b_comf = 1 m/s^2.
        assert!(follow_e < -1.0);
        assert_eq!(m.trailing_accel_beside(&sc, 0.5, &idm, &shape), -1.0);
        // The paper's C-IDM beside (no bound): T follows the ego ahead at any c > 0.
        assert_eq!(
            m.trailing_accel_beside(&sc, 0.5, &idm, &YieldShape::CIDM),
            follow_e
        );
        // Without a lane model a beside step changes T's rule only.
        let (next, beside) = m.step_beside(&sc, 0.0, &idm, &shape, 0.3, 0.2);
        assert!(beside);
        assert_eq!(next.ego, m.step(&sc, 0.0, 0.3, 0.2).ego);
        assert_eq!(next.trailing, point_mass_step(sc.trailing, follow_l, 0.2));
    }

    /// The lane change: at the start of a step, by MOBIL's criterion on the neighbours in
    /// T's lane; the step after it is the in-lane step.
    #[test]
    fn lane_change_by_the_safety_criterion() {
        let mut m = model();
        let ego_idm = IdmParams {
            v0: 25.0,
            ..m.trailing_idm
        };
        m.accel_lane = Some(LaneModel {
            lane: AccelerationLane { end_s: 200.0 },
            b_safe: 4.0,
            b_hard: 6.0,
            ego_idm,
        });
        let lon = |s: f64, v: f64| Lon { s, v, a: 0.0 };
        let idm = m.trailing_idm;
        let shape = YieldShape::CIDM;
        // Before the merge point: never.
        let ramp = Scene {
            ego: lon(-1.0, 25.0),
            trailing: lon(-200.0, 25.0),
            lead: lon(300.0, 25.0),
        };
        assert!(!m.changes_lane(&ramp, &idm));
        for gap_t in [10.0, 20.0, 30.0, 40.0, 60.0, 90.0] {
            for gap_l in [10.0, 20.0, 40.0, 80.0] {
                let sc = Scene {
                    ego: lon(50.0, 24.0),
                    trailing: lon(50.0 - gap_t, 26.0),
                    lead: lon(50.0 + gap_l, 25.0),
                };
                let t_brakes = idm.accel(
                    26.0,
                    Some(Leader {
                        gap: gap_t - 4.5,
                        v: 24.0,
                    }),
                );
                let e_brakes = ego_idm.accel(
                    24.0,
                    Some(Leader {
                        gap: gap_l - 4.5,
                        v: 25.0,
                    }),
                );
                let want = t_brakes >= -4.0 && e_brakes >= -4.0;
                assert_eq!(m.changes_lane(&sc, &idm), want, "{gap_t} {gap_l}");
                let (next, beside) = m.step_beside(&sc, 1.0, &idm, &shape, 0.0, 0.2);
                assert_eq!(beside, !want);
                if want {
                    assert_eq!(next, m.step(&sc, 1.0, 0.0, 0.2));
                }
            }
        }
        // Past L (the ego ahead of both): L is the follower, judged by the ego's IDM.
        let sc = Scene {
            ego: lon(100.0, 30.0),
            trailing: lon(20.0, 25.0),
            lead: lon(95.0, 25.0),
        };
        assert!(!m.changes_lane(&sc, &idm));
        let sc = Scene {
            lead: lon(40.0, 25.0),
            ..sc
        };
        assert!(m.changes_lane(&sc, &idm));
    }

    /// The guard and the wall in the model: an ego beside T that never gets a gap stops
    /// with its front at the end, and braking for it is at least b_hard once begun.
    #[test]
    fn the_lane_end_stops_an_ego_that_gets_no_gap() {
        let mut m = model();
        m.accel_lane = Some(LaneModel {
            lane: AccelerationLane { end_s: 200.0 },
            b_safe: 4.0,
            b_hard: 6.0,
            ego_idm: m.trailing_idm,
        });
        let idm = m.trailing_idm;
        // T right beside the ego, both at 25 m/s (L far ahead): never a gap.
        let mut sc = Scene {
            ego: Lon {
                s: 100.0,
                v: 25.0,
                a: 0.5,
            },
            trailing: Lon {
                s: 100.0,
                v: 25.0,
                a: 0.0,
            },
            lead: Lon {
                s: 1000.0,
                v: 25.0,
                a: 0.0,
            },
        };
        let mut braking_began = false;
        for _ in 0..200 {
            // T kept beside by force (the rule is the ego's).
            sc.trailing.s = sc.ego.s;
            let (next, beside) = m.step_beside(&sc, 0.0, &idm, &YieldShape::CIDM, 0.0, 0.2);
            assert!(beside);
            let dv = (next.ego.v - sc.ego.v) / 0.2;
            if dv < 0.0 {
                braking_began = true;
                assert!(dv <= -6.0 + 1e-9 || next.ego.v == 0.0, "{dv}");
            } else {
                assert!(
                    !braking_began || sc.ego.v == 0.0,
                    "released at {}",
                    sc.ego.v
                );
            }
            assert!(next.ego.s + 2.25 <= 200.0 + 1e-9);
            // The commanded acceleration is the planner's, untouched.
            assert_eq!(next.ego.a, 0.5);
            sc = next;
        }
        // Stopped by the guard within its margin of the end.
        let room = 200.0 - sc.ego.s - 2.25;
        assert!(braking_began && sc.ego.v == 0.0);
        assert!((0.0..=0.5).contains(&room), "{room}");
    }
}
