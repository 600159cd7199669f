//! A compensated law in the exported step (the compensations of `control::compensators`,
//! which run as mpolc-kernel's `LtiStep`): with the law's state x = [ξ; held; pending],
//! v = F x + D z, clipped, ξ′ = G_x x + G_z z + G_v v + G_u u, held′ = u, the delay line
//! shifted with v as its newest force and u its oldest (v itself without a line), written in
//! the order of `LtiStep::compute` and `LtiStep::commit`, so that in double precision the
//! forces are the engine's to the bit as for the paper's laws.

use mpolc_kernel::law::{Layout, LtiLaw};

use super::Writer;

/// The law's matrices and their names in the C source.
fn matrices(law: &LtiLaw) -> [(&'static str, &nalgebra::DMatrix<f64>); 6] {
    [
        ("LTI_F", &law.f),
        ("LTI_D", &law.d),
        ("LTI_GX", &law.g_x),
        ("LTI_GZ", &law.g_z),
        ("LTI_GV", &law.g_v),
        ("LTI_GU", &law.g_u),
    ]
}

impl Writer {
    /// The law's matrices as `static const` arrays (column-major), but for the empty ones:
    /// a law without states of its own has no G, one without any state no F (C has no
    /// arrays of length 0).
    pub(super) fn lti_constants(&mut self, law: &LtiLaw) {
        for (name, m) in matrices(law) {
            if !m.is_empty() {
                self.constant(name, m.as_slice());
            }
        }
    }

    /// The body of the law's step on `self.z_in`: `LtiStep::compute`, the clip (`limits`),
    /// `LtiStep::commit` (the law reads neither d_k nor the force computed last, which the
    /// kernel's `LawStep` keeps for the paper's laws).
    pub(super) fn lti_step(&mut self, layout: Layout, limits: bool) {
        let (m, dim, nc) = (layout.internal, layout.dimension(), layout.actuators);
        let (inputs, states) = ("MPOLC_INPUTS", "MPOLC_STATES");
        let (own, whole) = ("MPOLC_LTI_INTERNAL", "MPOLC_LTI_STATES");
        let z = self.z_in;
        // A product over no column sets y to 0 (nalgebra's gemv with β = 0), and the next
        // product adds to that 0: −0 + 0 is +0, as in the engine.
        let over_x = |w: &mut Self, y: &str, rows: &str, a: &str| {
            if dim == 0 {
                w.line(&format!("for (i = 0; i < {rows}; ++i) {y}[i] = 0.0;"));
            } else {
                w.gemv(y, [rows, whole], "1.0", a, "state->lti_x", "0.0");
            }
        };
        over_x(self, "state->u_new", inputs, "LTI_F");
        self.gemv("state->u_new", [inputs, states], "1.0", "LTI_D", z, "1.0");
        if m > 0 {
            over_x(self, "state->lti_partial", own, "LTI_GX");
            self.gemv("state->lti_partial", [own, states], "1.0", "LTI_GZ", z, "1.0");
        }
        if limits {
            self.line("for (i = 0; i < MPOLC_INPUTS; ++i) state->u_new[i] = clamp(state->u_new[i], LIMITS[i]);");
        }
        let first = layout.pending_at();
        if layout.steps > 0 {
            self.line(&format!("for (i = 0; i < MPOLC_INPUTS; ++i) state->u_out[i] = state->lti_x[{first} + i];"));
        } else {
            self.line("for (i = 0; i < MPOLC_INPUTS; ++i) state->u_out[i] = state->u_new[i];");
        }
        if m > 0 {
            self.gemv("state->lti_partial", [own, inputs], "1.0", "LTI_GV", "state->u_new", "1.0");
            self.gemv("state->lti_partial", [own, inputs], "1.0", "LTI_GU", "state->u_out", "1.0");
            self.line("for (i = 0; i < MPOLC_LTI_INTERNAL; ++i) state->lti_x[i] = state->lti_partial[i];");
        }
        if layout.held {
            let at = layout.held_at();
            self.line(&format!("for (i = 0; i < MPOLC_INPUTS; ++i) state->lti_x[{at} + i] = state->u_out[i];"));
        }
        if layout.steps > 0 {
            // The line one force older: x[i] ← x[i + n_c], in increasing i (a left shift).
            self.line(&format!("for (i = {first}; i < {}; ++i) state->lti_x[i] = state->lti_x[i + {nc}];", dim - nc));
            self.line(&format!("for (i = 0; i < MPOLC_INPUTS; ++i) state->lti_x[{} + i] = state->u_new[i];", dim - nc));
        }
    }
}
