//! Angles: wrapping and a fast `atan2` for the inner loops of region derivation.

use std::f64::consts::{FRAC_PI_2, PI};

/// Wraps an angle in radians to `(-π, π]`.
#[inline]
pub fn wrap(angle: f64) -> f64 {
    // Inputs are mostly differences of two wrapped angles: avoid the division of `%`.
    let mut a = if (-3.0 * PI..=3.0 * PI).contains(&angle) {
        angle
    } else {
        angle % (2.0 * PI)
    };
    while a <= -PI {
        a += 2.0 * PI;
    }
    while a > PI {
        a -= 2.0 * PI;
    }
    a
}

/// `atan2(y, x)` in radians, `(-π, π]`, with an absolute error below 2e-8 rad.
///
/// Region derivation evaluates it millions of times; the error is six orders of magnitude
/// below any angular tolerance a map uses, so relations are unaffected. `(0, 0)` gives 0.
#[inline]
pub fn fast_atan2(y: f64, x: f64) -> f64 {
    let ax = x.abs();
    let ay = y.abs();
    let (mx, mn) = if ax > ay { (ax, ay) } else { (ay, ax) };
    if mx == 0.0 {
        return 0.0;
    }
    let t = mn / mx;
    // atan on [0, 1] via one range reduction around tan(pi/8) and an odd polynomial.
    let r = atan_unit(t);
    let mut r = if ay > ax { FRAC_PI_2 - r } else { r };
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

#[inline]
fn atan_unit(t: f64) -> f64 {
    // Reduce to |u| <= tan(pi/8) with atan(t) = pi/4 + atan((t-1)/(t+1)) for t > tan(pi/8).
    const TAN_PI_8: f64 = 0.414_213_562_373_095_03;
    let (u, offset) = if t > TAN_PI_8 {
        ((t - 1.0) / (t + 1.0), std::f64::consts::FRAC_PI_4)
    } else {
        (t, 0.0)
    };
    let u2 = u * u;
    // Taylor series of atan up to u^17: |u| <= 0.4142 so the truncation error is < 2e-8.
    let p = 1.0
        + u2 * (-1.0 / 3.0
            + u2 * (1.0 / 5.0
                + u2 * (-1.0 / 7.0
                    + u2 * (1.0 / 9.0
                        + u2 * (-1.0 / 11.0
                            + u2 * (1.0 / 13.0 + u2 * (-1.0 / 15.0 + u2 * (1.0 / 17.0))))))));
    offset + u * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_matches_std_everywhere() {
        let mut worst: f64 = 0.0;
        for i in 0..20_000 {
            let a = i as f64 / 20_000.0 * 2.0 * PI - PI;
            for r in [1e-3, 1.0, 37.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-8, "worst error {worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }

    #[test]
    fn wrap_stays_in_half_open_interval() {
        assert_eq!(wrap(PI), PI);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-9);
        assert!((wrap(0.5) - 0.5).abs() < 1e-15);
    }
}
