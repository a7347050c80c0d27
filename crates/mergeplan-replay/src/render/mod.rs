//! Replays of a trial a person can watch: an animated GIF (`replay.gif`) and one
//! self-contained HTML page (`replay.html`) of the same top-down view, drawn to scale from a
//! [`Animation`], a list of vehicles per frame.
//!
//! The renderer knows no world and no trial: an [`Animation`] is plain data (lanes as centre
//! lines with a width, vehicles as oriented rectangles with their state), so the three-car
//! merge, a traffic stream or a SUMO trial render the same way once they fill one in
//! ([`crate::trial_replay`] does it for a trial of this crate).
//!
//! What a frame shows: the lanes (asphalt, solid edges, dashed where two lanes share the
//! road), landmarks (the merge point), every vehicle as a rectangle of its real length and
//! width turned to its heading, the ego in one colour and every other vehicle shaded by its
//! current cooperation estimate (grey without one) with a small bar for its 90 % band and the
//! true value as a red tick, the line from the ego to the nearest vehicle with its length
//! (red under the safety distance), the planner's command as an arrow under the ego, the
//! simulation time, the safety layer's alerts and a legend with a scale bar. The camera
//! follows the ego along x at a fixed scale; y is fixed for the whole replay (the band the
//! vehicles use), so the road does not move up and down.
//!
//! Frames are the scene's frames (one per simulation step), shown at real time divided by a
//! speed factor; above 50 frames per second (GIF's shortest delay that viewers honour is
//! 20 ms) every `stride`-th frame is kept ([`ReplayOptions::stride`]).
//!
//! ```
//! use mergeplan_replay::render::{Frame, Lane, ReplayOptions, Animation, Vehicle};
//! let car = |id: &str, x: f64, ego: bool| Vehicle {
//!     id: id.into(), label: id[..1].to_uppercase(), ego, x, y: 0.0, heading: 0.0,
//!     length: 4.5, width: 1.8, v: 20.0, a: 0.0, estimate: None, c_true: None, info: vec![],
//! };
//! let frames = (0..10)
//!     .map(|i| Frame {
//!         time: 0.2 * i as f64,
//!         vehicles: vec![car("ego", 4.0 * i as f64, true), car("other", 4.0 * i as f64 + 30.0, false)],
//!         command: None,
//!         alert: None,
//!         notes: vec![],
//!     })
//!     .collect();
//! let scene = Animation {
//!     title: "two cars".into(),
//!     frame_dt: 0.2,
//!     d_safety: 15.0,
//!     command_max: 1.0,
//!     lanes: vec![Lane { name: "main".into(), centre: vec![(-100.0, 0.0), (200.0, 0.0)], width: 3.5 }],
//!     landmarks: vec![],
//!     events: vec![],
//!     frames,
//! };
//! let opts = ReplayOptions::default();
//! let gif = mergeplan_replay::render::gif_bytes(&scene, &opts).unwrap();
//! assert_eq!(&gif[..6], b"GIF89a");
//! let html = mergeplan_replay::render::html_page(&scene, &opts).unwrap();
//! assert!(html.starts_with("<!DOCTYPE html>"));
//! ```

mod html;
mod layout;
mod raster;

pub use html::html_page;
pub use layout::{Geometry, Rgb, c_color, corners};
pub use raster::{EGO_COLOR, OFF_ROAD_COLOR, ROAD_COLOR, frame_rgb, gif_bytes, write_png};

/// The embedded font (DejaVu Sans) could not be registered with plotters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("cannot register the embedded font DejaVu Sans")]
pub struct FontError;

/// Registers DejaVu Sans (regular and bold) as plotters' `sans-serif` family, once per
/// process; every drawing function calls it, so that text renders with no system fonts.
pub fn register_fonts() -> Result<(), FontError> {
    use plotters::style::FontStyle;
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
            && plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
                .is_ok()
    });
    if ok { Ok(()) } else { Err(FontError) }
}

use bounds::{Interval, RangeError, check, check_int};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Everything a replay draws. Coordinates in m (x along the road, y to the left), headings
/// in rad counter-clockwise from +x, times in s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Animation {
    /// One line naming what is replayed (strategy, true c, seed, ...).
    pub title: String,
    /// Simulated time between consecutive frames.
    pub frame_dt: f64,
    /// The distance under which the ego-to-nearest line turns red.
    pub d_safety: f64,
    /// |command| drawn as the longest arrow (e.g. the jerk limit).
    pub command_max: f64,
    /// The road's lanes.
    pub lanes: Vec<Lane>,
    /// Marked points of the road (e.g. the merge point).
    pub landmarks: Vec<Landmark>,
    /// Moments marked on the time axis (merge, hard brake).
    pub events: Vec<Event>,
    /// The frames, in time order.
    pub frames: Vec<Frame>,
}

/// A lane: its centre line (at least two points, in driving order) and its width.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lane {
    /// Name shown nowhere but kept for tools.
    pub name: String,
    /// Centre line, m.
    pub centre: Vec<(f64, f64)>,
    /// Width, m.
    pub width: f64,
}

/// A marked point of the road.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Landmark {
    /// Its label.
    pub label: String,
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
}

/// A moment of the replay marked on the time axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Simulation time, s.
    pub time: f64,
    /// What happened (`merge`, `hard brake`).
    pub label: String,
}

/// One frame: the simulation time, every vehicle, and what the planner commanded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Simulation time, s.
    pub time: f64,
    /// The vehicles (any number; at most one with `ego`).
    pub vehicles: Vec<Vehicle>,
    /// The ego's command of this step (drawn as an arrow under the ego), if any.
    pub command: Option<Command>,
    /// An alert shown in red in the header (e.g. the safety layer braking).
    pub alert: Option<String>,
    /// Short status notes shown in the header (e.g. the trailing driver's decision).
    pub notes: Vec<String>,
}

/// The ego's command in a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// Symbol shown with the value (`j`, `a_cmd`).
    pub symbol: String,
    /// Value; positive points forward.
    pub value: f64,
    /// Unit shown with the value.
    pub unit: String,
}

/// One vehicle in one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vehicle {
    /// Stable identifier across frames.
    pub id: String,
    /// Short label drawn on the vehicle (one or two characters).
    pub label: String,
    /// The ego (drawn in [`EGO_COLOR`]; the camera follows it).
    pub ego: bool,
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
    /// Length, m.
    pub length: f64,
    /// Width, m.
    pub width: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Acceleration, m/s^2.
    pub a: f64,
    /// The current estimate of its cooperation level, if anything estimates it.
    pub estimate: Option<Band>,
    /// Its true cooperation level, if it has one.
    pub c_true: Option<f64>,
    /// Further state shown on hover and in the page's table (name, value).
    pub info: Vec<(String, String)>,
}

/// An estimate: mean and 90 % band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// Posterior mean.
    pub mean: f64,
    /// 5 % quantile.
    pub q05: f64,
    /// 95 % quantile.
    pub q95: f64,
}

/// How a replay is drawn and timed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayOptions {
    /// Playback speed relative to real time, [`MIN_SPEED`] ..= [`MAX_SPEED`].
    pub speed: f64,
    /// Image width, px.
    pub width: u32,
    /// Road stretch shown across the width at most, m (the scale also fits the height).
    pub view_length: f64,
}

/// Slowest playback speed factor.
pub const MIN_SPEED: f64 = 0.05;
/// Fastest playback speed factor.
pub const MAX_SPEED: f64 = 100.0;
/// Shortest frame delay a GIF viewer honours, s (browsers stretch shorter ones to 0.1 s).
pub const MIN_FRAME_DELAY: f64 = 0.02;

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            speed: 1.0,
            width: 960,
            view_length: 130.0,
        }
    }
}

impl ReplayOptions {
    /// Checks the options; the error names the option (`speed`, `width`, `view_length`) and
    /// its allowed range.
    pub fn validate(&self) -> Result<(), ReplayError> {
        check("speed", self.speed, Interval::closed(MIN_SPEED, MAX_SPEED))?;
        check_int("width", self.width, 320, 4096)?;
        check(
            "view_length",
            self.view_length,
            Interval::closed(10.0, 5000.0),
        )?;
        Ok(())
    }

    /// Every how many scene frames one is drawn: 1 unless real time divided by the speed
    /// would show frames faster than [`MIN_FRAME_DELAY`].
    ///
    /// ```
    /// use mergeplan_replay::render::ReplayOptions;
    /// let o = |speed| ReplayOptions { speed, ..ReplayOptions::default() };
    /// assert_eq!(o(1.0).stride(0.2), 1);
    /// assert_eq!(o(10.0).stride(0.2), 1); // 20 ms per frame
    /// assert_eq!(o(25.0).stride(0.2), 3); // 8 ms would be too fast: 24 ms
    /// ```
    pub fn stride(&self, frame_dt: f64) -> usize {
        let per_frame = frame_dt / self.speed;
        if per_frame >= MIN_FRAME_DELAY * (1.0 - 1e-9) {
            1
        } else {
            (MIN_FRAME_DELAY / per_frame * (1.0 - 1e-9)).ceil() as usize
        }
    }

    /// The indices of the scene frames drawn, for `n` frames of `frame_dt`.
    pub fn frame_indices(&self, n: usize, frame_dt: f64) -> Vec<usize> {
        (0..n).step_by(self.stride(frame_dt)).collect()
    }
}

/// Why a replay could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// An option out of range (the message starts with the option's name).
    #[error(transparent)]
    Option(#[from] RangeError),
    /// The scene cannot be drawn.
    #[error("cannot draw the replay: {0}")]
    Animation(String),
    /// The embedded font could not be registered.
    #[error(transparent)]
    Font(#[from] FontError),
    /// Drawing or encoding failed.
    #[error("cannot encode the replay: {0}")]
    Encode(String),
    /// Writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

impl Animation {
    /// Checks that the scene can be drawn: frames, finite positions, sizes and times.
    pub fn validate(&self) -> Result<(), ReplayError> {
        let bad = |m: String| Err(ReplayError::Animation(m));
        if self.frames.is_empty() {
            return bad("no frames".into());
        }
        if !(self.frame_dt.is_finite() && self.frame_dt > 0.0) {
            return bad(format!("frame_dt = {} must be positive", self.frame_dt));
        }
        for (i, f) in self.frames.iter().enumerate() {
            if !f.time.is_finite() {
                return bad(format!("frame {i}: time = {}", f.time));
            }
            if f.vehicles.iter().filter(|v| v.ego).count() > 1 {
                return bad(format!("frame {i}: more than one ego"));
            }
            for v in &f.vehicles {
                let finite = [v.x, v.y, v.heading].iter().all(|z| z.is_finite());
                if !(finite && v.length > 0.0 && v.width > 0.0) {
                    return bad(format!(
                        "frame {i}, vehicle {}: position ({}, {}), heading {}, size {} x {}",
                        v.id, v.x, v.y, v.heading, v.length, v.width
                    ));
                }
            }
        }
        for l in &self.lanes {
            if l.centre.len() < 2 || l.width.is_nan() || l.width <= 0.0 {
                return bad(format!("lane {}: needs two points and a width", l.name));
            }
        }
        Ok(())
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename, so a reader never sees
/// a half-written replay.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ReplayError> {
    let io = |source| ReplayError::Io {
        path: path.to_path_buf(),
        source,
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}
