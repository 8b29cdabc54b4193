//! Robust statistics the estimates share.

/// The median of the finite values (sorted in place); None without any.
pub fn median(v: &mut Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// A location with its standard error: the median and 1.2533 · 1.4826 · MAD / √n (the
/// median's standard error for normal scatter).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub std_error: f64,
    /// Samples it rests on.
    pub samples: usize,
}

/// The median of `v` with its standard error; None without finite values.
pub fn robust(mut v: Vec<f64>) -> Option<Estimate> {
    let m = median(&mut v)?;
    let mut dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    let mad = median(&mut dev).unwrap_or(0.0);
    let n = v.len();
    Some(Estimate {
        value: m,
        std_error: 1.2533 * 1.4826 * mad / (n as f64).sqrt(),
        samples: n,
    })
}

/// The value at quantile `q` (0–1) of sorted `v`.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x.fract());
    if i + 1 < sorted.len() {
        sorted[i] * (1.0 - f) + sorted[i + 1] * f
    } else {
        sorted[i]
    }
}

/// Least squares y = a + Σ b_k x_k; the coefficients [a, b_1, …] or None when singular.
pub fn linear_fit(xs: &[Vec<f64>], y: &[f64]) -> Option<Vec<f64>> {
    let k = xs.first()?.len() + 1;
    let mut ata = vec![vec![0.0; k]; k];
    let mut aty = vec![0.0; k];
    for (x, &yv) in xs.iter().zip(y) {
        let row: Vec<f64> = std::iter::once(1.0).chain(x.iter().copied()).collect();
        for i in 0..k {
            aty[i] += row[i] * yv;
            for j in 0..k {
                ata[i][j] += row[i] * row[j];
            }
        }
    }
    solve(ata, aty)
}

/// Gaussian elimination with partial pivoting.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() < 1e-12 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// One bin of a quantity against another: the bin's range of `x`, its median `x` and the
/// median (with error) of `y`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bin {
    /// Lowest x in the bin.
    pub x_min: f64,
    /// Highest x in the bin.
    pub x_max: f64,
    /// Median x.
    pub x: f64,
    /// Median y with its standard error.
    pub y: Estimate,
}

/// `sorted` cut into up to `n` runs of equal counts, each of at least `min` items (none when
/// there are fewer than `min`): the bins of every curve the calibration reports.
pub fn equal_count_runs<T>(sorted: &[T], n: usize, min: usize) -> impl Iterator<Item = &[T]> {
    let (len, min) = (sorted.len(), min.max(1));
    let k = if len < min {
        0
    } else {
        n.min(len / min).max(1)
    };
    (0..k).map(move |b| &sorted[b * len / k..(b + 1) * len / k])
}

/// `(x, y)` pairs in up to `n` bins of equal counts (at least `min_count` each), by x.
pub fn bins(mut pairs: Vec<(f64, f64)>, n: usize, min_count: usize) -> Vec<Bin> {
    pairs.retain(|p| p.0.is_finite() && p.1.is_finite());
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    equal_count_runs(&pairs, n, min_count)
        .filter_map(|s| {
            let mut xs: Vec<f64> = s.iter().map(|p| p.0).collect();
            let x = median(&mut xs)?;
            Some(Bin {
                x_min: s.first()?.0,
                x_max: s.last()?.0,
                x,
                y: robust(s.iter().map(|p| p.1).collect())?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_fits_and_bins() {
        assert_eq!(median(&mut vec![3.0, 1.0, f64::NAN, 2.0]), Some(2.0));
        assert_eq!(median(&mut vec![]), None);
        // y = 1 + 2 x1 − 3 x2 exactly.
        let xs: Vec<Vec<f64>> = (0..20)
            .map(|i| vec![i as f64, (i * i % 7) as f64])
            .collect();
        let y: Vec<f64> = xs.iter().map(|x| 1.0 + 2.0 * x[0] - 3.0 * x[1]).collect();
        let c = linear_fit(&xs, &y).unwrap();
        for (a, b) in c.iter().zip([1.0, 2.0, -3.0]) {
            assert!((a - b).abs() < 1e-9, "{c:?}");
        }
        let b = bins(
            (0..100).map(|i| (i as f64, 2.0 * i as f64)).collect(),
            4,
            10,
        );
        assert_eq!(b.len(), 4);
        assert_eq!((b[0].x_min, b[0].x_max), (0.0, 24.0));
        assert!((b[0].y.value - 24.0).abs() < 1e-9);
        assert_eq!(quantile(&[0.0, 10.0], 0.25), 2.5);
    }
}
