//! Elementwise kernels of the update (Adam, bias and ReLU, the ReLU's mask, bias sums, Polyak
//! averaging, the thin heads' input gradient), compiled three times (AVX-512, AVX2, portable)
//! and chosen once at run time; and the thin heads' dot product, written for AVX-512 in the
//! portable loop's order.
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
    /// Adds `bias` to every row of `out` (`rows x bias.len()`), then the ReLU if `relu`: a
    /// layer's output after its GEMM, in one pass.
    pub(crate) fn bias_activation(out: &mut [f32], bias: &[f32], relu: bool) {
        for row in out.chunks_exact_mut(bias.len()) {
            if relu {
                for (o, b) in row.iter_mut().zip(bias) {
                    *o = (*o + b).max(0.0);
                }
            } else {
                for (o, b) in row.iter_mut().zip(bias) {
                    *o += b;
                }
            }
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

/// Lanes of the dot-product accumulators: one AVX-512 vector (two AVX2 vectors).
const LANES: usize = 16;

/// `sum(a[p] * b[p])` in a fixed order at every vector width: lane `l` sums the products at
/// `p = l, l + 16, ...`, the lanes are added pairwise (a tree), then the tail in order.
#[inline(always)]
pub(crate) fn dot_kernel(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let (a_body, a_tail) = a.split_at(a.len() - a.len() % LANES);
    let (b_body, b_tail) = b.split_at(a_body.len());
    for (x, y) in a_body.chunks_exact(LANES).zip(b_body.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        for l in 0..width {
            acc[l] += acc[l + width];
        }
    }
    let mut sum = acc[0];
    for (x, y) in a_tail.iter().zip(b_tail) {
        sum += x * y;
    }
    sum
}

/// [`dot_kernel`] on AVX-512: the same lanes, tree and tail, so the same bits.
///
/// # Safety
/// The CPU must have AVX-512F, and `b` must be at least as long as `a`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn dot_avx512(a: &[f32], b: &[f32]) -> f32 {
    use std::arch::x86_64::*;
    let body = a.len() - a.len() % LANES;
    let mut acc = _mm512_setzero_ps();
    let mut p = 0;
    while p < body {
        // SAFETY: `p + LANES <= body <= a.len() <= b.len()`.
        let (x, y) = unsafe {
            (
                _mm512_loadu_ps(a.as_ptr().add(p)),
                _mm512_loadu_ps(b.as_ptr().add(p)),
            )
        };
        acc = _mm512_add_ps(acc, _mm512_mul_ps(x, y));
        p += LANES;
    }
    // The tree: lanes l + 8, then l + 4, l + 2, l + 1.
    let lo = _mm512_castps512_ps256(acc);
    let hi = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(acc), 1));
    let s8 = _mm256_add_ps(lo, hi);
    let s4 = _mm_add_ps(_mm256_castps256_ps128(s8), _mm256_extractf128_ps(s8, 1));
    let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
    let s1 = _mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1));
    let mut sum = _mm_cvtss_f32(s1);
    for (x, y) in a[body..].iter().zip(&b[body..]) {
        sum += x * y;
    }
    sum
}

/// A thin layer's forward: `out[i, j] = bias[j] + dot(x[i, :], w[j, :])` for `x` of `rows x k`
/// and `w` of `bias.len() x k` (PyTorch's layout), row-major; [`dot_kernel`]'s order at every
/// vector width.
pub(crate) fn thin_forward(out: &mut [f32], x: &[f32], w: &[f32], bias: &[f32], k: usize) {
    let n = bias.len();
    assert!(w.len() >= n * k, "weights too short");
    let rows = |dot: &dyn Fn(&[f32], &[f32]) -> f32, out: &mut [f32]| {
        for (o, xr) in out.chunks_exact_mut(n).zip(x.chunks_exact(k)) {
            for (j, o) in o.iter_mut().enumerate() {
                *o = bias[j] + dot(xr, &w[j * k..(j + 1) * k]);
            }
        }
    };
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F; both rows passed have `k` elements.
        return rows(&|a, b| unsafe { dot_avx512(a, b) }, out);
    }
    rows(&dot_kernel, out)
}

dispatch! {
    /// A thin layer's input gradient: `dx[i, :] = sum over j of delta[i, j] w[j, cols]`, `j` in
    /// order, for `delta` of `rows x n` and `w` of `n x k` (`cols` a range of its columns; `dx`
    /// is `rows x cols.len()`).
    pub(crate) fn thin_input_gradient(
        dx: &mut [f32],
        delta: &[f32],
        w: &[f32],
        n: usize,
        k: usize,
        cols: std::ops::Range<usize>,
    ) {
        let width = cols.len();
        for (d, dr) in dx.chunks_exact_mut(width).zip(delta.chunks_exact(n)) {
            let w0 = &w[cols.clone()];
            for (d, w) in d.iter_mut().zip(w0) {
                *d = dr[0] * w;
            }
            for (j, &g) in dr.iter().enumerate().skip(1) {
                let wj = &w[j * k + cols.start..j * k + cols.end];
                for (d, w) in d.iter_mut().zip(wj) {
                    *d += g * w;
                }
            }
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
            for relu in [false, true] {
                let mut o1 = data(width * 5, 11);
                let mut o2 = o1.clone();
                bias_activation(&mut o1, &bias, relu);
                for row in o2.chunks_exact_mut(width) {
                    for (o, b) in row.iter_mut().zip(&bias) {
                        *o += b;
                        if relu {
                            *o = o.max(0.0);
                        }
                    }
                }
                assert_eq!(
                    o1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    o2.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                );
            }
        }
    }

    /// The thin-layer kernels: the dispatched copies give the portable bits, and the values are
    /// the products they name (within rounding), for widths around the lane count.
    #[test]
    fn thin_layer_kernels_match_the_portable_loop_and_the_product() {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (rows, k, n) in [
            (5usize, 1usize, 1usize),
            (7, 15, 4),
            (9, 16, 2),
            (3, 17, 1),
            (4, 130, 3),
        ] {
            let x = data(rows * k, 7);
            let w = data(n * k, 8);
            let bias = data(n, 9);
            let mut out = vec![0.0; rows * n];
            thin_forward(&mut out, &x, &w, &bias, k);
            let mut portable = vec![0.0; rows * n];
            for i in 0..rows {
                for j in 0..n {
                    portable[i * n + j] =
                        bias[j] + dot_kernel(&x[i * k..(i + 1) * k], &w[j * k..(j + 1) * k]);
                    let exact: f64 = bias[j] as f64
                        + (0..k)
                            .map(|p| x[i * k + p] as f64 * w[j * k + p] as f64)
                            .sum::<f64>();
                    assert!((out[i * n + j] as f64 - exact).abs() < 1e-4 * (1.0 + exact.abs()));
                }
            }
            assert_eq!(bits(&out), bits(&portable));

            let delta = data(rows * n, 10);
            for cols in [0..k, k / 2..k] {
                let width = cols.len();
                let mut dx = vec![7.0; rows * width];
                thin_input_gradient(&mut dx, &delta, &w, n, k, cols.clone());
                for i in 0..rows {
                    for (c, p) in cols.clone().enumerate() {
                        let mut want = delta[i * n] * w[p];
                        for j in 1..n {
                            want += delta[i * n + j] * w[j * k + p];
                        }
                        assert_eq!(dx[i * width + c].to_bits(), want.to_bits());
                    }
                }
            }
        }
    }
}
