//! The controller's step as C99 source (issue 28 §1): the same matrices and the same
//! sequence of floating-point operations as the kernel's `LawStep::compute` and
//! `LawStep::commit` (with the refresh; `mpolc_kernel::law`), so that a C compiler that neither contracts
//! a·b + c into a fused multiply-add nor reassociates (`-std=c99 -ffp-contract=off`, no
//! `-ffast-math`) gives the engine's forces to the bit. Static storage only: no `malloc`,
//! no recursion, no libm, every loop bounded by a compile-time constant. In
//! [`Precision::Single`] the same operations run on `float` (the matrices rounded to
//! `float`): its bound is checked in closed loop ([`crate::study::export`]). A law fed by
//! a Kalman filter ([`CFilter`], `devices::estimator`) is written with the filter's step
//! in front of it, in the engine's order too ([`Controller::c_source_estimated`]); a
//! compensation of `control::compensators` as its LTI step (`c_code::lti`).

use std::fmt::Write as _;

use mpolc_kernel::law::{Layout, OwnedGains};

use super::Controller;

mod filter;
mod header;
mod lti;

pub use filter::CFilter;

/// The floating-point type of the exported step (`mpolc_real`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// `double` (IEEE 754 binary64): the engine's arithmetic, to the bit.
    Double,
    /// `float` (binary32), for a target whose FPU has no double (e.g. a Cortex-M4F).
    Single,
}

impl Precision {
    /// The name as a study file, the CLI and Python spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Double => "double",
            Self::Single => "single",
        }
    }

    /// The C type.
    pub fn c_type(self) -> &'static str {
        match self {
            Self::Double => "double",
            Self::Single => "float",
        }
    }

    /// Bytes of one number of this type.
    pub fn bytes(self) -> usize {
        match self {
            Self::Double => 8,
            Self::Single => 4,
        }
    }
}

/// `mpolc_controller.h` and `mpolc_controller.c`, and what they cost.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CSource {
    /// The header: sizes, the state struct and the three functions.
    pub header: String,
    /// The source: the matrices as `static const` arrays and the step.
    pub source: String,
    /// Bytes of the state struct's numbers (8 per `double`, 4 per `float` or counter).
    pub state_bytes: usize,
    /// Bytes of the constant matrices.
    pub constant_bytes: usize,
    /// Multiplications and additions of one step (each product term a·x_j and each sum).
    pub flops_per_step: usize,
    /// Whether `mpolc_step` reads a `ground_acc` argument: not for a compensation's LTI
    /// law, which reads z_k only, nor behind a filter, whose step has
    /// no such argument.
    pub reads_ground_acc: bool,
}

/// What `ground_acc` is to a compensation's LTI law (the header's comment and README.md).
pub(crate) const GROUND_NOT_READ: &str =
    "not read: this compensation's law reads z_k only (the argument keeps the signature of the other laws' step)";

impl Controller {
    /// This controller's step (Eq. 31–35, 41–45 as [`Controller::step`] runs them) as
    /// C99 in `precision` ([`CSource`]), or the LTI step of a compensation of
    /// `control::compensators`; `about` (lines: model, step, delay, units, version) goes
    /// into both files' header comment. Units are the model's: z in m and m/s, the ground
    /// acceleration in m/s², u in the units of B's columns.
    pub fn c_source(&self, about: &str, precision: Precision) -> CSource {
        self.write_c(None, about, precision)
    }

    /// This controller fed by the Kalman filter `filter` (the step of
    /// `devices::estimator::EstimatedController`, in its order) as C99 in `precision`:
    /// `mpolc_step(state, y, u_out)` reads the sensors' y_k = C x_k + D u_{k−1} + F d_k + v_k
    /// (p values, each in its output's SI unit) and writes u_k; the filter's matrices are
    /// `static const` arrays, its x̂_{k|k−1}, x̂_{k|k}, ỹ_k and e_k fields of the state.
    ///
    /// # Panics
    /// If the filter's sizes are not the law's (states, actuators) or its p sensors.
    pub fn c_source_estimated(&self, filter: &CFilter<'_>, about: &str, precision: Precision) -> CSource {
        filter.check(self.states(), self.actuators());
        self.write_c(Some(filter), about, precision)
    }

    /// [`Controller::c_source`], with a filter in front of the law or without.
    fn write_c(&self, filter: Option<&CFilter<'_>>, about: &str, precision: Precision) -> CSource {
        let p = filter.map_or(0, |f| f.c.nrows());
        let mut w = Writer::new(self.states(), self.actuators(), self.law.delay.whole_steps(), p, precision);
        w.lti = self.kernel.lti().map(|run| run.law().layout);
        if let Some(f) = filter {
            w.filter_constants(f);
        }
        w.constants(self);
        let header = w.header(self, filter, about);
        let source = w.source(self, filter, about);
        CSource {
            header,
            source,
            state_bytes: w.state_bytes,
            constant_bytes: precision.bytes() * w.numbers,
            flops_per_step: w.flops,
            reads_ground_acc: filter.is_none() && w.lti.is_none(),
        }
    }
}

/// The text being written and what it counts.
struct Writer {
    s: usize,
    c: usize,
    l: usize,
    /// Sensors (0: the law reads z_k).
    p: usize,
    /// The layout of a compensation's LTI law (`None`: one of the paper's laws).
    lti: Option<Layout>,
    precision: Precision,
    /// What the law's step reads as z_k and d_k.
    z_in: &'static str,
    d_in: String,
    /// `static const` definitions.
    constants: String,
    numbers: usize,
    /// The body of `mpolc_step`.
    body: String,
    flops: usize,
    state_bytes: usize,
}

/// `about` as the lines of a C comment (without a `*/` that would end it early).
fn comment(about: &str) -> String {
    about.lines().map(|l| format!(" * {}\n", l.replace("*/", "* /"))).collect()
}

impl Writer {
    fn new(s: usize, c: usize, l: usize, p: usize, precision: Precision) -> Self {
        let (constants, body) = (String::new(), String::new());
        let (z_in, d_in) = ("z", "ground_acc".into());
        Self { s, c, l, p, lti: None, precision, z_in, d_in, constants, numbers: 0, body, flops: 0, state_bytes: 0 }
    }

    /// `static const mpolc_real NAME[len]`, column-major ([`c_array`]).
    fn constant(&mut self, name: &str, values: &[f64]) {
        self.numbers += values.len();
        c_array(&mut self.constants, "mpolc_real", name, values);
    }

    fn constants(&mut self, c: &Controller) {
        if let Some(run) = c.kernel.lti() {
            self.lti_constants(run.law());
        } else {
            self.law_constants(c);
        }
        if let Some(limits) = c.kernel.limits() {
            self.constant("LIMITS", limits);
        }
    }

    /// The prediction's and the feedback's matrices of one of the paper's laws.
    fn law_constants(&mut self, c: &Controller) {
        let p = c.kernel.prediction();
        if let Some(pz) = &p.pz {
            self.constant("PZ", pz.as_slice());
        }
        self.constant("PD", p.pd.as_slice());
        if let Some(run) = &p.running {
            self.constant("RUN_A", run.a.as_slice());
            if let Some(readout) = &run.readout {
                self.constant("RUN_READOUT", readout.as_slice());
            }
            // A^i X, i = 0…L−1, one after the other: RUN_POWERS + i·S·C is A^i X.
            let powers: Vec<f64> = run.powers.iter().flat_map(|m| m.iter().copied()).collect();
            self.constant("RUN_POWERS", &powers);
        }
        for (name, m) in [("W_OLDEST", &p.w_oldest), ("W_NEWEST", &p.w_newest), ("W_APPLIED", &p.w_applied)] {
            if let Some(m) = m {
                self.constant(name, m.as_slice());
            }
        }
        match c.kernel.feedback() {
            OwnedGains::Olc { kss } => self.constant("KSS", kss.as_slice()),
            OwnedGains::Molc { g1, g2 } => {
                self.constant("G1", g1.as_slice());
                self.constant("G2", g2.as_slice());
            }
        }
    }

    /// A line of the step's body.
    fn line(&mut self, text: &str) {
        self.body.push_str("    ");
        self.body.push_str(text);
        self.body.push('\n');
    }

    /// y ← α·a·x + β·y ([`crate::numerics::linalg::gemv`]'s arithmetic).
    fn gemv(&mut self, y: &str, [rows, cols]: [&str; 2], alpha: &str, a: &str, x: &str, beta: &str) {
        let (r, k) = (self.size(rows), self.size(cols));
        self.flops += 2 * r * k;
        self.line(&format!("gemv({y}, {rows}, {cols}, {alpha}, {a}, {x}, {beta});"));
    }

    fn size(&self, name: &str) -> usize {
        match name {
            "MPOLC_STATES" => self.s,
            "MPOLC_INPUTS" => self.c,
            "MPOLC_SENSORS" => self.p,
            "MPOLC_LTI_STATES" => self.lti.map_or(0, |l| l.dimension()),
            "MPOLC_LTI_INTERNAL" => self.lti.map_or(0, |l| l.internal),
            other => unreachable!("no size {other}"),
        }
    }

    /// The body of `mpolc_step`: the kernel's `LawStep::compute`, then `LawStep::commit`.
    fn step(&mut self, c: &Controller) {
        if let Some(layout) = self.lti {
            return self.lti_step(layout, c.kernel.limits().is_some());
        }
        let p = c.kernel.prediction();
        let molc = matches!(c.kernel.feedback(), OwnedGains::Molc { .. });
        let l = self.l;
        if molc {
            self.line("for (i = 0; i < MPOLC_INPUTS; ++i) state->base[i] = state->u_last[i];");
            self.gemv("state->base", ["MPOLC_INPUTS", "MPOLC_STATES"], "-1.0", "G1", "state->zhat_prev", "1.0");
        }
        if p.pz.is_some() {
            let z = self.z_in;
            self.gemv("state->zhat", ["MPOLC_STATES", "MPOLC_STATES"], "1.0", "PZ", z, "0.0");
        } else {
            self.line(&format!("for (i = 0; i < MPOLC_STATES; ++i) state->zhat[i] = {}[i];", self.z_in));
        }
        self.flops += 2 * self.s;
        self.line(&format!("for (i = 0; i < MPOLC_STATES; ++i) state->zhat[i] += {} * PD[i];", self.d_in));
        if let Some(run) = &p.running {
            if run.readout.is_some() {
                self.gemv(
                    "state->zhat",
                    ["MPOLC_STATES", "MPOLC_STATES"],
                    "1.0",
                    "RUN_READOUT",
                    "state->running",
                    "1.0",
                );
            } else {
                self.flops += self.s;
                self.line("for (i = 0; i < MPOLC_STATES; ++i) state->zhat[i] += state->running[i];");
            }
        }
        let oldest = "state->pending + state->head * MPOLC_INPUTS";
        if p.w_oldest.is_some() {
            self.gemv("state->zhat", ["MPOLC_STATES", "MPOLC_INPUTS"], "1.0", "W_OLDEST", oldest, "1.0");
        }
        if p.w_newest.is_some() {
            self.gemv("state->zhat", ["MPOLC_STATES", "MPOLC_INPUTS"], "1.0", "W_NEWEST", "state->base", "1.0");
        }
        if p.w_applied.is_some() {
            // u_out still holds the force applied in the previous step.
            self.gemv("state->zhat", ["MPOLC_STATES", "MPOLC_INPUTS"], "1.0", "W_APPLIED", "state->u_out", "1.0");
        }
        if molc {
            self.line("for (i = 0; i < MPOLC_INPUTS; ++i) state->u_new[i] = state->base[i];");
            self.gemv("state->u_new", ["MPOLC_INPUTS", "MPOLC_STATES"], "-1.0", "G2", "state->zhat", "1.0");
        } else {
            self.gemv("state->u_new", ["MPOLC_INPUTS", "MPOLC_STATES"], "-1.0", "KSS", "state->zhat", "0.0");
        }
        if c.kernel.limits().is_some() {
            self.line("for (i = 0; i < MPOLC_INPUTS; ++i) state->u_new[i] = clamp(state->u_new[i], LIMITS[i]);");
        }
        if p.running.is_some() {
            let power = |i: &str| format!("RUN_POWERS + ({i}) * MPOLC_STATES * MPOLC_INPUTS");
            self.line("for (i = 0; i < MPOLC_STATES; ++i) state->scratch[i] = state->running[i];");
            let last = power("MPOLC_DELAY - 1");
            self.gemv("state->scratch", ["MPOLC_STATES", "MPOLC_INPUTS"], "-1.0", &last, oldest, "1.0");
            self.gemv("state->running", ["MPOLC_STATES", "MPOLC_STATES"], "1.0", "RUN_A", "state->scratch", "0.0");
            self.gemv("state->running", ["MPOLC_STATES", "MPOLC_INPUTS"], "1.0", &power("0"), "state->u_new", "1.0");
            let fresh = power("MPOLC_DELAY - 1 - state->fresh_count");
            self.gemv("state->fresh", ["MPOLC_STATES", "MPOLC_INPUTS"], "1.0", &fresh, "state->u_new", "1.0");
            self.line("if (++state->fresh_count == MPOLC_DELAY) {");
            self.line("    for (i = 0; i < MPOLC_STATES; ++i) {");
            self.line("        state->running[i] = state->fresh[i];");
            self.line("        state->fresh[i] = 0.0;");
            self.line("    }");
            self.line("    state->fresh_count = 0;");
            self.line("}");
        }
        if l == 0 {
            self.line("for (i = 0; i < MPOLC_INPUTS; ++i) state->u_out[i] = state->u_new[i];");
        } else {
            self.line("for (i = 0; i < MPOLC_INPUTS; ++i) {");
            self.line("    state->u_out[i] = state->pending[state->head * MPOLC_INPUTS + i];");
            self.line("    state->pending[state->head * MPOLC_INPUTS + i] = state->u_new[i];");
            self.line("}");
            self.line("state->head = (state->head + 1) % MPOLC_DELAY;");
        }
        self.line("for (i = 0; i < MPOLC_INPUTS; ++i) state->u_last[i] = state->u_new[i];");
        if molc {
            // The engine swaps ẑ and ẑ_{k−1}; ẑ is written whole before it is read again.
            self.line("for (i = 0; i < MPOLC_STATES; ++i) state->zhat_prev[i] = state->zhat[i];");
        }
    }

    fn source(&mut self, c: &Controller, filter: Option<&CFilter<'_>>, about: &str) -> String {
        let signature = match filter {
            None => {
                if self.lti.is_some() {
                    // A compensation's law reads z_k only.
                    self.line("(void)ground_acc;");
                }
                self.step(c);
                "mpolc_step(mpolc_state *state, const mpolc_real *z, mpolc_real ground_acc, mpolc_real *u_out)"
            }
            Some(f) => {
                self.filter_step(c, f);
                "mpolc_step(mpolc_state *state, const mpolc_real *y, mpolc_real *u_out)"
            }
        };
        self.line("for (i = 0; i < MPOLC_INPUTS; ++i) u_out[i] = state->u_out[i];");
        let clamp = if c.kernel.limits().is_some() {
            "/* |u| <= limit, as Rust's f64::clamp (NaN stays NaN). */\n\
             static mpolc_real clamp(mpolc_real u, mpolc_real limit) {\n    \
             return u < -limit ? -limit : (u > limit ? limit : u);\n}\n\n"
        } else {
            ""
        };
        format!(
            "/* mpolc_controller.c: a real-time controller exported by mpolc.\n{about} *\n \
             * Compile with -std=c99 -ffp-contract=off (no -ffast-math): then every product and\n \
             * sum is the engine's, in its order{exact}. */\n\
             #include \"mpolc_controller.h\"\n\n\
             /* Clang honours the standard pragma; GCC does not know it (-ffp-contract=off). */\n\
             #if defined(__clang__)\n#pragma STDC FP_CONTRACT OFF\n#endif\n\n\
             {constants}\
             /* y <- alpha a x + beta y, a column-major rows x cols: column by column,\n \
             * y_i <- (alpha a_ij) x_j + y_i, beta y_i added to the first column's term\n \
             * (beta = 0: y is not read). The engine's order of operations; the first column\n \
             * apart, so that the loops over i have no branch. */\n\
             static void gemv(mpolc_real *y, int rows, int cols, mpolc_real alpha, const mpolc_real *a,\n                 \
             const mpolc_real *x, mpolc_real beta) {{\n    \
             const mpolc_real x0 = x[0]; /* cols >= 1: every matrix has a column */\n    \
             int i, j;\n    \
             if (beta == 0.0) {{\n        \
             for (i = 0; i < rows; ++i) y[i] = alpha * a[i] * x0;\n    \
             }} else {{\n        \
             for (i = 0; i < rows; ++i) y[i] = alpha * a[i] * x0 + beta * y[i];\n    }}\n    \
             for (j = 1; j < cols; ++j) {{\n        \
             const mpolc_real xj = x[j];\n        \
             const mpolc_real *aj = a + j * rows;\n        \
             for (i = 0; i < rows; ++i) y[i] = alpha * aj[i] * xj + y[i];\n    }}\n}}\n\n\
             {clamp}\
             void mpolc_init(mpolc_state *state) {{\n    \
             unsigned char *bytes = (unsigned char *)state;\n    \
             unsigned int i;\n    \
             for (i = 0; i < sizeof *state; ++i) bytes[i] = 0;\n}}\n\n\
             void mpolc_reset(mpolc_state *state) {{ mpolc_init(state); }}\n\n\
             void {signature} {{\n    \
             int i;\n{locals}{body}}}\n",
            locals = if filter.is_some() { "    mpolc_real w_hat;\n" } else { "" },
            about = comment(about),
            exact = match self.precision {
                Precision::Double => ", and the forces are the engine's to the bit",
                Precision::Single => " (in float: within the bound of README.md)",
            },
            constants = self.constants,
            body = self.body,
        )
    }
}

/// `static const TYPE NAME[len] = {…};` appended to `out`, the values in the order given
/// (column-major for a matrix); every f64 in Rust's shortest round-trip form, which a C
/// compiler reads back to the same double (and rounds to the nearest `float` for one).
pub fn c_array(out: &mut String, c_type: &str, name: &str, values: &[f64]) {
    let _ = write!(out, "static const {c_type} {name}[{}] = {{", values.len());
    for (i, v) in values.iter().enumerate() {
        out.push_str(if i % 4 == 0 { "\n    " } else { " " });
        let _ = write!(out, "{v:e},");
    }
    out.push_str("\n};\n\n");
}
