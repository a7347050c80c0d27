//! The one error type of the binary's edge: every library error becomes a [`CliError`] that
//! knows its exit code (ROBUSTNESS.md): 2 when the user has something to fix in the command
//! line, the configuration or the choice of directory, 1 for a runtime failure. Each library
//! error is sorted by an exhaustive `match`, so a new variant cannot slip through unsorted.

use mergeplan::compare::CompareError;
use mergeplan::config::ConfigError;
use mergeplan::experiment::ExperimentError;
use mergeplan::report::ReportError;
use mergeplan::shards::ShardsError;
use mergeplan::store::StoreError;
use mergeplan::trial::TrialError;
use mergeplan_viz::trial_replay::PlaybackError;

/// Whose problem an error is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A usage or configuration error: exit code 2.
    Usage,
    /// A runtime failure: exit code 1.
    Runtime,
}

/// An error of a command, with the exit code it ends the process with.
#[derive(Debug)]
pub struct CliError {
    kind: Kind,
    error: anyhow::Error,
}

impl CliError {
    /// A usage or configuration error.
    pub fn usage(error: impl Into<anyhow::Error>) -> Self {
        CliError {
            kind: Kind::Usage,
            error: error.into(),
        }
    }

    /// A runtime failure.
    pub fn runtime(error: impl Into<anyhow::Error>) -> Self {
        CliError {
            kind: Kind::Runtime,
            error: error.into(),
        }
    }

    fn of(kind: Kind, error: impl Into<anyhow::Error>) -> Self {
        CliError {
            kind,
            error: error.into(),
        }
    }

    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self.kind {
            Kind::Usage => 2,
            Kind::Runtime => 1,
        }
    }

    /// The error and its causes on one line; a cause whose text already ends the message (an
    /// error that prints its own source) is not repeated.
    pub fn one_line(&self) -> String {
        let mut msg = self.error.to_string();
        for cause in self.error.chain().skip(1) {
            let c = cause.to_string();
            if !msg.ends_with(&c) {
                msg.push_str(": ");
                msg.push_str(&c);
            }
        }
        msg
    }
}

fn store_kind(e: &StoreError) -> Kind {
    match e {
        StoreError::Io { .. } | StoreError::Csv { .. } => Kind::Runtime,
        StoreError::Toml { .. }
        | StoreError::ExistingDir(_)
        | StoreError::ConfigMismatch { .. }
        | StoreError::PlanMismatch { .. }
        | StoreError::DuplicateTrial { .. }
        | StoreError::ShardMismatch { .. }
        | StoreError::Locked { .. } => Kind::Usage,
    }
}

fn report_kind(e: &ReportError) -> Kind {
    match e {
        ReportError::Store(s) => store_kind(s),
        ReportError::Config(_)
        | ReportError::NotExperimentDir(_)
        | ReportError::Estimation { .. } => Kind::Usage,
        ReportError::Json(_) | ReportError::Plots(_) => Kind::Runtime,
    }
}

impl From<StoreError> for CliError {
    fn from(e: StoreError) -> Self {
        CliError::of(store_kind(&e), e)
    }
}

impl From<ReportError> for CliError {
    fn from(e: ReportError) -> Self {
        CliError::of(report_kind(&e), e)
    }
}

impl From<ExperimentError> for CliError {
    fn from(e: ExperimentError) -> Self {
        let kind = match &e {
            ExperimentError::Store(s) => store_kind(s),
            ExperimentError::Report(r) => report_kind(r),
            ExperimentError::Config(_)
            | ExperimentError::ResumeAndForce
            | ExperimentError::PlanRepeats { .. }
            | ExperimentError::ConfigTextMismatch => Kind::Usage,
            ExperimentError::ThreadPool { .. } => Kind::Runtime,
        };
        CliError::of(kind, e)
    }
}

impl From<ShardsError> for CliError {
    fn from(e: ShardsError) -> Self {
        let kind = match &e {
            ShardsError::Store(s) => store_kind(s),
            ShardsError::Report(r) => report_kind(r),
            ShardsError::NoInputs
            | ShardsError::OutputIsInput(_)
            | ShardsError::InputInUse { .. }
            | ShardsError::ExistingOutput(_)
            | ShardsError::BadShardRecord { .. }
            | ShardsError::ShardTwice { .. }
            | ShardsError::Config(_) => Kind::Usage,
            // The study lacks trials (a shard failed, was cancelled or never ran): a runtime
            // failure upstream, not a mistake in this command line.
            ShardsError::Incomplete { .. } | ShardsError::FailedTrials { .. } => Kind::Runtime,
        };
        CliError::of(kind, e)
    }
}

impl From<CompareError> for CliError {
    fn from(e: CompareError) -> Self {
        let kind = match &e {
            CompareError::Store(s) => store_kind(s),
            CompareError::Config(_)
            | CompareError::NotExperimentDir(_)
            | CompareError::DuplicateTrial { .. } => Kind::Usage,
        };
        CliError::of(kind, e)
    }
}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError::usage(e)
    }
}

fn trial_kind(e: &TrialError) -> Kind {
    match e {
        TrialError::Config(_) => Kind::Usage,
        TrialError::Spec { .. } | TrialError::World { .. } | TrialError::WorldUnavailable(_) => {
            Kind::Runtime
        }
    }
}

impl From<TrialError> for CliError {
    fn from(e: TrialError) -> Self {
        CliError::of(trial_kind(&e), e)
    }
}

impl From<PlaybackError> for CliError {
    fn from(e: PlaybackError) -> Self {
        let kind = match &e {
            PlaybackError::Config(_)
            | PlaybackError::Json { .. }
            | PlaybackError::NotATrialDir(_)
            | PlaybackError::NeedTrial(_)
            | PlaybackError::NoSuchTrial { .. }
            | PlaybackError::NotRun { .. }
            | PlaybackError::DryRun(_) => Kind::Usage,
            PlaybackError::Trial(t) => trial_kind(t),
            PlaybackError::Store(s) => store_kind(s),
            PlaybackError::Trace(_)
            | PlaybackError::Plot(_)
            | PlaybackError::Replay(_)
            | PlaybackError::Io { .. }
            | PlaybackError::NotReproduced { .. } => Kind::Runtime,
        };
        CliError::of(kind, e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    #[test]
    fn exit_codes_follow_whose_problem_it_is() {
        let existing = StoreError::ExistingDir(PathBuf::from("d"));
        assert_eq!(CliError::from(existing).exit_code(), 2);
        let io = StoreError::Io {
            path: PathBuf::from("d"),
            source: std::io::Error::other("disk full"),
        };
        let e = CliError::from(ExperimentError::from(ReportError::from(io)));
        assert_eq!(e.exit_code(), 1);
        assert_eq!(e.one_line(), "d: disk full");
        assert_eq!(CliError::from(ShardsError::NoInputs).exit_code(), 2);
        assert_eq!(
            CliError::from(ExperimentError::ResumeAndForce).exit_code(),
            2
        );
    }

    #[test]
    fn one_line_joins_causes_without_repeating_them() {
        let inner = anyhow::anyhow!("No such file or directory (os error 2)");
        let e = CliError::usage(inner.context("reading configuration x.toml"));
        assert_eq!(
            e.one_line(),
            "reading configuration x.toml: No such file or directory (os error 2)"
        );
        let e = CliError::runtime(StoreError::Io {
            path: PathBuf::from("d/out"),
            source: std::io::Error::other("Not a directory"),
        });
        assert_eq!(e.one_line(), "d/out: Not a directory");
    }
}
