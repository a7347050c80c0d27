//! Many built-in merge worlds stepped together, for gymnasium's vector API: one call steps
//! every world with its own jerk and resets the worlds whose trial ended on the call after
//! (gymnasium's "next step" autoreset), so that Python crosses into Rust once per batch,
//! not once per world.
//!
//! Each world's episodes are reproducible from the vector reset's seed alone: world `i`
//! draws every episode's world seed and true c from its own generator, seeded by
//! `splitmix64(seed, i)`; [`VecEnvCore::episode`] says which (seed, c) an episode is, and
//! [`EnvCore::reset`] with them is the same trial.

use crate::env::{EnvCore, EnvError};
use mergeplan::config::Config;
use mergeplan::experiment_config::splitmix64;
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use traffic::metrics::Termination;

/// How a world's episode ended, as a code per world: 0 it did not (or it was just reset).
pub fn termination_code(t: Option<Termination>) -> u8 {
    match t {
        None => 0,
        Some(Termination::PastMerge) => 1,
        Some(Termination::Collision) => 2,
        Some(Termination::TimeLimit) => 3,
    }
}

/// What one episode of one world is: its world seed and true c.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// The world's seed ([`EnvCore::reset`]'s).
    pub seed: u64,
    /// The trailing driver's true c.
    pub c: f64,
}

/// What ended an episode, per world, after a step (valid where `termination` is not 0).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Endings {
    /// [`termination_code`] of each world's step (0: still running or just reset).
    pub termination: Vec<u8>,
    /// The ended episode's trailing car braked hard.
    pub hard_brake: Vec<bool>,
    /// The ended episode came closer than the safety distance.
    pub close_approach: Vec<bool>,
    /// The ended episode's time to merge, s (NaN if the ego did not merge).
    pub time_to_merge: Vec<f64>,
    /// The ended episode's discounted return.
    pub discounted_return: Vec<f64>,
}

/// N worlds of one configuration; the batch buffers are reused from step to step.
#[derive(Debug)]
pub struct VecEnvCore {
    envs: Vec<EnvCore>,
    rngs: Vec<Xoshiro256PlusPlus>,
    episodes: Vec<Episode>,
    needs_reset: Vec<bool>,
    c_fixed: Option<f64>,
    c_values: Vec<f64>,
    /// Observations, `7 * n`, world-major.
    pub obs: Vec<f64>,
    /// Rewards of the last step.
    pub rewards: Vec<f64>,
    /// Terminated by the last step.
    pub terminated: Vec<bool>,
    /// Truncated by the last step.
    pub truncated: Vec<bool>,
    /// Worlds reset by the last step (their observation is the new episode's first).
    pub reset: Vec<bool>,
    /// What the last step ended.
    pub endings: Endings,
}

impl VecEnvCore {
    /// `n` worlds of `cfg`; `c`: every episode's true c, or `None` to draw it from
    /// `experiment.c_values`.
    pub fn new(cfg: Config, n: usize, c: Option<f64>) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::Value(
                "num_envs = 0 is out of range; allowed: 1 or more".into(),
            ));
        }
        if let Some(c) = c {
            check_c(c)?;
        }
        let c_values = cfg.experiment.c_values.clone();
        let env = EnvCore::new(cfg)?;
        Ok(VecEnvCore {
            envs: vec![env; n],
            rngs: (0..n)
                .map(|_| Xoshiro256PlusPlus::seed_from_u64(0))
                .collect(),
            episodes: vec![
                Episode {
                    seed: 0,
                    c: f64::NAN
                };
                n
            ],
            needs_reset: vec![true; n],
            c_fixed: c,
            c_values,
            obs: vec![0.0; 7 * n],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            reset: vec![false; n],
            endings: Endings {
                termination: vec![0; n],
                hard_brake: vec![false; n],
                close_approach: vec![false; n],
                time_to_merge: vec![f64::NAN; n],
                discounted_return: vec![f64::NAN; n],
            },
        })
    }

    /// The number of worlds.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Never true: there is at least one world.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The current episode of world `i`.
    pub fn episode(&self, i: usize) -> Episode {
        self.episodes[i]
    }

    /// World `i` itself.
    pub fn env(&self, i: usize) -> &EnvCore {
        &self.envs[i]
    }

    /// Seeds every world's generator from `seed` and starts a new episode in each, of true c
    /// `c` if given (this reset only), else the vector's own. The first observations are in
    /// [`VecEnvCore::obs`].
    pub fn reset(&mut self, seed: u64, c: Option<f64>) -> Result<(), EnvError> {
        if let Some(c) = c {
            check_c(c)?;
        }
        for i in 0..self.len() {
            self.rngs[i] = Xoshiro256PlusPlus::seed_from_u64(splitmix64(seed, i as u64));
            self.start(i, c)?;
            self.endings.termination[i] = 0;
        }
        Ok(())
    }

    /// Starts world `i`'s next episode: its first observation, reward 0, not ended, reset.
    fn start(&mut self, i: usize, c: Option<f64>) -> Result<(), EnvError> {
        let rng = &mut self.rngs[i];
        let seed = rng.next_u64();
        let c = match c.or(self.c_fixed) {
            Some(c) => c,
            None => self.c_values[rng.random_range(0..self.c_values.len())],
        };
        let obs = self.envs[i].reset(c, seed)?;
        self.episodes[i] = Episode { seed, c };
        self.needs_reset[i] = false;
        self.obs[7 * i..7 * i + 7].copy_from_slice(&obs);
        self.rewards[i] = 0.0;
        self.terminated[i] = false;
        self.truncated[i] = false;
        self.reset[i] = true;
        Ok(())
    }

    /// One planner step of every world, world `i` holding `jerks[i]`; a world whose
    /// episode ended on the previous call is reset instead (its jerk unused, reward 0).
    /// Nothing changes when a jerk is not finite or their number is wrong.
    pub fn step(&mut self, jerks: &[f64]) -> Result<(), EnvError> {
        if jerks.len() != self.len() {
            return Err(EnvError::Value(format!(
                "{} actions for {} environments",
                jerks.len(),
                self.len()
            )));
        }
        if let Some((i, j)) = jerks.iter().enumerate().find(|(_, j)| !j.is_finite()) {
            return Err(EnvError::Value(format!(
                "action of environment {i} is {j}; expected a finite jerk"
            )));
        }
        for (i, &jerk) in jerks.iter().enumerate() {
            self.endings.termination[i] = 0;
            if self.needs_reset[i] {
                self.start(i, None)?;
                continue;
            }
            let s = self.envs[i].step(jerk)?;
            self.obs[7 * i..7 * i + 7].copy_from_slice(&s.obs);
            self.rewards[i] = s.reward;
            self.terminated[i] = s.terminated;
            self.truncated[i] = s.truncated;
            self.reset[i] = false;
            if s.termination.is_some() {
                self.needs_reset[i] = true;
                let m = self.envs[i].metrics().expect("a running world");
                let e = &mut self.endings;
                e.termination[i] = termination_code(s.termination);
                e.hard_brake[i] = m.hard_brake;
                e.close_approach[i] = m.close_approach;
                e.time_to_merge[i] = m.time_to_merge.unwrap_or(f64::NAN);
                e.discounted_return[i] = m.discounted_return;
            }
        }
        Ok(())
    }
}

fn check_c(c: f64) -> Result<(), EnvError> {
    if (0.0..=1.0).contains(&c) {
        Ok(())
    } else {
        Err(EnvError::Value(format!(
            "c = {c} is out of range; allowed: [0, 1]"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_world_is_the_single_environment_of_its_episode_seed_and_c() {
        let cfg = Config::default();
        let mut v = VecEnvCore::new(cfg.clone(), 3, None).unwrap();
        v.reset(11, None).unwrap();
        // Each world replayed alone, episode after episode, with the (seed, c) the vector
        // reports and the same jerks.
        let mut alone: Vec<EnvCore> = (0..3).map(|_| EnvCore::new(cfg.clone()).unwrap()).collect();
        for (i, e) in alone.iter_mut().enumerate() {
            let ep = v.episode(i);
            assert_eq!(e.reset(ep.c, ep.seed).unwrap(), v.obs[7 * i..7 * i + 7]);
        }
        let (mut ended, mut cs) = (0, Vec::new());
        for k in 0..400 {
            let jerks: Vec<f64> = (0..3).map(|i| [0.6, -0.3, 0.0][(i + k / 7) % 3]).collect();
            v.step(&jerks).unwrap();
            for (i, e) in alone.iter_mut().enumerate() {
                let obs = if v.reset[i] {
                    let ep = v.episode(i);
                    cs.push(ep.c);
                    e.reset(ep.c, ep.seed).unwrap()
                } else {
                    let s = e.step(jerks[i]).unwrap();
                    assert_eq!(s.reward.to_bits(), v.rewards[i].to_bits());
                    assert_eq!(
                        (s.terminated, s.truncated),
                        (v.terminated[i], v.truncated[i])
                    );
                    assert_eq!(v.endings.termination[i], termination_code(s.termination));
                    ended += usize::from(s.termination.is_some());
                    s.obs
                };
                assert_eq!(obs, v.obs[7 * i..7 * i + 7], "world {i}, step {k}");
            }
        }
        assert!(ended >= 6, "{ended} episodes ended");
        // c is drawn from experiment.c_values (0 and 1).
        assert!(cs.contains(&0.0) && cs.contains(&1.0), "{cs:?}");
        // The same seed gives the same episodes; another seed others.
        let mut w = VecEnvCore::new(cfg.clone(), 3, None).unwrap();
        w.reset(11, None).unwrap();
        let mut x = VecEnvCore::new(cfg, 3, None).unwrap();
        x.reset(12, None).unwrap();
        let mut v2 = VecEnvCore::new(Config::default(), 3, None).unwrap();
        v2.reset(11, None).unwrap();
        for i in 0..3 {
            assert_eq!(w.episode(i), v2.episode(i));
            assert_ne!(w.episode(i).seed, x.episode(i).seed);
        }
    }

    #[test]
    fn bad_actions_change_nothing_and_say_which_world() {
        let mut v = VecEnvCore::new(Config::default(), 2, Some(1.0)).unwrap();
        v.reset(1, None).unwrap();
        let before = v.obs.clone();
        let err = v.step(&[0.0, f64::NAN]).unwrap_err();
        assert!(err.to_string().contains("environment 1"), "{err}");
        assert!(v.step(&[0.0]).is_err());
        assert_eq!(v.obs, before);
        assert!(VecEnvCore::new(Config::default(), 0, None).is_err());
        assert!(VecEnvCore::new(Config::default(), 2, Some(2.0)).is_err());
        assert_eq!(v.episode(0).c, 1.0);
    }
}
