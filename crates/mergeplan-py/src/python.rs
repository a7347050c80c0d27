//! The bindings: the extension module `mergeplan._core`, which the pure-Python package
//! `mergeplan` (the gymnasium environment, its registration) wraps. Every error comes back
//! as a Python exception: a configuration, a setting, a c, a strategy or an action that
//! cannot be used as `ValueError` with the command line's message, a step without a running
//! trial as `RuntimeError`; a panic becomes PyO3's `PanicException` (the workspace's
//! profiles unwind, so none aborts the interpreter).

use crate::env::{EnvCore, EnvError, OBS_BOUNDS, OBS_NAMES, termination_name};
use crate::planner::{PlanStep, PlannerCore};
use crate::trial::trial_columns;
use crate::vector::VecEnvCore;
use mergeplan::config::{Config, ConfigSource, LoadError};
use mergeplan::settings::Setting;
use mergeplan_replay::render::ReplayOptions;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

impl From<EnvError> for PyErr {
    fn from(e: EnvError) -> Self {
        match e {
            EnvError::Value(m) => PyValueError::new_err(m),
            EnvError::State(m) => PyRuntimeError::new_err(m),
        }
    }
}

/// A Python value as a TOML value: bool, int, float, str, lists and dicts of them (numpy
/// scalars through their number protocols).
fn to_toml(obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    use toml::Value;
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(Value::Integer(obj.extract()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(obj.extract()?));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return Ok(Value::Table(to_table(d)?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<Value>> = obj.try_iter()?.map(|x| to_toml(&x?)).collect();
        return Ok(Value::Array(items?));
    }
    if let Ok(i) = obj.extract::<i64>() {
        return Ok(Value::Integer(i));
    }
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(Value::Float(x));
    }
    Err(value_error(format!(
        "{}: not a configuration value (bool, int, float, str, or lists and dicts of them)",
        obj.repr()?
    )))
}

fn to_table(d: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| value_error(format!("configuration key {k}: not a str")))?;
        t.insert(key, to_toml(&v)?);
    }
    Ok(t)
}

/// `set=`: a dict of dotted keys and values, or a list of `key=value` strings as the
/// command line's `--set`.
fn settings(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Setting>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    if set.is_none() {
        return Ok(Vec::new());
    }
    if let Ok(d) = set.cast::<PyDict>() {
        let mut out = Vec::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| value_error(format!("setting key {k}: not a str")))?;
            // The key checked as the command line checks it, then the value as given.
            let mut s: Setting = format!("{key}=0").parse().map_err(value_error)?;
            if s.key != key.trim() {
                return Err(value_error(format!("--set {key}: not a configuration key")));
            }
            s.value = to_toml(&v)?;
            out.push(s);
        }
        return Ok(out);
    }
    if set.is_instance_of::<PyString>() {
        return Err(value_error(
            "set= takes a dict or a list of \"key=value\" strings, not one string",
        ));
    }
    set.try_iter()
        .map_err(|_| value_error("set= takes a dict or a list of \"key=value\" strings"))?
        .map(|x| {
            let text: String = x?
                .extract()
                .map_err(|_| value_error("set= list entries must be \"key=value\" strings"))?;
            text.parse::<Setting>().map_err(value_error)
        })
        .collect()
}

/// The project configuration, exactly as the `mergeplan` command reads it: TOML text (or
/// a dict of sections, or a file with `path=`) and then the settings of `set=` in order,
/// validated. A bad key or value raises `ValueError` with the line the command prints.
#[pyclass(name = "Config", module = "mergeplan._core", frozen)]
struct PyConfig {
    cfg: Config,
}

#[pymethods]
impl PyConfig {
    #[new]
    #[pyo3(signature = (toml = None, *, set = None, path = None))]
    fn new(
        toml: Option<&Bound<'_, PyAny>>,
        set: Option<&Bound<'_, PyAny>>,
        path: Option<std::path::PathBuf>,
    ) -> PyResult<Self> {
        let sets = settings(set)?;
        let toml = toml.filter(|t| !t.is_none());
        let (text, source) = match (toml, path) {
            (Some(_), Some(_)) => {
                return Err(value_error(
                    "give the configuration as toml= or path=, not both",
                ));
            }
            (None, Some(p)) => {
                let text = std::fs::read_to_string(&p).map_err(|e| {
                    PyOSError::new_err(format!("reading configuration {}: {e}", p.display()))
                })?;
                (text, ConfigSource::File(p.display().to_string()))
            }
            (Some(t), None) => {
                let text = if let Ok(d) = t.cast::<PyDict>() {
                    to_table(d)?.to_string()
                } else {
                    t.extract::<String>().map_err(|_| {
                        value_error("toml= takes TOML text (str) or a dict of sections")
                    })?
                };
                (text, ConfigSource::Text)
            }
            (None, None) => (String::new(), ConfigSource::Defaults),
        };
        Ok(PyConfig {
            cfg: Config::load(&text, &source, &sets, None)
                .map_err(|e: LoadError| value_error(e.one_line()))?,
        })
    }

    /// The configuration as TOML, every key written out (what `mergeplan config` prints).
    fn to_toml(&self) -> String {
        self.cfg.to_toml_string()
    }

    /// The default configuration with a comment above every key.
    #[staticmethod]
    fn commented_default() -> String {
        Config::commented_default()
    }

    /// The discrete jerk set, m/s^3 (`planner.actions`).
    #[getter]
    fn actions(&self) -> Vec<f64> {
        self.cfg.planner.actions.clone()
    }

    /// The ego's jerk limits (`scenario.ego.jerk_min`, `jerk_max`), m/s^3.
    #[getter]
    fn jerk_limits(&self) -> (f64, f64) {
        (
            self.cfg.scenario.ego.jerk_min,
            self.cfg.scenario.ego.jerk_max,
        )
    }

    /// The experiment's true cooperation levels (`experiment.c_values`).
    #[getter]
    fn c_values(&self) -> Vec<f64> {
        self.cfg.experiment.c_values.clone()
    }

    /// The planner step, s (`world.planner_dt`).
    #[getter]
    fn planner_dt(&self) -> f64 {
        self.cfg.world.planner_dt
    }

    /// The time limit, s (`world.max_time`).
    #[getter]
    fn max_time(&self) -> f64 {
        self.cfg.world.max_time
    }

    fn __repr__(&self) -> String {
        "mergeplan.Config(...)  # .to_toml() prints every key".into()
    }
}

/// The built-in world one planner step at a time (the core of `mergeplan.MergeEnv`).
#[pyclass(name = "World", module = "mergeplan._core")]
struct PyWorld {
    core: EnvCore,
}

type StepTuple = ([f64; 7], f64, bool, bool, Option<&'static str>);

#[pymethods]
impl PyWorld {
    /// `record`: keep the trial's trace, which `render_rgb` draws.
    #[new]
    #[pyo3(signature = (config, record = false))]
    fn new(config: &PyConfig, record: bool) -> PyResult<Self> {
        let mut core = EnvCore::new(config.cfg.clone())?;
        core.set_recording(record);
        Ok(PyWorld { core })
    }

    /// The present moment as the replay view draws it: (width, height, RGB bytes, rows
    /// from the top). Needs `record=True`.
    fn render_rgb<'py>(&self, py: Python<'py>) -> PyResult<(u32, u32, Bound<'py, PyBytes>)> {
        let (w, h, rgb) = crate::view::render_rgb(&self.core, &ReplayOptions::default())?;
        Ok((w, h, PyBytes::new(py, &rgb)))
    }

    /// Starts the trial of true cooperation `c` and seed `seed` (the world of
    /// `mergeplan run --c C --seed SEED`); returns the first observation.
    fn reset(&mut self, c: f64, seed: u64) -> PyResult<[f64; 7]> {
        Ok(self.core.reset(c, seed)?)
    }

    /// One planner step holding `jerk`: (observation, reward, terminated, truncated,
    /// termination name or None).
    fn step(&mut self, jerk: f64) -> PyResult<StepTuple> {
        let s = self.core.step(jerk)?;
        Ok((
            s.obs,
            s.reward,
            s.terminated,
            s.truncated,
            s.termination.map(termination_name),
        ))
    }

    /// One planner step holding the commanded acceleration `accel`, m/s^2 (as the agent
    /// does once the planner's episode is over); returns as `step`.
    fn step_accel(&mut self, accel: f64) -> PyResult<StepTuple> {
        let s = self
            .core
            .step_command(traffic::sim::EgoCommand::Accel(accel))?;
        Ok((
            s.obs,
            s.reward,
            s.terminated,
            s.truncated,
            s.termination.map(termination_name),
        ))
    }

    /// What the trial is and has measured so far.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let Some(w) = self.core.world() else {
            return Ok(d);
        };
        use traffic::sim::Sim;
        d.set_item("time", Sim::time(w))?;
        d.set_item("seed", self.core.seed())?;
        d.set_item("c", self.core.c())?;
        d.set_item("c_now", self.core.cooperation_now())?;
        d.set_item("termination", Sim::termination(w).map(termination_name))?;
        let m = Sim::metrics(w);
        d.set_item("close_approach", m.close_approach)?;
        d.set_item("hard_brake", m.hard_brake)?;
        d.set_item("collision", m.collision.is_some())?;
        d.set_item("time_to_merge", m.time_to_merge)?;
        d.set_item("discounted_return", m.discounted_return)?;
        d.set_item("steps", m.planner_steps)?;
        Ok(d)
    }

    /// The observation's entries, in order.
    #[staticmethod]
    fn obs_names() -> Vec<&'static str> {
        OBS_NAMES.to_vec()
    }

    /// The observation space's (low, high) per entry.
    #[staticmethod]
    fn obs_bounds() -> Vec<(f64, f64)> {
        OBS_BOUNDS.to_vec()
    }
}

/// Many built-in worlds stepped together (the core of `mergeplan.MergeVectorEnv`): arrays
/// cross as bytes of native-endian float64 (bool and code arrays as bytes of uint8), which
/// numpy reads without a copy per element.
#[pyclass(name = "VectorWorld", module = "mergeplan._core")]
struct PyVectorWorld {
    core: VecEnvCore,
}

fn f64_bytes<'py>(py: Python<'py>, x: &[f64]) -> Bound<'py, PyBytes> {
    let mut b = Vec::with_capacity(8 * x.len());
    for v in x {
        b.extend_from_slice(&v.to_ne_bytes());
    }
    PyBytes::new(py, &b)
}

fn bool_bytes<'py>(py: Python<'py>, x: &[bool]) -> Bound<'py, PyBytes> {
    let b: Vec<u8> = x.iter().map(|&v| u8::from(v)).collect();
    PyBytes::new(py, &b)
}

#[pymethods]
impl PyVectorWorld {
    /// `n` worlds of `config`; `c`: every episode's true c, or None to draw it.
    #[new]
    #[pyo3(signature = (config, n, c = None))]
    fn new(config: &PyConfig, n: usize, c: Option<f64>) -> PyResult<Self> {
        Ok(PyVectorWorld {
            core: VecEnvCore::new(config.cfg.clone(), n, c)?,
        })
    }

    /// Seeds every world from `seed` and starts a new episode in each (true c `c` if given,
    /// for this reset only); returns the observations' bytes.
    #[pyo3(signature = (seed, c = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
        c: Option<f64>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        self.core.reset(seed, c)?;
        Ok(f64_bytes(py, &self.core.obs))
    }

    /// Steps every world with its jerk (bytes of n float64); returns the bytes of
    /// (observations, rewards, terminated, truncated, reset, termination codes).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        jerks: &[u8],
    ) -> PyResult<(
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
    )> {
        if jerks.len() != 8 * self.core.len() {
            return Err(value_error(format!(
                "{} bytes of actions for {} environments; expected {} float64",
                jerks.len(),
                self.core.len(),
                self.core.len()
            )));
        }
        let j: Vec<f64> = jerks
            .chunks_exact(8)
            .map(|c| f64::from_ne_bytes(c.try_into().expect("8 bytes")))
            .collect();
        self.core.step(&j)?;
        let c = &self.core;
        Ok((
            f64_bytes(py, &c.obs),
            f64_bytes(py, &c.rewards),
            bool_bytes(py, &c.terminated),
            bool_bytes(py, &c.truncated),
            bool_bytes(py, &c.reset),
            PyBytes::new(py, &c.endings.termination),
        ))
    }

    /// What the episodes that ended on the last step measured: a dict of lists over every
    /// world (meaningful where the termination code is not 0).
    fn endings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = &self.core.endings;
        let d = PyDict::new(py);
        d.set_item("hard_brake", e.hard_brake.clone())?;
        d.set_item("close_approach", e.close_approach.clone())?;
        d.set_item("time_to_merge", e.time_to_merge.clone())?;
        d.set_item("discounted_return", e.discounted_return.clone())?;
        Ok(d)
    }

    /// Every world's current episode: (world seeds, true c values).
    fn episodes(&self) -> (Vec<u64>, Vec<f64>) {
        (0..self.core.len())
            .map(|i| {
                let e = self.core.episode(i);
                (e.seed, e.c)
            })
            .unzip()
    }

    /// The number of worlds.
    fn __len__(&self) -> usize {
        self.core.len()
    }
}

/// One trial as `mergeplan run --strategy S --c C --seed SEED` runs it: a dict with the
/// per-step trace columns (lists, named as in `trace.csv`) and the trial's summary.
#[pyfunction]
#[pyo3(signature = (config, strategy = "learned", c = 1.0, seed = 1))]
fn run_trial<'py>(
    py: Python<'py>,
    config: &PyConfig,
    strategy: &str,
    c: f64,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config.cfg.clone();
    let strategy = strategy.to_string();
    let t = py
        .detach(move || trial_columns(&cfg, &strategy, c, seed))
        .map_err(value_error)?;
    let d = PyDict::new(py);
    for (name, values) in t.columns {
        d.set_item(name, values)?;
    }
    d.set_item("termination", t.termination.map(termination_name))?;
    d.set_item("discounted_return", t.discounted_return)?;
    d.set_item("close_approach", t.close_approach)?;
    d.set_item("collision", t.collision)?;
    d.set_item("time_to_merge", t.time_to_merge)?;
    Ok(d)
}

/// The environment's 7 numbers, checked.
fn observation(obs: Vec<f64>) -> PyResult<[f64; 7]> {
    let obs: [f64; 7] = obs.try_into().map_err(|o: Vec<f64>| {
        value_error(format!(
            "obs has {} entries; expected 7 ({})",
            o.len(),
            OBS_NAMES.join(", ")
        ))
    })?;
    if let Some(x) = obs.iter().find(|x| !x.is_finite()) {
        return Err(value_error(format!(
            "obs holds {x}; expected finite numbers"
        )));
    }
    Ok(obs)
}

/// The agent of a strategy on observations you supply: `act(obs)` with the environment's
/// 7 numbers returns the jerk and the estimate of c; `last_plan_ms` is the latency of the
/// last call's planning.
#[pyclass(name = "Planner", module = "mergeplan._core", unsendable)]
struct PyPlanner {
    core: PlannerCore,
    last: Option<PlanStep>,
    budget: (Option<u64>, Option<f64>),
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (config, strategy = "learned", seed = 1, c = f64::NAN))]
    fn new(config: &PyConfig, strategy: &str, seed: u64, c: f64) -> PyResult<Self> {
        let search = &config.cfg.planner.search;
        Ok(PyPlanner {
            core: PlannerCore::new(&config.cfg, strategy, seed, c).map_err(value_error)?,
            last: None,
            budget: (
                search.max_queries,
                search.max_time.map(|t| t.as_secs_f64() * 1e3),
            ),
        })
    }

    /// Updates on `obs` and decides: a dict with `jerk`, `c_mean`, `c_q05`, `c_q95`
    /// (NaN without an estimator), `plan_ms`, `iterations`, `planned`, `accel` (`sidm`).
    fn act<'py>(&mut self, py: Python<'py>, obs: Vec<f64>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.core.act(observation(obs)?);
        self.last = Some(p);
        let d = PyDict::new(py);
        d.set_item("jerk", p.jerk)?;
        d.set_item("accel", p.accel)?;
        d.set_item("c_mean", p.c_mean)?;
        d.set_item("c_q05", p.c_q05)?;
        d.set_item("c_q95", p.c_q95)?;
        d.set_item("plan_ms", p.plan_ms)?;
        d.set_item("iterations", p.iterations)?;
        d.set_item("planned", p.planned)?;
        Ok(d)
    }

    /// Wall time of the last call's planning, ms (None before the first call).
    #[getter]
    fn last_plan_ms(&self) -> Option<f64> {
        self.last.map(|p| p.plan_ms)
    }

    /// The search's budget per planning call: a dict of `max_queries` (tree queries) and
    /// `max_time_ms` (wall time), each None when unbounded (`planner.max_queries`,
    /// `planner.max_time_ms`).
    #[getter]
    fn budget<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("max_queries", self.budget.0)?;
        d.set_item("max_time_ms", self.budget.1)?;
        Ok(d)
    }
}

/// The learned agent's estimator on observations you supply: `update(obs, jerk)` with the
/// environment's 7 numbers and the jerk the ego held since the previous observation (None
/// at the first) returns the posterior of c (`c_mean`, `c_q05`, `c_q95`) and, with `[driver]
/// learn`, of the driver's parameters (`driver`: name -> (mean, q05, q95)).
#[pyclass(name = "Estimator", module = "mergeplan._core", unsendable)]
struct PyEstimator {
    core: crate::estimator::EstimatorCore,
}

#[pymethods]
impl PyEstimator {
    #[new]
    #[pyo3(signature = (config, strategy = "learned", seed = 1))]
    fn new(config: &PyConfig, strategy: &str, seed: u64) -> PyResult<Self> {
        Ok(PyEstimator {
            core: crate::estimator::EstimatorCore::new(&config.cfg, strategy, seed)
                .map_err(value_error)?,
        })
    }

    #[pyo3(signature = (obs, jerk = None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        obs: Vec<f64>,
        jerk: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let obs = observation(obs)?;
        let e = self.core.update(obs, jerk).map_err(value_error)?;
        let d = PyDict::new(py);
        d.set_item("c_mean", e.c_mean)?;
        d.set_item("c_q05", e.c_q05)?;
        d.set_item("c_q95", e.c_q95)?;
        if let Some(p) = e.driver {
            let drv = PyDict::new(py);
            for (i, name) in merge_planner::driver::DRIVER_PARAM_NAMES.iter().enumerate() {
                if p.mean[i].is_finite() {
                    drv.set_item(*name, (p.mean[i], p.q05[i], p.q95[i]))?;
                }
            }
            d.set_item("driver", drv)?;
        }
        Ok(d)
    }
}

/// A study as `mergeplan experiment --out OUT` runs it, without plots: a dict of what the
/// run did (`planned`, `already_done`, `completed`, `failed` lines, `wall_seconds`).
#[pyfunction]
#[pyo3(signature = (config, out, *, trials = None, seed = None, strategies = None, threads = None, resume = false, force = false))]
#[allow(clippy::too_many_arguments)]
fn run_experiment<'py>(
    py: Python<'py>,
    config: &PyConfig,
    out: std::path::PathBuf,
    trials: Option<u64>,
    seed: Option<u64>,
    strategies: Option<Vec<String>>,
    threads: Option<usize>,
    resume: bool,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config.cfg.clone();
    let args = crate::study::StudyArgs {
        out,
        trials,
        seed,
        strategies,
        threads,
        resume,
        force,
    };
    let r = py
        .detach(move || crate::study::run(cfg, &args))
        .map_err(value_error)?;
    let d = PyDict::new(py);
    d.set_item("planned", r.planned)?;
    d.set_item("already_done", r.already_done)?;
    d.set_item("completed", r.completed)?;
    d.set_item("failed", r.failed)?;
    d.set_item("wall_seconds", r.wall_seconds)?;
    Ok(d)
}

/// Panics on purpose, for the test that a panic is a Python exception, not an abort.
#[pyfunction]
fn _panic_for_test() {
    panic!("a panic on purpose");
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConfig>()?;
    m.add_class::<PyWorld>()?;
    m.add_class::<PyVectorWorld>()?;
    m.add_class::<PyPlanner>()?;
    m.add_class::<PyEstimator>()?;
    m.add_function(wrap_pyfunction!(run_trial, m)?)?;
    m.add_function(wrap_pyfunction!(run_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
