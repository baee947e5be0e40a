//! Run-time dispatch to code compiled for AVX: one macro instead of the same three items
//! written at every vectorized kernel.
//!
//! The kernels are written once, as `#[inline(always)]` functions over f64 slices or
//! [`crate::math::batch::Batch`] lanes. [`avx_dispatch!`] defines the public entry, which calls the
//! kernel inside a function compiled with AVX enabled when the processor has it (detected at
//! run time) and as compiled otherwise. The kernel is inlined into both, so either path does
//! the same IEEE operations lane by lane (Rust does not contract to fused multiply-adds):
//! the same bits, four f64 lanes a register with AVX instead of two.

/// `avx_dispatch! { /// docs
/// pub fn name(a: A, b: B) -> R { kernel(a, b) } }` defines `name`, which evaluates the body
/// compiled for AVX when the processor has it and as compiled otherwise. The body should be
/// one call of an `#[inline(always)]` kernel, so that the whole kernel is compiled for AVX.
/// Free functions only: a nested function cannot take the caller's `self`.
macro_rules! avx_dispatch {
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$attr])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx")]
                fn avx($($arg: $ty),*) $(-> $ret)? $body
                if std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the processor has AVX (checked just above).
                    return unsafe { avx($($arg),*) };
                }
            }
            $body
        }
    };
}
pub(crate) use avx_dispatch;

#[cfg(test)]
mod tests {
    avx_dispatch! {
        /// A kernel whose result depends on the order of its operations.
        fn ordered_sum(xs: &[f64]) -> f64 {
            xs.iter().fold(0.0, |s, x| s + x)
        }
    }

    #[test]
    fn the_dispatched_kernel_computes_what_the_plain_loop_does() {
        let xs = [1e16, 1.0, -1e16, 1.0];
        // Left to right: 1e16 + 1 rounds back to 1e16, so the sum is 1, not 2.
        assert_eq!(ordered_sum(&xs), 1.0);
        assert_eq!(ordered_sum(&[]), 0.0);
    }
}
