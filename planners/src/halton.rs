//! The Halton low-discrepancy sequence over a box, the sampler VAMP's MotionBenchMaker
//! figures were measured with.

use rand::Rng;

use crate::space::BoxSpace;

/// Bases of the radical inverses, one per dimension: the odd primes, as VAMP's Panda
/// sampler uses (3, 5, 7, … for dimensions 0, 1, 2, …; base 2 is left out).
const BASES: [u32; 16] = [3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59];

/// The radical inverse of `k` in `base`: its base-`base` digits mirrored about the
/// radix point, in [0, 1).
fn radical_inverse(mut k: u64, base: u32) -> f64 {
    let b = f64::from(base);
    let (mut x, mut scale) = (0.0, 1.0 / b);
    while k > 0 {
        x += (k % u64::from(base)) as f64 * scale;
        k /= u64::from(base);
        scale /= b;
    }
    x
}

/// Points k = 1, 2, … of the Halton sequence scaled to a box, optionally shifted by a
/// random offset per dimension modulo 1 (a Cranley–Patterson rotation), which keeps the
/// sequence's even spread while letting a seed choose among equally good sequences.
///
/// ```
/// use ambient_planners::halton::Halton;
/// use ambient_planners::space::BoxSpace;
/// let space = BoxSpace::new([0.0; 2], [1.0; 2]);
/// let mut h = Halton::<2>::new(None);
/// // The first points in bases 3 and 5.
/// assert_eq!(h.next(&space), [1.0 / 3.0, 1.0 / 5.0]);
/// assert_eq!(h.next(&space), [2.0 / 3.0, 2.0 / 5.0]);
/// ```
#[derive(Debug, Clone)]
pub struct Halton<const D: usize> {
    k: u64,
    offset: [f64; D],
}

impl<const D: usize> Halton<D> {
    /// The sequence from its first point; `offset` (each in [0, 1)) shifts every point,
    /// `None` is the plain sequence. Panics when `D` exceeds the 16 bases.
    pub fn new(offset: Option<[f64; D]>) -> Self {
        assert!(
            D <= BASES.len(),
            "Halton has bases for at most 16 dimensions"
        );
        Self {
            k: 0,
            offset: offset.unwrap_or([0.0; D]),
        }
    }

    /// The sequence shifted by an offset drawn from `rng`.
    pub fn randomised(rng: &mut impl Rng) -> Self {
        Self::new(Some(std::array::from_fn(|_| rng.gen::<f64>())))
    }

    /// The next point, in `space`.
    pub fn next(&mut self, space: &BoxSpace<D>) -> [f64; D] {
        self.k += 1;
        std::array::from_fn(|i| {
            let u = (radical_inverse(self.k, BASES[i]) + self.offset[i]).fract();
            space.lower[i] + u * (space.upper[i] - space.lower[i])
        })
    }
}
