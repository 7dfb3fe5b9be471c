//! Which vector instructions the hot loops may use, detected once at run time.
//!
//! The force pass and the integration are compiled twice on x86-64: for the baseline (SSE2)
//! and for AVX2. Both do the same IEEE operations in the same order (Rust never fuses
//! `a * b + c` on its own), so they agree to the bit; AVX2's three-operand forms only drop most
//! register copies (13 % fewer instructions per step on a settled bed).
//! `BALLAST_SIMD=baseline` in the environment, or [`set_baseline_only`], forces the baseline.

use std::sync::atomic::{AtomicU8, Ordering};

const UNDECIDED: u8 = 0;
const BASELINE: u8 = 1;
const AVX2: u8 = 2;
static LEVEL: AtomicU8 = AtomicU8::new(UNDECIDED);

/// True when the AVX2 copies run: the processor has AVX2 and the baseline is not forced.
#[inline]
pub fn has_avx2() -> bool {
    match LEVEL.load(Ordering::Relaxed) {
        UNDECIDED => {
            let forced = std::env::var("BALLAST_SIMD").is_ok_and(|v| v == "baseline");
            let level = if !forced && avx2_available() { AVX2 } else { BASELINE };
            LEVEL.store(level, Ordering::Relaxed);
            level == AVX2
        }
        level => level == AVX2,
    }
}

/// Whether the processor has AVX2.
pub fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Run the baseline copies only (`true`), or the best the processor has (`false`).
pub fn set_baseline_only(on: bool) {
    LEVEL.store(if !on && avx2_available() { AVX2 } else { BASELINE }, Ordering::Relaxed);
}

/// Defines a function whose body is compiled twice on x86-64, for the baseline and for AVX2,
/// and runs the AVX2 copy where [`has_avx2`] says so. Write the function as usual inside the
/// macro (plain `name: Type` parameters, at most one generic parameter with one bound).
macro_rules! avx2_twin {
    (
        $(#[$meta:meta])*
        fn $name:ident $(<$g:ident: $bound:path>)? ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $body:block
    ) => {
        $(#[$meta])*
        fn $name $(<$g: $bound>)? ($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                fn avx2 $(<$g: $bound>)? ($($arg: $ty),*) -> $ret $body
                if $crate::core::simd::has_avx2() {
                    // SAFETY: the processor has AVX2 (checked just above).
                    return unsafe { avx2 $(::<$g>)? ($($arg),*) };
                }
            }
            $body
        }
    };
}
pub(crate) use avx2_twin;
