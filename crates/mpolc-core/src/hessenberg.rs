//! Transfer functions of large discrete systems in O(N²) per frequency, SLICOT's way
//! (TB05AD): reduce Φ to upper Hessenberg form once, then solve one Hessenberg system per
//! frequency.
//!
//! For x_{k+1} = Φ x_k + Γ d_k, y_k = c x_k the transfer function is
//! H(z) = c (zI − Φ)⁻¹ Γ. With the orthogonal similarity Φ = Q H_s Qᵀ (H_s upper
//! Hessenberg, Householder reflections, O(N³) once) it is H(z) = c̃ (zI − H_s)⁻¹ Γ̃ with
//! Γ̃ = QᵀΓ and c̃ = cQ. Gaussian elimination with partial pivoting on a Hessenberg matrix
//! only ever compares and combines two adjacent rows, so it costs O(N²); and since only the
//! scalar c̃ x is wanted, the back substitution U x = w is replaced by the transposed
//! forward solve Uᵀ v = c̃ᵀ, H(z) = vᵀ w, which consumes each row of U as soon as it is
//! final. Nothing of size N² is written per frequency: the only mutable state is the row
//! being eliminated and the running sums of the forward solve, two complex N-vectors held
//! as separate real and imaginary parts so that the inner loops vectorise.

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

/// A single-input single-output discrete system (Φ, Γ, c) in Hessenberg coordinates:
/// H_s = QᵀΦQ upper Hessenberg, Γ̃ = QᵀΓ, c̃ = cQ. Same transfer function as (Φ, Γ, c).
#[derive(Debug, Clone, PartialEq)]
pub struct HessenbergSystem {
    dim: usize,
    /// H_s row-major (N×N; zero below the subdiagonal).
    h: Vec<f64>,
    /// Γ̃ (N).
    input: Vec<f64>,
    /// c̃ (N).
    output: Vec<f64>,
}

/// Buffers of [`HessenbergSystem::transfer`], allocated once for all frequencies.
#[derive(Debug, Clone)]
pub struct Workspace {
    row_re: Vec<f64>,
    row_im: Vec<f64>,
    sum_re: Vec<f64>,
    sum_im: Vec<f64>,
}

impl Workspace {
    /// Buffers for systems of dimension `dim`.
    pub fn new(dim: usize) -> Self {
        Self { row_re: vec![0.0; dim], row_im: vec![0.0; dim], sum_re: vec![0.0; dim], sum_im: vec![0.0; dim] }
    }
}

/// Most sweeps of [`balance`]; each sweep changes scales by powers of 2 and the
/// iteration stops as soon as a sweep improves no row/column pair by 5 %.
const MAX_BALANCE_SWEEPS: usize = 100;

/// Parlett–Reinsch balancing (as LAPACK's `dgebal` without permutation): D⁻¹ΦD with
/// D = diag(d), d_i powers of 2 chosen so that the off-diagonal 1-norms of row i and
/// column i are within a factor of 2. Returns (D⁻¹ΦD, d). Exact in binary arithmetic, so
/// it changes no eigenvalue or transfer function, only the rounding of what follows.
fn balance(phi: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let n = phi.nrows();
    let mut a = phi.clone();
    let mut d = vec![1.0; n];
    for _ in 0..MAX_BALANCE_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            let column: f64 = (0..n).filter(|&j| j != i).map(|j| a[(j, i)].abs()).sum();
            let row: f64 = (0..n).filter(|&j| j != i).map(|j| a[(i, j)].abs()).sum();
            if !(column > 0.0 && row > 0.0 && column.is_finite() && row.is_finite()) {
                continue;
            }
            let (mut c, mut f) = (column, 1.0);
            while c < row / 2.0 {
                c *= 4.0;
                f *= 2.0;
            }
            while c >= row * 2.0 {
                c /= 4.0;
                f /= 2.0;
            }
            if (c + row / f) < 0.95 * (column + row) {
                changed = true;
                d[i] *= f;
                a.row_mut(i).scale_mut(1.0 / f);
                a.column_mut(i).scale_mut(f);
            }
        }
        if !changed {
            break;
        }
    }
    (a, d)
}

impl HessenbergSystem {
    /// Balances Φ by a diagonal similarity D⁻¹ΦD (powers of 2, exact), then reduces it to
    /// Hessenberg form by faer's blocked Householder reduction (single-threaded); D and Q
    /// are applied to Γ and cᵀ. O(N³) flops, once. Balancing matters for the closed loops:
    /// their predictor and gain blocks are orders of magnitude apart, and an orthogonal
    /// reduction of the unbalanced matrix would spread that spread's rounding everywhere.
    ///
    /// # Panics
    /// If Φ is not square or `gamma`, `output` do not have N entries.
    pub fn new(phi: &DMatrix<f64>, gamma: &[f64], output: &[f64]) -> Self {
        let dim = phi.nrows();
        assert_eq!(phi.ncols(), dim, "Φ must be square");
        assert!(gamma.len() == dim && output.len() == dim, "Γ and c need one entry per state");
        let (balanced, scale) = balance(phi);
        // nalgebra and faer are both column-major: view Φ in place, copy once to reduce it.
        let mut a = MatRef::from_column_major_slice(balanced.as_slice(), dim, dim).to_owned();
        let mut vectors = Mat::from_fn(dim, 2, |i, j| if j == 0 { gamma[i] / scale[i] } else { output[i] * scale[i] });
        if dim >= 2 {
            let par = Par::Seq;
            let block = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(dim - 1, dim - 1);
            let mut householder = Mat::<f64>::zeros(block, dim - 1);
            let mut memory =
                MemBuffer::new(hessenberg_in_place_scratch::<f64>(dim, block, par, Default::default()).or(
                    apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<f64>(dim - 1, block, 2),
                ));
            let stack = MemStack::new(&mut memory);
            hessenberg_in_place(a.as_mut(), householder.as_mut(), par, stack, Default::default());
            // The reflections act on rows 1…N−1; their vectors sit below the subdiagonal.
            apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
                a.as_ref().submatrix(1, 0, dim - 1, dim - 1),
                householder.as_ref(),
                Conj::No,
                vectors.as_mut().subrows_mut(1, dim - 1),
                par,
                stack,
            );
        }
        let h = (0..dim * dim)
            .map(|idx| {
                let (i, j) = (idx / dim, idx % dim);
                if i > j + 1 { 0.0 } else { a[(i, j)] }
            })
            .collect();
        let column = |j: usize| (0..dim).map(|i| vectors[(i, j)]).collect();
        Self { dim, h, input: column(0), output: column(1) }
    }

    /// State dimension N.
    pub fn dim(&self) -> usize {
        self.dim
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

    /// [`Self::transfer`]'s elimination, inlined into [`Transfer`]'s per-instruction-set
    /// copies so that its row loops vectorise to the widest registers the CPU has.
    #[inline(always)]
    fn eliminate(&self, z: Complex64, work: &mut Workspace) -> Option<Complex64> {
        let n = self.dim;
        if n == 0 {
            return Some(Complex64::new(0.0, 0.0));
        }
        let row_re = &mut work.row_re[..n];
        let row_im = &mut work.row_im[..n];
        let sum_re = &mut work.sum_re[..n];
        let sum_im = &mut work.sum_im[..n];
        // The row being eliminated starts as row 0 of zI − H_s, with its right-hand side.
        for ((r, i), &h) in row_re.iter_mut().zip(row_im.iter_mut()).zip(&self.h[..n]) {
            *r = -h;
            *i = 0.0;
        }
        row_re[0] += z.re;
        row_im[0] += z.im;
        sum_re.fill(0.0);
        sum_im.fill(0.0);
        let mut rhs = Complex64::new(self.input[0], 0.0);
        let mut y = Complex64::new(0.0, 0.0);
        // Uᵀ v = c̃ᵀ, column k: v_k = (c̃_k − Σ_{i<k} U_ik v_i) / U_kk, with the sum so far.
        let open = |k: usize, sum_re: &[f64], sum_im: &[f64]| Complex64::new(self.output[k] - sum_re[k], -sum_im[k]);
        let zero = Complex64::new(0.0, 0.0);
        for k in 0..n - 1 {
            let pivot_row = Complex64::new(row_re[k], row_im[k]);
            let open = open(k, sum_re, sum_im);
            // Row k+1 of zI − H_s is −h (real) plus z on the diagonal (column k+1).
            let next = &self.h[(k + 1) * n..(k + 2) * n];
            let below = -next[k];
            let next_rhs = self.input[k + 1];
            let tail = k + 1..n;
            if below.abs() > pivot_row.l1_norm() {
                // Row k+1 is the pivot row: it becomes row k of U; the eliminated row is
                // the current one minus m times it.
                let v = open / below;
                let m = pivot_row / below;
                y += v * next_rhs;
                rhs -= m * next_rhs;
                for ((((sr, si), rr), ri), &h) in sum_re[tail.clone()]
                    .iter_mut()
                    .zip(&mut sum_im[tail.clone()])
                    .zip(&mut row_re[tail.clone()])
                    .zip(&mut row_im[tail.clone()])
                    .zip(&next[tail])
                {
                    let u = -h;
                    *sr += v.re * u;
                    *si += v.im * u;
                    *rr -= m.re * u;
                    *ri -= m.im * u;
                }
                let (vz, mz) = (v * z, m * z);
                sum_re[k + 1] += vz.re;
                sum_im[k + 1] += vz.im;
                row_re[k + 1] -= mz.re;
                row_im[k + 1] -= mz.im;
            } else {
                if pivot_row == zero {
                    // Column k is zero from row k down.
                    return None;
                }
                // The current row is the pivot row: it becomes row k of U; the eliminated
                // row is row k+1 minus m times it.
                let v = open / pivot_row;
                let m = below / pivot_row;
                y += v * rhs;
                rhs = next_rhs - m * rhs;
                for ((((sr, si), rr), ri), &h) in sum_re[tail.clone()]
                    .iter_mut()
                    .zip(&mut sum_im[tail.clone()])
                    .zip(&mut row_re[tail.clone()])
                    .zip(&mut row_im[tail.clone()])
                    .zip(&next[tail])
                {
                    let (a, b) = (*rr, *ri);
                    *sr += v.re * a - v.im * b;
                    *si += v.re * b + v.im * a;
                    *rr = -h - (m.re * a - m.im * b);
                    *ri = -(m.re * b + m.im * a);
                }
                row_re[k + 1] += z.re;
                row_im[k + 1] += z.im;
            }
        }
        // The last row of U is what is left of the eliminated row.
        let last = Complex64::new(row_re[n - 1], row_im[n - 1]);
        (last != zero).then(|| y + open(n - 1, sum_re, sum_im) / last * rhs)
    }
}

/// [`HessenbergSystem::transfer`] compiled for each instruction set and chosen at run time
/// (pulp, through faer). Rust never fuses a·b + c into an FMA, so the arithmetic, and the
/// result, is the same on every instruction set.
struct Transfer<'a> {
    system: &'a HessenbergSystem,
    z: Complex64,
    work: &'a mut Workspace,
}

impl WithSimd for Transfer<'_> {
    type Output = Option<Complex64>;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> Self::Output {
        self.system.eliminate(self.z, self.work)
    }
}
