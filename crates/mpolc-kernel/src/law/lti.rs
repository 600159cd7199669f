//! The step of a compensated law (mpolc-core's `control::compensators` designs them and
//! derives them in `docs/compensation.md`): the state x = [ξ; held; pending] in one
//! preallocated vector, v = F x + D z, ξ′ = G_x x + G_z z + G_v v + G_u u, held′ = u, the
//! line shifted with v as its newest force. No allocation after [`LtiStep::new`]. The
//! products are [`gemv_slices`]: nalgebra's arithmetic to the bit, compiled per instruction
//! set, in one dispatch for those of [`LtiStep::compute`] and one for those of
//! [`LtiStep::commit`]. With nalgebra's own loop a 3-storey step took 1.8–3.8× as long
//! (the budget bench of BENCHMARKS.md §10); with a dispatch per product and a library call
//! per copy, OLC with the latency gain on Table 1 at L = 10 took 1251 instructions a step
//! instead of 671, Padé 2045 instead of 1134 (callgrind).

use nalgebra::{DMatrix, DVector};

use crate::linalg::{copy, dispatched, gemv_slices};

/// Where the parts of x sit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// m, the law's own states.
    pub internal: usize,
    /// Whether the force applied in the previous step is a state.
    pub held: bool,
    /// L, the forces in the delay line.
    pub steps: usize,
    /// n_c.
    pub actuators: usize,
}

impl Layout {
    /// Length of x.
    pub fn dimension(&self) -> usize {
        self.pending_at() + self.steps * self.actuators
    }

    /// First index of the held force.
    pub fn held_at(&self) -> usize {
        self.internal
    }

    /// First index of the delay line (its oldest force).
    pub fn pending_at(&self) -> usize {
        self.internal + if self.held { self.actuators } else { 0 }
    }
}

/// A compensated law in the form of the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct LtiLaw {
    /// Where the parts of x sit.
    pub layout: Layout,
    /// F (n_c × dim).
    pub f: DMatrix<f64>,
    /// D (n_c × 2n).
    pub d: DMatrix<f64>,
    /// G_x (m × dim).
    pub g_x: DMatrix<f64>,
    /// G_z (m × 2n).
    pub g_z: DMatrix<f64>,
    /// G_v (m × n_c).
    pub g_v: DMatrix<f64>,
    /// G_u (m × n_c).
    pub g_u: DMatrix<f64>,
}

/// A compensated law and its state.
#[derive(Clone, Debug)]
pub struct LtiStep {
    law: LtiLaw,
    /// x.
    x: DVector<f64>,
    /// G_x x + G_z z of the computation in progress.
    partial: DVector<f64>,
    /// v of the computation in progress.
    v: DVector<f64>,
}

impl LtiStep {
    /// The law `law` at rest (x = 0).
    pub fn new(law: LtiLaw) -> Self {
        let (m, nc, dim) = (law.layout.internal, law.layout.actuators, law.layout.dimension());
        Self { law, x: DVector::zeros(dim), partial: DVector::zeros(m), v: DVector::zeros(nc) }
    }

    /// The law's matrices and layout (what mpolc-core's C export writes).
    pub fn law(&self) -> &LtiLaw {
        &self.law
    }

    /// x (units of its parts: ξ as the design gives it, forces in units of u).
    pub fn state(&self) -> &[f64] {
        self.x.as_slice()
    }

    /// x, to be set (a realization samples the step from unit states).
    pub fn state_mut(&mut self) -> &mut [f64] {
        self.x.as_mut_slice()
    }

    /// v = F x + D z from z (2n values, m and m/s) and x, in units of u; x is not changed.
    ///
    /// # Panics
    /// If `z.len()` is not 2n.
    // Never inlined: inlined into each fixed-size simulation loop, its dynamic products made
    // LLVM stop inlining the paper's laws' own products there (nalgebra's per-column loop
    // called out of line: 290 instead of 83 ns per MPOLC step of `simulate::run`).
    #[inline(never)]
    pub fn compute(&mut self, z: &[f64]) -> &[f64] {
        let Self { law, x, partial, v } = self;
        assert_eq!(z.len(), law.d.ncols(), "state length");
        let (x, partial, v) = (x.as_slice(), partial.as_mut_slice(), v.as_mut_slice());
        dispatched(
            #[inline(always)]
            || {
                gemv_slices(v, 1.0, law.f.as_slice(), x, 0.0);
                gemv_slices(v, 1.0, law.d.as_slice(), z, 1.0);
                gemv_slices(partial, 1.0, law.g_x.as_slice(), x, 0.0);
                gemv_slices(partial, 1.0, law.g_z.as_slice(), z, 1.0);
            },
        );
        self.v.as_slice()
    }

    /// Moves x on with the force `v` (the computed one, after any clipping; units of u) and
    /// writes the force applied now into `applied`.
    ///
    /// # Panics
    /// If `v` or `applied` does not have n_c values.
    #[inline(never)]
    pub fn commit(&mut self, v: &[f64], applied: &mut [f64]) {
        let Self { law, x, partial, .. } = self;
        let layout = law.layout;
        let (nc, dim, first) = (layout.actuators, layout.dimension(), layout.pending_at());
        assert_eq!((v.len(), applied.len()), (nc, nc), "force length");
        let (x, partial) = (x.as_mut_slice(), partial.as_mut_slice());
        // The copies too in the dispatch, as indexed loops (`copy`): `copy_from_slice` and
        // `copy_within` were calls of `memcpy` and `memmove` for a few numbers.
        dispatched(
            #[inline(always)]
            || {
                copy(applied, if layout.steps > 0 { &x[first..first + nc] } else { v });
                gemv_slices(partial, 1.0, law.g_v.as_slice(), v, 1.0);
                gemv_slices(partial, 1.0, law.g_u.as_slice(), applied, 1.0);
                copy(&mut x[..layout.internal], partial);
                if layout.held {
                    copy(&mut x[layout.held_at()..layout.held_at() + nc], applied);
                }
                if layout.steps > 0 {
                    // The line moves one force towards its oldest end (a forward loop reads
                    // each entry before it is overwritten).
                    for i in first..dim - nc {
                        x[i] = x[i + nc];
                    }
                    copy(&mut x[dim - nc..], v);
                }
            },
        );
    }

    /// Back to the state before the first step.
    pub fn reset(&mut self) {
        self.x.fill(0.0);
    }
}
