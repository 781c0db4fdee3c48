//! Small dense systems: Gaussian elimination with partial pivoting (Golub
//! and Van Loan, *Matrix Computations*, algorithm 3.4.1), for the contact
//! Newton's per-vehicle Jacobian and a vehicle's static settling (a few to
//! a few tens of unknowns), with a check that no pivot vanishes.

/// A system whose matrix is singular to working precision.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "the {n}x{n} system is singular to working precision: pivot {pivot:e} at column {column}, against {scale:e} the largest entry"
)]
pub struct Singular {
    pub n: usize,
    pub column: usize,
    pub pivot: f64,
    pub scale: f64,
}

/// A pivot this small against the matrix's largest entry is taken as zero:
/// elimination would then amplify rounding by more than `1 / PIVOT_FLOOR`
/// (`n` times the unit roundoff, Golub and Van Loan section 3.3).
fn pivot_floor(n: usize) -> f64 {
    n as f64 * f64::EPSILON
}

/// Solve the dense `n x n` system `a x = b` in place (row-major `a`); `b`
/// becomes `x`. Fails without touching `b`'s meaning if a pivot is below
/// [`pivot_floor`] of the largest entry (or the matrix is not finite).
pub fn solve(a: &mut [f64], b: &mut [f64], n: usize) -> Result<(), Singular> {
    let scale = a[..n * n].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        if p != k {
            for c in 0..n {
                a.swap(k * n + c, p * n + c);
            }
            b.swap(k, p);
        }
        let pivot = a[k * n + k];
        let regular = pivot.abs() > pivot_floor(n) * scale && scale.is_finite();
        if !regular {
            return Err(Singular {
                n,
                column: k,
                pivot,
                scale,
            });
        }
        for i in k + 1..n {
            let f = a[i * n + k] / pivot;
            for c in k..n {
                a[i * n + c] -= f * a[k * n + c];
            }
            b[i] -= f * b[k];
        }
    }
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|c| a[k * n + c] * b[c]).sum();
        b[k] = (b[k] - s) / a[k * n + k];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pivoting_system_is_solved_exactly() {
        // the first pivot is zero: partial pivoting swaps rows
        let mut a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 2.0, 0.0, 1.0];
        let x = [1.0, -2.0, 3.0];
        let mut b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum())
            .collect();
        solve(&mut a, &mut b, 3).unwrap();
        for (got, want) in b.iter().zip(x) {
            assert!((got - want).abs() < 1e-14, "{got} against {want}");
        }
    }

    #[test]
    fn a_singular_system_is_refused_with_its_column() {
        let mut a = vec![1.0, 2.0, 2.0, 4.0];
        let e = solve(&mut a, &mut [1.0, 2.0], 2).unwrap_err();
        assert_eq!((e.n, e.column), (2, 1));
        let mut a = vec![f64::NAN, 0.0, 0.0, 1.0];
        assert!(solve(&mut a, &mut [1.0, 1.0], 2).is_err());
    }

    #[test]
    fn a_badly_scaled_but_regular_system_passes() {
        // a stiffness of 1e9 beside one of 1: conditioning 1e9, well inside
        let mut a = vec![1e9, 0.0, 0.0, 1.0];
        let mut b = vec![2e9, 3.0];
        solve(&mut a, &mut b, 2).unwrap();
        assert_eq!(b, vec![2.0, 3.0]);
    }
}
