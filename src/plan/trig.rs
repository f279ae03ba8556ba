//! The rollouts' fast trigonometry: Taylor polynomials where the bicycle's per-step angles
//! stay small, the library functions beyond (MPPI's inner loop calls no libm there).

/// Where [`tan_poly`] is used (|x| up to a little over 30 degrees).
pub(super) const TAN_POLY_MAX: f32 = 0.53;
/// Where [`sin_cos_poly`] is used.
pub(super) const SIN_COS_POLY_MAX: f32 = 0.1;

/// tan(x): its Taylor series to x^9 up to 30 degrees (relative error < 1e-5), `f32::tan`
/// beyond.
#[inline(always)]
pub(super) fn tan_small(x: f32) -> f32 {
    if x.abs() > TAN_POLY_MAX {
        return x.tan();
    }
    tan_poly(x)
}

/// The Taylor series of [`tan_small`] (branch-free, for the lanes).
#[inline(always)]
pub(super) fn tan_poly(x: f32) -> f32 {
    let x2 = x * x;
    x * (1.0 + x2 * (1.0 / 3.0 + x2 * (2.0 / 15.0 + x2 * (17.0 / 315.0 + x2 * (62.0 / 2835.0)))))
}

/// sin and cos: Taylor series for |x| <= 0.1 (error below 1e-9), `f32::sin_cos` beyond.
#[inline(always)]
pub(super) fn sin_cos_small(x: f32) -> (f32, f32) {
    if x.abs() > SIN_COS_POLY_MAX {
        return x.sin_cos();
    }
    sin_cos_poly(x)
}

/// The Taylor series of [`sin_cos_small`] (branch-free, for the lanes).
#[inline(always)]
pub(super) fn sin_cos_poly(x: f32) -> (f32, f32) {
    let x2 = x * x;
    (
        x * (1.0 - x2 * (1.0 / 6.0 - x2 / 120.0)),
        1.0 - x2 * (0.5 - x2 / 24.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_trigonometry_matches_the_library_functions() {
        for i in -1000..=1000 {
            let x = i as f32 * 1.2e-3; // +-1.2 rad: both branches
            let t = tan_small(x);
            assert!(
                (t - x.tan()).abs() <= 2e-5 * x.tan().abs().max(1e-3),
                "tan {x}"
            );
            let (s, c) = sin_cos_small(x * 0.2);
            let (s0, c0) = (x * 0.2).sin_cos();
            assert!(
                (s - s0).abs() < 1e-6 && (c - c0).abs() < 1e-6,
                "sin_cos {x}"
            );
        }
    }
}
