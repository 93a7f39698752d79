//! Chi-square distribution functions for gates and consistency bounds.
//!
//! [`chi_square_quantile`] gives the Mahalanobis gate for any confidence and the two-sided
//! bounds of an averaged NEES/NIS: if `N` independent χ²(k) values are averaged, the mean's
//! 95 % interval is `[q(0.025, N·k), q(0.975, N·k)] / N`.

use crate::EkfError;

/// Lanczos approximation parameters (g = 7, 9 terms; relative error below 1e-15).
const LANCZOS_G: f64 = 7.0;
const LANCZOS_COEFFICIENTS: [f64; 9] = [
    0.999_999_999_999_809_9,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_1,
    -176.615_029_162_140_6,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_572e-6,
    1.505_632_735_149_311_6e-7,
];
/// Convergence threshold of the incomplete-gamma series and continued fraction.
const GAMMA_EPSILON: f64 = 1e-16;
/// Iteration cap of the incomplete-gamma series and continued fraction; both converge in
/// O(sqrt(a)) terms, so this covers any dof below ~10^8.
const GAMMA_MAX_ITERATIONS: usize = 100_000;
/// Relative step at which the quantile's Newton/bisection search stops.
const QUANTILE_RELATIVE_TOLERANCE: f64 = 1e-14;
const QUANTILE_MAX_ITERATIONS: usize = 400;

/// ln Γ(x) for x > 0.
fn ln_gamma(x: f64) -> f64 {
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = LANCZOS_COEFFICIENTS[0];
    let t = x + LANCZOS_G + 0.5;
    for (i, c) in LANCZOS_COEFFICIENTS.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma P(a, x), a > 0, x ≥ 0 (Numerical Recipes §6.2).
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefix = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // Series: P = e^{-x} x^a / Γ(a+1) Σ x^n / ((a+1)…(a+n)).
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..GAMMA_MAX_ITERATIONS {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * GAMMA_EPSILON {
                break;
            }
        }
        (sum.ln() + log_prefix).exp()
    } else {
        // Continued fraction for Q = 1 − P (modified Lentz).
        let tiny = f64::MIN_POSITIVE / GAMMA_EPSILON;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..GAMMA_MAX_ITERATIONS {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < GAMMA_EPSILON {
                break;
            }
        }
        1.0 - (log_prefix + h.ln()).exp()
    }
}

fn check_dof(function: &'static str, dof: f64) -> Result<(), EkfError> {
    if dof.is_finite() && dof > 0.0 {
        Ok(())
    } else {
        Err(EkfError::InvalidArgument {
            function,
            reason: format!("dof must be finite and > 0, found {dof}"),
        })
    }
}

/// The chi-square cumulative distribution function with `dof` degrees of freedom at `x`.
pub fn chi_square_cdf(x: f64, dof: f64) -> Result<f64, EkfError> {
    check_dof("chi_square_cdf", dof)?;
    if x.is_nan() {
        return Err(EkfError::InvalidArgument {
            function: "chi_square_cdf",
            reason: "x is NaN".into(),
        });
    }
    if x == f64::INFINITY {
        return Ok(1.0);
    }
    Ok(gamma_p(0.5 * dof, 0.5 * x.max(0.0)))
}

/// The chi-square quantile: the `x` with `P(χ²(dof) ≤ x) = p`, for `p` in (0, 1).
///
/// Bracketing Newton iteration on [`chi_square_cdf`] (bisection whenever a Newton step leaves
/// the bracket), to a relative 1e-14.
pub fn chi_square_quantile(p: f64, dof: f64) -> Result<f64, EkfError> {
    const NAME: &str = "chi_square_quantile";
    check_dof(NAME, dof)?;
    if !(p > 0.0 && p < 1.0) {
        return Err(EkfError::InvalidArgument {
            function: NAME,
            reason: format!("p must lie in (0, 1), found {p}"),
        });
    }
    let a = 0.5 * dof;
    let ln_norm = ln_gamma(a) + a * 2f64.ln();
    let (mut lo, mut hi) = (0.0_f64, dof.max(1.0));
    while gamma_p(a, 0.5 * hi) < p {
        lo = hi;
        hi *= 2.0;
    }
    let mut x = 0.5 * (lo + hi);
    for _ in 0..QUANTILE_MAX_ITERATIONS {
        let f = gamma_p(a, 0.5 * x) - p;
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        // pdf of χ²(k): x^{k/2−1} e^{−x/2} / (2^{k/2} Γ(k/2)).
        let pdf = ((a - 1.0) * x.ln() - 0.5 * x - ln_norm).exp();
        let newton = x - f / pdf;
        let next =
            if newton.is_finite() && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - x).abs() <= QUANTILE_RELATIVE_TOLERANCE * x.abs()
            || hi - lo <= QUANTILE_RELATIVE_TOLERANCE * hi
        {
            return Ok(next);
        }
        x = next;
    }
    Ok(x)
}

/// The two-sided `confidence` interval of the mean of `count` independent χ²(`dof`) values:
/// `[q((1−c)/2, count·dof), q((1+c)/2, count·dof)] / count`.
pub fn mean_chi_square_bounds(
    confidence: f64,
    dof: f64,
    count: usize,
) -> Result<(f64, f64), EkfError> {
    if !(confidence > 0.0 && confidence < 1.0) || count == 0 {
        return Err(EkfError::InvalidArgument {
            function: "mean_chi_square_bounds",
            reason: format!(
                "confidence must lie in (0, 1) and count be > 0, found {confidence} and {count}"
            ),
        });
    }
    let total = dof * count as f64;
    let tail = 0.5 * (1.0 - confidence);
    Ok((
        chi_square_quantile(tail, total)? / count as f64,
        chi_square_quantile(1.0 - tail, total)? / count as f64,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tabulated quantiles (NIST/SEMATECH e-Handbook Table 1.4.2.8.7 and Abramowitz & Stegun
    /// Table 26.8), printed to three decimals: the tolerance is half a unit of the last place.
    const TABLE_TOLERANCE: f64 = 5e-4;

    fn check(p: f64, dof: f64, expected: f64) {
        let q = chi_square_quantile(p, dof).unwrap();
        assert!((q - expected).abs() <= TABLE_TOLERANCE, "q({p}, {dof}) = {q}, table {expected}");
    }

    #[test]
    fn quantile_matches_tables() {
        check(0.95, 1.0, 3.841);
        check(0.975, 1.0, 5.024);
        check(0.95, 2.0, 5.991);
        check(0.025, 3.0, 0.216);
        check(0.975, 3.0, 9.348);
        check(0.99, 10.0, 23.209);
        check(0.01, 10.0, 2.558);
        check(0.025, 100.0, 74.222);
        check(0.975, 100.0, 129.561);
        check(0.05, 100.0, 77.929);
        check(0.95, 100.0, 124.342);
    }

    #[test]
    fn two_dof_matches_closed_form() {
        // χ²(2) is exponential with mean 2: q(p) = −2 ln(1 − p). The closed form is exact, so
        // the only error is the 1e-14 search tolerance plus rounding in the gamma functions.
        for p in [1e-6, 0.01, 0.025, 0.3, 0.5, 0.95, 0.975, 0.999_999] {
            let q = chi_square_quantile(p, 2.0).unwrap();
            let exact = -2.0 * (1.0 - p).ln();
            assert!((q - exact).abs() <= 1e-10 * exact.max(1.0), "p {p}: {q} vs {exact}");
        }
    }

    #[test]
    fn nees_bounds_of_the_issue() {
        // The issue quotes [2.36, 3.72] for 3 dof averaged over 50 runs (two decimals).
        let (lo, hi) = mean_chi_square_bounds(0.95, 3.0, 50).unwrap();
        assert!((lo - 2.36).abs() < 0.005 && (hi - 3.72).abs() < 0.005, "{lo} {hi}");
    }

    #[test]
    fn cdf_inverts_quantile() {
        for dof in [0.5, 1.0, 3.0, 17.0, 300.0, 5000.0] {
            for p in [0.001, 0.2, 0.7, 0.999] {
                let q = chi_square_quantile(p, dof).unwrap();
                // Both functions are accurate to ~1e-14; the cdf's slope is ≤ 1 per unit of p here.
                assert!((chi_square_cdf(q, dof).unwrap() - p).abs() < 1e-10, "dof {dof} p {p}");
            }
        }
    }

    #[test]
    fn rejects_bad_arguments() {
        assert!(chi_square_quantile(0.0, 2.0).is_err());
        assert!(chi_square_quantile(1.0, 2.0).is_err());
        assert!(chi_square_quantile(f64::NAN, 2.0).is_err());
        assert!(chi_square_quantile(0.5, 0.0).is_err());
        assert!(chi_square_quantile(0.5, f64::INFINITY).is_err());
        assert!(chi_square_cdf(f64::NAN, 2.0).is_err());
        assert!(mean_chi_square_bounds(0.95, 2.0, 0).is_err());
    }
}
