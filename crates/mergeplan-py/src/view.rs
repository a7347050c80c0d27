//! The environment drawn as `mergeplan replay` draws a trial: the present moment as the last
//! frame of the replay view ([`mergeplan_replay::scene`]) of the trial's trace so far, so
//! that the road, the scale and the colours are the replay's.

use crate::env::{EnvCore, EnvError, termination_name};
use mergeplan_replay::render::{ReplayOptions, frame_rgb};
use mergeplan_replay::scene::{Story, events, scene_of};

/// The present moment of `core`'s trial as an RGB image: `(width, height, pixels)`, rows
/// from the top, 3 bytes per pixel. Needs a trial started with recording on
/// ([`EnvCore::set_recording`]).
pub fn render_rgb(core: &EnvCore, opts: &ReplayOptions) -> Result<(u32, u32, Vec<u8>), EnvError> {
    let (Some(trace), Some(now), Some(m)) = (core.trace(), core.current_row(), core.metrics())
    else {
        return Err(EnvError::State(
            "render() before reset(), or without render_mode=\"rgb_array\"".into(),
        ));
    };
    let mut rows = trace.to_vec();
    rows.push(now);
    let ended = m
        .termination
        .map(|t| format!(", {}", termination_name(t)))
        .unwrap_or_default();
    let story = Story {
        title: format!(
            "MergeEnv, true c = {}, seed {}{ended}",
            core.c(),
            core.seed()
        ),
        c_true: core.cooperation_now().unwrap_or(core.c()),
        sidm: false,
        events: events(
            m.time_to_merge,
            None,
            m.first_close_approach_time,
            m.first_hard_brake_time,
        ),
    };
    let anim = scene_of(core.config(), &story, &rows);
    frame_rgb(&anim, opts, rows.len() - 1).map_err(|e| EnvError::Value(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use mergeplan::config::Config;
    use mergeplan_replay::render::{EGO_COLOR, Geometry};

    #[test]
    fn the_ego_is_drawn_where_the_world_has_it_and_moves_with_it() {
        let mut env = EnvCore::new(Config::default()).unwrap();
        assert!(render_rgb(&env, &ReplayOptions::default()).is_err());
        env.set_recording(true);
        env.reset(1.0, 4).unwrap();
        let opts = ReplayOptions::default();
        let mut frames = Vec::new();
        for step in 0..12 {
            let (w, h, rgb) = render_rgb(&env, &opts).unwrap();
            assert_eq!(rgb.len(), 3 * w as usize * h as usize);
            // A pixel inside the ego, behind its centre (where its label is), through the
            // replay's own geometry.
            let now = env.current_row().unwrap();
            let mut rows = env.trace().unwrap().to_vec();
            rows.push(now);
            let story = Story {
                title: String::new(),
                c_true: 1.0,
                sidm: false,
                events: vec![],
            };
            let anim = scene_of(env.config(), &story, &rows);
            let geo = Geometry::of(&anim, &opts);
            let cam = Geometry::camera_x(anim.frames.last().unwrap());
            let (bx, by) = (
                now.ego_x - 1.5 * now.ego_heading.cos(),
                now.ego_y - 1.5 * now.ego_heading.sin(),
            );
            let (px, py) = geo.image_pixel(cam, bx, by);
            let i = 3 * (py as usize * w as usize + px as usize);
            assert_eq!(
                (rgb[i], rgb[i + 1], rgb[i + 2]),
                (EGO_COLOR.0, EGO_COLOR.1, EGO_COLOR.2),
                "step {step}"
            );
            frames.push(rgb);
            env.step(0.6).unwrap();
        }
        assert_eq!(env.trace().unwrap().len(), 12);
        // The scene moves: the other cars pass the camera that follows the ego.
        assert_ne!(frames[0], frames[11]);
        // A new trial starts a new trace.
        env.reset(0.0, 5).unwrap();
        assert_eq!(env.trace().unwrap().len(), 0);
    }
}
