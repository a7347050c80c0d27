//! A trial's replay files: the files of a `mergeplan run --out DIR` directory (the trace, the
//! configuration and the trial's record, the estimation and trajectory plots, the replays),
//! redrawing them from those files (`mergeplan replay DIR`), and replaying any trial of an
//! experiment directory by re-running it from its seed and the stored `config.toml`
//! (`mergeplan replay EXPDIR --trial K --strategy NAME`), checked against its stored row.
//!
//! The frames themselves come from [`mergeplan_replay::scene`] (re-exported here as
//! [`scene`]): the replay view is its own crate, which the Python package shares.

use crate::plot::{
    PlotError, TrajectoryPoint, TrialMarks, estimation_marked, register_fonts, trajectory,
};
use mergeplan::config::{Config, ConfigError};
use mergeplan::experiment_config::plan_trials;
use mergeplan::record::{DriverPoint, EstimatePoint, StrategyName, TrialRecord, TrialSpec};
use mergeplan::store::{CONFIG_TOML, StoreError, TRIALS_CSV, read_text, read_trials};
use mergeplan::trace::{TraceError, TraceRow, read_trace, write_trace};
use mergeplan::trial::{TrialError, TrialOutcome, run_trial};
use mergeplan_replay::render::{self, ReplayError, ReplayOptions};
pub use mergeplan_replay::scene::{LANE_WIDTH, scene};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use traffic::metrics::Termination;

/// The trace of a run directory.
pub const TRACE_CSV: &str = "trace.csv";
/// The trial's spec, record and ending in a run directory.
pub const TRIAL_JSON: &str = "trial.json";
/// The animated replay.
pub const REPLAY_GIF: &str = "replay.gif";
/// The replay page.
pub const REPLAY_HTML: &str = "replay.html";
/// Stem of the trajectory plot (`.png`, `.svg`).
pub const TRAJECTORY: &str = "trajectory";
/// Stem of the estimation plot (`.png`, `.svg`).
pub const ESTIMATION: &str = "estimation";
/// Where replays of an experiment's trials go by default: `EXPDIR/replays/STRATEGY-K/`.
pub const REPLAYS_DIR: &str = "replays";

/// `trial.json`: what identifies the trial, its summary row and how it ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialFile {
    /// The trial.
    pub spec: TrialSpec,
    /// Its summary row.
    pub record: TrialRecord,
    /// Why it ended.
    pub termination: Option<Termination>,
    /// Simulated time at its end, s.
    pub end_time: f64,
}

/// Why a replay could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlaybackError {
    /// The configuration is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The trial could not run.
    #[error(transparent)]
    Trial(#[from] TrialError),
    /// The trace could not be read or written.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// An experiment file could not be read.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The replay could not be drawn or written.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// `trial.json` is unreadable.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A file system error.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The directory is neither a run directory nor an experiment directory.
    #[error(
        "{0} is not a trial's directory (no {TRACE_CSV} and {TRIAL_JSON} from `mergeplan run --out`) \
         nor an experiment directory (no {TRIALS_CSV}); for an experiment pass --trial K --strategy NAME"
    )]
    NotATrialDir(PathBuf),
    /// An experiment directory without `--trial` and `--strategy`.
    #[error(
        "{0} is an experiment directory: pass --trial K --strategy NAME to replay one of its trials"
    )]
    NeedTrial(PathBuf),
    /// The experiment has no such trial.
    #[error(
        "--trial = {trial_id} with --strategy {strategy} is not in the experiment's plan; allowed: --trial 0 ..= {last} and --strategy one of {strategies}"
    )]
    NoSuchTrial {
        /// The strategy asked for.
        strategy: StrategyName,
        /// The trial asked for.
        trial_id: u64,
        /// The last trial of the plan.
        last: u64,
        /// The plan's strategies.
        strategies: String,
    },
    /// The trial is planned but has no row in `trials.csv` yet.
    #[error(
        "trial {strategy} #{trial_id} has no row in {path} yet (unfinished run?): nothing to check the re-run against"
    )]
    NotRun {
        /// The strategy.
        strategy: StrategyName,
        /// The trial.
        trial_id: u64,
        /// The trials file.
        path: PathBuf,
    },
    /// The re-run's record differs from the stored row.
    #[error("re-running {strategy} #{trial_id} did not reproduce its stored row ({fields}){hint}")]
    NotReproduced {
        /// The strategy.
        strategy: StrategyName,
        /// The trial.
        trial_id: u64,
        /// The fields that differ, with both values.
        fields: String,
        /// Why, when known.
        hint: String,
    },
    /// A dry-run directory has no real trials to replay.
    #[error("{0} holds a dry run (synthetic trials): there is no simulation to replay")]
    DryRun(PathBuf),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> PlaybackError + '_ {
    move |source| PlaybackError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The merge and first hard brake of a trial.
pub fn marks(record: &TrialRecord) -> TrialMarks {
    TrialMarks {
        merge_time: record.time_to_merge,
        hard_brake_time: record.hard_brake_time,
    }
}

/// The trajectory plot's points of a trace.
pub fn trajectory_points(rows: &[TraceRow]) -> Vec<TrajectoryPoint> {
    rows.iter()
        .map(|r| TrajectoryPoint {
            time: r.time,
            ego_s: r.ego_s,
            trailing_s: r.trailing_s,
            lead_s: r.lead_s,
            distance_et: r.distance_et,
        })
        .collect()
}

/// The cooperation estimates of a trace (the rows that have one).
pub fn estimates(rows: &[TraceRow]) -> Vec<EstimatePoint> {
    rows.iter()
        .filter(|r| r.c_mean.is_finite())
        .map(|r| EstimatePoint {
            time: r.time,
            mean: r.c_mean,
            q05: r.c_q05,
            q95: r.c_q95,
            driver: driver_point(r),
        })
        .collect()
}

/// The learned driver parameters of a trace row (`None` when none is learned).
fn driver_point(r: &TraceRow) -> Option<DriverPoint> {
    let mean = [
        r.v0_mean,
        r.time_headway_mean,
        r.a_max_mean,
        r.b_comf_mean,
        r.onset_time_mean,
        r.strength_mean,
    ];
    mean.iter().any(|m| m.is_finite()).then_some(DriverPoint {
        mean,
        q05: [
            r.v0_q05,
            r.time_headway_q05,
            r.a_max_q05,
            r.b_comf_q05,
            r.onset_time_q05,
            r.strength_q05,
        ],
        q95: [
            r.v0_q95,
            r.time_headway_q95,
            r.a_max_q95,
            r.b_comf_q95,
            r.onset_time_q95,
            r.strength_q95,
        ],
        truth: [
            r.v0_true,
            r.time_headway_true,
            r.a_max_true,
            r.b_comf_true,
            r.onset_time_true,
            r.strength_true,
        ],
    })
}

/// Why a trial ended, in words, e.g. `merged and cleared (ego 60 m past the merge point)`.
pub fn termination_text(t: Option<Termination>, end_past_merge: f64, max_time: f64) -> String {
    match t {
        Some(Termination::PastMerge) => {
            format!("merged and cleared (ego {end_past_merge} m past the merge point)")
        }
        Some(Termination::TimeLimit) => format!("time limit ({max_time} s)"),
        Some(Termination::Collision) => "collision".to_string(),
        None => "not ended".to_string(),
    }
}

/// Writes the plots and replays of a trial into `dir`: `estimation` (when the strategy
/// estimates), `trajectory`, `replay.gif`, `replay.html`. Returns the files written.
pub fn write_views(
    dir: &Path,
    cfg: &Config,
    spec: &TrialSpec,
    record: &TrialRecord,
    rows: &[TraceRow],
    opts: &ReplayOptions,
) -> Result<Vec<PathBuf>, PlaybackError> {
    opts.validate()?;
    register_fonts()?;
    let mut written = Vec::new();
    let m = marks(record);
    let est = estimates(rows);
    if !est.is_empty() {
        let stem = dir.join(ESTIMATION);
        estimation_marked(&stem, &est, spec.c_true, &m)?;
        written.extend([stem.with_extension("png"), stem.with_extension("svg")]);
    }
    if !rows.is_empty() {
        let stem = dir.join(TRAJECTORY);
        let title = format!(
            "Trajectory: {}, true c = {}, seed {}",
            spec.strategy, spec.c_true, spec.seed
        );
        trajectory(
            &stem,
            &trajectory_points(rows),
            cfg.world.safety.d_safety,
            &m,
            &title,
        )?;
        written.extend([stem.with_extension("png"), stem.with_extension("svg")]);
        let sc = scene(cfg, spec, record, rows);
        let gif = dir.join(REPLAY_GIF);
        render::write_file(&gif, &render::gif_bytes(&sc, opts)?)?;
        let html = dir.join(REPLAY_HTML);
        render::write_file(&html, render::html_page(&sc, opts)?.as_bytes())?;
        written.extend([gif, html]);
    }
    Ok(written)
}

/// Writes a run directory: `trace.csv`, `config.toml` (the configuration the trial ran
/// with), `trial.json`, then the plots and replays ([`write_views`]). Returns the files.
pub fn write_run_dir(
    dir: &Path,
    cfg: &Config,
    spec: &TrialSpec,
    outcome: &TrialOutcome,
    opts: &ReplayOptions,
) -> Result<Vec<PathBuf>, PlaybackError> {
    opts.validate()?;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let rows = outcome.trace.as_deref().unwrap_or(&[]);
    let trace = dir.join(TRACE_CSV);
    write_trace(&trace, rows)?;
    let config = dir.join(CONFIG_TOML);
    render::write_file(&config, cfg.to_toml_string().as_bytes())?;
    let file = TrialFile {
        spec: *spec,
        record: outcome.record.clone(),
        termination: outcome.termination,
        end_time: outcome.end_time,
    };
    let json = dir.join(TRIAL_JSON);
    let text = serde_json::to_string_pretty(&file).map_err(|e| PlaybackError::Json {
        path: json.clone(),
        message: e.to_string(),
    })?;
    render::write_file(&json, text.as_bytes())?;
    let mut written = vec![trace, config, json];
    written.extend(write_views(dir, cfg, spec, &outcome.record, rows, opts)?);
    Ok(written)
}

/// True when `dir` holds a run directory's files.
pub fn is_run_dir(dir: &Path) -> bool {
    dir.join(TRACE_CSV).is_file() && dir.join(TRIAL_JSON).is_file()
}

/// True when `dir` holds an experiment's files.
pub fn is_experiment_dir(dir: &Path) -> bool {
    dir.join(TRIALS_CSV).is_file() && dir.join(CONFIG_TOML).is_file()
}

/// The configuration stored in `path`; a dry run's is refused by name.
fn stored_config(dir: &Path) -> Result<Config, PlaybackError> {
    let path = dir.join(CONFIG_TOML);
    let text = read_text(&path)?;
    // The dry-run marker key (see `experiment::DRY_RUN_KEY`, which this module may not
    // import): a dry run's config.toml is not a project configuration.
    if toml::from_str::<toml::Table>(&text).is_ok_and(|t| t.contains_key("dry_run")) {
        return Err(PlaybackError::DryRun(dir.to_path_buf()));
    }
    Config::from_toml_str(&text)
        .map_err(|e| match e {
            ConfigError::Parse(m) => ConfigError::Parse(format!("{}: {m}", path.display())),
            other => other,
        })
        .map_err(Into::into)
}

/// The `trial.json` of a run directory.
pub fn read_trial_file(dir: &Path) -> Result<TrialFile, PlaybackError> {
    let json = dir.join(TRIAL_JSON);
    let text = std::fs::read_to_string(&json).map_err(io_err(&json))?;
    serde_json::from_str(&text).map_err(|e| PlaybackError::Json {
        path: json.clone(),
        message: e.to_string(),
    })
}

/// `mergeplan replay DIR` for a run directory: redraws the plots and replays from its
/// `trace.csv`, `config.toml` and `trial.json`.
pub fn rewrite_run_dir(dir: &Path, opts: &ReplayOptions) -> Result<Vec<PathBuf>, PlaybackError> {
    if !is_run_dir(dir) {
        return Err(PlaybackError::NotATrialDir(dir.to_path_buf()));
    }
    let cfg = stored_config(dir)?;
    let file = read_trial_file(dir)?;
    let rows = read_trace(&dir.join(TRACE_CSV))?;
    write_views(dir, &cfg, &file.spec, &file.record, &rows, opts)
}

/// The fields in which a trial's `stored` record and its `rerun` differ (`name: stored X,
/// re-run Y`), wall-clock planning times aside (they are measured, not computed).
pub fn record_differences(stored: &TrialRecord, rerun: &TrialRecord) -> Vec<String> {
    let strip = |r: &TrialRecord| TrialRecord {
        plan_ms_median: 0.0,
        plan_ms_max: 0.0,
        ..r.clone()
    };
    let (a, b) = (strip(stored), strip(rerun));
    if a == b {
        return Vec::new();
    }
    let (ja, jb) = (
        serde_json::to_value(&a).unwrap_or_default(),
        serde_json::to_value(&b).unwrap_or_default(),
    );
    match (ja.as_object(), jb.as_object()) {
        (Some(oa), Some(ob)) => oa
            .iter()
            .filter(|(k, v)| ob.get(*k) != Some(v))
            .map(|(k, v)| {
                format!(
                    "{k}: stored {v}, re-run {}",
                    ob.get(k).cloned().unwrap_or_default()
                )
            })
            .collect(),
        _ => vec!["the records".into()],
    }
}

/// What [`replay_experiment_trial`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentReplay {
    /// The trial replayed.
    pub spec: TrialSpec,
    /// The directory written.
    pub dir: PathBuf,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// `mergeplan replay EXPDIR --trial K --strategy NAME`: re-runs trial `trial_id` of
/// `strategy` from the experiment's `config.toml` and the trial's seed, checks that the
/// re-run's record equals the stored row of `trials.csv` (wall-clock times aside), and
/// writes it as a run directory into `out` (default `EXPDIR/replays/STRATEGY-K/`).
pub fn replay_experiment_trial(
    exp_dir: &Path,
    strategy: StrategyName,
    trial_id: u64,
    out: Option<&Path>,
    opts: &ReplayOptions,
) -> Result<ExperimentReplay, PlaybackError> {
    opts.validate()?;
    if !is_experiment_dir(exp_dir) {
        return Err(PlaybackError::NotATrialDir(exp_dir.to_path_buf()));
    }
    let cfg = stored_config(exp_dir)?;
    let plan = plan_trials(&cfg.experiment);
    let Some(spec) = plan
        .iter()
        .find(|s| s.strategy == strategy && s.trial_id == trial_id)
        .copied()
    else {
        let names: Vec<String> = cfg
            .experiment
            .strategies
            .iter()
            .map(|s| s.to_string())
            .collect();
        return Err(PlaybackError::NoSuchTrial {
            strategy,
            trial_id,
            last: cfg.experiment.trials.saturating_sub(1),
            strategies: names.join(", "),
        });
    };
    let trials = exp_dir.join(TRIALS_CSV);
    let (records, _) = read_trials(&trials)?;
    let Some(stored) = records
        .iter()
        .find(|r| r.strategy == strategy && r.trial_id == trial_id)
    else {
        return Err(PlaybackError::NotRun {
            strategy,
            trial_id,
            path: trials,
        });
    };
    let outcome = run_trial(&cfg, &spec, true)?;
    let diff = record_differences(stored, &outcome.record);
    if !diff.is_empty() {
        let hint = if cfg.planner.search.max_time.is_some() {
            ": the configuration sets a planning time budget (planner.max_time_ms), which makes trials depend on the machine".to_string()
        } else {
            String::new()
        };
        return Err(PlaybackError::NotReproduced {
            strategy,
            trial_id,
            fields: diff.join("; "),
            hint,
        });
    }
    let dir = out.map_or_else(
        || {
            exp_dir
                .join(REPLAYS_DIR)
                .join(format!("{strategy}-{trial_id}"))
        },
        Path::to_path_buf,
    );
    let files = write_run_dir(&dir, &cfg, &spec, &outcome, opts)?;
    Ok(ExperimentReplay { spec, dir, files })
}

#[cfg(test)]
mod tests {
    use super::scene;
    use crate::render::{self, Geometry, OFF_ROAD_COLOR, ROAD_COLOR, ReplayOptions, Rgb};
    use mergeplan::config::Config;
    use mergeplan::record::{StrategyName, TrialSpec};
    use mergeplan::trace::TraceRow;
    use traffic::config::WorldKind;

    /// Rows of a trial with the vehicles where the SUMO world puts them: the ego on the
    /// acceleration lane at `x` (`y = -lane_width`), T in the main lane 20 m behind it, L
    /// 60 m ahead; the other columns from a short built-in trial.
    fn sumo_rows(cfg: &Config, spec: &TrialSpec, x: f64, lane_width: f64) -> Vec<TraceRow> {
        let mut builtin = cfg.clone();
        builtin.world.kind = WorldKind::Builtin;
        builtin.sumo = None;
        let out = mergeplan::trial::run_trial(&builtin, spec, true).unwrap();
        let rows = out.trace.unwrap();
        (0..3)
            .map(|k| {
                let dx = 4.0 * k as f64;
                TraceRow {
                    time: 0.2 * k as f64,
                    ego_s: x + dx,
                    ego_x: x + dx,
                    ego_y: -lane_width,
                    ego_heading: 0.0,
                    trailing_s: x + dx - 20.0,
                    trailing_x: x + dx - 20.0,
                    trailing_y: 0.0,
                    trailing_heading: 0.0,
                    lead_s: x + dx + 60.0,
                    lead_x: x + dx + 60.0,
                    lead_y: 0.0,
                    lead_heading: 0.0,
                    ..rows[k]
                }
            })
            .collect()
    }

    /// The colour of world point `(x, y)` in frame `index`, drawn with `opts`.
    fn colour_at(anim: &render::Animation, index: usize, x: f64, y: f64) -> Rgb {
        let opts = ReplayOptions::default();
        let (w, _, rgb) = render::frame_rgb(anim, &opts, index).unwrap();
        let geo = Geometry::of(anim, &opts);
        let cam = Geometry::camera_x(&anim.frames[index]);
        let (px, py) = geo.image_pixel(cam, x, y);
        let i = 3 * (py as usize * w as usize + px as usize);
        Rgb(rgb[i], rgb[i + 1], rgb[i + 2])
    }

    #[test]
    fn a_sumo_trial_is_drawn_on_sumo_s_road_with_its_acceleration_lane() {
        let mut cfg = Config::default();
        cfg.planner.search.max_queries = Some(20);
        cfg.world.kind = WorldKind::Sumo;
        let spec = TrialSpec {
            strategy: StrategyName::Fixed0,
            c_true: 1.0,
            trial_id: 0,
            seed: 3,
        };
        let sumo = cfg.sumo.clone().unwrap_or_default();
        let w = sumo.lane_width;
        // SUMO's acceleration lane of the default road ends 4 m before its 200 m.
        let end = sumo.accel_lane - 4.0;
        let x = end - 30.0;
        let rows = sumo_rows(&cfg, &spec, x, w);
        let record = mergeplan::trial::run_trial(
            &Config {
                world: traffic::config::WorldConfig {
                    kind: WorldKind::Builtin,
                    ..cfg.world
                },
                sumo: None,
                ..cfg.clone()
            },
            &spec,
            false,
        )
        .unwrap()
        .record;
        let anim = scene(&cfg, &spec, &record, &rows);
        let k = 1;
        let ego_x = rows[k].ego_x;
        // Road under and beside the ego on its lane, and ahead of it to the lane's end;
        // beside the ego on either side within its lane (it drives on the lane, not on the
        // verge); the main lane beside it.
        for (dx, dy) in [
            (0.0, 1.2),
            (0.0, -1.2),
            (6.0, 0.0),
            (15.0, 0.0),
            (25.0, 0.0),
        ] {
            let (px, py) = (ego_x + dx, -w + dy);
            assert_eq!(colour_at(&anim, k, px, py), ROAD_COLOR, "({px}, {py})");
        }
        assert_eq!(colour_at(&anim, k, ego_x + 10.0, 0.0), ROAD_COLOR);
        // Past the lane's end there is no road beside the main lane.
        for px in [end + 3.0, end + 12.0, end + 25.0] {
            assert_eq!(
                colour_at(&anim, k, px, -w),
                OFF_ROAD_COLOR,
                "({px}, {})",
                -w
            );
        }
        // The merge point is where the acceleration lane starts, and its end is marked.
        let marks: Vec<(&str, f64, f64)> = anim
            .landmarks
            .iter()
            .map(|l| (l.label.as_str(), l.x, l.y))
            .collect();
        assert_eq!(
            marks,
            [
                ("merge point", 0.0, -w),
                ("acceleration lane ends", end, -w)
            ]
        );
        // The built-in world's replay keeps its own road: no lane beside the main lane past
        // the merge point.
        let mut builtin = cfg.clone();
        builtin.world.kind = WorldKind::Builtin;
        let anim = scene(&builtin, &spec, &record, &rows);
        assert_eq!(colour_at(&anim, k, ego_x + 15.0, -w), OFF_ROAD_COLOR);
        assert_eq!(anim.lanes.len(), 2);
    }
}
