"""Type stubs of the extension module ``mpolc._mpolc`` (crate ``crates/mpolc-py``).

Hand-written; keep in step with the Rust sources (``python -m mypy.stubtest mpolc``
checks them against the built module). Units are SI: kg, N/m, N·s/m, s, m, m/s², N.
"""

import os
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, final, overload

import numpy as np
import numpy.typing as npt

_Array = npt.NDArray[np.float64]
_ArrayLike = npt.ArrayLike
_Path = Union[str, "os.PathLike[str]"]

__all__ = [
    "__version__",
    "STANDARD_GRAVITY",
    "DIVERGENCE_FACTOR",
    "MAX_DELAY_STEPS",
    "MpolcError",
    "ShapeError",
    "ModelError",
    "ConfigError",
    "RecordError",
    "NotStabilizableError",
    "NotDetectableError",
    "ConvergenceError",
    "Model",
    "Controller",
    "SimulationResult",
    "Study",
    "StudyRecord",
    "KanaiTajimi",
    "chung_tendon_3",
    "dare",
    "olc_gain",
    "molc_gains",
    "read_record",
    "resample",
    "simulate",
    "simulate_many",
    "load_config",
    "run_config",
    "stationary_rms",
    "kanai_tajimi_record",
]

__version__: str
STANDARD_GRAVITY: float
DIVERGENCE_FACTOR: float
MAX_DELAY_STEPS: int
MAX_STEPS: int
MAX_SCAN_DELAY: int
MAX_STOREYS: int
DEFAULT_MAX_RUNS: int

class MpolcError(ValueError):
    """Base class of every error raised by mpolc (a ValueError)."""

class ShapeError(MpolcError):
    """An array has the wrong number of dimensions or the wrong size."""

class ModelError(MpolcError):
    """The structural model is refused (non-finite, not symmetric, M not PD, K not PSD)."""

class ConfigError(MpolcError):
    """A study file (TOML) is unreadable or invalid."""

class RecordError(MpolcError):
    """A ground-acceleration record is unreadable or malformed."""

class NotStabilizableError(MpolcError):
    """(A, B) is not stabilizable."""

class NotDetectableError(MpolcError):
    """(Q, A) is not detectable."""

class ConvergenceError(MpolcError):
    """An iteration did not converge."""

@final
class Model:
    """Structure of Eq. (1), M Ẍ + C Ẋ + K X = E₁ ẍ_g + B₁ u, in SI units."""

    def __new__(
        cls,
        mass: _ArrayLike,
        stiffness: _ArrayLike,
        damping: _ArrayLike,
        control_location: _ArrayLike,
        load_location: Optional[_ArrayLike] = None,
        *,
        ground_influence: Optional[_ArrayLike] = None,
    ) -> "Model":
        """Exactly one of load_location (E₁) and ground_influence (r, E₁ = −M r). More than
        200 DOFs or a singular M give a finite-element model to ``reduce`` first."""
    @staticmethod
    def from_files(
        mass: Union[_Path, _ArrayLike],
        stiffness: Union[_Path, _ArrayLike],
        damping: Union[_Path, _ArrayLike],
        control_location: Union[_Path, _ArrayLike],
        load_location: Union[None, _Path, _ArrayLike] = None,
        *,
        ground_influence: Union[None, _Path, _ArrayLike] = None,
    ) -> "Model":
        """As ``Model(...)``, each matrix a file (.npy, .mtx, .txt/.csv/.dat) or an array."""
    def reduce(self, *, keep: Optional[Sequence[int]] = None, modes: Optional[int] = None) -> "Model":
        """Guyan condensation onto ``keep`` (0-based DOFs) or truncation to ``modes`` modes."""
    def participation(self) -> _Array:
        """Each undamped mode's share of the earthquake's effective mass (fractions)."""
    @property
    def controllable(self) -> bool:
        """False for a finite-element model that must be reduced first."""
    @staticmethod
    def from_config(path: _Path) -> "Model":
        """The ``[model]`` of a study file (TOML), in SI units."""
    @staticmethod
    def shear_building(
        mass: Union[float, _ArrayLike],
        storey_stiffness: Union[float, _ArrayLike],
        *,
        damping_ratio: Optional[float] = None,
        modes: Tuple[int, int] = (1, 2),
        storey_damping: Union[None, float, _ArrayLike] = None,
        actuators: List[Tuple[int, float]],
        storeys: Optional[int] = None,
    ) -> "Model":
        """A shear building from floor masses (kg), storey stiffnesses (N/m), Rayleigh or
        storey damping and (storey, gain) actuators; as ``[model.shear-building]``."""
    @property
    def frequencies_hz(self) -> _Array:
        """Natural frequencies, ascending (Hz)."""
    @property
    def damping_ratios(self) -> _Array:
        """Damping ratios of the modes (fraction)."""
    @property
    def dofs(self) -> int: ...
    @property
    def actuators(self) -> int: ...
    @property
    def mass(self) -> _Array:
        """M (kg)."""
    @property
    def stiffness(self) -> _Array:
        """K (N/m)."""
    @property
    def damping(self) -> _Array:
        """C (N·s/m)."""
    @property
    def control_location(self) -> _Array:
        """B₁ (n×n_c)."""
    @property
    def load_location(self) -> _Array:
        """E₁ (n×1)."""
    def continuous(self) -> Tuple[_Array, _Array, _Array]:
        """(Ac, Bc, Ec) of Eq. (3)."""
    def discretize(self, dt: float) -> Tuple[_Array, _Array, _Array]:
        """(A, B, E) of Eq. (5)–(6) for the step dt (s)."""
    def to_statespace(self, dt: Optional[float] = None) -> Any:
        """A ``control.StateSpace`` (needs python-control)."""

@final
class Controller:
    """Real-time controller of one law (OLC / MOLC, delayed or predictive)."""

    def __new__(
        cls,
        model: Model,
        dt: float,
        *,
        algorithm: str = "olc",
        delay_steps: Optional[int] = None,
        compensation: str = "none",
        predictor: str = "trapezoid",
        state_weight: Union[None, str, _ArrayLike] = None,
        control_weight: _ArrayLike,
        estimator: Optional["Estimator"] = None,
        force_limit: Optional[_ArrayLike] = None,
        delay: Optional[float] = None,
        actuator_time_constant: Optional[_ArrayLike] = None,
    ) -> "Controller":
        """The delay is delay_steps (L, default 0) or delay (τ in s), not both, any
        fraction of a step with or without estimator, force limits and lags; the
        actuator lag (s) is part of the loop every analysis of the controller builds."""
    def step(self, z: _ArrayLike, ground_acc: Optional[float] = None) -> _Array:
        """u_m for the state z_m (m, m/s) and ground acceleration d_m (m/s²); with an
        estimator, for the sensors' reading y_m alone."""
    @property
    def estimate(self) -> Optional[_Array]:
        """x̂_{m|m} of the last step (with an estimator), else None."""
    @property
    def force_limit(self) -> Optional[List[float]]: ...
    @property
    def actuator_time_constant(self) -> List[float]:
        """Lag time constant of each actuator (s; 0: none)."""
    def reset(self) -> None:
        """Back to the state before the first step."""
    def closed_loop(self, model: Model) -> Tuple[_Array, _Array, _Array, _Array]:
        """(Phi, Gamma, C, D) of the loop around ``model``: ground acceleration (m/s²) to
        top-floor displacement (m), step ``dt``."""
    def export_c(
        self,
        dir: Union[str, "os.PathLike[str]"],
        ground_acc: _ArrayLike,
        *,
        precision: str = "double",
        force: bool = False,
    ) -> Dict[str, Any]:
        """Writes the law as C99 (mpolc_controller.h/.c, test_vectors.h and test_vectors.bin
        over ``ground_acc`` at dt, test_main.c, README.md) to the new directory ``dir``:
        ``mpolc_step(state, z, ground_acc, u)``, or with an estimator ``mpolc_step(state, y,
        u)`` on the sensors' readings with the Kalman filter's step (its vectors the loop as
        built: sensor noise, lags, force limit); returns {"files", "state_bytes", "constant_bytes",
        "flops_per_step", "steps", "bound", "held_unstable"} ("held_unstable": in single
        precision, the spectral radius ≥ 1 of an unstable loop the force limit holds, whose
        float rounding may leave the bound; else None)."""
    @property
    def algorithm(self) -> str: ...
    @property
    def delay_steps(self) -> Optional[int]:
        """L, None for a delay that is not a whole number of steps."""
    @property
    def delay_s(self) -> float:
        """τ (s)."""
    @property
    def compensation(self) -> str: ...
    @property
    def predictor(self) -> Optional[str]: ...
    @property
    def dt(self) -> float: ...
    @property
    def states(self) -> int: ...
    @property
    def actuators(self) -> int: ...
    @property
    def model(self) -> Model: ...
    @property
    def state_weight(self) -> _Array: ...
    @property
    def control_weight(self) -> _Array: ...
    @property
    def plant(self) -> Tuple[_Array, _Array, _Array]: ...
    @property
    def continuous(self) -> Tuple[_Array, _Array, _Array]: ...
    @property
    def gains(self) -> Dict[str, Any]: ...

@final
class Estimator:
    """Steady-state Kalman filter (current-estimator form) of a sensor set."""

    def __new__(
        cls,
        model: Model,
        dt: float,
        outputs: List[str],
        noise_rms: _ArrayLike,
        ground_noise_rms: float,
        *,
        seed: int = 1,
    ) -> "Estimator": ...
    @property
    def gain(self) -> _Array:
        """M = P Cᵀ Σ⁻¹ (2n × p)."""
    @property
    def covariance(self) -> _Array:
        """P, the a priori error covariance (2n × 2n)."""
    @property
    def filtered_covariance(self) -> _Array:
        """P − M Σ Mᵀ, the covariance of the error of x̂_{k|k}."""
    @property
    def innovation_covariance(self) -> _Array: ...
    @property
    def unobserved_modes(self) -> List[Dict[str, float]]:
        """Stable modes the sensors do not see (frequency_hz, damping_ratio, modulus); each
        was also reported by a UserWarning when the estimator was built."""
    def output_matrices(self) -> Tuple[_Array, _Array, _Array]:
        """(C, D, F) of y = C z + D u + F d."""
    @property
    def outputs(self) -> List[str]: ...
    @property
    def noise_rms(self) -> List[float]: ...
    @property
    def ground_noise_rms(self) -> float: ...
    @property
    def dt(self) -> float: ...

@final
class SimulationResult:
    """Histories and metrics of one run."""

    @property
    def t(self) -> Optional[_Array]:
        """t_k = k·dt (s), shape (steps,); None with keep_history=False."""
    @property
    def z(self) -> Optional[_Array]:
        """z_k, shape (steps, 2n): displacements (m), then velocities (m/s); None with keep_history=False."""
    @property
    def u(self) -> Optional[_Array]:
        """u_k, shape (steps, n_c); None with keep_history=False."""
    @property
    def force(self) -> Optional[_Array]:
        """Actuator force (N), shape (steps, n_c); None with keep_history=False."""
    @property
    def ground_acc(self) -> Optional[_Array]:
        """d_k (m/s²), shape (steps,); None with keep_history=False."""
    @property
    def uncontrolled(self) -> Optional["SimulationResult"]: ...
    @property
    def dt(self) -> float: ...
    @property
    def steps(self) -> int: ...
    @property
    def record(self) -> str: ...
    @property
    def algorithm(self) -> str: ...
    @property
    def delay_steps(self) -> Optional[int]:
        """L, None for a delay that is not a whole number of steps."""
    @property
    def delay_s(self) -> float:
        """τ (s)."""
    @property
    def actual_delay_steps(self) -> Optional[int]:
        """The true loop's delay in steps, None when not a whole number of steps."""
    @property
    def actual_delay_s(self) -> float:
        """The true loop's delay (s)."""
    @property
    def stiffness_scale(self) -> Optional[float]: ...
    @property
    def damping_scale(self) -> Optional[float]: ...
    @property
    def compensation(self) -> str: ...
    @property
    def predictor(self) -> Optional[str]: ...
    @property
    def stable(self) -> bool: ...
    @property
    def spectral_radius(self) -> float: ...
    @property
    def unstable_step(self) -> Optional[int]: ...
    @property
    def kd_percent(self) -> Optional[float]:
        """K_d of Eq. (46) (%)."""
    @property
    def ku_percent(self) -> Optional[_Array]:
        """K_u of Eq. (47) per actuator (%)."""
    @property
    def rms_top_displacement_m(self) -> Optional[float]: ...
    @property
    def peak_top_displacement_m(self) -> Optional[float]: ...
    @property
    def rms_control_force_n(self) -> Optional[_Array]: ...
    @property
    def saturation_percent(self) -> Optional[_Array]:
        """% of steps at each actuator's force limit (a controller with force_limit)."""
    @property
    def metrics(self) -> Optional[Dict[str, _Array]]: ...
    @property
    def criteria(self) -> Optional[Dict[str, Dict[str, float]]]:
        """The evaluation criteria against the uncontrolled run of the same record, the
        ``criteria`` of ``mpolc run --format json``'s results: ``{"peak": {...}, "rms":
        {...}}``, each with drift, acceleration, base_shear (controlled / uncontrolled, the
        largest over floors), force_percent_weight (%) and stroke; None when diverged."""
    def plot(self, **kwargs: Any) -> Any:
        """Top-floor displacement and control force over time against the uncontrolled run
        (``mpolc.plot.time_histories``; needs matplotlib): a matplotlib ``Figure``."""
    def to_dict(self, record: Optional[str] = None) -> Dict[str, Any]:
        """The run as one entry of ``mpolc run --format json``'s results."""

@final
class StudyRecord:
    """One ``[[record]]`` of a study."""

    @property
    def name(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def scale(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def acceleration(self) -> _Array: ...

@final
class Study:
    """A validated study file (TOML), as ``mpolc run`` reads it."""

    @property
    def source(self) -> str: ...
    @property
    def model(self) -> Model: ...
    @property
    def dt(self) -> float: ...
    @property
    def algorithms(self) -> List[str]: ...
    @property
    def delays(self) -> List[Union[int, float]]:
        """Design delays in steps: int L, or float L + μ when not whole."""
    @property
    def delays_s(self) -> List[float]:
        """Design delays (s)."""
    @property
    def compensation(self) -> List[str]: ...
    @property
    def predictors(self) -> List[str]: ...
    @property
    def records(self) -> List[StudyRecord]: ...
    def weights(self, algorithm: str) -> Tuple[_Array, _Array]:
        """(Q, R) of one algorithm."""
    def controller(
        self,
        algorithm: str,
        delay_steps: Optional[int] = None,
        compensation: str = "none",
        predictor: str = "trapezoid",
        *,
        delay: Optional[float] = None,
    ) -> Controller:
        """The controller ``mpolc run`` uses for one law of the study."""
    def run(self) -> Dict[str, Any]:
        """The report of ``mpolc run --format json``: model, results (each with its criteria) and criteria per law."""

def chung_tendon_3() -> Model:
    """The 3-storey tendon structure of Table 1, in SI units."""

def dare(a: _ArrayLike, b: _ArrayLike, q: _ArrayLike, r: _ArrayLike) -> Tuple[_Array, float]:
    """(P, relative residual) of the DARE of Eq. (10)."""

def olc_gain(a: _ArrayLike, b: _ArrayLike, q: _ArrayLike, r: _ArrayLike) -> _Array:
    """K_ss of Eq. (12)."""

def molc_gains(
    a: _ArrayLike, b: _ArrayLike, q: _ArrayLike, r: _ArrayLike
) -> Tuple[_Array, _Array, _Array, _Array]:
    """(K1, K2, G1, G2) of Eq. (28) and (31)."""

def frequency_response(
    model: Model, dt: float, frequencies_hz: Optional[_ArrayLike] = None, controller: Optional[Controller] = None
) -> Tuple[_Array, _Array, float]:
    """(frequencies in Hz, |H| top-floor displacement per ground acceleration in s², spectral radius)."""

def critical_delay(
    model: Model,
    dt: float,
    *,
    algorithm: str = "olc",
    compensation: str = "none",
    predictor: str = "trapezoid",
    state_weight: Optional[Union[str, _ArrayLike]] = None,
    control_weight: Union[float, _ArrayLike],
    max_delay: int = 60,
    estimator: Optional["Estimator"] = None,
    force_limit: Optional[_ArrayLike] = None,
    actuator_time_constant: Optional[_ArrayLike] = None,
) -> Tuple[Optional[int], _Array]:
    """(smallest unstable delay L or None, spectral radius for L = 0…max_delay), on the loop
    as built by the estimator and actuator lags (force limits left out)."""

def delay_margin(
    model: Model, dt: float, controller: Controller, true_delays_s: Optional[_ArrayLike] = None
) -> Tuple[List[Tuple[float, float]], _Array, _Array]:
    """(stable intervals of true delay [(lo, hi), …] in s, the true delays in s, ρ at each),
    on the loop as built by the estimator and actuator lags (force limits left out)."""

def lag_margin(
    model: Model, dt: float, controller: Controller, lags_s: Optional[_ArrayLike] = None
) -> Tuple[List[Tuple[float, float]], _Array, _Array]:
    """(stable intervals of an unknown actuator lag's time constant [(lo, hi), …] in s, the lags in s, ρ at each)."""

def read_record(path: _Path) -> Tuple[_Array, float]:
    """(accelerations in m/s², sample interval in s)."""

def resample(acc: _ArrayLike, dt_record: float, dt: float, scale: float = 1.0) -> _Array:
    """The record at the control step (m/s²)."""

def simulate(
    model: Model,
    ground_acc: Union[_ArrayLike, _Path],
    dt_record: Optional[float] = None,
    controller: Optional[Controller] = None,
    dt: Optional[float] = None,
    scale: float = 1.0,
    *,
    actual_delay_steps: Optional[int] = None,
    keep_history: bool = True,
    noise_seed: Optional[int] = None,
    measurement_noise: bool = True,
    actuator_time_constant: Optional[_ArrayLike] = None,
    actual_delay: Optional[float] = None,
) -> SimulationResult:
    """Uncontrolled and controlled runs with the CLI's metrics."""

def simulate_many(
    model: Model,
    records: Union[List[Union[_ArrayLike, _Path]], Dict[str, Union[_ArrayLike, _Path]]],
    controllers: Union[List[Controller], Dict[str, Any]],
    *,
    dt_record: Optional[float] = None,
    scale: float = 1.0,
    max_runs: Optional[int] = None,
) -> Dict[str, Any]:
    """Many records × controllers (or a grid of laws, with the loop's devices and the device
    axes ``noise_rms_factors``, ``force_limits``, ``time_constants`` of ``mpolc sweep``) in
    parallel: columns of the rows of ``mpolc sweep``."""

def load_config(path: _Path) -> Study:
    """Reads and validates a study file (TOML)."""

@overload
def run_config(path: _Path, *, with_criteria: Literal[False] = False) -> List[Dict[str, Any]]:
    """The ``results`` list of ``mpolc run PATH --format json`` (each with its ``criteria``)."""
@overload
def run_config(path: _Path, *, with_criteria: Literal[True]) -> Tuple[List[Dict[str, Any]], List[Dict[str, Any]]]:
    """(``results``, ``criteria``) of ``mpolc run PATH --format json``: the runs, and per law
    the largest criteria over the records."""

@final
class KanaiTajimi:
    """Kanai-Tajimi ground filter (optionally Clough-Penzien): give rms (m/s²) or s0 (m²/s³)."""

    def __init__(
        self,
        omega_g: float,
        zeta_g: float,
        *,
        rms: Optional[float] = None,
        s0: Optional[float] = None,
        clough_penzien: Optional[Tuple[float, float]] = None,
    ) -> None: ...
    @property
    def omega_g(self) -> float: ...
    @property
    def zeta_g(self) -> float: ...
    @property
    def s0(self) -> float: ...
    @property
    def clough_penzien(self) -> Optional[Tuple[float, float]]: ...
    @property
    def rms(self) -> float: ...

def stationary_rms(
    model: Model, dt: float, excitation: KanaiTajimi, controller: Optional[Controller] = None
) -> Dict[str, Any]:
    """Exact stationary RMS response (the fields of one result of `mpolc rms --format json`)."""

def kanai_tajimi_record(
    excitation: KanaiTajimi,
    duration: float,
    dt: float,
    seed: int,
    *,
    envelope: Optional[Tuple[float, float, float]] = None,
    pga: Optional[float] = None,
    target_rms: Optional[float] = None,
) -> _Array:
    """Synthetic ground acceleration (m/s²), exactly sampled; same seed, same record."""
