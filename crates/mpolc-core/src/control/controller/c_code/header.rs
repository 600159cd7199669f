//! `mpolc_controller.h`: the sizes, the state struct (whose fields the step needs and
//! their bytes) and the three functions' declarations.

use super::{CFilter, Controller, GROUND_NOT_READ, OwnedGains, Writer, comment};

impl Writer {
    /// The fields of the state struct.
    fn fields(&mut self, c: &Controller, filter: bool) -> String {
        let molc = matches!(c.kernel.feedback(), OwnedGains::Molc { .. });
        let running = c.kernel.prediction().running.is_some();
        let mut fields = String::new();
        let mut field = |decl: &str, bytes: usize| {
            fields.push_str("    ");
            fields.push_str(decl);
            fields.push('\n');
            bytes
        };
        let (s, cc, l, b) = (self.s, self.c, self.l, self.precision.bytes());
        let mut bytes = 0;
        if let Some(layout) = self.lti {
            let (dim, m) = (layout.dimension(), layout.internal);
            if dim > 0 {
                bytes +=
                    field("mpolc_real lti_x[MPOLC_LTI_STATES]; /* the law's state: its own, held, pending */", b * dim);
            }
            if m > 0 {
                bytes += field("mpolc_real lti_partial[MPOLC_LTI_INTERNAL]; /* its own next state */", b * m);
            }
        } else {
            bytes += field("mpolc_real zhat[MPOLC_STATES];      /* the prediction of this step */", b * s);
            if molc {
                bytes += field("mpolc_real zhat_prev[MPOLC_STATES]; /* the previous step's */", b * s);
                bytes += field("mpolc_real base[MPOLC_INPUTS];      /* u_{k-1} - G1 zhat_{k-1} */", b * cc);
            }
            if l > 0 {
                bytes +=
                    field("mpolc_real pending[MPOLC_DELAY * MPOLC_INPUTS]; /* the delay line, a ring */", b * l * cc);
                bytes += field("unsigned int head;              /* its oldest force */", 4);
            }
            if running {
                bytes +=
                    field("mpolc_real running[MPOLC_STATES];   /* the running sum over the pending forces */", b * s);
                bytes += field("mpolc_real scratch[MPOLC_STATES];", b * s);
                bytes += field("mpolc_real fresh[MPOLC_STATES];     /* the same sum since its last refresh */", b * s);
                bytes += field("unsigned int fresh_count;", 4);
            }
            bytes += field("mpolc_real u_last[MPOLC_INPUTS];    /* the force computed last */", b * cc);
        }
        bytes += field("mpolc_real u_new[MPOLC_INPUTS];", b * cc);
        bytes += field("mpolc_real u_out[MPOLC_INPUTS];     /* the force applied now */", b * cc);
        if filter {
            let p = self.p;
            bytes += field("mpolc_real prior[MPOLC_STATES];     /* the filter's x^_{k|k-1} */", b * s);
            bytes += field("mpolc_real estimate[MPOLC_STATES];  /* x^_{k|k}, the law's z_k */", b * s);
            bytes += field("mpolc_real corrected[MPOLC_SENSORS]; /* y_k - D u_{k-1} */", b * p);
            bytes += field("mpolc_real innovation[MPOLC_SENSORS]; /* e_k */", b * p);
        }
        self.state_bytes = bytes;
        fields
    }

    pub(super) fn header(&mut self, c: &Controller, filter: Option<&CFilter<'_>>, about: &str) -> String {
        let fields = self.fields(c, filter.is_some());
        let (sizes, step) = match filter {
            None => (
                "/* Sizes: states of z (2n), actuators, delay L (steps). */\n".to_string(),
                format!(
                    "/* One control step at step k: z = the measured state z_k (MPOLC_STATES values:\n \
                     * floor displacements relative to the ground in m, then velocities in m/s),\n \
                     * ground_acc = {ground}; writes u_k, the force to apply during\n \
                     * step k (MPOLC_INPUTS values, units of the model's B), into u_out. */\n\
                     void mpolc_step(mpolc_state *state, const mpolc_real *z, mpolc_real ground_acc, mpolc_real *u_out);\n",
                    ground = if self.lti.is_some() { GROUND_NOT_READ } else { "d_k (m/s^2)" }
                ),
            ),
            Some(_) => (
                format!(
                    "/* Sizes: states the Kalman filter estimates, actuators, delay L (steps), sensors. */\n\
                     #define MPOLC_SENSORS {p}\n",
                    p = self.p
                ),
                "/* One control step at step k: y = the sensors' readings y_k (MPOLC_SENSORS values,\n \
                 * each in its output's SI unit, in the order of README.md), read at t_k before this\n \
                 * step's force is applied (an accelerometer feels u_{k-1}); writes u_k, the force to\n \
                 * apply during step k (MPOLC_INPUTS values, units of the model's B), into u_out. */\n\
                 void mpolc_step(mpolc_state *state, const mpolc_real *y, mpolc_real *u_out);\n"
                    .to_string(),
            ),
        };
        let lti = self.lti.map_or_else(String::new, |layout| {
            format!(
                "/* The compensation's law: the length of its state (its own states, the force held\n \
                 * from the previous step, the delay line) and its own states. */\n\
                 #define MPOLC_LTI_STATES {}\n#define MPOLC_LTI_INTERNAL {}\n\n",
                layout.dimension(),
                layout.internal
            )
        });
        format!(
            "/* mpolc_controller.h: a real-time controller exported by mpolc.\n{about} */\n\
             #ifndef MPOLC_CONTROLLER_H\n#define MPOLC_CONTROLLER_H\n\n\
             {sizes}\
             #define MPOLC_STATES {s}\n#define MPOLC_INPUTS {c}\n#define MPOLC_DELAY {l}\n\n\
             {lti}\
             /* The floating-point type of the step. */\n\
             typedef {real} mpolc_real;\n\n\
             typedef struct {{\n{fields}}} mpolc_state;\n\n\
             /* Zeroes the state: before the first step. */\n\
             void mpolc_init(mpolc_state *state);\n\n\
             /* The same as mpolc_init: back to the state before the first step. */\n\
             void mpolc_reset(mpolc_state *state);\n\n\
             {step}\n\
             #endif\n",
            about = comment(about),
            s = self.s,
            c = self.c,
            l = self.l,
            real = self.precision.c_type(),
        )
    }
}
