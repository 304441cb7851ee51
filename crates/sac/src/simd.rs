//! Elementwise kernels of the update (Adam, ReLU and its mask, bias sums, Polyak averaging),
//! compiled three times (AVX-512, AVX2, portable) and chosen once at run time.
//!
//! Each kernel is one plain loop; the wider copies only let the compiler use wider vectors for
//! the same operations. IEEE addition, multiplication, division and square root round exactly
//! whatever the vector width, and no multiply-add is fused (no fast-math), so every copy gives
//! the same bits as the portable one (tested below and in `tests/`).

/// Runs `$body` (an expression over the arguments) compiled for the best instruction set the
/// CPU has: `$name` becomes a safe function with that dispatch.
macro_rules! dispatch {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn kernel($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                unsafe fn avx512($($arg: $ty),*) $(-> $ret)? { kernel($($arg),*) }
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? { kernel($($arg),*) }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has AVX-512F.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2.
                    return unsafe { avx2($($arg),*) };
                }
            }
            kernel($($arg),*)
        }
    };
}

/// The Adam moments and step of one parameter vector (see [`crate::Adam::step`]); returns
/// whether a parameter became infinite or NaN.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn adam_kernel(
    params: &mut [f32],
    grads: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    beta1: f32,
    beta2: f32,
    eps: f32,
    step_size: f32,
    bc2_sqrt: f32,
) -> bool {
    let mut non_finite = false;
    for ((p, g), (m, v)) in params
        .iter_mut()
        .zip(grads)
        .zip(m.iter_mut().zip(v.iter_mut()))
    {
        *m = beta1 * *m + (1.0 - beta1) * g;
        *v = beta2 * *v + (1.0 - beta2) * g * g;
        let denom = v.sqrt() / bc2_sqrt + eps;
        *p -= step_size * *m / denom;
        // Exponent all ones: infinite or NaN.
        non_finite |= p.to_bits() & 0x7f80_0000 == 0x7f80_0000;
    }
    non_finite
}

dispatch! {
    /// [`adam_kernel`] at the CPU's widest vectors.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn adam(
        params: &mut [f32],
        grads: &[f32],
        m: &mut [f32],
        v: &mut [f32],
        beta1: f32,
        beta2: f32,
        eps: f32,
        step_size: f32,
        bc2_sqrt: f32,
    ) -> bool {
        adam_kernel(params, grads, m, v, beta1, beta2, eps, step_size, bc2_sqrt)
    }
}

dispatch! {
    /// Rows of `out` (`rows x bias.len()`) set to `bias`.
    pub(crate) fn fill_rows(out: &mut [f32], bias: &[f32]) {
        for row in out.chunks_exact_mut(bias.len()) {
            row.copy_from_slice(bias);
        }
    }
}

dispatch! {
    /// `x = max(x, 0)` elementwise.
    pub(crate) fn relu(x: &mut [f32]) {
        for v in x.iter_mut() {
            *v = v.max(0.0);
        }
    }
}

dispatch! {
    /// Through a ReLU: `d = 0` where the activation `a <= 0`, as a select (no branch).
    pub(crate) fn relu_mask(d: &mut [f32], a: &[f32]) {
        for (d, a) in d.iter_mut().zip(a) {
            *d = if *a <= 0.0 { 0.0 } else { *d };
        }
    }
}

dispatch! {
    /// `gb = sum over rows of delta` (`delta` is `rows x gb.len()`), rows added in order.
    pub(crate) fn bias_grad(gb: &mut [f32], delta: &[f32]) {
        gb.fill(0.0);
        for row in delta.chunks_exact(gb.len()) {
            for (b, d) in gb.iter_mut().zip(row) {
                *b += d;
            }
        }
    }
}

dispatch! {
    /// `t = tau * s + (1 - tau) * t` elementwise.
    pub(crate) fn polyak(t: &mut [f32], s: &[f32], tau: f32) {
        for (t, s) in t.iter_mut().zip(s) {
            *t = tau * s + (1.0 - tau) * *t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u32) -> Vec<f32> {
        (0..n)
            .map(|i| {
                let x = ((i as u32).wrapping_mul(2_654_435_761) ^ seed) as f32 / u32::MAX as f32;
                (x - 0.5) * 4.0
            })
            .collect()
    }

    /// Every dispatched kernel gives the bits of the portable loop, on lengths that are not a
    /// multiple of any vector width, with zeros, negative zeros and subnormals in the data.
    #[test]
    fn dispatched_kernels_match_the_portable_loop_bit_for_bit() {
        for n in [1usize, 7, 64, 1000, 4099] {
            let mut a = data(n, 1);
            a[0] = 0.0;
            if n > 2 {
                a[1] = -0.0;
                a[2] = 1e-40;
            }
            let b = data(n, 2);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();

            let (mut p1, mut m1, mut v1) = (
                a.clone(),
                data(n, 3),
                data(n, 4).iter().map(|x| x.abs()).collect::<Vec<_>>(),
            );
            let (mut p2, mut m2, mut v2) = (p1.clone(), m1.clone(), v1.clone());
            let f1 = adam(&mut p1, &b, &mut m1, &mut v1, 0.9, 0.999, 1e-8, 3e-4, 0.03);
            let f2 = adam_kernel(&mut p2, &b, &mut m2, &mut v2, 0.9, 0.999, 1e-8, 3e-4, 0.03);
            assert_eq!(
                (bits(&p1), bits(&m1), bits(&v1), f1),
                (bits(&p2), bits(&m2), bits(&v2), f2)
            );

            let (mut r1, mut r2) = (a.clone(), a.clone());
            relu(&mut r1);
            for v in r2.iter_mut() {
                *v = v.max(0.0);
            }
            assert_eq!(bits(&r1), bits(&r2));

            let (mut d1, mut d2) = (b.clone(), b.clone());
            relu_mask(&mut d1, &a);
            for (d, x) in d2.iter_mut().zip(&a) {
                if *x <= 0.0 {
                    *d = 0.0;
                }
            }
            assert_eq!(bits(&d1), bits(&d2));

            let (mut t1, mut t2) = (a.clone(), a.clone());
            polyak(&mut t1, &b, 0.005);
            for (t, s) in t2.iter_mut().zip(&b) {
                *t = 0.005 * s + (1.0 - 0.005) * *t;
            }
            assert_eq!(bits(&t1), bits(&t2));
        }
        for width in [1usize, 3, 16, 257] {
            let delta = data(width * 33, 5);
            let mut g1 = vec![1.0; width];
            bias_grad(&mut g1, &delta);
            let mut g2 = vec![0.0f32; width];
            for row in delta.chunks_exact(width) {
                for (b, d) in g2.iter_mut().zip(row) {
                    *b += d;
                }
            }
            assert_eq!(
                g1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                g2.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            let bias = data(width, 6);
            let mut out = vec![0.0; width * 5];
            fill_rows(&mut out, &bias);
            assert!(out.chunks_exact(width).all(|r| r == &bias[..]));
        }
    }
}
