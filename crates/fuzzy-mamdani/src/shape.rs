//! Membership functions ("terms" of a linguistic variable).

/// The shape of a term's membership function.
///
/// Piecewise-linear shapes ([`Shape::Falling`], [`Shape::Rising`], [`Shape::Triangle`],
/// [`Shape::Trapezoid`], [`Shape::Rectangle`], [`Shape::Points`]) are integrated exactly by the
/// engine; smooth shapes ([`Shape::Gaussian`], [`Shape::Bell`], [`Shape::Sigmoid`]) adaptively.
/// [`Shape::Singleton`] is for outputs defuzzified by [`crate::Defuzzifier::WeightedAverage`].
///
/// Membership at a vertical edge (a rectangle's side, a triangle with `a == b`) is the larger
/// of the two values, so a rectangle is 1 on its closed interval.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// 1 at and below `start`, 0 at and above `end`, linear between: the paper's Eqs. (5),
    /// (7), (9), `max(min(1, (end - x) / (end - start)), 0)`. Needs `start < end`.
    Falling {
        /// Last point of full membership.
        start: f64,
        /// First point of zero membership.
        end: f64,
    },
    /// 0 at and below `start`, 1 at and above `end`, linear between: the paper's Eqs. (6),
    /// (8), (10), `max(min((x - start) / (end - start), 1), 0)`. Needs `start < end`.
    Rising {
        /// Last point of zero membership.
        start: f64,
        /// First point of full membership.
        end: f64,
    },
    /// 0 outside `[a, c]`, 1 at `b`. Needs `a <= b <= c` and `a < c`.
    Triangle {
        /// Left foot.
        a: f64,
        /// Peak.
        b: f64,
        /// Right foot.
        c: f64,
    },
    /// 0 outside `[a, d]`, 1 on `[b, c]`. Needs `a <= b <= c <= d` and `a < d`.
    Trapezoid {
        /// Left foot.
        a: f64,
        /// Left shoulder.
        b: f64,
        /// Right shoulder.
        c: f64,
        /// Right foot.
        d: f64,
    },
    /// 1 on `[start, end]`, 0 elsewhere. Needs `start < end`.
    Rectangle {
        /// Left edge.
        start: f64,
        /// Right edge.
        end: f64,
    },
    /// Piecewise-linear through `(x, y)` points, constant beyond the first and last. Needs at
    /// least two points, non-decreasing `x` (an `x` repeated at most twice makes a vertical
    /// edge) and every `y` in `[0, 1]`.
    Points(Vec<(f64, f64)>),
    /// 1 at one point, 0 elsewhere; only meaningful with weighted-average defuzzification.
    Singleton(f64),
    /// `exp(-(x - mean)² / (2 sigma²))`. Needs `sigma > 0`.
    Gaussian {
        /// Centre.
        mean: f64,
        /// Standard deviation.
        sigma: f64,
    },
    /// Generalised bell `1 / (1 + |(x - center) / width|^(2 slope))`. Needs `width > 0`,
    /// `slope > 0`.
    Bell {
        /// Centre.
        center: f64,
        /// Half width at membership 0.5.
        width: f64,
        /// Steepness of the flanks.
        slope: f64,
    },
    /// `1 / (1 + exp(-slope (x - center)))`; rising for `slope > 0`, falling for `slope < 0`.
    /// Needs `slope != 0`.
    Sigmoid {
        /// Point of membership 0.5.
        center: f64,
        /// Steepness and direction.
        slope: f64,
    },
}

impl Shape {
    /// The shape's name as written in TOML definitions (`falling`, `gaussian`...).
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Falling { .. } => "falling",
            Shape::Rising { .. } => "rising",
            Shape::Triangle { .. } => "triangle",
            Shape::Trapezoid { .. } => "trapezoid",
            Shape::Rectangle { .. } => "rectangle",
            Shape::Points(_) => "points",
            Shape::Singleton(_) => "singleton",
            Shape::Gaussian { .. } => "gaussian",
            Shape::Bell { .. } => "bell",
            Shape::Sigmoid { .. } => "sigmoid",
        }
    }

    /// Checks the parameters; the message says which constraint fails and with which values.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |vals: &[f64]| -> Result<(), String> {
            match vals.iter().find(|v| !v.is_finite()) {
                Some(v) => Err(format!("parameters must be finite, found {v}")),
                None => Ok(()),
            }
        };
        match *self {
            Shape::Falling { start, end }
            | Shape::Rising { start, end }
            | Shape::Rectangle { start, end } => {
                finite(&[start, end])?;
                if start >= end {
                    return Err(format!("needs start < end, found start {start} >= end {end}"));
                }
            }
            Shape::Triangle { a, b, c } => {
                finite(&[a, b, c])?;
                if !(a <= b && b <= c && a < c) {
                    return Err(format!("needs a <= b <= c and a < c, found [{a}, {b}, {c}]"));
                }
            }
            Shape::Trapezoid { a, b, c, d } => {
                finite(&[a, b, c, d])?;
                if !(a <= b && b <= c && c <= d && a < d) {
                    return Err(format!(
                        "needs a <= b <= c <= d and a < d, found [{a}, {b}, {c}, {d}]"
                    ));
                }
            }
            Shape::Points(ref pts) => {
                if pts.len() < 2 {
                    return Err(format!("needs at least 2 points, found {}", pts.len()));
                }
                for (i, &(x, y)) in pts.iter().enumerate() {
                    finite(&[x, y]).map_err(|m| format!("point {i}: {m}"))?;
                    if !(0.0..=1.0).contains(&y) {
                        return Err(format!("point {i}: membership must be in [0, 1], found {y}"));
                    }
                }
                for i in 1..pts.len() {
                    if pts[i].0 < pts[i - 1].0 {
                        return Err(format!(
                            "x must not decrease: point {i} has x {} after {}",
                            pts[i].0,
                            pts[i - 1].0
                        ));
                    }
                    if i >= 2 && pts[i].0 == pts[i - 2].0 {
                        return Err(format!(
                            "x {} appears more than twice (points {}..={i})",
                            pts[i].0,
                            i - 2
                        ));
                    }
                }
                if pts[0].0 == pts[pts.len() - 1].0 {
                    return Err("points span no width: first and last x are equal".into());
                }
            }
            Shape::Singleton(x) => finite(&[x])?,
            Shape::Gaussian { mean, sigma } => {
                finite(&[mean, sigma])?;
                if sigma <= 0.0 {
                    return Err(format!("needs sigma > 0, found {sigma}"));
                }
            }
            Shape::Bell { center, width, slope } => {
                finite(&[center, width, slope])?;
                if width <= 0.0 {
                    return Err(format!("needs width > 0, found {width}"));
                }
                if slope <= 0.0 {
                    return Err(format!("needs slope > 0, found {slope}"));
                }
            }
            Shape::Sigmoid { center, slope } => {
                finite(&[center, slope])?;
                if slope == 0.0 {
                    return Err("needs slope != 0, found 0".into());
                }
            }
        }
        Ok(())
    }

    /// The membership degree of `x`, in `[0, 1]`. `x` must not be NaN (the engine checks).
    pub fn membership(&self, x: f64) -> f64 {
        match *self {
            Shape::Falling { start, end } => pl_membership(&[(start, 1.0), (end, 0.0)], x),
            Shape::Rising { start, end } => pl_membership(&[(start, 0.0), (end, 1.0)], x),
            Shape::Triangle { a, b, c } => pl_membership(&[(a, 0.0), (b, 1.0), (c, 0.0)], x),
            Shape::Trapezoid { a, b, c, d } => {
                pl_membership(&[(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)], x)
            }
            Shape::Rectangle { start, end } => f64::from(u8::from(start <= x && x <= end)),
            Shape::Points(ref p) => pl_membership(p, x),
            Shape::Singleton(s) => f64::from(u8::from(x == s)),
            Shape::Gaussian { mean, sigma } => gaussian(mean, sigma, x),
            Shape::Bell { center, width, slope } => bell(center, width, slope, x),
            Shape::Sigmoid { center, slope } => sigmoid(center, slope, x),
        }
    }

    /// The breakpoints of a piecewise-linear shape (constant extension beyond the ends), or
    /// `None` for the smooth shapes and the singleton.
    pub fn piecewise_linear(&self) -> Option<Vec<(f64, f64)>> {
        Some(match *self {
            Shape::Falling { start, end } => vec![(start, 1.0), (end, 0.0)],
            Shape::Rising { start, end } => vec![(start, 0.0), (end, 1.0)],
            Shape::Triangle { a, b, c } => vec![(a, 0.0), (b, 1.0), (c, 0.0)],
            Shape::Trapezoid { a, b, c, d } => vec![(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)],
            Shape::Rectangle { start, end } => {
                vec![(start, 0.0), (start, 1.0), (end, 1.0), (end, 0.0)]
            }
            Shape::Points(ref p) => p.clone(),
            _ => return None,
        })
    }
}

/// Membership of a piecewise-linear function through `pts` (validated: x non-decreasing).
/// At a vertical edge the larger value is taken.
pub(crate) fn pl_membership(pts: &[(f64, f64)], x: f64) -> f64 {
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if x < first.0 {
        return first.1;
    }
    if x > last.0 {
        return last.1;
    }
    let mut best = f64::NEG_INFINITY;
    for seg in pts.windows(2) {
        let ((x0, y0), (x1, y1)) = (seg[0], seg[1]);
        if x0 > x {
            break;
        }
        if x <= x1 {
            let y = if x1 == x0 {
                y0.max(y1)
            } else if x == x1 {
                y1
            } else {
                y0 + (y1 - y0) * (x - x0) / (x1 - x0)
            };
            best = best.max(y);
        }
    }
    best
}

pub(crate) fn gaussian(mean: f64, sigma: f64, x: f64) -> f64 {
    let z = (x - mean) / sigma;
    (-0.5 * z * z).exp()
}

pub(crate) fn bell(center: f64, width: f64, slope: f64, x: f64) -> f64 {
    let z = ((x - center) / width).abs();
    1.0 / (1.0 + z.powf(2.0 * slope))
}

pub(crate) fn sigmoid(center: f64, slope: f64, x: f64) -> f64 {
    1.0 / (1.0 + (-slope * (x - center)).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(shape: Shape, x: f64, expected: f64) {
        let got = shape.membership(x);
        // Tolerance: a few ulps of the values involved (all O(1)).
        assert!((got - expected).abs() < 1e-15, "{shape:?} at {x}: {got} != {expected}");
    }

    #[test]
    // Written as the paper writes them (max(min(...))), not as clamp.
    #[allow(clippy::manual_clamp)]
    fn paper_ramps_match_equations_5_and_6() {
        let (a, b) = (0.05, 0.25);
        for i in -10..=40 {
            let x = f64::from(i) * 0.01;
            check(Shape::Falling { start: a, end: b }, x, ((b - x) / (b - a)).min(1.0).max(0.0));
            check(Shape::Rising { start: a, end: b }, x, ((x - a) / (b - a)).min(1.0).max(0.0));
        }
    }

    #[test]
    fn vertical_edges_take_the_upper_value() {
        check(Shape::Rectangle { start: 1.0, end: 2.0 }, 1.0, 1.0);
        check(Shape::Rectangle { start: 1.0, end: 2.0 }, 2.0, 1.0);
        check(Shape::Rectangle { start: 1.0, end: 2.0 }, 2.0 + 1e-12, 0.0);
        check(Shape::Triangle { a: 0.0, b: 0.0, c: 1.0 }, 0.0, 1.0);
        check(Shape::Triangle { a: 0.0, b: 0.0, c: 1.0 }, -1e-12, 0.0);
    }

    #[test]
    fn smooth_shapes_at_known_points() {
        check(Shape::Gaussian { mean: 1.0, sigma: 2.0 }, 3.0, (-0.5f64).exp());
        check(Shape::Bell { center: 0.0, width: 2.0, slope: 3.0 }, 2.0, 0.5);
        check(Shape::Sigmoid { center: 1.0, slope: 4.0 }, 1.0, 0.5);
        check(Shape::Singleton(0.3), 0.3, 1.0);
        check(Shape::Singleton(0.3), 0.3000001, 0.0);
    }

    #[test]
    fn validation_names_the_constraint() {
        let bad = [
            Shape::Falling { start: 0.25, end: 0.05 },
            Shape::Triangle { a: 0.0, b: 2.0, c: 1.0 },
            Shape::Trapezoid { a: 0.0, b: 0.0, c: 0.0, d: 0.0 },
            Shape::Points(vec![(0.0, 0.0)]),
            Shape::Points(vec![(0.0, 0.0), (1.0, 1.5)]),
            Shape::Points(vec![(1.0, 0.0), (0.0, 1.0)]),
            Shape::Points(vec![(0.0, 0.0), (0.5, 1.0), (0.5, 0.0), (0.5, 1.0)]),
            Shape::Gaussian { mean: 0.0, sigma: 0.0 },
            Shape::Bell { center: 0.0, width: 1.0, slope: -1.0 },
            Shape::Sigmoid { center: 0.0, slope: 0.0 },
            Shape::Rising { start: f64::NAN, end: 1.0 },
        ];
        for s in bad {
            assert!(s.validate().is_err(), "{s:?} should be refused");
        }
        assert!(Shape::Triangle { a: 0.0, b: 0.0, c: 1.0 }.validate().is_ok());
    }
}
