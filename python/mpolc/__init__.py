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

__all__ = [
    "DIVERGENCE_FACTOR",
    "MAX_DELAY_STEPS",
    "STANDARD_GRAVITY",
    "ConfigError",
    "Controller",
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
    "stationary_rms",
]
