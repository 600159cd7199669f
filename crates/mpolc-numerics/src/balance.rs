//! Diagonal scaling of a system (A, B, C) by powers of 2, so that rank decisions and
//! solvers see the same problem whatever the units of its states, inputs and outputs.
//!
//! Parlett–Reinsch balancing of A (LAPACK's `dgebal` without permutation) extended to the
//! system matrix [[A, B], [C, 0]] as SLICOT's `TB01ID` does, with the columns of B and the
//! rows of C also scaled to the size of A: Â = D⁻¹AD, B̂ = D⁻¹BE, Ĉ = FCD. A change of units
//! x' = Tx, u' = S⁻¹u, y' = Gy (T, S, G diagonal) turns (A, B, C) into (TAT⁻¹, TBS, GCT⁻¹),
//! which balances to the same (Â, B̂, Ĉ) up to factors of 2 (D' ≈ TD, E' ≈ S⁻¹E, F' ≈ FG⁻¹).
//! Powers of 2 make every scaling exact in binary arithmetic.

use nalgebra::DMatrix;

/// Most sweeps over the states; each changes scales by powers of 2 and the iteration
/// stops as soon as a sweep improves no state's row/column pair by 5 %.
const MAX_SWEEPS: usize = 100;

/// A balanced system and its scalings (all entries powers of 2).
#[derive(Debug, Clone, PartialEq)]
pub struct Balanced {
    /// Â = D⁻¹AD.
    pub a: DMatrix<f64>,
    /// B̂ = D⁻¹BE.
    pub b: DMatrix<f64>,
    /// Ĉ = FCD.
    pub c: DMatrix<f64>,
    /// d, D = diag(d) (the state scaling).
    pub states: Vec<f64>,
    /// e, E = diag(e) (the input scaling).
    pub inputs: Vec<f64>,
    /// f, F = diag(f) (the output scaling).
    pub outputs: Vec<f64>,
}

/// The power of 2 that brings `norm` closest to `target` from within a factor of 2
/// (1 for a zero or non-finite norm: nothing to scale).
fn power_of_two_towards(norm: f64, target: f64) -> f64 {
    if !(norm > 0.0 && norm.is_finite() && target > 0.0 && target.is_finite()) {
        return 1.0;
    }
    let (mut x, mut f) = (norm, 1.0);
    while x < target / 2.0 {
        x *= 2.0;
        f *= 2.0;
    }
    while x >= target * 2.0 {
        x /= 2.0;
        f /= 2.0;
    }
    f
}

/// Balances (A, B, C) (module docs): n×n A, n×m B, p×n C (m or p may be 0). First brings
/// every column of B and row of C to within a factor of 2 of the mean column 1-norm of A,
/// then sweeps the states, balancing each: the 1-norm of its column of Â (off the
/// diagonal) with Ĉ's against that of its row of Â with B̂'s, as `dgebal` does for A
/// alone (which is what it does with m = p = 0).
pub fn balance_system(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> Balanced {
    balanced(a, b, c, true)
}

/// [`balance_system`]; `isolated`: whether a state with an empty row or column is scaled too
/// (`dgebal` leaves it, as [`balance`] does).
fn balanced(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, isolated: bool) -> Balanced {
    let n = a.nrows();
    let (mut a, mut b, mut c) = (a.clone(), b.clone(), c.clone());
    let (mut d, mut e, mut f) = (vec![1.0; n], vec![1.0; b.ncols()], vec![1.0; c.nrows()]);
    // Inputs and outputs are scaled once, before the states: scaled again in every sweep,
    // they chased the states' scaling and the whole system drifted to 2^−100 (seen on the
    // nilpotent A = [[0, 1], [0, 0]]); once, the states' sweeps below end as `dgebal`'s do
    // (each accepted scaling lowers the 1-norm of the off-diagonal system by 5 %).
    let target = match l1(a.iter().copied()) / n.max(1) as f64 {
        t if t > 0.0 && t.is_finite() => t,
        _ => 1.0,
    };
    for (mut column, e) in b.column_iter_mut().zip(e.iter_mut()) {
        *e = power_of_two_towards(l1(column.iter().copied()), target);
        column.scale_mut(*e);
    }
    for (mut row, f) in c.row_iter_mut().zip(f.iter_mut()) {
        *f = power_of_two_towards(l1(row.iter().copied()), target);
        row.scale_mut(*f);
    }
    for _ in 0..MAX_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            let column = l1((0..n).filter(|&j| j != i).map(|j| a[(j, i)])) + l1(c.column(i).iter().copied());
            let row = l1((0..n).filter(|&j| j != i).map(|j| a[(i, j)])) + l1(b.row(i).iter().copied());
            if !(column.is_finite() && row.is_finite()) || (column == 0.0 && row == 0.0) {
                continue;
            }
            // A state with an empty column (or row) has an eigenvalue of its own that
            // `dgebal` would permute away; here its other side is brought to the size of A,
            // so that a tiny B (forces in N) does not pass for a missing one.
            if column == 0.0 || row == 0.0 {
                if !isolated {
                    continue;
                }
                let g = if column == 0.0 {
                    1.0 / power_of_two_towards(row, target)
                } else {
                    power_of_two_towards(column, target)
                };
                if g != 1.0 {
                    changed = true;
                    scale_state(i, g, &mut a, &mut b, &mut c, &mut d);
                }
                continue;
            }
            let (mut x, mut g) = (column, 1.0);
            while x < row / 2.0 {
                x *= 4.0;
                g *= 2.0;
            }
            while x >= row * 2.0 {
                x /= 4.0;
                g /= 2.0;
            }
            if (x + row / g) < 0.95 * (column + row) {
                changed = true;
                scale_state(i, g, &mut a, &mut b, &mut c, &mut d);
            }
        }
        if !changed {
            break;
        }
    }
    Balanced { a, b, c, states: d, inputs: e, outputs: f }
}

/// Σ|v_i|. Generic, not through `dyn Iterator`: a call per entry made the balancing most of
/// a stability scan's time.
fn l1(v: impl Iterator<Item = f64>) -> f64 {
    v.map(f64::abs).sum()
}

/// x_i → x_i / g: Â's row i by 1/g and column i by g, B̂'s row i by 1/g, Ĉ's column i by g.
fn scale_state(i: usize, g: f64, a: &mut DMatrix<f64>, b: &mut DMatrix<f64>, c: &mut DMatrix<f64>, d: &mut [f64]) {
    d[i] *= g;
    a.row_mut(i).scale_mut(1.0 / g);
    a.column_mut(i).scale_mut(g);
    b.row_mut(i).scale_mut(1.0 / g);
    c.column_mut(i).scale_mut(g);
}

/// Balances A alone (`dgebal` without permutation): returns (D⁻¹AD, d).
pub fn balance(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let n = a.nrows();
    let s = balanced(a, &DMatrix::zeros(n, 0), &DMatrix::zeros(0, n), false);
    (s.a, s.states)
}
