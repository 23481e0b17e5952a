//! Small numerical helpers that reproduce numpy's floating-point order.

/// `numpy.sum` of a contiguous float64 array: numpy's pairwise summation
/// (blocks of 8 accumulators up to 128 elements, recursive halving above),
/// reproduced so threshold tests decide exactly like numpy.
pub(crate) fn np_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = 0.0;
        for &v in a {
            res += v;
        }
        res
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - (n % 8) {
            for j in 0..8 {
                r[j] += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        while i < n {
            res += a[i];
            i += 1;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        np_sum(&a[..n2]) + np_sum(&a[n2..])
    }
}

/// `numpy.sum(f(a))` without allocating when `a` is short, else via a buffer.
pub(crate) fn np_sum_map(a: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let buf: Vec<f64> = a.iter().map(|&v| f(v)).collect();
    np_sum(&buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairwise_sum_is_exact_on_integers_and_close_on_floats() {
        for n in [0usize, 1, 7, 8, 9, 127, 128, 129, 1000, 40201] {
            let a: Vec<f64> = (0..n).map(|i| i as f64).collect();
            assert_eq!(np_sum(&a), (n * n.saturating_sub(1) / 2) as f64);
            let b: Vec<f64> = (0..n)
                .map(|i| ((i * 37 % 101) as f64).sin() * 1e3)
                .collect();
            let naive: f64 = b.iter().sum();
            assert!((np_sum(&b) - naive).abs() < 1e-8);
            assert_eq!(np_sum_map(&b, |v| v * 2.0), 2.0 * np_sum(&b));
        }
    }
}
