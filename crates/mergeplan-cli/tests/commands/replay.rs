//! Traces, trajectory plots and replays of single trials: the trace's new columns against
//! the world's geometry and the trial's record, why `run` says a trial ended, the GIF's frame
//! count and timing and where it draws the vehicles (pixels of the decoded GIF against
//! `trace.csv`), the page's well-formedness, completeness and self-containedness, a scene of
//! many vehicles, replays of experiment trials re-run and checked against their stored row,
//! and the page in a real headless Chromium (skipped, visibly, where it is not installed;
//! `CHROMIUM_REQUIRED=1` makes that a failure).

use mergeplan::config::Config;
use mergeplan::experiment::{Hooks, StudyOptions, run_study};
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trace::{SafetyState, TrailingDecision, read_trace};
use mergeplan::trial::{experiment_trial, run_trial};
use mergeplan_viz::render::{
    self, Animation, Band, EGO_COLOR, Frame, Geometry, Lane, ReplayOptions, Rgb, Vehicle, c_color,
};
use mergeplan_viz::trial_replay::{
    self, PlaybackError, REPLAY_GIF, REPLAY_HTML, TRACE_CSV, TRIAL_JSON, TrialFile,
};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use traffic::road::{Lane as RoadLane, Road};

const BIN: &str = env!("CARGO_BIN_EXE_mergeplan");

/// A test's scratch directory (replays are megabytes): removed when the test passes, kept
/// for inspection when it fails.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = fs::remove_dir_all(&self.0);
        }
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

fn tmp(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("mergeplan-replay-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

fn small() -> Config {
    let mut cfg = Config::default();
    cfg.planner.search.max_queries = Some(40);
    cfg.filter.particles = 100;
    cfg
}

fn spec(strategy: StrategyName, c: f64, seed: u64) -> TrialSpec {
    TrialSpec {
        strategy,
        c_true: c,
        trial_id: 0,
        seed,
    }
}

/// A run directory written by the library as `run --out` writes it.
fn run_dir(name: &str, cfg: &Config, s: &TrialSpec, opts: &ReplayOptions) -> Scratch {
    let dir = tmp(name);
    let out = run_trial(cfg, s, true).unwrap();
    trial_replay::write_run_dir(&dir, cfg, s, &out, opts).unwrap();
    dir
}

/// The header of a CSV file.
fn header(path: &Path) -> Vec<String> {
    let text = fs::read_to_string(path).unwrap();
    text.lines()
        .next()
        .unwrap()
        .split(',')
        .map(String::from)
        .collect()
}

#[test]
fn trace_keeps_its_columns_and_adds_the_new_ones_at_the_end() {
    let cfg = small();
    let s = spec(StrategyName::Fixed1, 0.0, 3);
    let dir = run_dir("columns", &cfg, &s, &ReplayOptions::default());
    let old = "time,ego_s,ego_x,ego_y,ego_heading,ego_v,ego_a,ego_a_cmd,trailing_s,trailing_v,\
trailing_a,lead_s,lead_v,distance_et,obs_ego_s,obs_ego_v,obs_ego_a,obs_trailing_s,\
obs_trailing_v,obs_lead_s,obs_lead_v,jerk,accel_cmd,c_mean,c_q05,c_q95,plan_ms,iterations";
    let new = "trailing_x,trailing_y,trailing_heading,lead_x,lead_y,lead_heading,\
trailing_yields,trailing_decision,safety,collision,reward";
    // Then the driver parameters' columns, NaN unless learned, then the ego's lane as
    // observed, then T's c of the moment.
    let driver: Vec<String> = mergeplan::record::DRIVER_PARAM_NAMES
        .iter()
        .flat_map(|n| ["mean", "q05", "q95", "true"].map(|k| format!("{n}_{k}")))
        .collect();
    let want: Vec<String> = old
        .split(',')
        .chain(new.split(','))
        .map(String::from)
        .chain(driver)
        .chain(["obs_ego_beside", "trailing_c"].map(String::from))
        .collect();
    assert_eq!(header(&dir.join(TRACE_CSV)), want);
}

#[test]
fn trace_columns_agree_with_the_road_the_record_and_the_driver_model() {
    let cfg = small();
    let road = Road::new(&cfg.scenario.road).unwrap();
    for (strategy, c, seed) in [
        (StrategyName::Fixed1, 0.0, 3),
        (StrategyName::Learned, 1.0, 4),
    ] {
        let s = spec(strategy, c, seed);
        let out = run_trial(&cfg, &s, true).unwrap();
        let rows = out.trace.as_ref().unwrap();
        let r = &out.record;
        // Rewards: the returns are their plain and discounted sums.
        let sum: f64 = rows.iter().map(|x| x.reward).sum();
        let disc: f64 = rows
            .iter()
            .enumerate()
            .map(|(k, x)| cfg.reward.discount.powi(k as i32) * x.reward)
            .sum();
        approx::assert_relative_eq!(sum, r.undiscounted_return, max_relative = 1e-12);
        approx::assert_relative_eq!(disc, r.discounted_return, max_relative = 1e-12);
        for x in rows {
            // Lateral positions from the road geometry (main lane: y = 0, heading 0).
            let p = road.pose(RoadLane::Merge, x.ego_s);
            assert_eq!((x.ego_x, x.ego_y, x.ego_heading), (p.x, p.y, p.heading));
            assert_eq!(
                (x.trailing_x, x.trailing_y, x.trailing_heading),
                (x.trailing_s, 0.0, 0.0)
            );
            assert_eq!((x.lead_x, x.lead_y, x.lead_heading), (x.lead_s, 0.0, 0.0));
            assert_eq!(
                x.trailing_yields,
                x.trailing_decision == TrailingDecision::Yield
            );
            assert!(!x.collision);
        }
        // A driver with c = 0 never yields (TTM(E) >= 0 always).
        if c == 0.0 {
            assert!(rows.iter().all(|x| !x.trailing_yields));
        }
        // The initial decision is the C-IDM rule on the initial state.
        let x0 = &rows[0];
        let at = |s, v| traffic::vehicle::PathState { s, v };
        let d0 = traffic::cidm::decide(c, at(x0.ego_s, x0.ego_v), at(x0.trailing_s, x0.trailing_v));
        assert_eq!(x0.trailing_decision, TrailingDecision::from(d0));
        // The safety layer brakes only in trials with a close approach, first within one
        // planner step of it (it acts in the world step after the distance fell short).
        let first = rows.iter().find(|x| x.safety.braking()).map(|x| x.time);
        match r.close_approach_time {
            None => assert_eq!(first, None),
            Some(t) => {
                let f = first.expect("the layer braked");
                assert!(
                    f > t && f <= t + cfg.world.planner_dt + cfg.world.dt + 1e-9,
                    "{t} {f}"
                );
            }
        }
        if strategy == StrategyName::Fixed1 {
            // fixed1 against c = 0 brakes hard (the paper's point): the trailing car behind
            // is the one braked.
            assert!(
                rows.iter()
                    .any(|x| x.safety == SafetyState::BrakingTrailing)
            );
        }
    }
}

fn bin(args: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap()
}

#[test]
fn run_says_why_the_trial_ended_and_writes_every_file() {
    let dir = tmp("run-ended");
    let cfg = dir.join("c.toml");
    fs::write(
        &cfg,
        "[planner]\nmax_queries = 30\n[filter]\nparticles = 50\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let o = bin(&[
        "run",
        "--strategy",
        "learned",
        "--c",
        "1",
        "--seed",
        "2",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("ended:           merged and cleared (ego 60 m past the merge point) at "),
        "{text}"
    );
    for f in [
        TRACE_CSV,
        TRIAL_JSON,
        "config.toml",
        "estimation.png",
        "estimation.svg",
        "trajectory.png",
        "trajectory.svg",
        REPLAY_GIF,
        REPLAY_HTML,
    ] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
        assert!(
            text.contains(&format!("wrote {}", out_dir.join(f).display())),
            "{text}"
        );
    }
    // A time limit that ends the trial before the merge.
    fs::write(
        &cfg,
        "[planner]\nmax_queries = 30\n[world]\nmax_time = 2.0\n",
    )
    .unwrap();
    let o = bin(&[
        "run",
        "--strategy",
        "fixed0",
        "--c",
        "0",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("ended:           time limit (2 s) at 2.00 s"),
        "{text}"
    );
    // A bad speed is refused by name and range before the trial runs.
    let o = bin(&[
        "run",
        "--strategy",
        "fixed0",
        "--c",
        "0",
        "--replay-speed",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--replay-speed = 0 is out of range; allowed: [0.05, 100]"),
        "{err}"
    );
}

/// The decoded frames of a GIF: (width, height, delays, RGB frames).
fn decode(bytes: &[u8]) -> (u32, u32, Vec<u16>, Vec<Vec<u8>>) {
    let mut o = gif::DecodeOptions::new();
    o.set_color_output(gif::ColorOutput::RGBA);
    let mut d = o.read_info(bytes).unwrap();
    let (w, h) = (d.width() as u32, d.height() as u32);
    let (mut delays, mut frames) = (Vec::new(), Vec::new());
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!(
            (f.width as u32, f.height as u32, f.left, f.top),
            (w, h, 0, 0)
        );
        delays.push(f.delay);
        frames.push(
            f.buffer
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
        );
    }
    (w, h, delays, frames)
}

#[test]
fn gif_has_one_frame_per_step_at_real_time_divided_by_the_speed() {
    let cfg = small();
    let s = spec(StrategyName::Fixed0, 1.0, 5);
    let out = run_trial(&cfg, &s, true).unwrap();
    let rows = out.trace.unwrap();
    let scene = trial_replay::scene(&cfg, &s, &out.record, &rows);
    let n = rows.len();
    for (speed, stride) in [(1.0, 1usize), (2.0, 1), (0.5, 1), (25.0, 3)] {
        let opts = ReplayOptions {
            speed,
            ..ReplayOptions::default()
        };
        let (_, _, delays, frames) = decode(&render::gif_bytes(&scene, &opts).unwrap());
        assert_eq!(frames.len(), n.div_ceil(stride), "speed {speed}");
        // Real time: the delays add up to the simulated time shown, divided by the speed.
        let shown = frames.len() as f64 * stride as f64 * cfg.world.planner_dt;
        let total: f64 = delays.iter().map(|&d| d as f64 / 100.0).sum();
        assert!(
            (total - shown / speed).abs() <= 0.011,
            "speed {speed}: {total} vs {}",
            shown / speed
        );
        if stride == 1 {
            let each = (cfg.world.planner_dt / speed * 100.0).round() as u16;
            assert!(delays.iter().all(|&d| d == each), "{delays:?}");
        }
    }
}

/// Pixels of colour `c` (exactly) in the rows `rows` of an RGB frame of width `w`.
fn blob(frame: &[u8], w: u32, rows: std::ops::Range<u32>, c: Rgb) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for y in rows {
        for x in 0..w {
            let i = 3 * (y * w + x) as usize;
            if (frame[i], frame[i + 1], frame[i + 2]) == (c.0, c.1, c.2) {
                out.push((x as f64 + 0.5, y as f64 + 0.5));
            }
        }
    }
    out
}

/// Centroid and principal-axis angle (rad, image y down) of a set of pixels.
fn moments(px: &[(f64, f64)]) -> ((f64, f64), f64) {
    let n = px.len() as f64;
    let (mx, my) = px
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in px {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    ((mx, my), 0.5 * (2.0 * sxy).atan2(sxx - syy))
}

#[test]
fn gif_frame_draws_the_ego_where_trace_csv_puts_it_to_scale_and_turned() {
    let cfg = small();
    let s = spec(StrategyName::Learned, 0.0, 3);
    let opts = ReplayOptions::default();
    let dir = run_dir("pixels", &cfg, &s, &opts);
    let rows = read_trace(&dir.join(TRACE_CSV)).unwrap();
    let file: TrialFile =
        serde_json::from_str(&fs::read_to_string(dir.join(TRIAL_JSON)).unwrap()).unwrap();
    let scene = trial_replay::scene(&cfg, &s, &file.record, &rows);
    let geo = Geometry::of(&scene, &opts);
    let (w, h, _, frames) = decode(&fs::read(dir.join(REPLAY_GIF)).unwrap());
    assert_eq!((w, h), (geo.width, geo.height));
    let k = geo.scale;
    let road_rows = geo.header..geo.header + geo.road_height;
    let size = cfg.scenario.vehicle;
    // Frame 3: the ego on the curve of the merge lane (turned); the last frame: past the
    // merge point, straight.
    let last = rows.len() - 1;
    assert!(rows[3].ego_heading > 5f64.to_radians() && rows[last].ego_heading == 0.0);
    for i in [3usize, 20, last] {
        let r = &rows[i];
        let ego = blob(&frames[i], w, road_rows.clone(), EGO_COLOR);
        let ((ex, ey), angle) = moments(&ego);
        // The camera follows the ego along x: it is centred; y is the trace's, to scale.
        let want_y =
            geo.header as f64 + 0.5 * geo.road_height as f64 - (r.ego_y - geo.y_centre) * k;
        assert!((ex - 0.5 * w as f64).abs() < 1.5, "frame {i}: x {ex}");
        assert!((ey - want_y).abs() < 1.5, "frame {i}: y {ey} vs {want_y}");
        // Its real size and heading, pixel by pixel: the rectangle of the trace's pose and
        // the configured length and width, drawn at the camera and scale. Every pixel more
        // than 1.5 px inside it is the ego's colour (but the label in its middle), and no
        // pixel more than 1.5 px outside it is.
        let (sin_h, cos_h) = r.ego_heading.sin_cos();
        let margin = 2.0 / k;
        let (mut inside, mut wrong_in, mut wrong_out) = (0, 0, 0);
        for y in road_rows.clone() {
            for x in 0..w {
                let (dx, dy) = (
                    (x as f64 + 0.5 - 0.5 * w as f64) / k,
                    -(y as f64 + 0.5 - want_y) / k,
                );
                let along = dx * cos_h + dy * sin_h;
                let across = -dx * sin_h + dy * cos_h;
                let q = 3 * (y * w + x) as usize;
                let is_ego = frames[i][q..q + 3] == [EGO_COLOR.0, EGO_COLOR.1, EGO_COLOR.2];
                let label = along.hypot(across) * k < 8.0;
                if along.abs() < 0.5 * size.length - margin
                    && across.abs() < 0.5 * size.width - margin
                    && !label
                {
                    inside += 1;
                    wrong_in += usize::from(!is_ego);
                } else if (along.abs() > 0.5 * size.length + margin
                    || across.abs() > 0.5 * size.width + margin)
                    && is_ego
                {
                    wrong_out += 1;
                }
            }
        }
        assert!(inside > 100, "frame {i}: {inside} pixels inside");
        assert_eq!(
            (wrong_in, wrong_out),
            (0, 0),
            "frame {i}: pixels off the rectangle"
        );
        // Its heading (image y points down: the angle is minus the heading).
        assert!(
            (angle + r.ego_heading).abs() < 2f64.to_radians(),
            "frame {i}: {angle} vs {}",
            r.ego_heading
        );
        // The trailing car, shaded by its estimate, offset from the ego by the trace's
        // difference in x and y.
        let t = blob(&frames[i], w, road_rows.clone(), c_color(r.c_mean));
        let ((tx, ty), _) = moments(&t);
        assert!(
            ((tx - ex) - (r.trailing_x - r.ego_x) * k).abs() < 2.0,
            "frame {i}: dx"
        );
        assert!(
            ((ty - ey) + (r.trailing_y - r.ego_y) * k).abs() < 2.0,
            "frame {i}: dy"
        );
    }
}

/// Checks that `html` is well formed: every element closed in order (void elements and
/// `/>` aside), attributes quoted, script and style bodies skipped. Returns the elements'
/// names in document order.
fn well_formed(html: &str) -> Vec<String> {
    const VOID: [&str; 6] = ["meta", "input", "br", "img", "link", "hr"];
    let mut stack: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut rest = html;
    while let Some(lt) = rest.find('<') {
        rest = &rest[lt..];
        if rest.starts_with("<!DOCTYPE") || rest.starts_with("<!--") {
            let end = if rest.starts_with("<!--") {
                rest.find("-->").unwrap() + 3
            } else {
                rest.find('>').unwrap() + 1
            };
            rest = &rest[end..];
            continue;
        }
        let gt = rest.find('>').expect("a tag ends");
        let tag = &rest[1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack
                .pop()
                .unwrap_or_else(|| panic!("</{name}> closes nothing"));
            assert_eq!(open, name.trim(), "</{name}> closes <{open}>");
            continue;
        }
        let self_closing = tag.ends_with('/');
        let name: String = tag
            .split(|c: char| c.is_whitespace() || c == '/')
            .next()
            .unwrap()
            .to_string();
        assert!(
            !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric()),
            "bad tag <{tag}>"
        );
        // Attributes: name="value" pairs only.
        let attrs = tag[name.len()..].trim_end_matches('/');
        let mut a = attrs.trim();
        while !a.is_empty() {
            let eq = a
                .find('=')
                .unwrap_or_else(|| panic!("attribute without value in <{tag}>"));
            assert!(
                a[eq + 1..].starts_with('"'),
                "unquoted attribute in <{tag}>"
            );
            let close = a[eq + 2..].find('"').unwrap() + eq + 2;
            a = a[close + 1..].trim_start();
        }
        names.push(name.clone());
        if name == "script" || name == "style" {
            let end = rest
                .find(&format!("</{name}>"))
                .expect("raw text element closed");
            assert!(
                !rest[..end].contains('<') || name == "script" && !rest[..end].contains("</"),
                "markup inside <{name}>"
            );
            rest = &rest[end + name.len() + 3..];
            continue;
        }
        if !self_closing && !VOID.contains(&name.as_str()) {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
    names
}

#[test]
fn page_is_well_formed_self_contained_and_embeds_every_step() {
    let cfg = small();
    let s = spec(StrategyName::Learned, 1.0, 7);
    let dir = run_dir("page", &cfg, &s, &ReplayOptions::default());
    let html = fs::read_to_string(dir.join(REPLAY_HTML)).unwrap();
    let names = well_formed(&html);
    for must in [
        "html", "svg", "input", "button", "table", "script", "polygon",
    ] {
        assert!(names.iter().any(|n| n == must), "no <{must}>");
    }
    // No network and no other file: no URL scheme, no protocol-relative or file reference.
    for bad in [
        "http", "//", "src=", "href=", "url(", "@import", "<link", "<img", "<iframe",
    ] {
        assert!(!html.contains(bad), "the page contains `{bad}`");
    }
    // Every step: the embedded data has each row of trace.csv, at its time and position.
    let rows = read_trace(&dir.join(TRACE_CSV)).unwrap();
    let data = page_data(&html);
    let times = data["times"].as_array().unwrap();
    assert_eq!(times.len(), rows.len());
    for (k, r) in rows.iter().enumerate() {
        assert!(same(&times[k], r.time));
        let states = data["states"][k].as_array().unwrap();
        let ego = states.iter().find(|v| v["ego"] == true).unwrap();
        assert!(
            same(&ego["x"], r.ego_x) && same(&ego["y"], r.ego_y),
            "step {k}: {ego} vs {} {}",
            r.ego_x,
            r.ego_y
        );
        let t = states.iter().find(|v| v["id"] == "trailing").unwrap();
        assert!(same(&t["estimate"]["mean"], r.c_mean));
        // The step's picture: its header says its time.
        assert!(
            data["header"][k]
                .as_str()
                .unwrap()
                .contains(&format!("t = {:.2} s", r.time))
        );
        assert!(
            data["vehicles_svg"][k]
                .as_str()
                .unwrap()
                .contains("<polygon")
        );
    }
}

/// A number of the page's JSON equals `x`: the page writes the shortest text that reads back
/// as `x` (what a browser's parser does), but serde_json's default parser may land one unit
/// in the last place off, so that much is allowed and no more.
fn same(v: &serde_json::Value, x: f64) -> bool {
    let y = v.as_f64().unwrap();
    y == x || (y - x).abs() <= f64::EPSILON * x.abs()
}

/// The JSON data block of a replay page.
fn page_data(html: &str) -> serde_json::Value {
    let start = html
        .find(r#"<script type="application/json" id="replay-data">"#)
        .unwrap();
    let body = &html[start..];
    let json = &body[body.find('>').unwrap() + 1..body.find("</script>").unwrap()];
    serde_json::from_str(json).unwrap()
}

fn car(id: &str, ego: bool, x: f64, y: f64, heading: f64, c: Option<f64>) -> Vehicle {
    Vehicle {
        id: id.into(),
        label: id[..1].to_uppercase(),
        ego,
        x,
        y,
        heading,
        length: 4.5,
        width: 1.8,
        v: 25.0,
        a: 0.0,
        estimate: c.map(|m| Band {
            mean: m,
            q05: (m - 0.1).max(0.0),
            q95: (m + 0.1).min(1.0),
        }),
        c_true: c,
        info: vec![],
    }
}

#[test]
fn renderer_draws_any_number_of_vehicles_on_any_lanes() {
    // A stream of seven cars on a two-lane road: no merge, no trailing car, no trial.
    let frames: Vec<Frame> = (0..5)
        .map(|f| {
            let dx = 5.0 * f as f64;
            let mut vs = vec![car("ego", true, dx + 3.0, 0.0, 0.0, None)];
            for j in 0..6 {
                let c = j as f64 / 5.0;
                vs.push(car(
                    &format!("v{j}"),
                    false,
                    dx - 45.0 + 16.0 * j as f64,
                    if j % 2 == 0 { 0.0 } else { -3.5 },
                    0.0,
                    Some(c),
                ));
            }
            Frame {
                time: 0.1 * f as f64,
                vehicles: vs,
                command: None,
                alert: None,
                notes: vec![],
            }
        })
        .collect();
    let lane = |y: f64| Lane {
        name: format!("y{y}"),
        centre: (-200..=200).map(|x| (x as f64, y)).collect(),
        width: 3.5,
    };
    let scene = Animation {
        title: "a stream".into(),
        frame_dt: 0.1,
        d_safety: 10.0,
        command_max: 1.0,
        lanes: vec![lane(0.0), lane(-3.5)],
        landmarks: vec![],
        events: vec![],
        frames,
    };
    let opts = ReplayOptions::default();
    let geo = Geometry::of(&scene, &opts);
    let (w, _, _, frames) = decode(&render::gif_bytes(&scene, &opts).unwrap());
    assert_eq!(frames.len(), 5);
    let f = &scene.frames[4];
    let cam = Geometry::camera_x(f);
    for v in &f.vehicles {
        // A point inside the rectangle, clear of the label in its middle.
        let (px, py) = geo.image_pixel(cam, v.x + 0.35 * v.length, v.y);
        let i = 3 * (py as u32 * w + px as u32) as usize;
        let want = if v.ego {
            EGO_COLOR
        } else {
            c_color(v.estimate.unwrap().mean)
        };
        assert_eq!(
            (frames[4][i], frames[4][i + 1], frames[4][i + 2]),
            (want.0, want.1, want.2),
            "{}",
            v.id
        );
    }
    let html = render::html_page(&scene, &opts).unwrap();
    well_formed(&html);
    let data = page_data(&html);
    for k in 0..5 {
        let svg = data["vehicles_svg"][k].as_str().unwrap();
        assert_eq!(
            svg.matches(r#"class="hit""#).count(),
            7,
            "one hover area per vehicle"
        );
    }
}

#[test]
fn experiment_trials_replay_bit_identically_or_say_why_not() {
    let dir = tmp("experiment");
    let exp = dir.join("exp");
    let mut cfg = small();
    cfg.experiment.trials = 2;
    cfg.experiment.strategies = vec![StrategyName::Fixed0, StrategyName::Learned];
    let opts = StudyOptions {
        plots: false,
        ..StudyOptions::new(exp.clone())
    };
    run_study(
        &opts,
        &cfg.experiment,
        cfg.to_toml_string(),
        |s: &TrialSpec| experiment_trial(&cfg, s),
        &Hooks::SILENT,
    )
    .unwrap();
    let ro = ReplayOptions::default();
    let r =
        trial_replay::replay_experiment_trial(&exp, StrategyName::Learned, 1, None, &ro).unwrap();
    assert_eq!(r.dir, exp.join("replays").join("learned-1"));
    assert_eq!(
        (r.spec.strategy, r.spec.trial_id),
        (StrategyName::Learned, 1)
    );
    for f in [
        TRACE_CSV,
        TRIAL_JSON,
        REPLAY_GIF,
        REPLAY_HTML,
        "trajectory.png",
        "estimation.png",
    ] {
        assert!(r.dir.join(f).is_file(), "{f}");
    }
    // The replay directory is a run directory: `replay DIR` redraws the same GIF.
    let gif = fs::read(r.dir.join(REPLAY_GIF)).unwrap();
    fs::remove_file(r.dir.join(REPLAY_GIF)).unwrap();
    trial_replay::rewrite_run_dir(&r.dir, &ro).unwrap();
    assert_eq!(fs::read(r.dir.join(REPLAY_GIF)).unwrap(), gif);
    // A trial outside the plan, and a stored row the re-run does not reproduce.
    let e = trial_replay::replay_experiment_trial(&exp, StrategyName::Oracle, 0, None, &ro)
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("allowed: --trial 0 ..= 1 and --strategy one of fixed0, learned"),
        "{e}"
    );
    let e = trial_replay::replay_experiment_trial(&exp, StrategyName::Fixed0, 2, None, &ro)
        .unwrap_err();
    assert!(matches!(e, PlaybackError::NoSuchTrial { .. }), "{e}");
    let trials = exp.join("trials.csv");
    let text = fs::read_to_string(&trials).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let cols: Vec<&str> = lines[0].split(',').collect();
    let steps = cols.iter().position(|c| *c == "steps").unwrap();
    let row = lines
        .iter()
        .position(|l| l.starts_with("fixed0,") && l.split(',').nth(2) == Some("0"))
        .unwrap();
    let mut cells: Vec<String> = lines[row].split(',').map(String::from).collect();
    cells[steps] = "999".into();
    lines[row] = cells.join(",");
    fs::write(&trials, lines.join("\n") + "\n").unwrap();
    let e = trial_replay::replay_experiment_trial(&exp, StrategyName::Fixed0, 0, None, &ro)
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, PlaybackError::NotReproduced { .. }) && msg.contains("steps: stored 999"),
        "{msg}"
    );
    // Through the binary: an experiment directory needs --trial and --strategy.
    let o = bin(&["replay", exp.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("pass --trial K --strategy NAME"));
    let o = bin(&["replay", dir.join("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a trial's directory"));
}

/// Chromium, or None after printing the skip line (uncaptured), unless
/// `CHROMIUM_REQUIRED=1`.
fn chromium() -> Option<PathBuf> {
    let found = ["chromium", "chromium-browser"].iter().find_map(|name| {
        std::env::var_os("PATH").and_then(|paths| {
            std::env::split_paths(&paths)
                .map(|p| p.join(name))
                .find(|p| p.is_file())
        })
    });
    if found.is_none() {
        if std::env::var("CHROMIUM_REQUIRED").is_ok_and(|v| v == "1") {
            panic!("CHROMIUM_REQUIRED=1 but chromium was not found (apt-get install -y chromium)");
        }
        use std::io::Write;
        // Straight to the stream: libtest captures eprintln! of passing tests.
        let _ = writeln!(
            std::io::stderr(),
            "skipped: chromium not found, the replay page was not opened in a browser (apt-get install -y chromium)"
        );
    }
    found
}

/// Headless Chromium on `page` with URL fragment `fragment`, its own throw-away profile
/// `profile` and no network services; `mode` is `--screenshot=FILE` or `--dump-dom`.
fn chromium_on(
    chrome: &Path,
    page: &Path,
    fragment: &str,
    profile: &Path,
    mode: &str,
) -> std::process::Output {
    Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(mode)
        .arg("--window-size=1000,760")
        .arg(format!("file://{}#{fragment}", page.display()))
        .output()
        .unwrap()
}

/// A screenshot of `page` opened with `fragment`, decoded to (width, height, RGB).
fn screenshot(chrome: &Path, page: &Path, fragment: &str, out: &Path) -> (u32, u32, Vec<u8>) {
    let o = chromium_on(
        chrome,
        page,
        fragment,
        &out.with_extension("profile"),
        &format!("--screenshot={}", out.display()),
    );
    assert!(
        out.is_file(),
        "no screenshot: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dec = png::Decoder::new(fs::File::open(out).unwrap());
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let rgb = buf[..info.buffer_size()]
        .chunks_exact(ch)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, rgb)
}

/// Pixels within `tol` of colour `c`.
fn near(img: &[u8], w: u32, c: Rgb, tol: i32) -> Vec<(f64, f64)> {
    img.chunks_exact(3)
        .enumerate()
        .filter(|(_, p)| {
            (p[0] as i32 - c.0 as i32).abs() <= tol
                && (p[1] as i32 - c.1 as i32).abs() <= tol
                && (p[2] as i32 - c.2 as i32).abs() <= tol
        })
        .map(|(i, _)| ((i as u32 % w) as f64, (i as u32 / w) as f64))
        .collect()
}

#[test]
fn page_in_headless_chromium_moves_the_vehicles_with_the_slider() {
    let Some(chrome) = chromium() else { return };
    let cfg = small();
    let s = spec(StrategyName::Fixed1, 0.0, 3);
    let dir = run_dir("chromium", &cfg, &s, &ReplayOptions::default());
    let page = dir.join(REPLAY_HTML);
    let rows = read_trace(&dir.join(TRACE_CSV)).unwrap();
    // The page after its script ran: at step 0, and with the slider advanced to step 25
    // (the fragment sets the slider and fires its `input` event, as dragging it does).
    let dom = |fragment: &str, name: &str| {
        let o = chromium_on(&chrome, &page, fragment, &dir.join(name), "--dump-dom");
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let d0 = dom("", "dom0.profile");
    let d1 = dom("step=25", "dom1.profile");
    assert!(
        d0.contains(r#"data-step="0""#),
        "{}",
        &d0[..d0.len().min(400)]
    );
    assert!(
        d1.contains(r#"data-step="25""#),
        "{}",
        &d1[..d1.len().min(400)]
    );
    assert!(
        d1.contains(&format!(
            "t = {:.2} s, step 26 of {}",
            rows[25].time,
            rows.len()
        )),
        "the clock shows the slider's step"
    );
    let (w, h, a) = screenshot(&chrome, &page, "", &dir.join("t0.png"));
    let (_, _, b) = screenshot(&chrome, &page, "step=25", &dir.join("t1.png"));
    assert_eq!(a.len(), (w * h * 3) as usize);
    // The ego (its colour, exactly as the page fills it) is on screen in both, and higher up
    // after the slider moved: it drove up the merge lane towards the main lane.
    // Pixels of the ego's colour in one shot and not the other: the car at t = 0 and at t1
    // (legend swatches of the same colour are in both and cancel out).
    let (ea, eb) = (near(&a, w, EGO_COLOR, 2), near(&b, w, EGO_COLOR, 2));
    let set = |v: &[(f64, f64)]| {
        v.iter()
            .map(|p| (p.0 as u32, p.1 as u32))
            .collect::<std::collections::HashSet<_>>()
    };
    let (sa, sb) = (set(&ea), set(&eb));
    let only = |x: &std::collections::HashSet<(u32, u32)>,
                y: &std::collections::HashSet<(u32, u32)>| {
        x.difference(y)
            .map(|p| (p.0 as f64, p.1 as f64))
            .collect::<Vec<_>>()
    };
    let (ca, cb) = (only(&sa, &sb), only(&sb, &sa));
    let size = cfg.scenario.vehicle;
    assert!(
        ca.len() > 100 && cb.len() > 100,
        "{} {}",
        ca.len(),
        cb.len()
    );
    let ((_, ya), _) = moments(&ca);
    let ((_, yb), _) = moments(&cb);
    let scene = trial_replay::scene(
        &cfg,
        &s,
        &trial_replay::read_trial_file(&dir).unwrap().record,
        &rows,
    );
    let k = Geometry::of(&scene, &ReplayOptions::default()).scale;
    let want = (rows[25].ego_y - rows[0].ego_y) * k;
    // Legend swatches are in both shots and do not move; the moved part is the car.
    let moved = ya - yb;
    assert!(
        (moved - want).abs() < 0.25 * want.abs() + 3.0,
        "ego moved {moved} px, trace says {want}"
    );
    // And the picture changed (road, other vehicles, the clock).
    let changed = a
        .chunks_exact(3)
        .zip(b.chunks_exact(3))
        .filter(|(p, q)| p != q)
        .count();
    assert!(
        changed > (size.length * size.width * k * k) as usize * 3,
        "{changed} pixels changed"
    );
}
