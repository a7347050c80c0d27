//! The client against stand-ins for SUMO, so these run without SUMO installed: a TraCI server
//! that reports another version, one that never answers, one that hangs up, and programs
//! that are not SUMO at all.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::thread;
use std::time::{Duration, Instant};

use traci::{Error, SimulationSetup, Sumo, SumoConfig, TESTED_API, TESTED_SUMO};

/// Reads one request message; returns its payload (commands), or `None` at end of stream.
fn read_message(s: &mut TcpStream) -> Option<Vec<u8>> {
    let mut len = [0u8; 4];
    s.read_exact(&mut len).ok()?;
    let mut body = vec![0u8; u32::from_be_bytes(len) as usize - 4];
    s.read_exact(&mut body).ok()?;
    Some(body)
}

/// A one-connection server on a free local port running `serve` on the accepted stream.
fn server(serve: impl FnOnce(TcpStream) + Send + 'static) -> SocketAddr {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap();
    thread::spawn(move || {
        if let Ok((s, _)) = l.accept() {
            serve(s);
        }
    });
    addr
}

/// The reply to getVersion, written out byte by byte: message length, status for command
/// 0x00 (length 7: length byte, id, result 0, empty description), then command 0x00 with the
/// API version and the identifier string.
fn version_reply(api: i32, ident: &str) -> Vec<u8> {
    let mut cmd = vec![(2 + 4 + 4 + ident.len()) as u8, 0x00];
    cmd.extend_from_slice(&api.to_be_bytes());
    cmd.extend_from_slice(&(ident.len() as i32).to_be_bytes());
    cmd.extend_from_slice(ident.as_bytes());
    let mut body = vec![7, 0x00, 0x00, 0, 0, 0, 0];
    body.extend_from_slice(&cmd);
    let mut msg = ((body.len() + 4) as u32).to_be_bytes().to_vec();
    msg.extend_from_slice(&body);
    msg
}

#[test]
fn another_sumo_version_is_refused_naming_both_versions() {
    let addr = server(|mut s| {
        let req = read_message(&mut s).unwrap();
        // The client's first request is getVersion: command length 2, id 0x00.
        assert_eq!(req, vec![0x02, 0x00]);
        s.write_all(&version_reply(21, "SUMO 1.20.0")).unwrap();
    });
    let e = Sumo::connect(addr, Duration::from_secs(5), false).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(
            &e,
            Error::VersionMismatch { found_api: 21, found_sumo, tested_api: TESTED_API, .. }
                if found_sumo == "SUMO 1.20.0"
        ),
        "{msg}"
    );
    assert!(msg.contains("1.20.0") && msg.contains("API 21"), "{msg}");
    assert!(
        msg.contains(TESTED_SUMO) && msg.contains(&format!("API {TESTED_API}")),
        "{msg}"
    );
    assert!(msg.contains("scripts/install-sumo.sh"), "{msg}");
}

#[test]
fn the_same_api_with_another_release_is_refused_too() {
    let addr = server(|mut s| {
        read_message(&mut s).unwrap();
        s.write_all(&version_reply(TESTED_API, "SUMO 1.27.0"))
            .unwrap();
    });
    let e = Sumo::connect(addr, Duration::from_secs(5), false).unwrap_err();
    assert!(matches!(e, Error::VersionMismatch { .. }), "{e}");
}

#[test]
fn an_untested_version_is_accepted_when_asked() {
    let addr = server(|mut s| {
        read_message(&mut s).unwrap();
        s.write_all(&version_reply(21, "SUMO 1.20.0")).unwrap();
        // Then the step-length query: status OK and a double 0.25 for "simulation 0x7b".
        let req = read_message(&mut s).unwrap();
        assert_eq!(&req[..3], &[req.len() as u8, 0xab, 0x7b]);
        let mut resp = vec![7, 0xab, 0, 0, 0, 0, 0];
        let mut cmd = vec![0xbb, 0x7b, 0, 0, 0, 0, 0x0b];
        cmd.extend_from_slice(&0.25f64.to_be_bytes());
        resp.push((cmd.len() + 1) as u8);
        resp.extend_from_slice(&cmd);
        let mut msg = ((resp.len() + 4) as u32).to_be_bytes().to_vec();
        msg.extend_from_slice(&resp);
        s.write_all(&msg).unwrap();
    });
    let sumo = Sumo::connect(addr, Duration::from_secs(5), true).unwrap();
    assert_eq!(sumo.version(), (21, "SUMO 1.20.0"));
    assert_eq!(sumo.step_length(), 0.25);
}

#[test]
fn a_server_that_never_answers_times_out() {
    let addr = server(|mut s| {
        read_message(&mut s);
        // Hold the connection open without answering until the client gives up.
        let _ = read_message(&mut s);
    });
    let t = Instant::now();
    let e = Sumo::connect(addr, Duration::from_millis(300), false).unwrap_err();
    assert!(matches!(e, Error::Timeout { .. }), "{e}");
    assert!(
        t.elapsed() >= Duration::from_millis(250),
        "{:?}",
        t.elapsed()
    );
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
}

#[test]
fn a_server_that_hangs_up_is_a_connection_error() {
    let addr = server(|mut s| {
        read_message(&mut s);
        // Dropping the stream closes it mid-request.
    });
    let e = Sumo::connect(addr, Duration::from_secs(5), false).unwrap_err();
    assert!(matches!(e, Error::Connection { .. }), "{e}");
}

#[test]
fn a_program_that_is_no_sumo_fails_to_start_with_its_reason() {
    let dir = std::env::temp_dir().join(format!("traci-fake-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut config = SumoConfig::new(SimulationSetup::new(dir.join("none.net.xml")));

    config.binary = Some(dir.join("does-not-exist"));
    let e = Sumo::start(&config).unwrap_err();
    assert!(matches!(e, Error::Spawn { .. }), "{e}");

    // Exits at once, with a message on standard error.
    let quits = dir.join("quits.sh");
    std::fs::write(&quits, "#!/bin/sh\necho 'Error: no network' >&2\nexit 3\n").unwrap();
    make_executable(&quits);
    config.binary = Some(quits);
    let e = Sumo::start(&config).unwrap_err();
    assert!(matches!(e, Error::Exited { .. }), "{e}");
    assert!(e.to_string().contains("Error: no network"), "{e}");

    // Runs but never opens the port.
    let sleeps = dir.join("sleeps.sh");
    std::fs::write(&sleeps, "#!/bin/sh\nexec sleep 30\n").unwrap();
    make_executable(&sleeps);
    config.binary = Some(sleeps);
    config.connect_timeout = Duration::from_millis(300);
    let t = Instant::now();
    let e = Sumo::start(&config).unwrap_err();
    assert!(matches!(e, Error::ConnectTimeout { .. }), "{e}");
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    std::fs::remove_dir_all(&dir).unwrap();
}

fn make_executable(p: &std::path::Path) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755)).unwrap();
}
