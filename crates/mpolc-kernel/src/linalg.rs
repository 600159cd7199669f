//! The matrix-vector products of the real-time loops: y ← α·a·x + β·y ([`gemv`]) and
//! y ← a·x + y ([`axpy`]), nalgebra's arithmetic to the bit, without allocation.

use nalgebra::{Dim, IsContiguous, Matrix, Storage, StorageMut, U1};
use pulp::Arch;

/// y ← α·a·x + β·y, the matrix-vector product of the real-time loops (no allocation).
///
/// The arithmetic is nalgebra's `gemv` exactly: column by column, y_i ← (α a_ij) x_j + y_i,
/// with β y_i added to the first column's term (β = 0: y not read). So the result is bit for
/// bit the same whichever path runs, and the choice is by speed only. Fixed (stack) sizes
/// keep nalgebra's loop, which the compiler unrolls and, at opt-level 3 (mpolc-core's, where
/// the loops are compiled), vectorises across the rows; any dynamic dimension takes a
/// column-blocked loop ([`gemv_slices`]), because nalgebra's dynamic loop loads and stores
/// all of y once per column, and that was most of the time of a 100-state step.
///
/// Either is compiled for the instruction set of the function it is inlined into: the
/// real-time loops' (mpolc-core's `simulate::Loop` and `hardware_loop::BuiltLoop`, compiled
/// per instruction set) or a step's [`dispatched`]. Outside those, a dynamic product runs on
/// the baseline instruction set (SSE2 on x86-64).
// Always inlined, for that reason. A dispatch per dynamic product instead was a call with
// its loops' set-up each time: a fifth of the dynamic loop as built's instructions on
// Table 1 (callgrind, 3725 against 2986 a step).
#[inline(always)]
pub fn gemv<R: Dim, K: Dim, SY, SA, SX>(
    y: &mut Matrix<f64, R, U1, SY>,
    alpha: f64,
    a: &Matrix<f64, R, K, SA>,
    x: &Matrix<f64, K, U1, SX>,
    beta: f64,
) where
    SY: StorageMut<f64, R> + IsContiguous,
    SA: Storage<f64, R, K> + IsContiguous,
    SX: Storage<f64, K> + IsContiguous,
{
    assert_eq!((a.nrows(), a.ncols()), (y.nrows(), x.nrows()), "gemv: dimensions mismatch");
    if fixed_size::<R, K>() {
        gemv_fixed(y.as_mut_slice(), alpha, a.as_slice(), x.as_slice(), |_, term, y| match beta {
            // β = 0: y is not read (nalgebra's `array_axc`).
            0.0 => term,
            _ => term + beta * y,
        });
    } else {
        gemv_slices(y.as_mut_slice(), alpha, a.as_slice(), x.as_slice(), beta);
    }
}

/// y ← α·a·x + base: [`copy`] of `base` into y then [`gemv`] with β = 1, to the bit
/// (1·base_i is base_i), the sum started from `base` where the copy would have been.
///
/// Why not the copy: it moved four entries at a time, just after they were stored one by
/// one, and a load that spans several stores waits until they are written (no
/// store-to-load forwarding); the copies of the Kalman filter's correction waited so in
/// every step of the loop as built.
///
/// # Panics
/// If the dimensions differ.
#[inline(always)]
pub fn gemv_onto<R: Dim, K: Dim, SY, SA, SX>(
    y: &mut Matrix<f64, R, U1, SY>,
    alpha: f64,
    a: &Matrix<f64, R, K, SA>,
    x: &Matrix<f64, K, U1, SX>,
    base: &[f64],
) where
    SY: StorageMut<f64, R> + IsContiguous,
    SA: Storage<f64, R, K> + IsContiguous,
    SX: Storage<f64, K> + IsContiguous,
{
    assert_eq!((a.nrows(), a.ncols(), base.len()), (y.nrows(), x.nrows(), y.nrows()), "gemv_onto: dimensions mismatch");
    if fixed_size::<R, K>() {
        gemv_fixed(y.as_mut_slice(), alpha, a.as_slice(), x.as_slice(), |i, term, _| term + base[i]);
    } else {
        copy(y.as_mut_slice(), base);
        gemv_slices(y.as_mut_slice(), alpha, a.as_slice(), x.as_slice(), 1.0);
    }
}

/// [`gemv`] for sizes known at compile time: nalgebra's arithmetic in plain indexed loops
/// (bounds checks the compiler drops, the sizes being constants), which LLVM unrolls once
/// inlined; `first(i, term, y_i)` is row i's sum after the first column. Nothing in it is
/// left for the optimiser to decide to inline: nalgebra's own gemv calls a loop per column
/// (`array_axcpy`) that LLVM stopped inlining into the simulation loop when that loop grew
/// (61 % of a Table 1 run, 290 ns per MPOLC step instead of 83), and iterator adapters went
/// the same way.
#[inline(always)]
fn gemv_fixed(y: &mut [f64], alpha: f64, a: &[f64], x: &[f64], first: impl Fn(usize, f64, f64) -> f64) {
    let rows = y.len();
    for j in 0..x.len() {
        let xj = x[j];
        for i in 0..rows {
            let term = alpha * a[j * rows + i] * xj;
            y[i] = if j == 0 { first(i, term, y[i]) } else { term + y[i] };
        }
    }
}

/// y ← a·x + y, nalgebra's `axpy(a, x, 1.0)` to the bit ((a x_i)·1 + 1·y_i is a x_i + y_i
/// exactly), in an indexed loop that is always inlined (as `gemv`'s fixed-size loop).
#[inline(always)]
pub fn axpy<R: Dim, SY, SX>(y: &mut Matrix<f64, R, U1, SY>, a: f64, x: &Matrix<f64, R, U1, SX>)
where
    SY: StorageMut<f64, R> + IsContiguous,
    SX: Storage<f64, R> + IsContiguous,
{
    let (y, x) = (y.as_mut_slice(), x.as_slice());
    assert_eq!(y.len(), x.len(), "axpy: dimensions mismatch");
    for i in 0..y.len() {
        y[i] += a * x[i];
    }
}

/// y ← base + a·x: [`copy`] of `base` into y then [`axpy`], to the bit, without the copy
/// (see [`gemv_onto`]).
///
/// # Panics
/// If the lengths differ.
#[inline(always)]
pub fn axpy_onto<R: Dim, SY, SX>(y: &mut Matrix<f64, R, U1, SY>, a: f64, x: &Matrix<f64, R, U1, SX>, base: &[f64])
where
    SY: StorageMut<f64, R> + IsContiguous,
    SX: Storage<f64, R> + IsContiguous,
{
    let (y, x) = (y.as_mut_slice(), x.as_slice());
    assert_eq!((y.len(), base.len()), (x.len(), x.len()), "axpy_onto: dimensions mismatch");
    for i in 0..y.len() {
        y[i] = base[i] + a * x[i];
    }
}

/// y ← x, in an indexed loop that is always inlined. `copy_from_slice`, nalgebra's
/// `copy_from` and `mem::swap` of two fixed-size vectors were each left out of line (a
/// call of `memcpy` or of a byte loop) in the real-time loops, which are too large for
/// LLVM to inline everything they call: 90 instructions of a Table 1 step for one swap.
///
/// # Panics
/// If the lengths differ.
// The loop is the point (clippy's suggestion is `copy_from_slice`).
#[allow(clippy::manual_memcpy)]
#[inline(always)]
pub fn copy(y: &mut [f64], x: &[f64]) {
    assert_eq!(y.len(), x.len(), "copy: lengths differ");
    for i in 0..y.len() {
        y[i] = x[i];
    }
}

/// Whether both dimensions are known at compile time (nalgebra's `Const`).
#[inline(always)]
fn fixed_size<R: Dim, K: Dim>() -> bool {
    R::try_to_usize().is_some() && K::try_to_usize().is_some()
}

/// Products with at most this many rows take [`gemv_scaled`]'s row-by-row loop.
const DOT_ROWS: usize = 4;

/// Columns of a per pass over y in [`gemv_slices`].
const GEMV_BLOCK: usize = 4;

/// `body` compiled for each instruction set and chosen at run time (pulp), so that the loops
/// of the [`gemv_slices`] it calls vectorise to the widest registers the CPU has. One
/// dispatch for several products: a dispatch is a call that nothing is inlined across, with
/// the set-up of every product's loops (`law::lti`). Rust never fuses a·b + c into an FMA,
/// so the arithmetic stays nalgebra's on every instruction set.
// `body` should be an `#[inline(always)]` closure, to be compiled into pulp's function.
#[inline(always)]
pub fn dispatched<R>(body: impl FnOnce() -> R) -> R {
    Arch::new().dispatch(body)
}

/// `body` [`dispatched`] when any of the sizes `A`, `B`, `C` is dynamic; run inline when all
/// are fixed, its products then compiled with the caller (as a real-time target builds
/// them: no run-time choice of instruction set).
///
/// A step that calls [`gemv`] on dynamic sizes outside a loop compiled per instruction set
/// runs in this, one dispatch a step.
#[inline(always)]
pub fn dispatched_unless_fixed<A: Dim, B: Dim, C: Dim, R>(body: impl FnOnce() -> R) -> R {
    if fixed_size::<A, B>() && C::try_to_usize().is_some() { body() } else { dispatched(body) }
}

/// y ← α·a·x + β·y, a column-major with y.len() rows and x.len() columns. Each entry gets
/// nalgebra's sequence of operations (see [`gemv`]); only the loop order differs:
/// `GEMV_BLOCK` (4) columns per pass over y, or row after row for at most `DOT_ROWS` (4) rows.
/// Vectorised to the machine's instruction set only where it is inlined into a function
/// compiled for it ([`gemv`]).
///
/// # Panics
/// If `a` has fewer than y.len() · x.len() entries.
#[inline(always)]
pub fn gemv_slices(y: &mut [f64], alpha: f64, a: &[f64], x: &[f64], beta: f64) {
    // α = 1 is the common case: 1·a_ij = a_ij exactly, so the multiplication can go.
    if alpha == 1.0 {
        gemv_scaled(y, |v| v, a, x, beta);
    } else {
        gemv_scaled(y, |v| alpha * v, a, x, beta);
    }
}

#[inline(always)]
fn gemv_scaled(y: &mut [f64], scale: impl Fn(f64) -> f64 + Copy, a: &[f64], x: &[f64], beta: f64) {
    let (rows, cols) = (y.len(), x.len());
    if rows == 0 {
        return;
    }
    if cols == 0 {
        // nalgebra: y ← β y, or 0 when β = 0 (y not read).
        y.iter_mut().for_each(|v| *v = if beta == 0.0 { 0.0 } else { beta * *v });
        return;
    }
    // Indexed loops, not iterator adapters: LLVM left `Zip::new` out of line in this
    // function compiled per instruction set (a fifth of a Table 1 dynamic step).
    let a = &a[..rows * cols];
    let x0 = x[0];
    if rows <= DOT_ROWS {
        // Few rows (a force, a compensation's few states): each row's sum in a register, in
        // the same order. The column blocks' slicing and their vector loops' guards, set up
        // again for every product, were most of a small compensated law's step.
        for i in 0..rows {
            let mut sum = scale(a[i]) * x0;
            if beta != 0.0 {
                sum += beta * y[i];
            }
            for j in 1..cols {
                sum += scale(a[j * rows + i]) * x[j];
            }
            y[i] = sum;
        }
        return;
    }
    for i in 0..rows {
        let term = scale(a[i]) * x0;
        y[i] = if beta == 0.0 { term } else { term + beta * y[i] };
    }
    let blocks = (cols - 1) / GEMV_BLOCK;
    for b in 0..blocks {
        let at = 1 + b * GEMV_BLOCK;
        let (x0, x1, x2, x3) = (x[at], x[at + 1], x[at + 2], x[at + 3]);
        let block = &a[at * rows..(at + GEMV_BLOCK) * rows];
        for i in 0..rows {
            let (a0, a1, a2, a3) = (block[i], block[rows + i], block[2 * rows + i], block[3 * rows + i]);
            // (α a_ij) x_j + y_i, column after column, as nalgebra adds them.
            y[i] = scale(a3) * x3 + (scale(a2) * x2 + (scale(a1) * x1 + (scale(a0) * x0 + y[i])));
        }
    }
    for j in 1 + blocks * GEMV_BLOCK..cols {
        let (xj, column) = (x[j], &a[j * rows..(j + 1) * rows]);
        for i in 0..rows {
            y[i] += scale(column[i]) * xj;
        }
    }
}
