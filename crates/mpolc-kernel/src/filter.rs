//! The step of a steady-state Kalman filter in current-estimator form (mpolc-core's
//! `devices::estimator` designs it and gives the equations): with the measurement y_k read
//! before the actuators are updated and u_{k−1} the force applied in the previous step,
//!
//! ỹ_k = y_k − D u_{k−1},  e_k = ỹ_k − C x̂_{k|k−1},  x̂_{k|k} = x̂_{k|k−1} + M e_k,
//! ŵ_k = W e_k,  x̂_{k+1|k} = A x̂_{k|k} + B₀ u_k + B₁ u_{k−1} + E ŵ_k,
//!
//! B₀ = B and no B₁ for a law designed for whole steps; for a design delay of L + μ steps
//! the force u_k acts from t_k + μΔt, u_{k−1} until then (B₀, B₁ of the modified
//! z-transform, mpolc-core's `structure::delay`).
//!
//! [`Filter::correct`] is the first line (up to x̂_{k|k} and the ground acceleration the law
//! reads), [`Filter::predict`] the last, once the law has computed u_k from x̂_{k|k}.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, Dyn, OMatrix, OVector, U1};

use crate::linalg::{axpy, copy, gemv, gemv_onto};

/// The allocations of a filter with `S` states, `C` actuators and `P` sensors: `Dyn`
/// (sized at construction) or `Const<N>` (fixed size, on the stack).
pub trait FilterStorage<S: Dim, C: Dim, P: Dim>:
    Allocator<S, S>
    + Allocator<S, C>
    + Allocator<S>
    + Allocator<P, S>
    + Allocator<P, C>
    + Allocator<S, P>
    + Allocator<P>
    + Allocator<C>
{
}

impl<S: Dim, C: Dim, P: Dim> FilterStorage<S, C, P> for DefaultAllocator where
    DefaultAllocator: Allocator<S, S>
        + Allocator<S, C>
        + Allocator<S>
        + Allocator<P, S>
        + Allocator<P, C>
        + Allocator<S, P>
        + Allocator<P>
        + Allocator<C>
{
}

/// The filter's matrices, column-major slices: A (S×S), B (S×C), E (S), C (P×S), D (P×C),
/// M (S×P), W (P, the one row of W), and the sensor whose ỹ the law reads as the ground
/// acceleration (`None`: ŵ_k).
#[derive(Debug, Clone, Copy)]
pub struct FilterMatrices<'a> {
    /// A of the plant (Eq. 5).
    pub a: &'a [f64],
    /// B of the plant (B₀ with a fraction of a step).
    pub b: &'a [f64],
    /// B₁ (S×C), the previous force's weight, for a design delay with a fraction of a step.
    pub b_previous: Option<&'a [f64]>,
    /// E of the plant (one column).
    pub e: &'a [f64],
    /// C of the sensors.
    pub c: &'a [f64],
    /// D of the sensors (the force's direct effect on them, per unit of u).
    pub d: &'a [f64],
    /// M = P Cᵀ Σ⁻¹.
    pub gain: &'a [f64],
    /// W = σ² Fᵀ Σ⁻¹.
    pub ground_gain: &'a [f64],
    /// A ground-acceleration sensor's index, if there is one.
    pub ground_channel: Option<usize>,
}

/// A column-major slice in the filter's storage.
fn cast<R: Dim, K: Dim>(column_major: &[f64], rows: R, cols: K) -> OMatrix<f64, R, K>
where
    DefaultAllocator: Allocator<R, K>,
{
    OMatrix::from_column_slice_generic(rows, cols, column_major)
}

/// A steady-state Kalman filter's matrices and state in sizes `S`, `C`, `P` (module docs).
#[derive(Debug, Clone)]
pub struct Filter<S: Dim = Dyn, C: Dim = Dyn, P: Dim = Dyn>
where
    DefaultAllocator: FilterStorage<S, C, P>,
{
    a: OMatrix<f64, S, S>,
    b: OMatrix<f64, S, C>,
    b_previous: Option<OMatrix<f64, S, C>>,
    e: OVector<f64, S>,
    c: OMatrix<f64, P, S>,
    d: OMatrix<f64, P, C>,
    gain: OMatrix<f64, S, P>,
    ground_gain: OVector<f64, P>,
    ground_channel: Option<usize>,
    /// x̂_{k|k−1}.
    prior: OVector<f64, S>,
    /// x̂_{k|k}.
    estimate: OVector<f64, S>,
    /// e_k.
    innovation: OVector<f64, P>,
    /// ỹ_k.
    corrected: OVector<f64, P>,
    /// ŵ_k.
    ground_estimate: f64,
    /// u_{k−1} during a step (u_k once [`Filter::predict`] has run).
    applied: OVector<f64, C>,
}

impl<S: Dim, C: Dim, P: Dim> Filter<S, C, P>
where
    DefaultAllocator: FilterStorage<S, C, P>,
{
    /// The filter of `m` in the sizes `s` states, `c` actuators, `p` sensors, at rest
    /// (x̂_{0|−1} = 0, u_{−1} = 0).
    ///
    /// # Panics
    /// If a matrix does not have the length its sizes give.
    pub fn new(m: &FilterMatrices<'_>, s: S, c: C, p: P) -> Self {
        let (ns, nc, np) = (s.value(), c.value(), p.value());
        let lengths = [m.a.len(), m.b.len(), m.e.len(), m.c.len(), m.d.len(), m.gain.len(), m.ground_gain.len()];
        assert_eq!(lengths, [ns * ns, ns * nc, ns, np * ns, np * nc, ns * np, np], "filter matrix sizes");
        assert!(m.b_previous.is_none_or(|b1| b1.len() == ns * nc), "filter matrix sizes");
        Self {
            a: cast(m.a, s, s),
            b: cast(m.b, s, c),
            b_previous: m.b_previous.map(|b1| cast(b1, s, c)),
            e: cast(m.e, s, U1),
            c: cast(m.c, p, s),
            d: cast(m.d, p, c),
            gain: cast(m.gain, s, p),
            ground_gain: cast(m.ground_gain, p, U1),
            ground_channel: m.ground_channel,
            prior: OVector::zeros_generic(s, U1),
            estimate: OVector::zeros_generic(s, U1),
            innovation: OVector::zeros_generic(p, U1),
            corrected: OVector::zeros_generic(p, U1),
            ground_estimate: 0.0,
            applied: OVector::zeros_generic(c, U1),
        }
    }

    /// Back to rest: x̂_{0|−1} = 0, u_{−1} = 0.
    pub fn reset(&mut self) {
        self.prior.fill(0.0);
        self.estimate.fill(0.0);
        self.applied.fill(0.0);
    }

    /// From the measurement y_k (P values, each in its sensor's unit): ỹ_k, e_k, x̂_{k|k}
    /// ([`Filter::estimate`]) and ŵ_k; returns the ground acceleration the law reads (m/s²):
    /// ỹ of the ground sensor, or ŵ_k without one.
    ///
    /// # Panics
    /// If `y.len()` is not P.
    #[inline(always)]
    pub fn correct(&mut self, y: &[f64]) -> f64 {
        gemv_onto(&mut self.corrected, -1.0, &self.d, &self.applied, y);
        gemv_onto(&mut self.innovation, -1.0, &self.c, &self.prior, self.corrected.as_slice());
        gemv_onto(&mut self.estimate, 1.0, &self.gain, &self.innovation, self.prior.as_slice());
        // ŵ_k = W e_k (W is one row).
        // An indexed sum (the iterators' order): nalgebra's iterators and `Zip` were left out
        // of line in the loop as built.
        let (w, e) = (self.ground_gain.as_slice(), self.innovation.as_slice());
        self.ground_estimate = (0..e.len()).fold(-0.0, |sum, i| sum + w[i] * e[i]);
        self.ground_channel.map_or(self.ground_estimate, |g| self.corrected[g])
    }

    /// x̂_{k|k} of the last [`Filter::correct`].
    pub fn estimate(&self) -> &[f64] {
        self.estimate.as_slice()
    }

    /// Records u_k (C values), the force applied in this step, and moves on to
    /// x̂_{k+1|k} = A x̂_{k|k} + B₀ u_k + B₁ u_{k−1} + E ŵ_k (no B₁ term without one);
    /// returns u_k.
    ///
    /// # Panics
    /// If `u.len()` is not C.
    #[inline(always)]
    pub fn predict(&mut self, u: &[f64]) -> &[f64] {
        gemv(&mut self.prior, 1.0, &self.a, &self.estimate, 0.0);
        if let Some(b1) = &self.b_previous {
            // `applied` still holds u_{k−1}.
            gemv(&mut self.prior, 1.0, b1, &self.applied, 1.0);
        }
        copy(self.applied.as_mut_slice(), u);
        gemv(&mut self.prior, 1.0, &self.b, &self.applied, 1.0);
        axpy(&mut self.prior, self.ground_estimate, &self.e);
        self.applied.as_slice()
    }
}
