"""mpolc: active structural control under earthquakes with a delayed control loop.

The Rust engine of the ``mpolc`` command line (crate ``mpolc-core``), from Python: the
structural model of Eq. (1)–(6), the OLC and MOLC gains (Eq. 10–31), the real-time
controller of the six laws of the paper (ideal, delayed and predictive OLC / MOLC,
Eq. 11, 31–45), time-history simulation and the metrics K_d (Eq. 46) and K_u (Eq. 47).
Every number comes from the same Rust code as ``mpolc run``.

Units are SI throughout: kg, N/m, N·s/m, s, m, m/s², N. Arrays go in as anything
``numpy.asarray(x, dtype=float)`` accepts and come out as new float64 numpy arrays.

Example::

    import mpolc
    model = mpolc.chung_tendon_3()
    acc, dt = mpolc.read_record("data/earthquakes/kobe_1995_nishi_akashi_000.txt")
    ctrl = mpolc.Controller(model, 0.01, algorithm="molc", delay_steps=20,
                            compensation="predictive", control_weight=1488400.0)
    result = mpolc.simulate(model, acc, dt, ctrl)
    print(result.kd_percent)

A delay can be given in seconds instead of steps (``delay=0.2`` here; ``actual_delay=`` for
``simulate``'s ``actual_delay_steps=``, ``"delays_s"`` for a grid's ``"delays"``), also one
that is not a whole number of steps, τ = (L + μ)Δt: the plant is then sampled with the
input delayed by μΔt (on every loop: an estimator's Kalman filter then predicts with the
previous step's force too), and results give ``delay_steps`` as None beside ``delay_s`` (s).

Every error is an :class:`MpolcError` (a ``ValueError``) or one of its subclasses, with
the message the CLI prints.
"""

from ._mpolc import (
    DIVERGENCE_FACTOR,
    MAX_DELAY_STEPS,
    STANDARD_GRAVITY,
    ConfigError,
    Controller,
    ConvergenceError,
    Estimator,
    KanaiTajimi,
    Model,
    ModelError,
    MpolcError,
    NotDetectableError,
    NotStabilizableError,
    RecordError,
    ShapeError,
    SimulationResult,
    Study,
    StudyRecord,
    __version__,
    chung_tendon_3,
    critical_delay,
    delay_margin,
    lag_margin,
    dare,
    frequency_response,
    kanai_tajimi_record,
    load_config,
    molc_gains,
    olc_gain,
    read_record,
    resample,
    run_config,
    simulate,
    stationary_rms,
)
from ._mpolc import MAX_STEPS
from ._mpolc import DEFAULT_MAX_RUNS, MAX_SCAN_DELAY, MAX_STOREYS
from ._mpolc import simulate_many as _simulate_many

__all__ = [
    "DIVERGENCE_FACTOR",
    "MAX_DELAY_STEPS",
    "STANDARD_GRAVITY",
    "ConfigError",
    "Controller",
    "Estimator",
    "ConvergenceError",
    "KanaiTajimi",
    "Model",
    "ModelError",
    "MpolcError",
    "NotDetectableError",
    "NotStabilizableError",
    "RecordError",
    "ShapeError",
    "SimulationResult",
    "Study",
    "StudyRecord",
    "__version__",
    "chung_tendon_3",
    "critical_delay",
    "delay_margin",
    "lag_margin",
    "dare",
    "frequency_response",
    "kanai_tajimi_record",
    "load_config",
    "molc_gains",
    "olc_gain",
    "read_record",
    "resample",
    "run_config",
    "simulate",
    "simulate_many",
    "Columns",
    "MAX_STEPS",
    "MAX_SCAN_DELAY",
    "MAX_STOREYS",
    "DEFAULT_MAX_RUNS",
    "stationary_rms",
    "plot",
    "opensees",
]


class Columns(dict):
    """The rows of a batch of runs as columns: a dict from field names to numpy arrays of
    one entry per run (the fields of ``mpolc sweep``)."""

    def to_pandas(self):  # -> pandas.DataFrame
        """The columns as a ``pandas.DataFrame`` (needs pandas); ``ku_percent`` becomes one
        column per actuator, ``ku_percent_1``, ``ku_percent_2``, ...; the criteria are
        columns already (``peak_drift_ratio`` … ``rms_stroke_ratio``)."""
        try:
            import pandas
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Columns.to_pandas needs pandas: pip install pandas") from e
        flat = {k: v for k, v in self.items() if k != "ku_percent"}
        for j in range(self["ku_percent"].shape[1]):
            flat[f"ku_percent_{j + 1}"] = self["ku_percent"][:, j]
        return pandas.DataFrame(flat)


def simulate_many(model, records, controllers, *, dt_record=None, scale=1.0, max_runs=None):
    """Runs many records under many controllers (a list of ``Controller``) or a grid of
    laws (a dict) in parallel with the GIL released, and returns :class:`Columns`; every
    run equals the controlled run of :func:`simulate` exactly. See
    ``mpolc._mpolc.simulate_many`` for the arguments and the columns."""
    import numpy

    raw = _simulate_many(model, records, controllers, dt_record=dt_record, scale=scale, max_runs=max_runs)
    return Columns({k: numpy.asarray(v, dtype=object) if isinstance(v, list) else v for k, v in raw.items()})


simulate_many.__doc__ = (simulate_many.__doc__ or "") + "\n\n" + (_simulate_many.__doc__ or "")

from . import distributed  # noqa: E402  (needs Columns above; imports Dask only when used)
from . import plot  # noqa: E402  (imports matplotlib only when a figure is drawn)
from . import opensees  # noqa: E402  (imports OpenSeesPy only when opensees.load() is called)
