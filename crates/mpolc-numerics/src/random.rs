//! Seeded pseudo-random numbers whose stream depends only on the seed: SplitMix64 for the
//! bits, and two ways to standard normal deviates from them:
//!
//! - [`SplitMix64::normal_pair`], Box–Muller: the stream of the synthetic ground motions,
//!   which their files name and which a seed must keep reproducing;
//! - [`Ziggurat::sample`], Marsaglia & Tsang's ziggurat (2000, "The ziggurat method for
//!   generating random variables", J. Stat. Softw. 5(8)) with 128 layers: the sensors' noise
//!   of the loop as built, where Box–Muller's logarithm, square root, sine and cosine were a
//!   third of a Table 1 step with four sensors (`built` bench); the ziggurat needs one 64-bit
//!   draw, a multiplication and a comparison for 97.2 % of its deviates (the mean over the
//!   layers of x_{i+1}/x_i).

use std::sync::OnceLock;

/// SplitMix64 (Steele, Lea & Flood 2014, "Fast splittable pseudorandom number generators";
/// the constants of Vigna's reference `splitmix64.c`): a 64-bit integer generator whose
/// stream depends only on the seed, so a seed gives the same numbers on every machine.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    #[inline(always)]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on [0, 1): the top 53 bits times 2⁻⁵³ (exact in f64).
    #[inline(always)]
    pub fn uniform(&mut self) -> f64 {
        top_53_bits(self.next_u64())
    }

    /// A pair of independent standard normal deviates (Box–Muller).
    pub fn normal_pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.uniform(); // in (0, 1]: ln is finite
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        (r * c, r * s)
    }
}

/// 2⁻⁵³, the spacing of the uniform deviates.
const ULP_53: f64 = 1.0 / (1u64 << 53) as f64;

/// The top 53 bits of `bits` times 2⁻⁵³: uniform on [0, 1), exact in f64.
#[inline(always)]
fn top_53_bits(bits: u64) -> f64 {
    (bits >> 11) as f64 * ULP_53
}

/// Layers of the ziggurat (a power of two: the layer is a draw's low bits).
const LAYERS: usize = 128;
/// The right edge r of the base layer for 128 layers, and v, the area of every layer under
/// the unnormalised density e^{−x²/2}: Marsaglia & Tsang (2000), §3.
const R: f64 = 3.442_619_855_899;
const V: f64 = 9.912_563_035_262_17e-3;

/// e^{−x²/2}, the normal density without its 1/√(2π).
fn density(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

/// Standard normal deviates by the ziggurat (module docs) from a [`SplitMix64`] stream:
/// a handle on the layers' tables, computed once per process.
#[derive(Debug, Clone, Copy)]
pub struct Ziggurat {
    tables: &'static Tables,
}

impl Default for Ziggurat {
    fn default() -> Self {
        Self::new()
    }
}

impl Ziggurat {
    /// The ziggurat of 128 layers (the first call computes its tables, with `exp`, `ln`).
    pub fn new() -> Self {
        static TABLES: OnceLock<Tables> = OnceLock::new();
        Self { tables: TABLES.get_or_init(Tables::new) }
    }

    /// One standard normal deviate from `rng`. One draw gives the layer (its 7 lowest
    /// bits), the sign (bit 7) and the abscissa (the top 53 bits); a point outside the
    /// layer's inner rectangle is tested against the density (the wedge) or, in the base
    /// layer, drawn from the tail beyond r by Marsaglia's (1964) method, and the draw is
    /// repeated when rejected.
    #[inline(always)]
    pub fn sample(self, rng: &mut SplitMix64) -> f64 {
        let t = self.tables;
        loop {
            let bits = rng.next_u64();
            // The 8 low bits: the layer and the sign, which picks ±2⁻⁵³ x_i. A product's
            // rounding is symmetric, so m·(−c) is −(m·c) to the bit: the signed deviate
            // without a branch on the sign (mispredicted every other deviate) and without
            // moving a sign bit into place (callgrind: 36 instead of 44 instructions a deviate
            // in the loop as built).
            let signed = (bits & (2 * LAYERS as u64 - 1)) as usize;
            let i = signed % LAYERS;
            // (m 2⁻⁵³) x_i with m the top 53 bits, as m (2⁻⁵³ x_i): scaling by a power of
            // two is exact, so both round the same product, and this one is a
            // multiplication fewer.
            let x = (bits >> 11) as f64 * t.signed_x_ulp[signed];
            if x.abs() < t.x[i + 1] {
                return x;
            }
            let (next, accepted) = t.outside_rectangle(rng.clone(), i, x.abs());
            *rng = next;
            if let Some(magnitude) = accepted {
                // x's sign bit is the draw's, −0 included.
                return magnitude.copysign(x);
            }
        }
    }
}

/// The layers' edges x₀ > x₁ = r > … > x₁₂₈ = 0 (x₀ = v/f(r), the base layer's width when
/// the tail is counted in it) and the density at them.
#[derive(Debug)]
struct Tables {
    x: [f64; LAYERS + 1],
    /// 2⁻⁵³ x_{j mod 128} at j < 256, negative from j = 128 on (a draw's 8 low bits).
    signed_x_ulp: [f64; 2 * LAYERS],
    f: [f64; LAYERS + 1],
}

impl Tables {
    /// x_{i+1} = f⁻¹(v/x_i + f(x_i)): each layer of area v.
    fn new() -> Self {
        let mut x = [0.0; LAYERS + 1];
        x[0] = V / density(R);
        x[1] = R;
        for i in 1..LAYERS - 1 {
            // f(x_{i+1}) = v/x_i + f(x_i) ≤ 1; min(1) keeps the rounding of the published
            // r, v from a logarithm above zero near the top.
            let next = (V / x[i] + density(x[i])).min(1.0);
            x[i + 1] = (-2.0 * next.ln()).sqrt();
        }
        // The top layer's inner rectangle is empty: x₁₂₈ = 0, f = 1.
        let signed_x_ulp = core::array::from_fn(|j| if j < LAYERS { x[j] * ULP_53 } else { -x[j - LAYERS] * ULP_53 });
        Self { x, signed_x_ulp, f: x.map(density) }
    }

    /// [`Ziggurat::sample`]'s rare branch, out of line: the generator after it and |x| at `x`
    /// in layer `i` beyond its inner rectangle, or `None` when the point is rejected. The
    /// generator goes in and out by value, so that the common branch keeps it in a register.
    #[cold]
    #[inline(never)]
    fn outside_rectangle(&self, mut rng: SplitMix64, i: usize, x: f64) -> (SplitMix64, Option<f64>) {
        if i == 0 {
            // The tail x > r: x = r + a with a = −ln(u₁)/r, accepted when −2 ln u₂ > a².
            loop {
                let a = -(1.0 - rng.uniform()).ln() / R;
                let b = -(1.0 - rng.uniform()).ln();
                if 2.0 * b > a * a {
                    return (rng, Some(R + a));
                }
            }
        }
        let y = self.f[i] + rng.uniform() * (self.f[i + 1] - self.f[i]);
        (rng, (y < density(x)).then_some(x))
    }
}
