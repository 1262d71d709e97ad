//! What can go wrong in the trainer, as one type: each variant says what
//! failed and carries what a user needs to fix it (the field, the file, the
//! kernel's or the runtime's own error).

use std::fmt;
use std::path::PathBuf;

use glide_kernel::{LayoutError, ObservationError, StepError, WorldError};
use glide_policy_runtime::{FormatError, InferenceError};

/// A configuration that cannot run, naming the field.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    /// The field, as written in the TOML file.
    pub field: String,
    /// What is wrong with it.
    pub problem: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.problem)
    }
}

impl std::error::Error for ConfigError {}

/// An error of training, evaluation, export or plotting.
#[derive(Debug)]
pub enum TrainError {
    /// A configuration that cannot run (the field as the TOML file writes it).
    Config(ConfigError),
    /// A configuration file that does not parse.
    ConfigFile {
        /// The file, if it came from one.
        path: Option<PathBuf>,
        /// The parser's message.
        message: String,
    },
    /// A file or directory that cannot be read or written.
    Io {
        /// The path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A checkpoint that is corrupt, of another version, or of another run.
    Checkpoint {
        /// The file, where there is one.
        path: Option<PathBuf>,
        /// What is wrong with it.
        problem: String,
    },
    /// A run directory in a state that this call cannot continue.
    Run {
        /// The run directory.
        dir: PathBuf,
        /// What is wrong, and what to do.
        problem: String,
    },
    /// The kernel refused a scenario or a layout.
    World(WorldError),
    /// The kernel refused a step.
    Step(StepError),
    /// An observation buffer of the wrong length.
    Observation(ObservationError),
    /// A policy file that does not parse.
    Policy(FormatError),
    /// An actor that cannot run (a policy that does not fit the scenario).
    Inference(InferenceError),
    /// A controller that cannot act.
    Control(String),
    /// Drawing a plot failed.
    Plot(String),
    /// Anything else, said in words (thread start failures, a panicked rollout thread).
    Other(String),
}

impl fmt::Display for TrainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Config(e) => write!(f, "invalid configuration: {e}"),
            Self::ConfigFile {
                path: Some(p),
                message,
            } => write!(f, "{}: {message}", p.display()),
            Self::ConfigFile {
                path: None,
                message,
            } => write!(f, "configuration: {message}"),
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Checkpoint {
                path: Some(p),
                problem,
            } => write!(f, "{}: {problem}", p.display()),
            Self::Checkpoint {
                path: None,
                problem,
            } => write!(f, "checkpoint: {problem}"),
            Self::Run { dir, problem } => write!(f, "{}: {problem}", dir.display()),
            Self::World(e) => write!(f, "{e}"),
            Self::Step(e) => write!(f, "{e}"),
            Self::Observation(e) => write!(f, "{e}"),
            Self::Policy(e) => write!(f, "policy file: {e}"),
            Self::Inference(e) => write!(f, "inference: {e}"),
            Self::Control(e) => write!(f, "the controller cannot act: {e}"),
            Self::Plot(e) => write!(f, "plot: {e}"),
            Self::Other(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for TrainError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::World(e) => Some(e),
            Self::Step(e) => Some(e),
            Self::Observation(e) => Some(e),
            Self::Policy(e) => Some(e),
            Self::Inference(e) => Some(e),
            _ => None,
        }
    }
}

impl TrainError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

impl From<ConfigError> for TrainError {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

impl From<glide_kernel::MissionError> for TrainError {
    fn from(e: glide_kernel::MissionError) -> Self {
        match e {
            glide_kernel::MissionError::World(e) => Self::World(e),
            glide_kernel::MissionError::Link(..) => Self::Other(e.to_string()),
        }
    }
}

impl From<WorldError> for TrainError {
    fn from(e: WorldError) -> Self {
        Self::World(e)
    }
}

impl From<LayoutError> for TrainError {
    fn from(e: LayoutError) -> Self {
        Self::World(WorldError::from(e))
    }
}

impl From<StepError> for TrainError {
    fn from(e: StepError) -> Self {
        Self::Step(e)
    }
}

impl From<ObservationError> for TrainError {
    fn from(e: ObservationError) -> Self {
        Self::Observation(e)
    }
}

impl From<FormatError> for TrainError {
    fn from(e: FormatError) -> Self {
        Self::Policy(e)
    }
}

impl From<InferenceError> for TrainError {
    fn from(e: InferenceError) -> Self {
        Self::Inference(e)
    }
}

impl From<crate::eval::EvalError> for TrainError {
    fn from(e: crate::eval::EvalError) -> Self {
        use crate::eval::EvalError;
        match e {
            EvalError::World(e) => Self::World(e),
            EvalError::Control(e) => Self::Inference(e),
            EvalError::Mismatch(m) => Self::Control(m),
            EvalError::Io { path, source } => Self::Io {
                path,
                source: std::io::Error::other(source),
            },
            EvalError::Policy(e) => Self::Policy(e),
            e @ (EvalError::Link(..) | EvalError::Thread(_)) => Self::Other(e.to_string()),
        }
    }
}

/// A result of the trainer.
pub type Result<T, E = TrainError> = std::result::Result<T, E>;
