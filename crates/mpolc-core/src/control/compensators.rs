//! The delay compensations beyond the paper's predictor, each as one discrete LTI law
//! (`docs/compensation.md` derives them and names their sources):
//!
//! - `smith`: the discrete Smith predictor on the state, OLC and MOLC;
//! - `latency-gain`: u = −K (A − BK)^L z (OLC);
//! - `augmented`: the LQR of the plant augmented with the pending forces (OLC);
//! - `pade`: the LQR of the plant with a Padé approximation of e^{−sτ} in front (OLC);
//! - `thiran`: the LQR of the plant behind L pure delays and a first-order Thiran all-pass
//!   for the fraction μ (OLC).
//!
//! Every law has the state x = [ξ; held; pending]: its own states ξ (m), the force applied
//! in the previous step (n_c, only where the law reads it), and the L forces in the delay
//! line, oldest first. With v the force computed now and u the force applied now (the
//! oldest pending one for L ≥ 1, v for L = 0):
//!
//! v = F x + D z,   ξ′ = G_x x + G_z z + G_v v + G_u u,
//!
//! held′ = u, the line shifts and its newest entry becomes v. Built here once (offline,
//! allocating); run by [`crate::control::controller::Controller`].

use nalgebra::DMatrix;
use thiserror::Error;

use crate::control::law::{Algorithm, Compensation, Law};
use crate::control::predictor::Feedback;
use crate::numerics::expm::{DiscretizeError, expm};
use crate::numerics::riccati::{DareError, dare};
use crate::structure::delay::{hold, split_input};
use crate::structure::discretize::Discrete;
use crate::structure::model::StateSpace;

/// Orders of the Padé approximation `pade` accepts.
pub const PADE_ORDERS: std::ops::RangeInclusive<usize> = 1..=5;

/// What the LQR-based compensations (`augmented`, `pade`, `thiran`) are designed with.
#[derive(Debug, Clone, Copy)]
pub struct Synthesis<'a> {
    /// Q on the structure's state z (2n×2n); the added states carry no weight.
    pub q: &'a DMatrix<f64>,
    /// R (n_c×n_c).
    pub r: &'a DMatrix<f64>,
    /// Order N of the Padé approximation of e^{−sτ} ([`PADE_ORDERS`]).
    pub pade_order: usize,
}

/// Why a compensated law could not be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CompensatorError {
    /// The compensation is defined for OLC only.
    #[error("compensation `{compensation}` is defined for OLC only (docs/compensation.md), not for {algorithm}")]
    OlcOnly {
        /// The compensation.
        compensation: &'static str,
        /// The algorithm asked for.
        algorithm: &'static str,
    },
    /// The compensation designs its own LQR and needs Q and R.
    #[error("compensation `{compensation}` designs its own LQR: it needs the weights Q and R")]
    NeedsWeights {
        /// The compensation.
        compensation: &'static str,
    },
    /// The Padé order is outside [`PADE_ORDERS`].
    #[error("pade-order: {order} is not an order from 1 to 5")]
    PadeOrder {
        /// The order asked for.
        order: usize,
    },
    /// The Riccati equation of the augmented plant failed.
    #[error("compensation `{compensation}`: Riccati equation of the augmented plant")]
    Dare {
        /// The compensation.
        compensation: &'static str,
        /// Why.
        #[source]
        source: DareError,
    },
    /// An exponential failed.
    #[error(transparent)]
    Discretize(#[from] DiscretizeError),
}

/// Where the parts of x sit, and a compensated law in the form of the module docs: the
/// kernel's, which runs its step (`mpolc_kernel::law::lti`).
pub use mpolc_kernel::law::{Layout, LtiLaw};

/// u = S x + S_v v of `layout`: (S, S_v).
fn applied(layout: Layout) -> (DMatrix<f64>, DMatrix<f64>) {
    let nc = layout.actuators;
    let mut s = DMatrix::zeros(nc, layout.dimension());
    let mut s_v = DMatrix::zeros(nc, nc);
    if layout.steps > 0 {
        s.view_mut((0, layout.pending_at()), (nc, nc)).fill_with_identity();
    } else {
        s_v.fill_with_identity();
    }
    (s, s_v)
}

/// The law of `layout` for 2n = `states` with every matrix zero.
fn zero_law(layout: Layout, states: usize) -> LtiLaw {
    let (m, nc, dim) = (layout.internal, layout.actuators, layout.dimension());
    LtiLaw {
        layout,
        f: DMatrix::zeros(nc, dim),
        d: DMatrix::zeros(nc, states),
        g_x: DMatrix::zeros(m, dim),
        g_z: DMatrix::zeros(m, states),
        g_v: DMatrix::zeros(m, nc),
        g_u: DMatrix::zeros(m, nc),
    }
}

/// `law` with v = −K [z; x]: D = −K_z, F = −K_x.
fn with_gain(mut law: LtiLaw, k: &DMatrix<f64>) -> LtiLaw {
    let n = law.d.ncols();
    law.d = -k.columns(0, n);
    law.f = -k.columns(n, k.ncols() - n);
    law
}

/// The law of `law` (a compensation of this module, τ > 0) for the plant `discrete`
/// (Eq. 5) of `continuous`, with the feedback gains `feedback` and, for the LQR designs,
/// the weights `synthesis`.
///
/// # Errors
/// [`CompensatorError`] for an algorithm the compensation is not defined for, missing
/// weights, a Padé order out of range, or a failed exponential or Riccati equation.
///
/// # Panics
/// For `none`, `predictive` or τ = 0, which are not laws of this module.
pub fn build(
    continuous: &StateSpace,
    discrete: &Discrete,
    feedback: Feedback<'_>,
    law: Law,
    synthesis: Option<&Synthesis<'_>>,
) -> Result<LtiLaw, CompensatorError> {
    let name = law.compensation.as_str();
    let olc_gain = || match feedback {
        Feedback::Olc { kss } => Ok(kss),
        Feedback::Molc { .. } => Err(CompensatorError::OlcOnly { compensation: name, algorithm: "molc" }),
    };
    let weights = || synthesis.ok_or(CompensatorError::NeedsWeights { compensation: name });
    if law.compensation != Compensation::Smith && law.algorithm == Algorithm::Molc {
        return Err(CompensatorError::OlcOnly { compensation: name, algorithm: "molc" });
    }
    let plant = FractionalPlant::new(continuous, discrete, law)?;
    match law.compensation {
        Compensation::Smith => Ok(smith(discrete, &plant, feedback)),
        Compensation::LatencyGain => latency_gain(continuous, discrete, &plant, olc_gain()?),
        Compensation::Augmented => augmented(discrete, &plant, weights()?),
        Compensation::Thiran => thiran(discrete, &plant, weights()?),
        Compensation::Pade => pade(continuous, discrete, &plant, law, weights()?),
        Compensation::None | Compensation::Predictive => panic!("`{name}` is not a law of this module"),
    }
}

/// The plant as the loop meets it: B₀, B₁ of [`crate::structure::delay`] (B, none for a
/// whole delay), with L and μ.
struct FractionalPlant {
    b0: DMatrix<f64>,
    b1: Option<DMatrix<f64>>,
    steps: usize,
    fraction: f64,
}

impl FractionalPlant {
    fn new(continuous: &StateSpace, discrete: &Discrete, law: Law) -> Result<Self, DiscretizeError> {
        assert!(law.delay.total_steps() > 0.0, "a compensation needs a delay");
        let (steps, fraction) = (law.delay.whole_steps(), law.delay.fraction());
        let (b0, b1) = if law.delay.is_whole() {
            (discrete.b.clone(), None)
        } else {
            let (b0, b1) = split_input(continuous, discrete.dt, fraction)?;
            (b0, Some(b1))
        };
        Ok(Self { b0, b1, steps, fraction })
    }

    fn layout(&self, internal: usize, held: bool) -> Layout {
        Layout { internal, held, steps: self.steps, actuators: self.b0.ncols() }
    }
}

/// The Smith predictor: the feedback sees s = z + e, e the difference of two models of the
/// plant, one driven by the forces just computed (the plant without delay, A, B) and one by
/// the forces applied (the true plant, A, B₀, B₁): e′ = A e + B v − B₀ u − B₁ u_held.
/// OLC: v = −K s. MOLC (Eq. 31 on s): v = v_prev − G₁ s_prev − G₂ s, with q = G₁ s_prev a
/// state and v_prev the newest pending force (the held one for L = 0).
fn smith(discrete: &Discrete, plant: &FractionalPlant, feedback: Feedback<'_>) -> LtiLaw {
    let (states, nc) = discrete.b.shape();
    let molc = matches!(feedback, Feedback::Molc { .. });
    let internal = states + if molc { nc } else { 0 };
    let layout = plant.layout(internal, plant.b1.is_some());
    let mut law = zero_law(layout, states);
    law.g_x.view_mut((0, 0), (states, states)).copy_from(&discrete.a);
    if let Some(b1) = &plant.b1 {
        law.g_x.view_mut((0, layout.held_at()), (states, nc)).copy_from(&(-b1));
    }
    law.g_v.rows_mut(0, states).copy_from(&discrete.b);
    law.g_u.rows_mut(0, states).copy_from(&(-&plant.b0));
    match feedback {
        Feedback::Olc { kss } => {
            law.d = -kss;
            law.f.columns_mut(0, states).copy_from(&(-kss));
        }
        Feedback::Molc { g1, g2 } => {
            law.d = -g2;
            law.f.columns_mut(0, states).copy_from(&(-g2));
            law.f.view_mut((0, states), (nc, nc)).copy_from(&(-DMatrix::identity(nc, nc)));
            let previous = if plant.steps > 0 { layout.dimension() - nc } else { layout.held_at() };
            let mut v_prev = law.f.view_mut((0, previous), (nc, nc));
            v_prev += DMatrix::identity(nc, nc);
            law.g_x.view_mut((states, 0), (nc, states)).copy_from(g1);
            law.g_z.rows_mut(states, nc).copy_from(g1);
        }
    }
    law
}

/// u = −K M z, M the ideal loop's transition over τ: (A − BK)^L, then over μΔt with the
/// force −K z held, (e^{A_c μΔt} − Γ(μΔt)B_c K).
fn latency_gain(
    continuous: &StateSpace,
    discrete: &Discrete,
    plant: &FractionalPlant,
    kss: &DMatrix<f64>,
) -> Result<LtiLaw, CompensatorError> {
    let states = discrete.a.nrows();
    let closed = &discrete.a - &discrete.b * kss;
    let mut m = DMatrix::identity(states, states);
    for _ in 0..plant.steps {
        m = &closed * m;
    }
    if plant.b1.is_some() {
        let (a_mu, b_mu) = hold(continuous, plant.fraction * discrete.dt)?;
        m = (a_mu - b_mu * kss) * m;
    }
    let mut law = zero_law(plant.layout(0, false), states);
    law.d = -(kss * m);
    Ok(law)
}

/// The design plant w = [z; x] with input v: z′ = A z + Z_x x + Z_u u, ξ′ = G_x x + G_u u,
/// held′ = u, the line shifted with v as its newest force; u = S x + S_v v.
fn augmented_plant(
    a: &DMatrix<f64>,
    layout: Layout,
    z_x: &DMatrix<f64>,
    z_u: &DMatrix<f64>,
    xi: (&DMatrix<f64>, &DMatrix<f64>),
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, nc, m, dim) = (a.nrows(), layout.actuators, layout.internal, layout.dimension());
    let (s, s_v) = applied(layout);
    let total = n + dim;
    let mut a_w = DMatrix::zeros(total, total);
    let mut b_w = DMatrix::zeros(total, nc);
    a_w.view_mut((0, 0), (n, n)).copy_from(a);
    a_w.view_mut((0, n), (n, dim)).copy_from(&(z_x + z_u * &s));
    b_w.rows_mut(0, n).copy_from(&(z_u * &s_v));
    a_w.view_mut((n, n), (m, dim)).copy_from(&(xi.0 + xi.1 * &s));
    b_w.rows_mut(n, m).copy_from(&(xi.1 * &s_v));
    if layout.held {
        let at = n + layout.held_at();
        a_w.view_mut((at, n), (nc, dim)).copy_from(&s);
        b_w.rows_mut(at, nc).copy_from(&s_v);
    }
    let first = n + layout.pending_at();
    for i in 0..layout.steps.saturating_sub(1) * nc {
        a_w[(first + i, first + i + nc)] = 1.0;
    }
    if layout.steps > 0 {
        b_w.view_mut((total - nc, 0), (nc, nc)).fill_with_identity();
    }
    (a_w, b_w)
}

/// K of the DARE of (A_w, B_w) with Q on z only.
fn lqr(
    a_w: &DMatrix<f64>,
    b_w: &DMatrix<f64>,
    w: &Synthesis<'_>,
    compensation: &'static str,
) -> Result<DMatrix<f64>, CompensatorError> {
    let n = w.q.nrows();
    let mut q = DMatrix::zeros(a_w.nrows(), a_w.nrows());
    q.view_mut((0, 0), (n, n)).copy_from(w.q);
    dare(a_w, b_w, &q, w.r).map(|s| s.k).map_err(|source| CompensatorError::Dare { compensation, source })
}

/// The delayed plant as a plant without delay: w = [z; held (μ > 0); pending],
/// z′ = A z + B₀ u + B₁ u_held; (layout, A_w, B_w).
fn delayed_plant(discrete: &Discrete, plant: &FractionalPlant) -> (Layout, DMatrix<f64>, DMatrix<f64>) {
    let states = discrete.a.nrows();
    let layout = plant.layout(0, plant.b1.is_some());
    let mut z_x = DMatrix::zeros(states, layout.dimension());
    if let Some(b1) = &plant.b1 {
        z_x.columns_mut(layout.held_at(), layout.actuators).copy_from(b1);
    }
    let (none, none_u) = (DMatrix::zeros(0, layout.dimension()), DMatrix::zeros(0, layout.actuators));
    let (a_w, b_w) = augmented_plant(&discrete.a, layout, &z_x, &plant.b0, (&none, &none_u));
    (layout, a_w, b_w)
}

/// The exact LQR of the delayed plant ([`delayed_plant`]), Q on z only.
fn augmented(discrete: &Discrete, plant: &FractionalPlant, w: &Synthesis<'_>) -> Result<LtiLaw, CompensatorError> {
    let (layout, a_w, b_w) = delayed_plant(discrete, plant);
    let k = lqr(&a_w, &b_w, w, "augmented")?;
    Ok(with_gain(zero_law(layout, discrete.a.nrows()), &k))
}

/// The first-order Thiran all-pass for a delay of μ steps, H(z) = (a + z⁻¹)/(1 + a z⁻¹),
/// a = (1 − μ)/(1 + μ), as w = a u + s, s′ = −a s + (1 − a²) u.
pub fn thiran_coefficient(fraction: f64) -> f64 {
    (1.0 - fraction) / (1.0 + fraction)
}

/// LQR of the plant (A, B) behind the L pending forces and the Thiran filter of the
/// fraction: ξ = s (n_c), z′ = A z + B (a u + s). For a whole delay (a = 1, H = 1) this is
/// `augmented`, and built as it.
fn thiran(discrete: &Discrete, plant: &FractionalPlant, w: &Synthesis<'_>) -> Result<LtiLaw, CompensatorError> {
    if plant.b1.is_none() {
        return augmented(discrete, plant, w);
    }
    let (states, nc) = discrete.b.shape();
    let a = thiran_coefficient(plant.fraction);
    let layout = plant.layout(nc, false);
    let mut z_x = DMatrix::zeros(states, layout.dimension());
    z_x.columns_mut(0, nc).copy_from(&discrete.b);
    let z_u = &discrete.b * a;
    let mut xi_x = DMatrix::zeros(nc, layout.dimension());
    xi_x.view_mut((0, 0), (nc, nc)).fill_diagonal(-a);
    let xi_u = DMatrix::identity(nc, nc) * (1.0 - a * a);
    let (a_w, b_w) = augmented_plant(&discrete.a, layout, &z_x, &z_u, (&xi_x, &xi_u));
    let k = lqr(&a_w, &b_w, w, "thiran")?;
    let mut law = with_gain(zero_law(layout, states), &k);
    law.g_x = xi_x;
    law.g_u = xi_u;
    Ok(law)
}

/// The [N/N] Padé approximation of e^{−x} (x = τs) in descending powers of x, denominator
/// monic: (numerator, denominator), each N + 1 coefficients. With
/// c_k = (2N − k)! N! / ((2N)! k! (N − k)!), numerator Σ (−1)^k c_k x^k, denominator Σ c_k x^k.
pub fn pade_coefficients(order: usize) -> (Vec<f64>, Vec<f64>) {
    let factorial = |k: usize| (1..=k).map(|i| i as f64).product::<f64>();
    let c = |k: usize| {
        factorial(2 * order - k) * factorial(order) / (factorial(2 * order) * factorial(k) * factorial(order - k))
    };
    let lead = c(order);
    let den: Vec<f64> = (0..=order).rev().map(|k| c(k) / lead).collect();
    let num: Vec<f64> = (0..=order).rev().map(|k| if k % 2 == 0 { 1.0 } else { -1.0 } * c(k) / lead).collect();
    (num, den)
}

/// The controllable canonical form of num/den (den monic, as SciPy's `tf2ss`):
/// A = [[−a₁ … −a_N], [I 0]], B = e₁, C = b₁… − b₀a₁…, D = b₀.
pub fn canonical(num: &[f64], den: &[f64]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, f64) {
    let n = den.len() - 1;
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        a[(0, j)] = -den[j + 1];
    }
    for i in 1..n {
        a[(i, i - 1)] = 1.0;
    }
    let mut b = DMatrix::zeros(n, 1);
    b[(0, 0)] = 1.0;
    let c = DMatrix::from_fn(1, n, |_, j| num[j + 1] - num[0] * den[j + 1]);
    (a, b, c, num[0])
}

/// LQR of the continuous plant with the Padé filter of order N for e^{−sτ} on each input,
/// sampled by ZOH: ξ = the filter states (N·n_c, input by input), driven by v. The design
/// knows no delay line; the law runs on the true loop, whose line it does not read.
fn pade(
    continuous: &StateSpace,
    discrete: &Discrete,
    plant: &FractionalPlant,
    law: Law,
    w: &Synthesis<'_>,
) -> Result<LtiLaw, CompensatorError> {
    if !PADE_ORDERS.contains(&w.pade_order) {
        return Err(CompensatorError::PadeOrder { order: w.pade_order });
    }
    let (states, nc) = discrete.b.shape();
    let order = w.pade_order;
    // Realized in x = τs, where the coefficients are of one scale, then in s: A_x/τ, B_x/τ.
    let tau = law.delay.seconds(discrete.dt);
    let (num, den) = pade_coefficients(order);
    let (fa, fb, fc, fd) = canonical(&num, &den);
    let (fa, fb) = (fa / tau, fb / tau);
    let m = order * nc;
    // Continuous [z; ξ] with input v, then exp([[A, B], [0, 0]] Δt).
    let total = states + m + nc;
    let mut big = DMatrix::zeros(total, total);
    big.view_mut((0, 0), (states, states)).copy_from(&continuous.a);
    for j in 0..nc {
        let bc = continuous.b.column(j);
        let at = states + j * order;
        big.view_mut((0, at), (states, order)).copy_from(&(bc * &fc));
        big.view_mut((0, states + m + j), (states, 1)).copy_from(&(bc * fd));
        big.view_mut((at, at), (order, order)).copy_from(&fa);
        big.view_mut((at, states + m + j), (order, 1)).copy_from(&fb);
    }
    let phi = expm(&(big * discrete.dt))?;
    let a_w = phi.view((0, 0), (states + m, states + m)).into_owned();
    let b_w = phi.view((0, states + m), (states + m, nc)).into_owned();
    let k = lqr(&a_w, &b_w, w, "pade")?;
    let layout = plant.layout(m, false);
    let mut out = zero_law(layout, states);
    out.d = -k.columns(0, states);
    out.f.columns_mut(0, m).copy_from(&(-k.columns(states, m)));
    out.g_x.view_mut((0, 0), (m, m)).copy_from(&a_w.view((states, states), (m, m)));
    out.g_v.copy_from(&b_w.rows(states, m));
    Ok(out)
}

/// (A_w, B_w, K) of [`augmented_design`].
pub type AugmentedDesign = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// The design plant and gain of `augmented` for `law` (for tests and the docs' check):
/// (A_w, B_w, K) with w = [z; held (μ > 0); pending, oldest first].
///
/// # Errors
/// As [`build`].
pub fn augmented_design(
    continuous: &StateSpace,
    discrete: &Discrete,
    law: Law,
    w: &Synthesis<'_>,
) -> Result<AugmentedDesign, CompensatorError> {
    let plant = FractionalPlant::new(continuous, discrete, law)?;
    let (_, a_w, b_w) = delayed_plant(discrete, &plant);
    let k = lqr(&a_w, &b_w, w, "augmented")?;
    Ok((a_w, b_w, k))
}
