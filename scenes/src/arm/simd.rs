//! Eight f32 lanes: the vector type of the batched collision kernel, with an AVX2
//! implementation (x86-64, chosen at run time) and a portable one that any target
//! compiles. The kernel is written once, generic over [`F8`].

/// Eight f32 lanes. Comparisons return lane masks (all bits set where true).
pub(crate) trait F8: Copy {
    fn splat(v: f32) -> Self;
    fn from_array(v: [f32; 8]) -> Self;
    fn to_array(self) -> [f32; 8];
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    /// self · a + b.
    fn mul_add(self, a: Self, b: Self) -> Self;
    fn max(self, o: Self) -> Self;
    fn min(self, o: Self) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// Round to nearest integer.
    fn round(self) -> Self;
    fn lt(self, o: Self) -> Self;
    fn and(self, o: Self) -> Self;
    fn xor(self, o: Self) -> Self;
    /// The sign bits as a byte (lane l at bit l).
    fn mask(self) -> u8;
    /// Lanes where `m` is set take `a`, others `b`.
    fn select(m: Self, a: Self, b: Self) -> Self;
    /// Lanes whose integer value (already rounded) has bit `bit` set, as a mask.
    fn int_bit(self, bit: i32) -> Self;
}

/// The portable form: plain arrays, which LLVM vectorises for the baseline target.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Portable([f32; 8]);

macro_rules! lanes {
    ($a:expr, |$x:ident| $e:expr) => {
        Portable(std::array::from_fn(|l| {
            let $x = $a.0[l];
            $e
        }))
    };
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {
        Portable(std::array::from_fn(|l| {
            let ($x, $y) = ($a.0[l], $b.0[l]);
            $e
        }))
    };
}

fn from_bool(b: bool) -> f32 {
    f32::from_bits(if b { u32::MAX } else { 0 })
}

impl F8 for Portable {
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Portable([v; 8])
    }
    #[inline(always)]
    fn from_array(v: [f32; 8]) -> Self {
        Portable(v)
    }
    #[inline(always)]
    fn to_array(self) -> [f32; 8] {
        self.0
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        lanes!(self, o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        lanes!(self, o, |a, b| a - b)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        lanes!(self, o, |a, b| a * b)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        self.mul(a).add(b)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        lanes!(self, o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        lanes!(self, o, |a, b| if a < b { a } else { b })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        lanes!(self, |a| a.abs())
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        lanes!(self, |a| a.sqrt())
    }
    #[inline(always)]
    fn round(self) -> Self {
        lanes!(self, |a| a.round_ties_even())
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        lanes!(self, o, |a, b| from_bool(a < b))
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        lanes!(self, o, |a, b| f32::from_bits(a.to_bits() & b.to_bits()))
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        lanes!(self, o, |a, b| f32::from_bits(a.to_bits() ^ b.to_bits()))
    }
    #[inline(always)]
    fn mask(self) -> u8 {
        let mut m = 0u8;
        for (l, v) in self.0.iter().enumerate() {
            m |= ((v.to_bits() >> 31) as u8) << l;
        }
        m
    }
    #[inline(always)]
    fn select(m: Self, a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|l| {
            if m.0[l].to_bits() >> 31 == 1 {
                a.0[l]
            } else {
                b.0[l]
            }
        }))
    }
    #[inline(always)]
    fn int_bit(self, bit: i32) -> Self {
        lanes!(self, |a| from_bool(((a as i32) >> bit) & 1 == 1))
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::F8;
    use std::arch::x86_64::*;

    /// AVX2 + FMA lanes. Only constructed inside functions compiled with those
    /// features, on a CPU that has them.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Avx2(__m256);

    // SAFETY (every method): the kernel that uses `Avx2` runs only after
    // `is_x86_feature_detected!("avx2")` and `("fma")`, and these inline into it.
    impl F8 for Avx2 {
        #[inline(always)]
        fn splat(v: f32) -> Self {
            unsafe { Avx2(_mm256_set1_ps(v)) }
        }
        #[inline(always)]
        fn from_array(v: [f32; 8]) -> Self {
            unsafe { Avx2(_mm256_loadu_ps(v.as_ptr())) }
        }
        #[inline(always)]
        fn to_array(self) -> [f32; 8] {
            let mut out = [0.0f32; 8];
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_add_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_sub_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_mul_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul_add(self, a: Self, b: Self) -> Self {
            unsafe { Avx2(_mm256_fmadd_ps(self.0, a.0, b.0)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_max_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_min_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { Avx2(_mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0)) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { Avx2(_mm256_sqrt_ps(self.0)) }
        }
        #[inline(always)]
        fn round(self) -> Self {
            unsafe {
                Avx2(_mm256_round_ps(
                    self.0,
                    _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC,
                ))
            }
        }
        #[inline(always)]
        fn lt(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_cmp_ps(self.0, o.0, _CMP_LT_OQ)) }
        }
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_and_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn xor(self, o: Self) -> Self {
            unsafe { Avx2(_mm256_xor_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn mask(self) -> u8 {
            unsafe { _mm256_movemask_ps(self.0) as u8 }
        }
        #[inline(always)]
        fn select(m: Self, a: Self, b: Self) -> Self {
            unsafe { Avx2(_mm256_blendv_ps(b.0, a.0, m.0)) }
        }
        #[inline(always)]
        fn int_bit(self, bit: i32) -> Self {
            unsafe {
                let i = _mm256_cvtps_epi32(self.0);
                let b = _mm256_and_si256(
                    _mm256_srlv_epi32(i, _mm256_set1_epi32(bit)),
                    _mm256_set1_epi32(1),
                );
                Avx2(_mm256_castsi256_ps(_mm256_cmpeq_epi32(
                    b,
                    _mm256_set1_epi32(1),
                )))
            }
        }
    }
}
