//! Transfer functions of large discrete systems in O(N²) per frequency, and their
//! eigenvalues from the same factorisation.
//!
//! For x_{k+1} = Φ x_k + Γ d_k, y_k = c x_k the transfer function is
//! H(z) = c (zI − Φ)⁻¹ Γ. Φ is reduced once by an orthogonal similarity Φ = Q T Qᵀ to real
//! Schur form T: upper triangular but for 2×2 diagonal blocks, one per complex pair of
//! eigenvalues. Then H(z) = c̃ (zI − T)⁻¹ Γ̃ with Γ̃ = QᵀΓ and c̃ = cQ, and each frequency is one
//! back substitution with T, O(N²) and backward stable like the reduction. The reduction is
//! SLICOT TB05AD's Hessenberg form (faer's blocked Householder reduction) carried on to
//! Schur form by the Francis double-shift QR iteration. It costs about as much as the
//! eigenvalues alone, which are then read off T's diagonal blocks: one O(N³) pass gives both
//! the response and the loop's stability. Q is never formed: every reflection is applied to
//! Γ and cᵀ as it is made.
//!
//! The back substitution reads each row of T as one dot product with the solution so far,
//! held as separate real and imaginary parts; nothing is written but the solution.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::hessenberg::{hessenberg_in_place, hessenberg_in_place_scratch};
use faer::linalg::householder::{
    apply_block_householder_sequence_transpose_on_the_left_in_place_scratch,
    apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj,
};
use faer::traits::pulp::{Arch, Simd, WithSimd};
use faer::{Conj, Mat, MatRef, Par};
use nalgebra::DMatrix;
use num_complex::Complex64;
use thiserror::Error;

use crate::balance::balance;
use crate::linalg::{ConvergenceError, largest_modulus, qr_iteration_cap};

/// Why a system could not be put in Schur form.
#[derive(Debug, Error, Clone, Copy, PartialEq)]
pub enum SchurError {
    /// Φ, Γ or c has an infinite or NaN entry.
    #[error("the system matrix or vectors have a non-finite entry (row {row}, column {column} of Φ, or its Γ/c entry)")]
    NonFinite {
        /// Row of the first non-finite entry found.
        row: usize,
        /// Its column (N for an entry of Γ or c).
        column: usize,
    },
    /// The QR iteration hit its cap of 30·max(10, N) double-shift sweeps.
    #[error(transparent)]
    Convergence(#[from] ConvergenceError),
}

/// A single-input single-output discrete system (Φ, Γ, c) in real Schur coordinates:
/// T = QᵀΦQ, Γ̃ = QᵀΓ, c̃ = cQ, with the same transfer function as (Φ, Γ, c), and Φ's
/// eigenvalues.
#[derive(Debug, Clone, PartialEq)]
pub struct SchurSystem {
    dim: usize,
    /// T row-major (N×N; zero below the subdiagonal, and on it except inside 2×2 blocks).
    t: Vec<f64>,
    /// Γ̃ (N).
    input: Vec<f64>,
    /// c̃ (N).
    output: Vec<f64>,
    /// Eigenvalues of Φ, in the order of T's diagonal.
    eigenvalues: Vec<Complex64>,
}

/// Buffers of [`SchurSystem::transfer`], allocated once for all frequencies.
#[derive(Debug, Clone)]
pub struct Workspace {
    x_re: Vec<f64>,
    x_im: Vec<f64>,
}

impl Workspace {
    /// Buffers for systems of dimension `dim`.
    pub fn new(dim: usize) -> Self {
        Self { x_re: vec![0.0; dim], x_im: vec![0.0; dim] }
    }
}

/// The eigenvalues of a real square matrix `a`, complex pairs adjacent, by the reduction of
/// [`SchurSystem::new`] with the QR sweeps applied to the unreduced block only (no Schur
/// form, no vectors): about half the work.
///
/// # Errors
/// As [`SchurSystem::new`].
///
/// # Panics
/// If `a` is not square.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex64>, SchurError> {
    let dim = a.nrows();
    assert_eq!(a.ncols(), dim, "the matrix must be square");
    let mut h = hessenberg(a, &mut [])?;
    Arch::new().dispatch(Qr { h: &mut h, n: dim, vectors: &mut [], whole: false })?;
    Ok(block_eigenvalues(&h, dim))
}

/// `a` balanced (D⁻¹aD) and reduced to upper Hessenberg form H = Qᵀ(D⁻¹aD)Q by faer's
/// blocked Householder reduction (single-threaded), row-major; each of `vectors` becomes
/// QᵀD⁻¹v, or QᵀDv for the second (an output row's transpose). O(N³).
///
/// # Errors
/// [`SchurError::NonFinite`] for the first infinite or NaN entry of `a`.
fn hessenberg<const V: usize>(a: &DMatrix<f64>, vectors: &mut [Vec<f64>; V]) -> Result<Vec<f64>, SchurError> {
    let dim = a.nrows();
    if let Some(idx) = a.iter().position(|x| !x.is_finite()) {
        return Err(SchurError::NonFinite { row: idx % dim, column: idx / dim });
    }
    let (balanced, scale) = balance(a);
    // nalgebra and faer are both column-major: view the matrix in place, copy once to reduce it.
    let mut m = MatRef::from_column_major_slice(balanced.as_slice(), dim, dim).to_owned();
    let mut columns =
        Mat::from_fn(dim, V, |i, j| if j == 0 { vectors[j][i] / scale[i] } else { vectors[j][i] * scale[i] });
    if dim >= 2 {
        let par = Par::Seq;
        let block = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(dim - 1, dim - 1);
        let mut householder = Mat::<f64>::zeros(block, dim - 1);
        let mut memory = MemBuffer::new(
            hessenberg_in_place_scratch::<f64>(dim, block, par, Default::default())
                .or(apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<f64>(dim - 1, block, V)),
        );
        let stack = MemStack::new(&mut memory);
        hessenberg_in_place(m.as_mut(), householder.as_mut(), par, stack, Default::default());
        if V > 0 {
            // The reflections act on rows 1…N−1; their vectors sit below the subdiagonal.
            apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
                m.as_ref().submatrix(1, 0, dim - 1, dim - 1),
                householder.as_ref(),
                Conj::No,
                columns.as_mut().subrows_mut(1, dim - 1),
                par,
                stack,
            );
        }
    }
    for (j, v) in vectors.iter_mut().enumerate() {
        v.iter_mut().enumerate().for_each(|(i, x)| *x = columns[(i, j)]);
    }
    Ok((0..dim * dim)
        .map(|idx| {
            let (i, j) = (idx / dim, idx % dim);
            if i > j + 1 { 0.0 } else { m[(i, j)] }
        })
        .collect())
}

impl SchurSystem {
    /// Balances Φ by a diagonal similarity D⁻¹ΦD (powers of 2, exact), reduces it to
    /// Hessenberg form by faer's blocked Householder reduction (single-threaded), then to
    /// real Schur form by `francis_qr`; D and every reflection are applied to Γ and cᵀ.
    /// O(N³) flops, once. Balancing matters for the closed loops: their predictor and gain
    /// blocks are orders of magnitude apart, and an orthogonal reduction of the unbalanced
    /// matrix would spread that spread's rounding everywhere.
    ///
    /// # Errors
    /// [`SchurError::NonFinite`] for an infinite or NaN entry; [`SchurError::Convergence`]
    /// if the QR iteration hits its cap (LAPACK's, 30·max(10, N) sweeps).
    ///
    /// # Panics
    /// If Φ is not square or `gamma`, `output` do not have N entries.
    pub fn new(phi: &DMatrix<f64>, gamma: &[f64], output: &[f64]) -> Result<Self, SchurError> {
        let dim = phi.nrows();
        assert_eq!(phi.ncols(), dim, "Φ must be square");
        assert!(gamma.len() == dim && output.len() == dim, "Γ and c need one entry per state");
        if let Some(row) = gamma.iter().zip(output).position(|(g, c)| !(g.is_finite() && c.is_finite())) {
            return Err(SchurError::NonFinite { row, column: dim });
        }
        let mut vectors = [gamma.to_vec(), output.to_vec()];
        let mut t = hessenberg(phi, &mut vectors)?;
        let [mut input, mut output] = vectors;
        Arch::new().dispatch(Qr { h: &mut t, n: dim, vectors: &mut [&mut input, &mut output], whole: true })?;
        let eigenvalues = block_eigenvalues(&t, dim);
        Ok(Self { dim, t, input, output, eigenvalues })
    }

    /// State dimension N.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The eigenvalues of Φ (complex pairs adjacent, as T's diagonal blocks hold them).
    pub fn eigenvalues(&self) -> &[Complex64] {
        &self.eigenvalues
    }

    /// Φ's spectral radius, max |λ| (0 for N = 0): the loop is stable below 1.
    pub fn spectral_radius(&self) -> f64 {
        largest_modulus(&self.eigenvalues)
    }

    /// H(z) = c (zI − Φ)⁻¹ Γ at the complex point `z` (for a frequency f and step Δt,
    /// z = e^{i2πfΔt}), in units of c x per unit of d; `None` if zI − Φ is singular
    /// (z is an eigenvalue of Φ). O(N²) flops; no allocation.
    ///
    /// # Panics
    /// If `work` was made for a smaller dimension.
    pub fn transfer(&self, z: Complex64, work: &mut Workspace) -> Option<Complex64> {
        Arch::new().dispatch(Transfer { system: self, z, work })
    }

    /// [`Self::transfer`]'s back substitution (zI − T) x = Γ̃ from the last row up, then
    /// c̃ x; inlined into [`Transfer`]'s per-instruction-set copies so that its dot products
    /// vectorise to the widest registers the CPU has.
    #[inline(always)]
    fn substitute(&self, z: Complex64, work: &mut Workspace) -> Option<Complex64> {
        let n = self.dim;
        let (x_re, x_im) = (&mut work.x_re[..n], &mut work.x_im[..n]);
        let t = &self.t;
        let zero = Complex64::new(0.0, 0.0);
        let mut rows = n;
        while rows > 0 {
            if rows >= 2 && t[(rows - 1) * n + rows - 2] != 0.0 {
                // A 2×2 block on rows p, p + 1: solved by elimination with row pivoting.
                let p = rows - 2;
                let (r0, r1) = (self.residual(p, rows, x_re, x_im), self.residual(p + 1, rows, x_re, x_im));
                let at = |i: usize, j: usize| t[i * n + j];
                let m = [
                    [z - at(p, p), -Complex64::from(at(p, p + 1))],
                    [-Complex64::from(at(p + 1, p)), z - at(p + 1, p + 1)],
                ];
                let ([[a, b], [c, d]], r0, r1) =
                    if m[1][0].l1_norm() > m[0][0].l1_norm() { ([m[1], m[0]], r1, r0) } else { (m, r0, r1) };
                if a == zero {
                    return None;
                }
                let l = c / a;
                let u = d - l * b;
                if u == zero {
                    return None;
                }
                let x1 = (r1 - l * r0) / u;
                let x0 = (r0 - b * x1) / a;
                (x_re[p], x_im[p], x_re[p + 1], x_im[p + 1]) = (x0.re, x0.im, x1.re, x1.im);
                rows -= 2;
            } else {
                let p = rows - 1;
                let pivot = z - t[p * n + p];
                if pivot == zero {
                    return None;
                }
                let x = self.residual(p, rows, x_re, x_im) / pivot;
                (x_re[p], x_im[p]) = (x.re, x.im);
                rows -= 1;
            }
        }
        Some(dot(&self.output, x_re, x_im))
    }

    /// Γ̃_p + Σ_{j ≥ from} T_pj x_j: row p of (zI − T) x = Γ̃ with the known x_j moved to the
    /// right. A function, not a closure, so that it is inlined into [`Transfer`]'s copies
    /// (a closure was compiled once, for the baseline instruction set).
    #[inline(always)]
    fn residual(&self, p: usize, from: usize, x_re: &[f64], x_im: &[f64]) -> Complex64 {
        let n = self.dim;
        Complex64::new(self.input[p], 0.0) + dot(&self.t[p * n + from..(p + 1) * n], &x_re[from..], &x_im[from..])
    }
}

/// Σ_j row_j (re_j + i·im_j), each part in eight interleaved partial sums added in a fixed
/// order: the same result on every instruction set, and sixteen independent additions in
/// flight.
#[inline(always)]
fn dot(row: &[f64], re: &[f64], im: &[f64]) -> Complex64 {
    const LANES: usize = 8;
    let (re, im) = (&re[..row.len()], &im[..row.len()]);
    let (rows, res, ims) = (row.chunks_exact(LANES), re.chunks_exact(LANES), im.chunks_exact(LANES));
    let (row_tail, re_tail, im_tail) = (rows.remainder(), res.remainder(), ims.remainder());
    let (mut sum_re, mut sum_im) = ([0.0; LANES], [0.0; LANES]);
    for ((r, a), b) in rows.zip(res).zip(ims) {
        for l in 0..LANES {
            sum_re[l] += r[l] * a[l];
            sum_im[l] += r[l] * b[l];
        }
    }
    let (mut tail_re, mut tail_im) = (0.0, 0.0);
    for ((r, a), b) in row_tail.iter().zip(re_tail).zip(im_tail) {
        tail_re += r * a;
        tail_im += r * b;
    }
    // Without the barrier, LLVM's cost model pairs the lanes as the sums below do (or the
    // real and imaginary parts) and keeps the loop in 2-wide registers; with it, the loop
    // runs on the widest registers the instruction set has.
    let fold = |s: [f64; LANES]| {
        let s = std::hint::black_box(s);
        ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
    };
    Complex64::new(fold(sum_re) + tail_re, fold(sum_im) + tail_im)
}

/// Sweeps without a deflation after which one sweep uses ad hoc shifts instead of the
/// trailing block's eigenvalues, alternately built from the top and from the bottom of the
/// active block (LAPACK dlahqr's schedule and values): they break the cycles that exact
/// shifts can fall into, as on a permutation matrix.
const EXCEPTIONAL_EVERY: usize = 10;

/// Reduces the upper Hessenberg `h` (row-major, n×n) in place to real Schur form by Francis
/// double-shift QR sweeps (Golub & Van Loan, Matrix Computations, §7.5). With `whole`, all
/// of T is updated, since the back substitution needs all of it, and each reflection P is
/// applied to every one of `vectors` (v ← P v), which so become QᵀΓ and (cQ)ᵀ. Without, the
/// sweeps touch only the unreduced block: its diagonal blocks, so the eigenvalues, come out
/// the same, and the rest of `h` is left stale. The 2×2 blocks left are not standardised
/// (their eigenvalues may be real); nothing here needs them triangular.
///
/// # Errors
/// [`ConvergenceError`] after 30·max(10, n) sweeps, with the last unconverged subdiagonal
/// entry relative to its diagonal neighbours as residual.
#[inline(always)]
fn francis_qr(h: &mut [f64], n: usize, vectors: &mut [&mut [f64]], whole: bool) -> Result<(), ConvergenceError> {
    let cap = qr_iteration_cap(n);
    let (mut sweeps, mut since_deflation) = (0, 0);
    // Rows and columns from `hi` on are in Schur form.
    let mut hi = n;
    while hi > 0 {
        let lo = active_start(h, n, hi);
        if hi - lo <= 2 {
            hi = lo;
            since_deflation = 0;
            continue;
        }
        if sweeps == cap {
            let at = |i: usize, j: usize| h[i * n + j].abs();
            let residual = at(hi - 1, hi - 2) / (at(hi - 2, hi - 2) + at(hi - 1, hi - 1));
            return Err(ConvergenceError { what: "real Schur form (Francis QR)", iterations: sweeps, residual });
        }
        sweeps += 1;
        since_deflation += 1;
        let (sum, product) = shifts(h, n, lo, hi, since_deflation);
        sweep(h, n, (lo, hi), (sum, product), vectors, whole);
    }
    Ok(())
}

/// The first row of the unreduced block that ends at row `hi` − 1: the largest l ≥ 1 whose
/// subdiagonal entry h[l][l−1] is negligible (then set to zero), or 0. Negligible is
/// LAPACK dlahqr's test: below ε times its diagonal neighbours, and small by Ahues and
/// Tisseur's test too, which keeps small eigenvalues accurate in graded matrices.
fn active_start(h: &mut [f64], n: usize, hi: usize) -> usize {
    let small = f64::MIN_POSITIVE * (n as f64 / f64::EPSILON);
    for l in (1..hi).rev() {
        let at = |i: usize, j: usize| h[i * n + j];
        let sub = at(l, l - 1).abs();
        let negligible = sub <= small || {
            let mut scale = at(l - 1, l - 1).abs() + at(l, l).abs();
            if scale == 0.0 {
                scale = if l >= 2 { at(l - 1, l - 2).abs() } else { 0.0 }
                    + if l + 1 < hi { at(l + 1, l).abs() } else { 0.0 };
            }
            sub <= f64::EPSILON * scale && {
                let (ab, ba) = (sub.max(at(l - 1, l).abs()), sub.min(at(l - 1, l).abs()));
                let diff = (at(l - 1, l - 1) - at(l, l)).abs();
                let (aa, bb) = (at(l, l).abs().max(diff), at(l, l).abs().min(diff));
                let s = aa + ab;
                ba * (ab / s) <= small.max(f64::EPSILON * (bb * (aa / s)))
            }
        };
        if negligible {
            h[l * n + l - 1] = 0.0;
            return l;
        }
    }
    0
}

/// Sum and product of the sweep's two shifts: the eigenvalues of the active block's
/// trailing 2×2, or every [`EXCEPTIONAL_EVERY`] sweeps without deflation LAPACK's ad hoc
/// pair (a, −0.4375 s; s, a) with a = 0.75 s + a diagonal entry, s from the subdiagonal.
fn shifts(h: &[f64], n: usize, lo: usize, hi: usize, since_deflation: usize) -> (f64, f64) {
    let at = |i: usize, j: usize| h[i * n + j];
    let ad_hoc = |s: f64, diagonal: f64| (0.75 * s + diagonal, -0.4375 * s, s, 0.75 * s + diagonal);
    let (a, b, c, d) = if since_deflation.is_multiple_of(2 * EXCEPTIONAL_EVERY) {
        ad_hoc(at(hi - 1, hi - 2).abs() + at(hi - 2, hi - 3).abs(), at(hi - 1, hi - 1))
    } else if since_deflation.is_multiple_of(EXCEPTIONAL_EVERY) {
        ad_hoc(at(lo + 1, lo).abs() + at(lo + 2, lo + 1).abs(), at(lo, lo))
    } else {
        (at(hi - 2, hi - 2), at(hi - 2, hi - 1), at(hi - 1, hi - 2), at(hi - 1, hi - 1))
    };
    (a + d, a * d - b * c)
}

/// A Householder reflection I − τ v vᵀ, v = (1, v₁, v₂), that maps (x, y, z) to (β, 0, 0).
#[derive(Clone, Copy)]
struct Reflector {
    tau: f64,
    v1: f64,
    v2: f64,
    beta: f64,
}

impl Reflector {
    /// `None` where (x, y, z) is already (x, 0, 0).
    fn new(x: f64, y: f64, z: f64) -> Option<Self> {
        if y == 0.0 && z == 0.0 {
            return None;
        }
        // β = −sign(x)·‖(x, y, z)‖, so that x − β has no cancellation; scaled against overflow.
        let scale = x.abs().max(y.abs()).max(z.abs());
        let norm = scale * ((x / scale).powi(2) + (y / scale).powi(2) + (z / scale).powi(2)).sqrt();
        let beta = -norm.copysign(x);
        let d = 1.0 / (x - beta);
        Some(Self { tau: (beta - x) / beta, v1: y * d, v2: z * d, beta })
    }

    /// (a₀, a₁, a₂) ← P (a₀, a₁, a₂) (a₂ ignored, and v₂ = 0, for a 2×2 reflection).
    #[inline(always)]
    fn apply(&self, a0: &mut f64, a1: &mut f64, a2: &mut f64) {
        let s = self.tau * (*a0 + self.v1 * *a1 + self.v2 * *a2);
        *a0 -= s;
        *a1 -= s * self.v1;
        *a2 -= s * self.v2;
    }
}

/// One double-shift sweep on the active block, rows and columns lo…hi−1: the bulge made
/// by (H − σ₁)(H − σ₂)e_lo (shifts given by their sum and product) chased down the block by
/// 3×3 reflections, the last one 2×2; each applied from both sides to all of T, and to the
/// vectors.
#[inline(always)]
fn sweep(
    h: &mut [f64],
    n: usize,
    (lo, hi): (usize, usize),
    (sum, product): (f64, f64),
    vectors: &mut [&mut [f64]],
    whole: bool,
) {
    // All of T, or (eigenvalues only) just the active block.
    let (last_column, first_row) = if whole { (n, 0) } else { (hi, lo) };
    let at = |h: &[f64], i: usize, j: usize| h[i * n + j];
    let (h00, h01, h10, h11, h21) =
        (at(h, lo, lo), at(h, lo, lo + 1), at(h, lo + 1, lo), at(h, lo + 1, lo + 1), at(h, lo + 2, lo + 1));
    let (mut x, mut y, mut z) = (h00 * h00 + h01 * h10 - sum * h00 + product, h10 * (h00 + h11 - sum), h10 * h21);
    for k in lo..hi - 1 {
        let three = k + 2 < hi;
        if let Some(p) = Reflector::new(x, y, z) {
            // Rows k…k+2 from column k on (column k−1 is the bulge, now (β, 0, 0) exactly).
            let first = if k > lo {
                h[k * n + k - 1] = p.beta;
                h[(k + 1) * n + k - 1] = 0.0;
                if three {
                    h[(k + 2) * n + k - 1] = 0.0;
                }
                k
            } else {
                lo
            };
            let (row0, rest) = h[k * n..].split_at_mut(n);
            let (row1, rest) = rest.split_at_mut(n);
            let columns = first..last_column;
            if three {
                for ((a0, a1), a2) in
                    row0[columns.clone()].iter_mut().zip(&mut row1[columns.clone()]).zip(&mut rest[columns])
                {
                    p.apply(a0, a1, a2);
                }
            } else {
                for (a0, a1) in row0[columns.clone()].iter_mut().zip(&mut row1[columns]) {
                    p.apply(a0, a1, &mut 0.0);
                }
            }
            // Columns k…k+2 down to row k+3 (below, they are zero).
            let width = if three { 3 } else { 2 };
            for i in first_row..(k + width + 1).min(hi) {
                let c = &mut h[i * n + k..i * n + k + width];
                let (a0, rest) = c.split_first_mut().expect("width ≥ 2");
                let (a1, rest) = rest.split_first_mut().expect("width ≥ 2");
                p.apply(a0, a1, rest.first_mut().unwrap_or(&mut 0.0));
            }
            for v in vectors.iter_mut() {
                let c = &mut v[k..k + width];
                let (a0, rest) = c.split_first_mut().expect("width ≥ 2");
                let (a1, rest) = rest.split_first_mut().expect("width ≥ 2");
                p.apply(a0, a1, rest.first_mut().unwrap_or(&mut 0.0));
            }
        }
        if k + 2 < hi {
            (x, y) = (at(h, k + 1, k), at(h, k + 2, k));
            z = if k + 3 < hi { at(h, k + 3, k) } else { 0.0 };
        }
    }
}

/// The eigenvalues of a real Schur form T (row-major, n×n), block by block.
fn block_eigenvalues(t: &[f64], n: usize) -> Vec<Complex64> {
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        let at = |r: usize, c: usize| t[r * n + c];
        if i + 1 < n && at(i + 1, i) != 0.0 {
            out.extend(block_pair(at(i, i), at(i, i + 1), at(i + 1, i), at(i + 1, i + 1)));
            i += 2;
        } else {
            out.push(Complex64::from(at(i, i)));
            i += 1;
        }
    }
    out
}

/// The two eigenvalues of the 2×2 block [[a, b], [c, d]] of a real Schur form.
pub(crate) fn block_pair(a: f64, b: f64, c: f64, d: f64) -> [Complex64; 2] {
    let (mean, half) = (0.5 * (a + d), 0.5 * (a - d));
    let discriminant = half * half + b * c;
    if discriminant >= 0.0 {
        // Real pair: the larger root without cancellation, the other from the product.
        let large = mean + discriminant.sqrt().copysign(mean);
        let small = if large == 0.0 { 0.0 } else { (a * d - b * c) / large };
        [large, small].map(Complex64::from)
    } else {
        let im = (-discriminant).sqrt();
        [Complex64::new(mean, im), Complex64::new(mean, -im)]
    }
}

/// [`francis_qr`] compiled for each instruction set and chosen at run time, so that its
/// row updates vectorise as wide as the CPU allows (same arithmetic, and result, on each).
struct Qr<'a, 'v> {
    h: &'a mut [f64],
    n: usize,
    vectors: &'a mut [&'v mut [f64]],
    whole: bool,
}

impl WithSimd for Qr<'_, '_> {
    type Output = Result<(), ConvergenceError>;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> Self::Output {
        francis_qr(self.h, self.n, self.vectors, self.whole)
    }
}

/// [`SchurSystem::transfer`] compiled for each instruction set and chosen at run time
/// (pulp, through faer). Rust never fuses a·b + c into an FMA, so the arithmetic, and the
/// result, is the same on every instruction set.
struct Transfer<'a> {
    system: &'a SchurSystem,
    z: Complex64,
    work: &'a mut Workspace,
}

impl WithSimd for Transfer<'_> {
    type Output = Option<Complex64>;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> Self::Output {
        self.system.substitute(self.z, self.work)
    }
}
