//! Finding SUMO, starting it with a TraCI port, connecting, checking its version, stopping it.

use std::io::Read;
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use crate::connection::Connection;
use crate::error::{Error, Result};

/// The SUMO release this client is tested with.
pub const TESTED_SUMO: &str = "1.28.0";
/// The TraCI API version of [`TESTED_SUMO`] (`getVersion`'s first field).
pub const TESTED_API: i32 = 22;

/// How much of SUMO's standard error is kept for error messages.
const STDERR_KEEP: usize = 4096;

/// The SUMO installation a binary belongs to: the parent of its `bin` directory when that
/// holds SUMO's `data` directory (the layout of SUMO's releases and of the `eclipse-sumo`
/// wheel), else `None`.
pub fn installation_of(binary: &Path) -> Option<PathBuf> {
    let bin = binary.parent()?;
    if bin.file_name()? != "bin" {
        return None;
    }
    let home = bin.parent()?;
    home.join("data").is_dir().then(|| home.to_path_buf())
}

/// Finds a SUMO program (`sumo`, `netconvert`): `$SUMO_HOME/bin/<name>` first, then `PATH`.
pub fn find_program(name: &'static str) -> Result<PathBuf> {
    find_program_in(
        name,
        std::env::var_os("SUMO_HOME"),
        std::env::var_os("PATH"),
    )
}

fn find_program_in(
    name: &'static str,
    sumo_home: Option<std::ffi::OsString>,
    path: Option<std::ffi::OsString>,
) -> Result<PathBuf> {
    let mut looked = Vec::new();
    if let Some(home) = sumo_home.filter(|h| !h.is_empty()) {
        let p = Path::new(&home).join("bin").join(name);
        if p.is_file() {
            return Ok(p);
        }
        looked.push(format!("{} does not exist", p.display()));
    } else {
        looked.push("SUMO_HOME is not set".to_string());
    }
    if let Some(path) = path {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Ok(p);
            }
        }
    }
    looked.push(format!("no {name} on PATH"));
    Err(Error::NotFound {
        program: name,
        looked: looked.join(", "),
    })
}

/// What SUMO simulates: the part of its command line that [`Sumo::load`] can replace without
/// starting a new process.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationSetup {
    /// The network (`.net.xml`).
    pub net_file: PathBuf,
    /// Route files (vehicle types, routes, vehicles), in order.
    pub route_files: Vec<PathBuf>,
    /// Additional files (detectors, ...).
    pub additional_files: Vec<PathBuf>,
    /// Simulation step in s (`--step-length`).
    pub step_length: f64,
    /// SUMO's random seed (`--seed`): driver imperfection, speed factors, departures.
    pub seed: u32,
    /// Further SUMO options, passed as given (for example `--collision.action`, `warn`).
    pub extra_args: Vec<String>,
}

impl SimulationSetup {
    /// A setup on `net_file` with no routes, step 0.1 s and seed 0.
    pub fn new(net_file: impl Into<PathBuf>) -> Self {
        Self {
            net_file: net_file.into(),
            route_files: Vec::new(),
            additional_files: Vec::new(),
            step_length: 0.1,
            seed: 0,
            extra_args: Vec::new(),
        }
    }

    /// The SUMO options for this setup (no program name, no TraCI port).
    pub fn args(&self) -> Vec<String> {
        fn join(files: &[PathBuf]) -> String {
            files
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(",")
        }
        let mut a = vec![
            "--net-file".to_string(),
            self.net_file.display().to_string(),
        ];
        if !self.route_files.is_empty() {
            a.push("--route-files".into());
            a.push(join(&self.route_files));
        }
        if !self.additional_files.is_empty() {
            a.push("--additional-files".into());
            a.push(join(&self.additional_files));
        }
        a.extend([
            "--step-length".into(),
            format!("{}", self.step_length),
            "--seed".into(),
            self.seed.to_string(),
            // Quiet: per-step progress on stdout costs time and nobody reads it.
            "--no-step-log".into(),
            "true".into(),
            "--duration-log.disable".into(),
            "true".into(),
        ]);
        a.extend(self.extra_args.iter().cloned());
        a
    }

    fn check(&self) -> Result<()> {
        if !(self.step_length.is_finite() && self.step_length > 0.0) {
            return Err(Error::Invalid {
                what: "step_length",
                reason: format!("{} s; must be positive", self.step_length),
            });
        }
        Ok(())
    }
}

/// How to start SUMO and how long to wait for it.
#[derive(Debug, Clone, PartialEq)]
pub struct SumoConfig {
    /// What to simulate.
    pub setup: SimulationSetup,
    /// The `sumo` binary; `None`: [`find_program`]`("sumo")`.
    pub binary: Option<PathBuf>,
    /// How long SUMO may take to open its TraCI port after starting.
    pub connect_timeout: Duration,
    /// How long any one request may wait for SUMO's reply before it is an error.
    pub io_timeout: Duration,
    /// Accept a SUMO other than [`TESTED_SUMO`] (for trying a new release; results unchecked).
    pub accept_untested_version: bool,
}

impl SumoConfig {
    /// Defaults: SUMO found through `SUMO_HOME` or `PATH`, 30 s to connect, 30 s per request,
    /// only the tested SUMO.
    pub fn new(setup: SimulationSetup) -> Self {
        Self {
            setup,
            binary: None,
            connect_timeout: Duration::from_secs(30),
            io_timeout: Duration::from_secs(30),
            accept_untested_version: false,
        }
    }
}

/// A running SUMO with its TraCI connection. Dropping it kills the process.
#[derive(Debug)]
pub struct Sumo {
    pub(crate) conn: Connection,
    child: Option<Child>,
    stderr: Arc<Mutex<Vec<u8>>>,
    port: u16,
    version: (i32, String),
    step_length: f64,
}

fn free_port() -> Result<u16> {
    // Binding port 0 makes the OS pick a free port; it is released again at once for SUMO,
    // so another process can take it in between: see the retry in `Sumo::start`.
    let l = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).map_err(Error::Port)?;
    Ok(l.local_addr().map_err(Error::Port)?.port())
}

/// Keeps the last [`STDERR_KEEP`] bytes SUMO writes to standard error. Reading in a thread
/// keeps the pipe drained, so a chatty SUMO never blocks on a full pipe.
fn capture(mut pipe: impl Read + Send + 'static) -> Arc<Mutex<Vec<u8>>> {
    let buf = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&buf);
    thread::spawn(move || {
        let mut chunk = [0u8; 1024];
        while let Ok(n) = pipe.read(&mut chunk) {
            if n == 0 {
                break;
            }
            let mut b = sink.lock().unwrap_or_else(|e| e.into_inner());
            b.extend_from_slice(&chunk[..n]);
            if b.len() > STDERR_KEEP {
                let cut = b.len() - STDERR_KEEP;
                b.drain(..cut);
            }
        }
    });
    buf
}

fn stderr_text(buf: &Arc<Mutex<Vec<u8>>>) -> String {
    let b = buf.lock().unwrap_or_else(|e| e.into_inner());
    String::from_utf8_lossy(&b).into_owned()
}

impl Sumo {
    /// Starts SUMO without GUI on a free local port, connects (retrying until
    /// `connect_timeout`), and checks the TraCI API version: a SUMO other than
    /// [`TESTED_SUMO`] is refused ([`Error::VersionMismatch`]) unless the config accepts it.
    pub fn start(config: &SumoConfig) -> Result<Sumo> {
        config.setup.check()?;
        let binary = match &config.binary {
            Some(b) => b.clone(),
            None => find_program("sumo")?,
        };
        // A port taken between `free_port` and SUMO's bind makes SUMO exit at once with this
        // message; a few fresh ports make that race harmless.
        const ATTEMPTS: usize = 3;
        let mut attempt = 0;
        loop {
            attempt += 1;
            match Self::start_once(config, &binary) {
                Err(Error::Exited { stderr, .. })
                    if attempt < ATTEMPTS && stderr.contains("Address already in use") => {}
                other => return other,
            }
        }
    }

    fn start_once(config: &SumoConfig, binary: &Path) -> Result<Sumo> {
        let port = free_port()?;
        let mut command = Command::new(binary);
        // Without SUMO_HOME SUMO warns once per process (schema lookups), and that warning
        // would land on whichever trial the process ran first: one more or less per trial
        // depending on the thread count. The installation the binary sits in is its home.
        if std::env::var_os("SUMO_HOME").is_none()
            && let Some(home) = installation_of(binary)
        {
            command.env("SUMO_HOME", home);
        }
        let mut child = command
            .args(config.setup.args())
            .args(["--remote-port", &port.to_string(), "--num-clients", "1"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| Error::Spawn {
                binary: binary.to_path_buf(),
                source,
            })?;
        let stderr = match child.stderr.take() {
            Some(pipe) => capture(pipe),
            None => Arc::new(Mutex::new(Vec::new())),
        };
        let mut sumo = match Self::connect_child(&mut child, port, config, &stderr) {
            Ok(conn) => Sumo {
                conn,
                child: Some(child),
                stderr,
                port,
                version: (0, String::new()),
                step_length: config.setup.step_length,
            },
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(e);
            }
        };
        sumo.check_version(config.accept_untested_version)?;
        Ok(sumo)
    }

    /// Connects to a SUMO started elsewhere (`sumo --remote-port PORT ...`) and checks its
    /// version as [`Sumo::start`] does. Dropping the result does not stop that SUMO;
    /// [`Sumo::close`] does.
    pub fn connect(
        addr: SocketAddr,
        io_timeout: Duration,
        accept_untested_version: bool,
    ) -> Result<Sumo> {
        let stream =
            TcpStream::connect_timeout(&addr, io_timeout).map_err(|source| Error::Connection {
                what: format!("connect to {addr}"),
                source,
            })?;
        let conn = Connection::new(stream, io_timeout).map_err(|source| Error::Connection {
            what: "connect".into(),
            source,
        })?;
        let mut sumo = Sumo {
            conn,
            child: None,
            stderr: Arc::new(Mutex::new(Vec::new())),
            port: addr.port(),
            version: (0, String::new()),
            step_length: f64::NAN,
        };
        sumo.check_version(accept_untested_version)?;
        // Unknown until asked: the step length of a SUMO someone else started.
        sumo.step_length = sumo.simulation().delta_t()?;
        Ok(sumo)
    }

    fn check_version(&mut self, accept_untested: bool) -> Result<()> {
        self.version = self.checked(|s| s.conn.version())?;
        let (api, ident) = &self.version;
        let tested = *api == TESTED_API && ident.split_whitespace().any(|w| w == TESTED_SUMO);
        if !tested && !accept_untested {
            return Err(Error::VersionMismatch {
                found_sumo: ident.clone(),
                found_api: *api,
                tested_sumo: TESTED_SUMO,
                tested_api: TESTED_API,
            });
        }
        Ok(())
    }

    fn connect_child(
        child: &mut Child,
        port: u16,
        config: &SumoConfig,
        stderr: &Arc<Mutex<Vec<u8>>>,
    ) -> Result<Connection> {
        let addr = SocketAddr::from((Ipv4Addr::LOCALHOST, port));
        let start = Instant::now();
        loop {
            if let Ok(Some(status)) = child.try_wait() {
                // Give the capture thread a moment to read SUMO's last words.
                thread::sleep(Duration::from_millis(20));
                return Err(Error::Exited {
                    status: status.to_string(),
                    when: "before accepting a TraCI connection".into(),
                    stderr: stderr_text(stderr),
                });
            }
            if let Ok(stream) = TcpStream::connect_timeout(&addr, Duration::from_millis(200)) {
                return Connection::new(stream, config.io_timeout).map_err(|source| {
                    Error::Connection {
                        what: "connect".into(),
                        source,
                    }
                });
            }
            if start.elapsed() >= config.connect_timeout {
                return Err(Error::ConnectTimeout {
                    port,
                    waited: start.elapsed(),
                    stderr: stderr_text(stderr),
                });
            }
            thread::sleep(Duration::from_millis(10));
        }
    }

    /// Runs a request; when it fails because the connection broke or timed out and the
    /// process has ended, reports that (with SUMO's last words) instead.
    pub(crate) fn checked<T>(&mut self, f: impl FnOnce(&mut Self) -> Result<T>) -> Result<T> {
        let result = f(self);
        let what = match &result {
            Err(Error::Connection { what, .. } | Error::Timeout { what, .. }) => what.clone(),
            _ => return result,
        };
        if let Some(child) = self.child.as_mut() {
            // A SUMO that died mid-request may need a moment to be reaped.
            for _ in 0..20 {
                if let Ok(Some(status)) = child.try_wait() {
                    return Err(Error::Exited {
                        status: status.to_string(),
                        when: format!("during {what}"),
                        stderr: stderr_text(&self.stderr),
                    });
                }
                thread::sleep(Duration::from_millis(5));
            }
        }
        result
    }

    /// The TraCI port SUMO listens on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// SUMO's process id, for tests and diagnostics.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// `getVersion` as read on connect: TraCI API version and SUMO's identifier.
    pub fn version(&self) -> (i32, &str) {
        (self.version.0, &self.version.1)
    }

    /// The step length in s of the current simulation.
    pub fn step_length(&self) -> f64 {
        self.step_length
    }

    /// What SUMO has written to standard error so far (its last 4 KiB): warnings, errors.
    pub fn stderr(&self) -> String {
        stderr_text(&self.stderr)
    }

    /// What SUMO has written to standard error since the last call (at most its last
    /// 4 KiB), emptying the buffer: the messages of one piece of work, such as one trial.
    /// SUMO writes them as it works, so what it wrote during a command has arrived once the
    /// command's reply has, give or take the reader thread's scheduling.
    pub fn take_stderr(&self) -> String {
        let mut b = self.stderr.lock().unwrap_or_else(|e| e.into_inner());
        let text = String::from_utf8_lossy(&b).into_owned();
        b.clear();
        text
    }

    /// One simulation step; returns the values of all subscriptions for the new time.
    pub fn step(&mut self) -> Result<Vec<crate::SubscriptionResult>> {
        self.checked(|s| s.conn.step(0.0))
    }

    /// Simulates up to `time` s (nothing if it is not after the current time).
    pub fn step_to(&mut self, time: f64) -> Result<Vec<crate::SubscriptionResult>> {
        self.checked(|s| s.conn.step(time))
    }

    /// Restarts the simulation in the same process with a new setup (network, routes, seed,
    /// step). All vehicles, subscriptions and TraCI changes of the old run are gone.
    pub fn load(&mut self, setup: &SimulationSetup) -> Result<()> {
        setup.check()?;
        let args = setup.args();
        self.checked(|s| s.conn.load(&args))?;
        self.step_length = setup.step_length;
        Ok(())
    }

    /// Ends the simulation cleanly: SUMO is told to close, writes its outputs and exits; a
    /// SUMO that does not exit within the I/O timeout is killed.
    pub fn close(mut self) -> Result<()> {
        let result = self.checked(|s| s.conn.close());
        if let Some(mut child) = self.child.take() {
            let deadline = Instant::now() + self.conn_timeout();
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => {
                        thread::sleep(Duration::from_millis(5))
                    }
                    _ => {
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                }
            }
        }
        result
    }

    fn conn_timeout(&self) -> Duration {
        self.conn.timeout()
    }
}

impl Drop for Sumo {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_binary_s_installation_is_the_parent_of_its_bin_with_sumo_s_data() {
        let d = std::env::temp_dir().join(format!("traci-home-{}", std::process::id()));
        std::fs::create_dir_all(d.join("bin")).unwrap();
        let sumo = d.join("bin").join("sumo");
        assert_eq!(installation_of(&sumo), None, "no data directory");
        std::fs::create_dir_all(d.join("data")).unwrap();
        assert_eq!(installation_of(&sumo), Some(d.clone()));
        assert_eq!(
            installation_of(&d.join("sumo")),
            None,
            "not in a bin directory"
        );
        assert_eq!(installation_of(Path::new("sumo")), None);
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn missing_program_names_the_places_and_the_install() {
        let e = find_program_in("sumo", None, Some("/nonexistent-dir".into())).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("SUMO_HOME is not set"), "{msg}");
        assert!(msg.contains("no sumo on PATH"), "{msg}");
        assert!(msg.contains("scripts/install-sumo.sh"), "{msg}");
        let e = find_program_in("sumo", Some("/nonexistent-home".into()), None).unwrap_err();
        assert!(
            e.to_string()
                .contains("/nonexistent-home/bin/sumo does not exist")
        );
    }

    #[test]
    fn sumo_home_comes_before_path() {
        let dir = std::env::temp_dir().join(format!("traci-find-{}", std::process::id()));
        let home_bin = dir.join("home").join("bin");
        let path_dir = dir.join("path");
        std::fs::create_dir_all(&home_bin).unwrap();
        std::fs::create_dir_all(&path_dir).unwrap();
        std::fs::write(home_bin.join("sumo"), "").unwrap();
        std::fs::write(path_dir.join("sumo"), "").unwrap();
        let found = find_program_in(
            "sumo",
            Some(dir.join("home").into()),
            Some(path_dir.clone().into()),
        )
        .unwrap();
        assert_eq!(found, home_bin.join("sumo"));
        let found = find_program_in("sumo", None, Some(path_dir.clone().into())).unwrap();
        assert_eq!(found, path_dir.join("sumo"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn setup_args() {
        let mut s = SimulationSetup::new("a.net.xml");
        s.route_files = vec!["r1.xml".into(), "r2.xml".into()];
        s.seed = 9;
        s.step_length = 0.05;
        let a = s.args();
        let pos = |k: &str| a.iter().position(|x| x == k).unwrap();
        assert_eq!(a[pos("--net-file") + 1], "a.net.xml");
        assert_eq!(a[pos("--route-files") + 1], "r1.xml,r2.xml");
        assert_eq!(a[pos("--seed") + 1], "9");
        assert_eq!(a[pos("--step-length") + 1], "0.05");
        assert!(!a.contains(&"--additional-files".to_string()));
        s.step_length = 0.0;
        assert!(s.check().is_err());
    }
}
