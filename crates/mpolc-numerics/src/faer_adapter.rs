//! Views between nalgebra's dynamic matrices and faer's (faer-ext does not support
//! nalgebra 0.35).
//!
//! A `DMatrix` keeps its entries contiguously in column-major order, so a faer view of it is
//! a pointer, two dimensions and a column stride: [`view`] and [`view_mut`] copy nothing.
//! faer writes its results straight into nalgebra storage through [`view_mut`], so results
//! stay `DMatrix` without a copy back.

use faer::{MatMut, MatRef};
use nalgebra::{DMatrix, Scalar};

/// A faer view of `m` (no copy).
pub fn view<T: Scalar>(m: &DMatrix<T>) -> MatRef<'_, T> {
    MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols())
}

/// A mutable faer view of `m` (no copy): faer writes into nalgebra's storage.
pub fn view_mut<T: Scalar>(m: &mut DMatrix<T>) -> MatMut<'_, T> {
    let (rows, cols) = m.shape();
    MatMut::from_column_major_slice_mut(m.as_mut_slice(), rows, cols)
}
