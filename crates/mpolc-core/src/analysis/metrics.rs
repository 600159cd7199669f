//! Performance criteria: K_d of Eq. (46), K_u of Eq. (47), and the peak and RMS responses
//! a structural engineer checks.

use nalgebra::allocator::Allocator;
use nalgebra::{Const, DMatrix, DVector, DefaultAllocator, Dim, Dyn, OMatrix, OVector, U1};

use crate::STANDARD_GRAVITY;
use crate::analysis::history::{Outcome, Simulation};
use crate::structure::model::{Model, StateSpace};
use mpolc_kernel::linalg::copy;

/// Responses of one stable run. Vectors over floors run from the first floor to the top.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// RMS of each floor's displacement relative to the ground (m).
    pub rms_displacement_m: Vec<f64>,
    /// Peak |displacement| of each floor (m).
    pub peak_displacement_m: Vec<f64>,
    /// RMS interstorey drift x_i − x_{i−1}, with x_0 = 0 the ground (m).
    pub rms_drift_m: Vec<f64>,
    /// Peak |interstorey drift| (m).
    pub peak_drift_m: Vec<f64>,
    /// RMS absolute acceleration of each floor, relative acceleration + ground (m/s²).
    pub rms_absolute_acceleration_m_s2: Vec<f64>,
    /// Peak |absolute acceleration| (m/s²).
    pub peak_absolute_acceleration_m_s2: Vec<f64>,
    /// RMS base shear V = 1ᵀM ä_abs, the inertia force of all floors (Σ mᵢ aᵢ for a
    /// lumped mass) that the foundation must carry (N).
    pub rms_base_shear_n: f64,
    /// Peak |base shear| (N).
    pub peak_base_shear_n: f64,
    /// RMS force of each actuator (N), see [`actuator_force_factors`].
    pub rms_control_force_n: Vec<f64>,
    /// Peak |force| of each actuator (N).
    pub peak_control_force_n: Vec<f64>,
    /// RMS control input u of each actuator: its stroke, in m for a tendon or any actuator
    /// whose column of B₁ is a stiffness (N/m), as in the paper.
    pub rms_actuator_stroke: Vec<f64>,
    /// Peak |u| of each actuator (units of u, as `rms_actuator_stroke`).
    pub peak_actuator_stroke: Vec<f64>,
    /// K_u of Eq. (47) for each actuator: RMS force / (tr(M)·g) × 100 (%).
    pub ku_percent: Vec<f64>,
}

impl Metrics {
    /// RMS displacement of the top floor (the last degree of freedom), m.
    pub fn rms_top_displacement_m(&self) -> f64 {
        *self.rms_displacement_m.last().expect("a model has at least one floor")
    }

    /// Peak |displacement| of the top floor, m.
    pub fn peak_top_displacement_m(&self) -> f64 {
        *self.peak_displacement_m.last().expect("a model has at least one floor")
    }
}

/// K_d of Eq. (46): (RMS uncontrolled − RMS controlled) / RMS uncontrolled × 100 (%).
pub fn kd_percent(rms_uncontrolled: f64, rms_controlled: f64) -> f64 {
    (rms_uncontrolled - rms_controlled) / rms_uncontrolled * 100.0
}

/// The factor b_j turning control input u_j into the force of actuator j: the entry of
/// largest magnitude in column j of B₁ (for the paper's tendon, 4k_c cos α, so the force is
/// the tendon force on the first floor). For one actuator acting on several floors this is
/// the largest nodal force it produces.
pub fn actuator_force_factors(model: &Model) -> Vec<f64> {
    model
        .control_location()
        .column_iter()
        .map(|c| c.iter().copied().fold(0.0, |best: f64, x| if x.abs() > best.abs() { x } else { best }))
        .collect()
}

/// What the metrics need of a structure, computed once: the rows of the continuous
/// model that give the floor accelerations (Eq. 3), the floor masses for the base shear and
/// the actuator force factors. [`Accumulator`] holds it in the loop's matrix sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct ResponseModel {
    /// Rows n…2n−1 of A_c (n×2n): relative floor acceleration per state (1/s², 1/s).
    acceleration_state: DMatrix<f64>,
    /// Rows n…2n−1 of B_c (n×n_c).
    acceleration_input: DMatrix<f64>,
    /// Rows n…2n−1 of E_c (n): relative floor acceleration per m/s² of ground motion.
    acceleration_ground: DVector<f64>,
    /// 1ᵀM (kg per floor): base shear per absolute floor acceleration.
    floor_mass: DVector<f64>,
    /// b_j of [`actuator_force_factors`] (N per unit u).
    force_factors: DVector<f64>,
    /// tr(M)·g (N), the denominator of K_u (Eq. 47).
    weight: f64,
}

impl ResponseModel {
    /// The response model of `model`, whose continuous matrices are `continuous`.
    pub fn new(model: &Model, continuous: &StateSpace) -> Self {
        let n = model.dofs();
        Self {
            acceleration_state: continuous.a.rows(n, n).into_owned(),
            acceleration_input: continuous.b.rows(n, n).into_owned(),
            acceleration_ground: continuous.e.view((n, 0), (n, 1)).column(0).into_owned(),
            floor_mass: model.mass().row_sum().transpose(),
            force_factors: DVector::from_vec(actuator_force_factors(model)),
            weight: model.mass().trace() * STANDARD_GRAVITY,
        }
    }

    /// Number of floors n.
    pub fn dofs(&self) -> usize {
        self.acceleration_state.nrows()
    }

    /// Number of actuators n_c.
    pub fn actuators(&self) -> usize {
        self.force_factors.len()
    }

    /// The weight tr(M)·g (N), the denominator of K_u (Eq. 47) and of the force criteria.
    pub fn weight(&self) -> f64 {
        self.weight
    }
}

/// The matrix sizes of an [`Accumulator`]: `N` floors, `S` = 2n states, `C` actuators,
/// each `Dyn` or a `Const`.
pub trait AccumulatorStorage<N: Dim, S: Dim, C: Dim>:
    Allocator<N, S>
    + Allocator<N, C>
    + Allocator<N>
    + Allocator<C>
    + Allocator<S>
    + Allocator<S, S>
    + Allocator<S, C>
    + Allocator<Block, S>
    + Allocator<Block, C>
    + Allocator<Block, N>
    + Allocator<Lanes, N>
    + Allocator<Lanes, C>
{
}

impl<N: Dim, S: Dim, C: Dim> AccumulatorStorage<N, S, C> for DefaultAllocator where
    DefaultAllocator: Allocator<N, S>
        + Allocator<N, C>
        + Allocator<N>
        + Allocator<C>
        + Allocator<S>
        + Allocator<S, S>
        + Allocator<S, C>
        + Allocator<Block, S>
        + Allocator<Block, C>
        + Allocator<Block, N>
        + Allocator<Lanes, N>
        + Allocator<Lanes, C>
{
}

/// Steps an [`Accumulator`] holds before it adds them to its sums. A power of two, so
/// that a step's row index can be masked into range (which lets the compiler drop the
/// bounds checks of the stores), and a multiple of [`LANES`].
const BLOCK: usize = 64;
type Block = Const<BLOCK>;

/// Partial sums per response: step k goes to sum k mod `LANES`, so that a block's sums
/// vectorise across steps (four doubles in an AVX2 register). The order is fixed, so a run's
/// metrics do not depend on how it was fed or where it stopped.
const LANES: usize = 4;
type Lanes = Const<LANES>;

/// `peak.max(v)` for a `peak` that is not NaN (a running peak that starts at 0), in one
/// instruction: `f64::max` also handles a NaN `peak`, which costs four more per call, and
/// the loops take a dozen peaks a step. A NaN `v` leaves `peak` unchanged, as `max` does.
#[inline(always)]
pub(crate) fn larger(peak: f64, v: f64) -> f64 {
    if v > peak { v } else { peak }
}

/// out_t ← f(out_t, x_t) over a block's steps t, in an indexed loop that is always inlined:
/// `Iterator::zip`'s constructor was left out of line in the simulation loops, called ~32
/// times a block (23 instructions of a Table 1 step, callgrind).
///
/// # Panics
/// If `x` is shorter than `out`.
#[inline(always)]
fn update(out: &mut [f64], x: &[f64], f: impl Fn(f64, f64) -> f64) {
    let x = &x[..out.len()];
    for t in 0..out.len() {
        out[t] = f(out[t], x[t]);
    }
}

/// Sums of squares and peak magnitudes of a set of responses, [`LANES`] partial ones each.
#[derive(Clone)]
struct Extremes<D: Dim>
where
    DefaultAllocator: Allocator<Lanes, D>,
{
    sum_sq: OMatrix<f64, Lanes, D>,
    peak: OMatrix<f64, Lanes, D>,
}

impl<D: Dim> Extremes<D>
where
    DefaultAllocator: Allocator<Lanes, D>,
{
    fn new(d: D) -> Self {
        Self { sum_sq: OMatrix::zeros_generic(Lanes {}, d), peak: OMatrix::zeros_generic(Lanes {}, d) }
    }

    /// Adds the samples `values` (a block's, in step order from a block start) of response `i`.
    // On slices and arrays: nalgebra's conversions of a column were left out of line in the
    // simulation loops (28 instructions of a Table 1 step, callgrind).
    #[inline(always)]
    fn add(&mut self, i: usize, values: &[f64]) {
        let sums = &mut self.sum_sq.as_mut_slice()[i * LANES..][..LANES];
        let peaks = &mut self.peak.as_mut_slice()[i * LANES..][..LANES];
        let (mut sum, mut peak) = ([0.0; LANES], [0.0; LANES]);
        copy(&mut sum, sums);
        copy(&mut peak, peaks);
        let chunks = values.chunks_exact(LANES);
        let rest = chunks.remainder();
        for chunk in chunks {
            for l in 0..LANES {
                sum[l] += chunk[l] * chunk[l];
                peak[l] = larger(peak[l], chunk[l].abs());
            }
        }
        for (l, &v) in rest.iter().enumerate() {
            sum[l] += v * v;
            peak[l] = larger(peak[l], v.abs());
        }
        copy(sums, &sum);
        copy(peaks, &peak);
    }

    /// (RMS, peak) over `count` samples.
    fn finish(&self, count: usize) -> (Vec<f64>, Vec<f64>) {
        let rms = self.sum_sq.column_iter().map(|s| (((s[0] + s[1]) + (s[2] + s[3])) / count as f64).sqrt());
        let peak = self.peak.column_iter().map(|p| larger(larger(p[0], p[1]), larger(p[2], p[3])));
        (rms.collect(), peak.collect())
    }
}

/// The metrics of a run accumulated step by step, in one pass and without storing the
/// history: each step adds z_k, u_k and d_k. Sized `N` floors, `S` states, `C` actuators
/// (fixed sizes for the common structures, `Dyn` for any); [`Accumulator::add`] does not
/// allocate.
///
/// The steps are kept in blocks of `BLOCK`, each response's samples side by side, and
/// added to the sums a block at a time: a step then costs the loop a few stores, and the
/// block's products and sums run across steps in full vector registers. (Summed step by
/// step, an uncontrolled Table 1 step took up to 1.6× as long; BENCHMARKS.md, in its git history.)
#[derive(Clone)]
pub struct Accumulator<N: Dim, S: Dim, C: Dim>
where
    DefaultAllocator: AccumulatorStorage<N, S, C>,
{
    acceleration_state: OMatrix<f64, N, S>,
    acceleration_input: OMatrix<f64, N, C>,
    acceleration_ground: OVector<f64, N>,
    floor_mass: OVector<f64, N>,
    force_factors: OVector<f64, C>,
    weight: f64,
    /// The block: column j holds state j at each of its steps, and likewise for the inputs
    /// and the ground acceleration.
    states: OMatrix<f64, Block, S>,
    inputs: OMatrix<f64, Block, C>,
    ground: [f64; BLOCK],
    /// Steps in the block, and whether any of them had an input.
    filled: usize,
    controlled: bool,
    /// Room for the block's floor accelerations and, one response at a time, its drifts,
    /// base shear or actuator forces.
    acceleration: OMatrix<f64, Block, N>,
    scratch: [f64; BLOCK],
    displacement: Extremes<N>,
    drift: Extremes<N>,
    absolute_acceleration: Extremes<N>,
    base_shear: Extremes<U1>,
    stroke: Extremes<C>,
    force: Extremes<C>,
    steps: usize,
}

/// A column-major matrix in the accumulator's storage.
fn cast<R: Dim, K: Dim>(column_major: &[f64], rows: R, cols: K) -> OMatrix<f64, R, K>
where
    DefaultAllocator: Allocator<R, K>,
{
    OMatrix::from_iterator_generic(rows, cols, column_major.iter().copied())
}

impl Accumulator<Dyn, Dyn, Dyn> {
    /// An accumulator of any size.
    pub fn dynamic(model: &ResponseModel) -> Self {
        let (n, c) = (model.dofs(), model.actuators());
        Self::new(model, Dyn(n), Dyn(2 * n), Dyn(c))
    }
}

impl<N: Dim, S: Dim, C: Dim> Accumulator<N, S, C>
where
    DefaultAllocator: AccumulatorStorage<N, S, C>,
{
    /// An empty accumulator for `model` in the sizes `n`, `s`, `c` (which must be the
    /// model's n, 2n and n_c).
    pub fn new(model: &ResponseModel, n: N, s: S, c: C) -> Self {
        assert_eq!((n.value(), s.value(), c.value()), (model.dofs(), 2 * model.dofs(), model.actuators()));
        Self {
            acceleration_state: cast(model.acceleration_state.as_slice(), n, s),
            acceleration_input: cast(model.acceleration_input.as_slice(), n, c),
            acceleration_ground: cast(model.acceleration_ground.as_slice(), n, U1),
            floor_mass: cast(model.floor_mass.as_slice(), n, U1),
            force_factors: cast(model.force_factors.as_slice(), c, U1),
            weight: model.weight,
            states: OMatrix::zeros_generic(Block {}, s),
            inputs: OMatrix::zeros_generic(Block {}, c),
            ground: [0.0; BLOCK],
            filled: 0,
            controlled: false,
            acceleration: OMatrix::zeros_generic(Block {}, n),
            scratch: [0.0; BLOCK],
            displacement: Extremes::new(n),
            drift: Extremes::new(n),
            absolute_acceleration: Extremes::new(n),
            base_shear: Extremes::new(U1),
            stroke: Extremes::new(c),
            force: Extremes::new(c),
            steps: 0,
        }
    }

    /// Adds step k: the state z_k (2n), the input u_k applied during it (n_c; `None` for
    /// an uncontrolled step, u_k = 0) and the ground acceleration d_k (m/s²). The steps
    /// are summed a block at a time: here when the block is full, and the rest by
    /// [`Accumulator::flush`].
    #[inline(always)]
    pub fn add(&mut self, z: &[f64], u: Option<&OVector<f64, C>>, d: f64) {
        // `filled` < BLOCK always; the mask says so to the compiler.
        let k = self.filled & (BLOCK - 1);
        // Indexed loops over slices, not nalgebra's iterators (left out of line in the
        // loops as built), up to the storage's column count: a constant for fixed sizes.
        let columns = self.states.ncols();
        assert_eq!(z.len(), columns, "state length");
        let states = self.states.as_mut_slice();
        for j in 0..columns {
            states[j * BLOCK + k] = z[j];
        }
        let inputs = self.inputs.as_mut_slice();
        match u {
            Some(u) => {
                self.controlled = true;
                let u = u.as_slice();
                for j in 0..u.len() {
                    inputs[j * BLOCK + k] = u[j];
                }
            }
            // Only read if another step of the block had an input.
            None => (0..inputs.len() / BLOCK).for_each(|j| inputs[j * BLOCK + k] = 0.0),
        }
        self.ground[k] = d;
        self.filled = k + 1;
        if self.filled == BLOCK {
            self.add_block();
        }
    }

    /// Sums the steps added since the last full block, after the last step.
    // Called by the simulation loop, so that the block's sums are compiled into the loop,
    // for its instruction set, and not once more per structure size in `finish`. (Telling
    // `add` which step is the last instead cost the uncontrolled loop 31 more instructions
    // per step, callgrind.)
    #[inline(always)]
    pub fn flush(&mut self) {
        if self.filled > 0 {
            self.add_block();
        }
    }

    /// Adds the block's steps to the sums and empties it. The absolute floor acceleration
    /// is the relative one of Eq. (3), ż = A_c z + B_c u + E_c d, plus d; the input terms
    /// are skipped for a block without control (u = 0: the stroke and force sums stay 0,
    /// which [`Accumulator::finish`] reports as such).
    // Inlined into the simulation loop, and so compiled for its instruction set.
    #[inline(always)]
    fn add_block(&mut self) {
        let m = self.filled;
        let (n, s) = self.acceleration_state.shape();
        let states = self.states.as_slice();
        let inputs = self.inputs.as_slice();
        let ground = &self.ground[..m];
        // Column j of a block's matrix, over its steps (always inlined, as `update` is).
        #[inline(always)]
        fn column(all: &[f64], j: usize, m: usize) -> &[f64] {
            &all[j * BLOCK..][..m]
        }
        let mut below: &[f64] = &[];
        for i in 0..n {
            let x = column(states, i, m);
            self.displacement.add(i, x);
            if i == 0 {
                self.drift.add(i, x);
            } else {
                let drift = &mut self.scratch[..m];
                copy(drift, x);
                update(drift, below, |x, b| x - b);
                self.drift.add(i, drift);
            }
            below = x;
        }
        // Per floor, the products in the order of a gemv on one state: the columns of A_c
        // one after another, then those of B_c, then E_c d, then + d.
        let accelerations = self.acceleration.as_mut_slice();
        for i in 0..n {
            let a = &mut accelerations[i * BLOCK..][..m];
            let coefficient = self.acceleration_state[(i, 0)];
            update(a, column(states, 0, m), |_, z| coefficient * z);
            for j in 1..s {
                let coefficient = self.acceleration_state[(i, j)];
                update(a, column(states, j, m), |v, z| v + coefficient * z);
            }
            if self.controlled {
                for j in 0..self.force_factors.len() {
                    let coefficient = self.acceleration_input[(i, j)];
                    update(a, column(inputs, j, m), |v, u| v + coefficient * u);
                }
            }
            let coefficient = self.acceleration_ground[i];
            update(a, ground, |v, d| (v + coefficient * d) + d);
            self.absolute_acceleration.add(i, a);
        }
        let shear = &mut self.scratch[..m];
        shear.fill(0.0);
        for i in 0..n {
            let mass = self.floor_mass[i];
            update(shear, column(accelerations, i, m), |v, a| v + mass * a);
        }
        self.base_shear.add(0, shear);
        if self.controlled {
            for j in 0..self.force_factors.len() {
                let u = column(inputs, j, m);
                self.stroke.add(j, u);
                let factor = self.force_factors[j];
                let force = &mut self.scratch[..m];
                update(force, u, |_, u| u * factor);
                self.force.add(j, force);
            }
        }
        self.steps += m;
        self.filled = 0;
        self.controlled = false;
    }

    /// The metrics of the steps added and flushed ([`Accumulator::flush`]); `None` if there
    /// were none.
    ///
    /// # Panics
    /// If steps were added after the last flush.
    pub fn finish(&self) -> Option<Metrics> {
        assert_eq!(self.filled, 0, "Accumulator::finish: steps added since the last flush");
        let steps = self.steps;
        if steps == 0 {
            return None;
        }
        let (rms_displacement_m, peak_displacement_m) = self.displacement.finish(steps);
        let (rms_drift_m, peak_drift_m) = self.drift.finish(steps);
        let (rms_absolute_acceleration_m_s2, peak_absolute_acceleration_m_s2) =
            self.absolute_acceleration.finish(steps);
        let (rms_base_shear, peak_base_shear) = self.base_shear.finish(steps);
        let (rms_actuator_stroke, peak_actuator_stroke) = self.stroke.finish(steps);
        let (rms_control_force_n, peak_control_force_n) = self.force.finish(steps);
        let ku_percent = rms_control_force_n.iter().map(|f| f / self.weight * 100.0).collect();
        Some(Metrics {
            rms_displacement_m,
            peak_displacement_m,
            rms_drift_m,
            peak_drift_m,
            rms_absolute_acceleration_m_s2,
            peak_absolute_acceleration_m_s2,
            rms_base_shear_n: rms_base_shear[0],
            peak_base_shear_n: peak_base_shear[0],
            rms_control_force_n,
            peak_control_force_n,
            rms_actuator_stroke,
            peak_actuator_stroke,
            ku_percent,
        })
    }
}

/// Metrics of a recorded stable run of `model` whose continuous matrices are `continuous`
/// (the same [`Accumulator`] the simulation loop runs, fed from the history).
/// Returns `None` for an empty or unstable run (its numbers would mean nothing).
pub fn metrics(model: &Model, continuous: &StateSpace, sim: &Simulation) -> Option<Metrics> {
    if sim.outcome != Outcome::Stable {
        return None;
    }
    let mut acc = Accumulator::dynamic(&ResponseModel::new(model, continuous));
    for k in 0..sim.steps() {
        acc.add(sim.state(k), Some(&DVector::from_column_slice(sim.input(k))), sim.ground[k]);
    }
    acc.flush();
    acc.finish()
}
