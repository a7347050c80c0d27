//! One SUMO process per thread, reused across trials: [`with_thread_session`] lends the
//! calling thread's [`Session`]; each trial starts its simulation with `load` (about 14 ms
//! against about 540 ms for a new process, `traci`'s README), in a work directory of the
//! thread's own for the trial's route file.
//!
//! A SUMO that fails (exits, hangs past the timeout, breaks the connection, refuses a
//! command) fails its trial, and the session drops that process: the next trial on the thread
//! starts a fresh one. A panic inside a trial drops the session with its process.
//!
//! Work directories: a session removes its own when it is dropped, but a worker thread's
//! session lives as long as the thread, and the threads of a pool are not joined before a
//! process exits, so a command ends with [`remove_session_dirs`] (also what an interrupt
//! handler calls). A session started while the directories of a process that no longer
//! runs are still there (it was killed) removes them.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use traci::{SimulationSetup, Sumo, SumoConfig};

use crate::error::Error;
use crate::network::LaneMap;

/// The calling thread's SUMO process, its work directory and what it has learnt of the
/// networks it ran.
#[derive(Debug)]
pub struct Session {
    sumo: Option<Sumo>,
    started_with: Option<(Option<PathBuf>, Duration)>,
    dir: PathBuf,
    maps: HashMap<PathBuf, LaneMap>,
    broken: bool,
    started: u64,
    loads: u64,
}

static NEXT_SESSION: AtomicU64 = AtomicU64::new(0);

/// The work directories of this process's sessions that have not been removed yet.
static SESSION_DIRS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The prefix of a session directory's name, before `{pid}-{n}`.
const SESSION_PREFIX: &str = "session-";

/// Removes the work directories of every session of this process that is still there
/// (their SUMO processes end with their connections when this process exits). For the end
/// of a command and for an interrupt handler: a session used after it recreates nothing,
/// so call it last.
pub fn remove_session_dirs() {
    // An interrupt can come while a thread holds the lock: take what is there.
    let dirs = match SESSION_DIRS.lock() {
        Ok(mut d) => std::mem::take(&mut *d),
        Err(p) => std::mem::take(&mut *p.into_inner()),
    };
    for d in dirs {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Whether process `pid` still runs (where the system says; elsewhere assumed so).
fn process_alive(pid: u32) -> bool {
    let proc_dir = Path::new("/proc");
    !proc_dir.is_dir() || proc_dir.join(pid.to_string()).exists()
}

/// Removes the session directories under `work_dir` of processes that no longer run.
fn remove_stale_sessions(work_dir: &Path) {
    let Ok(entries) = std::fs::read_dir(work_dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(SESSION_PREFIX)) else {
            continue;
        };
        let pid = rest.split('-').next().and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid
            && pid != std::process::id()
            && !process_alive(pid)
        {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

impl Session {
    /// A session without a process yet, its files in a fresh directory under `work_dir`
    /// (where it first removes the directories that killed processes left).
    pub fn new(work_dir: &Path) -> Result<Self, Error> {
        remove_stale_sessions(work_dir);
        let n = NEXT_SESSION.fetch_add(1, Ordering::Relaxed);
        let dir = work_dir.join(format!("{SESSION_PREFIX}{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| Error::file(&dir, e))?;
        if let Ok(mut d) = SESSION_DIRS.lock() {
            d.push(dir.clone());
        }
        Ok(Session {
            sumo: None,
            started_with: None,
            dir,
            maps: HashMap::new(),
            broken: false,
            started: 0,
            loads: 0,
        })
    }

    /// The session's own directory (route files).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Starts `setup` in this session's SUMO: a `load` into the running process, or a new
    /// process (`binary`, or SUMO found by `SUMO_HOME` / `PATH`; replies awaited at most
    /// `timeout`) when there is none or it was started with another binary or timeout.
    pub fn load(
        &mut self,
        setup: &SimulationSetup,
        binary: Option<&Path>,
        timeout: Duration,
    ) -> Result<&mut Sumo, Error> {
        let want = (binary.map(Path::to_path_buf), timeout);
        if self.started_with.as_ref() != Some(&want) {
            self.sumo = None;
        }
        if let Some(sumo) = self.sumo.as_mut() {
            if let Err(source) = sumo.load(setup) {
                self.broken = true;
                return Err(Error::Sumo {
                    what: "loading a trial".into(),
                    source,
                });
            }
            self.loads += 1;
        } else {
            let mut cfg = SumoConfig::new(setup.clone());
            cfg.binary = want.0.clone();
            cfg.io_timeout = timeout;
            cfg.connect_timeout = timeout.max(Duration::from_secs(10));
            let sumo = Sumo::start(&cfg).map_err(Error::sumo("starting SUMO"))?;
            self.sumo = Some(sumo);
            self.started_with = Some(want);
            self.started += 1;
        }
        self.broken = false;
        Ok(self.sumo.as_mut().expect("just set"))
    }

    /// The running SUMO (after [`Session::load`]).
    pub(crate) fn sumo(&mut self) -> Result<&mut Sumo, Error> {
        self.sumo
            .as_mut()
            .ok_or_else(|| Error::Setup("no SUMO process in this session".into()))
    }

    /// The lane map of the network SUMO runs now, read once per network.
    pub(crate) fn lane_map(&mut self, net: &Path) -> Result<LaneMap, Error> {
        if let Some(m) = self.maps.get(net) {
            return Ok(m.clone());
        }
        let map = LaneMap::read(self.sumo()?)?;
        self.maps.insert(net.to_path_buf(), map.clone());
        Ok(map)
    }

    /// Marks the process unusable: it is dropped (killed) before the next trial.
    pub(crate) fn mark_broken(&mut self) {
        self.broken = true;
    }

    /// SUMO's process id, if one runs (for tests and diagnostics).
    pub fn pid(&self) -> Option<u32> {
        self.sumo.as_ref().and_then(Sumo::pid)
    }

    /// SUMO processes this session has started.
    pub fn processes_started(&self) -> u64 {
        self.started
    }

    /// Simulations loaded into a running process.
    pub fn loads(&self) -> u64 {
        self.loads
    }

    /// What SUMO wrote to standard error (its last 4 KiB), if one runs.
    pub fn stderr(&self) -> String {
        self.sumo.as_ref().map(Sumo::stderr).unwrap_or_default()
    }

    /// What SUMO wrote to standard error since the last call ([`Sumo::take_stderr`]).
    pub(crate) fn take_stderr(&self) -> String {
        self.sumo
            .as_ref()
            .map(Sumo::take_stderr)
            .unwrap_or_default()
    }

    fn drop_broken(&mut self) {
        if self.broken {
            self.sumo = None;
            self.broken = false;
        }
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        self.sumo = None;
        let _ = std::fs::remove_dir_all(&self.dir);
        if let Ok(mut d) = SESSION_DIRS.lock() {
            d.retain(|x| *x != self.dir);
        }
    }
}

thread_local! {
    static SESSION: RefCell<Option<Session>> = const { RefCell::new(None) };
}

/// Runs `f` with the calling thread's session (made in `work_dir` on first use; the outer
/// error is that failing). A process that failed during `f` is dropped afterwards; if `f`
/// panics, the session is dropped with its process. Not re-entrant: `f` must not call it
/// again.
pub fn with_thread_session<T>(
    work_dir: &Path,
    f: impl FnOnce(&mut Session) -> T,
) -> Result<T, Error> {
    let taken = SESSION.with(|s| s.borrow_mut().take());
    let mut session = match taken {
        Some(s) => s,
        None => Session::new(work_dir)?,
    };
    let out = f(&mut session);
    session.drop_broken();
    SESSION.with(|s| *s.borrow_mut() = Some(session));
    Ok(out)
}

/// Drops the calling thread's session (and stops its SUMO), if it has one.
pub fn end_thread_session() {
    SESSION.with(|s| s.borrow_mut().take());
}

/// Runs `f` with the calling thread's session without creating one: `None` when the thread
/// has none (for tests and diagnostics).
pub fn inspect_thread_session<T>(f: impl FnOnce(&Session) -> T) -> Option<T> {
    SESSION.with(|s| s.borrow().as_ref().map(f))
}

/// The default work directory: `mergeplan-sumo` in the system's temporary directory.
pub fn default_work_dir() -> PathBuf {
    std::env::temp_dir().join("mergeplan-sumo")
}
