//! What the SUMO tests of this crate share: finding SUMO, and skipping without it.

use std::path::{Path, PathBuf};

/// The SUMO binaries a test uses.
pub struct Tools {
    /// `sumo`.
    pub sumo: PathBuf,
    /// `netconvert`.
    pub netconvert: PathBuf,
}

/// SUMO, or `None` after printing which test is skipped and how to enable it (a panic with
/// `SUMO_REQUIRED=1`).
pub fn tools(test: &str) -> Option<Tools> {
    let venv_bin = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv-sumo/sumo-home/bin");
    let find = |name: &'static str| {
        traci::find_program(name)
            .ok()
            .or_else(|| Some(venv_bin.join(name)).filter(|p| p.is_file()))
    };
    match (find("sumo"), find("netconvert")) {
        (Some(sumo), Some(netconvert)) => Some(Tools { sumo, netconvert }),
        _ => {
            if std::env::var("SUMO_REQUIRED").is_ok_and(|v| v == "1") {
                panic!(
                    "{test}: SUMO_REQUIRED=1 but SUMO was not found (install: scripts/install-sumo.sh)"
                );
            }
            // Uncaptured: libtest hides the stderr of passing tests.
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "skipped sumo-world {test}: SUMO not found (install: scripts/install-sumo.sh, \
                 then export SUMO_HOME=\"$(scripts/install-sumo.sh --print-home)\")"
            );
            None
        }
    }
}

/// The found SUMO, or a return from the test after [`tools`] has said why.
#[macro_export]
macro_rules! require_sumo {
    ($name:expr) => {
        match $crate::common::tools($name) {
            Some(t) => t,
            None => return,
        }
    };
}
