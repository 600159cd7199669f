//! The Python exception classes, and the one place where every error of `mpolc-core`
//! is mapped to one of them.
//!
//! Each class is defined here once, derives from `ValueError` through `MpolcError`, and
//! carries the message the CLI prints after `mpolc: error: ` (the error and its sources
//! joined by `": "`, as anyhow's `{:#}` does).

use std::error::Error as StdError;

use mpolc_core::analysis::simulate::SimulateError;
use mpolc_core::analysis::stationary::StationaryError;
use mpolc_core::control::compensators::CompensatorError;
use mpolc_core::control::controller::ControllerError;
use mpolc_core::control::gains::GainError;
use mpolc_core::control::predictor::PredictorError;
use mpolc_core::devices::actuator::ActuatorError;
use mpolc_core::devices::estimator::EstimatorError;
use mpolc_core::devices::sensors::SensorError;
use mpolc_core::ground::excitation::ExcitationError;
use mpolc_core::ground::record::RecordError;
use mpolc_core::limits::{InputError, Invalid};
use mpolc_core::numerics::expm::DiscretizeError;
use mpolc_core::numerics::lyapunov::LyapunovError;
use mpolc_core::numerics::riccati::DareError;
use mpolc_core::numerics::schur::SchurError;
use mpolc_core::structure::building::BuildingError;
use mpolc_core::structure::fe::FeError;
use mpolc_core::structure::matrix_check::MatrixError;
use mpolc_core::structure::matrix_file::MatrixFileError;
use mpolc_core::structure::modal::ModalError;
use mpolc_core::structure::model::ModelError;
use mpolc_core::study::config::ConfigError;
use mpolc_core::study::export::CExportError;
use mpolc_core::study::suite::SuiteError;
use mpolc_core::study::sweep::SweepError;
use pyo3::PyErr;

/// The exception classes (a module of their own: their names are those of core error types).
pub(crate) mod py {
    use pyo3::create_exception;
    use pyo3::exceptions::PyValueError;

    create_exception!(
        mpolc,
        MpolcError,
        PyValueError,
        "Base class of every error raised by mpolc (a ValueError): bad input or a failed design."
    );
    create_exception!(mpolc, ShapeError, MpolcError, "An array has the wrong number of dimensions or the wrong size.");
    create_exception!(
        mpolc,
        ModelError,
        MpolcError,
        "The structural model is refused: a non-finite entry, M or K not symmetric, M not positive definite, K not positive semidefinite."
    );
    create_exception!(
        mpolc,
        ConfigError,
        MpolcError,
        "A study file (TOML) is unreadable or invalid; the message names the file and key."
    );
    create_exception!(
        mpolc,
        RecordError,
        MpolcError,
        "A ground-acceleration record is unreadable or malformed; the message names the file and line."
    );
    create_exception!(
        mpolc,
        NotStabilizableError,
        MpolcError,
        "(A, B) is not stabilizable: B cannot reach a mode with |lambda| >= 1, so the DARE has no stabilizing solution."
    );
    create_exception!(
        mpolc,
        NotDetectableError,
        MpolcError,
        "(Q, A) is not detectable: the state weight Q does not see a mode with |lambda| >= 1."
    );
    create_exception!(
        mpolc,
        ConvergenceError,
        MpolcError,
        "An iteration (the DARE doubling, an eigenvalue computation, the Riccati recursion) did not converge."
    );
}

use py::{ConvergenceError, MpolcError, NotDetectableError, NotStabilizableError, ShapeError};

/// Which Python class an error becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Base,
    Shape,
    Model,
    Config,
    Record,
    NotStabilizable,
    NotDetectable,
    Convergence,
}

impl Kind {
    fn new_err(self, message: String) -> PyErr {
        match self {
            Self::Base => MpolcError::new_err(message),
            Self::Shape => ShapeError::new_err(message),
            Self::Model => py::ModelError::new_err(message),
            Self::Config => py::ConfigError::new_err(message),
            Self::Record => py::RecordError::new_err(message),
            Self::NotStabilizable => NotStabilizableError::new_err(message),
            Self::NotDetectable => NotDetectableError::new_err(message),
            Self::Convergence => ConvergenceError::new_err(message),
        }
    }
}

/// A core error with its Python class. Every match below is exhaustive (no `_` arm), so a
/// variant added to the core fails to compile here until it is classified.
pub(crate) trait Classify: StdError {
    fn kind(&self) -> Kind;
}

impl Classify for ModelError {
    fn kind(&self) -> Kind {
        match self {
            Self::Empty => Kind::Shape,
            Self::Matrix(e) => e.kind(),
            Self::TooManyDofs { .. }
            | Self::MassNotPositiveDefinite { .. }
            | Self::StiffnessNotPositiveSemidefinite { .. }
            | Self::GroundGain { .. } => Kind::Model,
            Self::Eigenvalues { .. } => Kind::Convergence,
        }
    }
}

impl Classify for FeError {
    fn kind(&self) -> Kind {
        match self {
            Self::Empty => Kind::Shape,
            Self::Matrix(e) => e.kind(),
            Self::TooManyDofs { .. }
            | Self::KeepEmpty
            | Self::KeepOutOfRange { .. }
            | Self::KeepRepeated { .. }
            | Self::Mechanism { .. }
            | Self::ModesOutOfRange { .. }
            | Self::Ambiguous => Kind::Model,
            Self::Modes(e) => e.kind(),
            Self::Model(e) => e.kind(),
        }
    }
}

impl Classify for MatrixError {
    fn kind(&self) -> Kind {
        match self {
            Self::Shape { .. } => Kind::Shape,
            Self::NonFinite { .. } | Self::NotSymmetric { .. } => Kind::Model,
        }
    }
}

impl Classify for ModalError {
    fn kind(&self) -> Kind {
        match self {
            Self::BothSingular { .. } | Self::NegativeStiffness { .. } => Kind::Model,
            Self::Eigen(_) => Kind::Convergence,
        }
    }
}

impl Classify for MatrixFileError {
    fn kind(&self) -> Kind {
        match self {
            Self::Io { .. }
            | Self::Format { .. }
            | Self::Header { .. }
            | Self::Data { .. }
            | Self::TooLarge { .. }
            | Self::NotVector { .. }
            | Self::NonFinite { .. } => Kind::Model,
        }
    }
}

impl Classify for BuildingError {
    fn kind(&self) -> Kind {
        match self {
            Self::Length { .. } | Self::EmptyList { .. } => Kind::Shape,
            Self::StoreysUnknown
            | Self::NoStoreys
            | Self::NotPositive { .. }
            | Self::NegativeDamping { .. }
            | Self::DampingRatio { .. }
            | Self::ModeOutOfRange { .. }
            | Self::ModesEqual { .. }
            | Self::NoActuator
            | Self::ActuatorStorey { .. }
            | Self::ActuatorGain { .. }
            | Self::TooManyStoreys { .. } => Kind::Model,
            Self::Model(e) => e.kind(),
        }
    }
}

impl Classify for DiscretizeError {
    fn kind(&self) -> Kind {
        match self {
            Self::BadTimeStep { .. } | Self::NonFinite | Self::Overflow { .. } => Kind::Base,
        }
    }
}

impl Classify for DareError {
    fn kind(&self) -> Kind {
        match self {
            Self::Empty { .. } | Self::Shape { .. } => Kind::Shape,
            Self::NonFinite { .. } | Self::StateWeightNotPsd { .. } | Self::ControlWeightNotPd { .. } => Kind::Base,
            Self::NotStabilizable { .. } => Kind::NotStabilizable,
            Self::NotDetectable { .. } => Kind::NotDetectable,
            Self::Convergence(_) | Self::NotStabilizing { .. } => Kind::Convergence,
        }
    }
}

impl Classify for GainError {
    fn kind(&self) -> Kind {
        match self {
            Self::Olc(e) | Self::Molc(e) => e.kind(),
            Self::SingularDisturbanceEquation => Kind::Base,
            Self::Recursion(_) => Kind::Convergence,
        }
    }
}

impl Classify for PredictorError {
    fn kind(&self) -> Kind {
        match self {
            Self::Singular => Kind::Base,
            Self::Discretize(e) => e.kind(),
        }
    }
}

impl Classify for ControllerError {
    fn kind(&self) -> Kind {
        match self {
            Self::AlgorithmMismatch { .. } => Kind::Base,
            Self::Predictor(e) => e.kind(),
            Self::Compensator(e) => e.kind(),
        }
    }
}

impl Classify for CompensatorError {
    fn kind(&self) -> Kind {
        match self {
            Self::OlcOnly { .. } | Self::NeedsWeights { .. } | Self::PadeOrder { .. } => Kind::Base,
            Self::Dare { source, .. } => source.kind(),
            Self::Discretize(e) => e.kind(),
        }
    }
}

impl Classify for SuiteError {
    fn kind(&self) -> Kind {
        match self {
            Self::Discretize(e) => e.kind(),
            Self::Gains(e) => e.kind(),
            Self::Controller(e) => e.kind(),
            Self::Input(e) => e.kind(),
            Self::Simulate(e) => e.kind(),
            Self::Estimator(e) => e.kind(),
            Self::Schur(e) => e.kind(),
            Self::LagDesignedFor => Kind::Base,
        }
    }
}

impl Classify for CExportError {
    fn kind(&self) -> Kind {
        match self {
            Self::Engine(e) => e.kind(),
            Self::NoRecord | Self::Exists { .. } | Self::NotReplaced { .. } | Self::Write { .. } => Kind::Base,
        }
    }
}

impl Classify for SchurError {
    fn kind(&self) -> Kind {
        match self {
            Self::NonFinite { .. } => Kind::Base,
            Self::Convergence(_) => Kind::Convergence,
        }
    }
}

impl Classify for EstimatorError {
    fn kind(&self) -> Kind {
        match self {
            Self::NoSensors | Self::NoiseLength { .. } | Self::Floors { .. } => Kind::Shape,
            Self::Noise { .. }
            | Self::NoiselessGroundReading { .. }
            | Self::GroundNoise { .. }
            | Self::NoiseRange { .. }
            | Self::Unobservable { .. } => Kind::Base,
            Self::Riccati(_) | Self::Convergence(_) => Kind::Convergence,
        }
    }
}

impl Classify for ActuatorError {
    fn kind(&self) -> Kind {
        match self {
            Self::Length { .. } => Kind::Shape,
            Self::ForceLimit { .. } | Self::TimeConstant { .. } => Kind::Base,
        }
    }
}

impl Classify for SensorError {
    fn kind(&self) -> Kind {
        match self {
            Self::Unknown { .. } | Self::Floor { .. } => Kind::Base,
        }
    }
}

impl Classify for SimulateError {
    fn kind(&self) -> Kind {
        match self {
            Self::Sizes { .. } => Kind::Shape,
        }
    }
}

impl Classify for SweepError {
    fn kind(&self) -> Kind {
        match self {
            Self::NoSweep | Self::Interrupted { .. } | Self::TooManyRuns(_) => Kind::Base,
            Self::Suite(e) => e.kind(),
        }
    }
}

impl Classify for Invalid {
    fn kind(&self) -> Kind {
        match self.error {
            InputError::NotPositiveFrequency { .. }
            | InputError::AboveNyquist { .. }
            | InputError::DelayValue(_)
            | InputError::TimeStep { .. }
            | InputError::NotFinite { .. }
            | InputError::NonFiniteEntry { .. }
            | InputError::NoSamples
            | InputError::TooManySteps { .. }
            | InputError::GroundTooLarge { .. }
            | InputError::EmptyList
            | InputError::Repeated { .. }
            | InputError::NotPositive { .. }
            | InputError::Storeys { .. }
            | InputError::Factors { .. }
            | InputError::Runs { .. }
            | InputError::RunsCap { .. }
            | InputError::ScanDelay { .. }
            | InputError::NoiseRms { .. }
            | InputError::Step(_) => Kind::Base,
        }
    }
}

impl Classify for ConfigError {
    fn kind(&self) -> Kind {
        match self {
            Self::Io { .. } | Self::Parse { .. } | Self::Invalid { .. } => Kind::Config,
        }
    }
}

impl Classify for RecordError {
    fn kind(&self) -> Kind {
        match self {
            Self::Io { .. }
            | Self::MissingDt { .. }
            | Self::BadAt2Header { .. }
            | Self::BadDt { .. }
            | Self::BadValue { .. }
            | Self::NonFinite { .. }
            | Self::Empty { .. }
            | Self::CountMismatch { .. }
            | Self::DuplicateHeader { .. } => Kind::Record,
        }
    }
}

impl Classify for LyapunovError {
    fn kind(&self) -> Kind {
        match self {
            Self::NotSquare { .. } | Self::Shape { .. } => Kind::Shape,
            Self::NonFinite { .. } | Self::Unstable { .. } => Kind::Base,
            Self::Schur { .. } => Kind::Convergence,
            Self::Exponential(e) => e.kind(),
        }
    }
}

impl Classify for ExcitationError {
    fn kind(&self) -> Kind {
        match self {
            Self::NotPositive { .. }
            | Self::Negative { .. }
            | Self::Damping { .. }
            | Self::Unrepresentable { .. }
            | Self::BothIntensities
            | Self::NoIntensity
            | Self::EnvelopeTooLong { .. }
            | Self::Samples { .. } => Kind::Base,
            Self::Lyapunov(e) => e.kind(),
            Self::Factor(_) => Kind::Convergence,
        }
    }
}

impl Classify for StationaryError {
    fn kind(&self) -> Kind {
        match self {
            Self::Discretize(e) => e.kind(),
            Self::Lyapunov(e) => e.kind(),
            Self::Excitation(e) => e.kind(),
            Self::ForceLimit => Kind::Base,
        }
    }
}

/// The error and its sources joined by `": "`: the text the CLI prints (anyhow's `{:#}`).
pub(crate) fn chain_message(e: &dyn StdError) -> String {
    let mut message = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        message.push_str(": ");
        message.push_str(&s.to_string());
        source = s.source();
    }
    message
}

/// An error on its way to Python. `?` turns any core error into one (with its class and
/// the CLI's message) and so is a [`PyErr`].
#[derive(Debug)]
pub(crate) struct Error(PyErr);

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Self(e)
    }
}

impl<E: Classify> From<E> for Error {
    fn from(e: E) -> Self {
        Self(e.kind().new_err(chain_message(&e)))
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> Self {
        e.0
    }
}

impl Error {
    /// A core error whose message gets `context: ` in front, as the CLI's
    /// `with_context(|| path)` does.
    pub(crate) fn with_context<E: Classify>(context: &str, e: E) -> Self {
        Self(e.kind().new_err(format!("{context}: {}", chain_message(&e))))
    }

    /// A [`ShapeError`] raised by the binding's own checks.
    pub(crate) fn shape(message: String) -> Self {
        Self(ShapeError::new_err(message))
    }

    /// An [`MpolcError`] raised by the binding's own checks.
    pub(crate) fn value(message: String) -> Self {
        Self(MpolcError::new_err(message))
    }
}

/// Result of the binding's functions.
pub(crate) type Result<T> = std::result::Result<T, Error>;
