//! Aggregated output sets and their defuzzification.
//!
//! Exact path: when every active term is piecewise linear, implication is min or product and
//! aggregation is max or sum, the aggregated set is piecewise linear. Its breakpoints are the
//! range ends, the terms' breakpoints, each term's crossings of its clip level (min
//! implication) and, on each interval between those, the crossings of the upper envelope
//! (max aggregation), found by walking the envelope. Area and first moment of each linear piece
//! are integrated in closed form (`h (y0 + y1) / 2`, `h (x0 (2 y0 + y1) + x1 (y0 + 2 y1)) / 6`),
//! so centroid, bisector and maxima carry only rounding error.
//!
//! General path (smooth terms or probabilistic-sum aggregation): the same breakpoints, plus
//! each smooth term's peak and analytic clip crossings, split the range; each interval is
//! integrated by adaptive Gauss–Kronrod (7/15 points) to a relative tolerance.
//!
//! Midpoint path: fuzzylite's sampling, for comparisons.

use crate::ops::{Aggregation, Defuzzifier, Implication};
use crate::shape::{Shape, bell, gaussian, pl_membership, sigmoid};

/// A term prepared for evaluation (no allocation when evaluated).
#[derive(Debug, Clone)]
pub(crate) enum TermC {
    Pl(Box<[(f64, f64)]>),
    Singleton(f64),
    Gaussian { mean: f64, sigma: f64 },
    Bell { center: f64, width: f64, slope: f64 },
    Sigmoid { center: f64, slope: f64 },
}

impl TermC {
    pub fn new(shape: &Shape) -> Self {
        if let Some(pts) = shape.piecewise_linear() {
            return TermC::Pl(pts.into_boxed_slice());
        }
        match *shape {
            Shape::Singleton(x) => TermC::Singleton(x),
            Shape::Gaussian { mean, sigma } => TermC::Gaussian { mean, sigma },
            Shape::Bell { center, width, slope } => TermC::Bell { center, width, slope },
            Shape::Sigmoid { center, slope } => TermC::Sigmoid { center, slope },
            // piecewise_linear() covered every other shape
            _ => TermC::Singleton(f64::NAN),
        }
    }

    #[inline]
    pub fn mu(&self, x: f64) -> f64 {
        match *self {
            TermC::Pl(ref p) => pl_membership(p, x),
            TermC::Singleton(s) => f64::from(u8::from(x == s)),
            TermC::Gaussian { mean, sigma } => gaussian(mean, sigma, x),
            TermC::Bell { center, width, slope } => bell(center, width, slope, x),
            TermC::Sigmoid { center, slope } => sigmoid(center, slope, x),
        }
    }

    pub fn is_pl(&self) -> bool {
        matches!(self, TermC::Pl(_))
    }

    /// Upper bound on the breakpoints this term adds to the candidate list.
    pub fn max_candidates(&self) -> usize {
        match self {
            TermC::Pl(p) => 2 * p.len(),
            TermC::Gaussian { .. } | TermC::Bell { .. } => 3,
            TermC::Sigmoid { .. } => 1,
            TermC::Singleton(_) => 0,
        }
    }
}

/// One output's aggregated set, as seen by the defuzzifiers.
pub(crate) struct Set<'a> {
    pub lo: f64,
    pub hi: f64,
    pub terms: &'a [TermC],
    /// (term index, activation level > 0) of every consequent that fired.
    pub active: &'a [(usize, f64)],
    pub implication: Implication,
    pub aggregation: Aggregation,
}

impl Set<'_> {
    fn active(&self) -> impl Iterator<Item = (&TermC, f64)> + '_ {
        self.active.iter().map(|&(t, w)| (&self.terms[t], w))
    }

    /// The aggregated membership at `x`.
    #[inline]
    pub fn mu(&self, x: f64) -> f64 {
        let mut acc = 0.0;
        for (term, w) in self.active() {
            acc = self.aggregation.apply(acc, self.implication.apply(w, term.mu(x)));
        }
        acc
    }

    /// Whether the exact piecewise-linear path applies.
    pub fn is_exact(&self) -> bool {
        self.aggregation != Aggregation::ProbabilisticSum && self.active().all(|(t, _)| t.is_pl())
    }

    /// Fills `cand` with the sorted, deduplicated breakpoints inside `[lo, hi]`. Never grows
    /// `cand` beyond the capacity the engine reserved.
    pub fn candidates(&self, cand: &mut Vec<f64>) {
        let (lo, hi) = (self.lo, self.hi);
        cand.clear();
        cand.push(lo);
        cand.push(hi);
        let mut add = |x: f64| {
            if lo < x && x < hi {
                cand.push(x);
            }
        };
        let clip = self.implication == Implication::Min;
        for (term, w) in self.active() {
            match *term {
                TermC::Pl(ref p) => {
                    for &(x, _) in p.iter() {
                        add(x);
                    }
                    if clip {
                        for s in p.windows(2) {
                            let (d0, d1) = (s[0].1 - w, s[1].1 - w);
                            if d0 * d1 < 0.0 {
                                add(s[0].0 + (s[1].0 - s[0].0) * d0 / (d0 - d1));
                            }
                        }
                    }
                }
                TermC::Gaussian { mean, sigma } => {
                    add(mean);
                    if clip && w < 1.0 {
                        let d = sigma * (-2.0 * w.ln()).sqrt();
                        add(mean - d);
                        add(mean + d);
                    }
                }
                TermC::Bell { center, width, slope } => {
                    add(center);
                    if clip && w < 1.0 {
                        let d = width * (1.0 / w - 1.0).powf(0.5 / slope);
                        add(center - d);
                        add(center + d);
                    }
                }
                TermC::Sigmoid { center, slope } => {
                    if clip && w < 1.0 {
                        add(center - (1.0 / w - 1.0).ln() / slope);
                    }
                }
                TermC::Singleton(_) => {}
            }
        }
        sort_small(cand);
        cand.dedup();
    }

    /// Calls `emit(x0, y0, x1, y1)` for each linear piece of the (piecewise-linear) set, left
    /// to right. `cand` must come from [`Set::candidates`].
    pub fn pieces(
        &self,
        cand: &[f64],
        lines: &mut [(f64, f64)],
        mut emit: impl FnMut(f64, f64, f64, f64),
    ) {
        let n_active = self.active.len();
        let Some(lines) = lines.get_mut(..n_active) else { return };
        for iv in cand.windows(2) {
            let (x0, x1) = (iv[0], iv[1]);
            if x1 <= x0 {
                continue;
            }
            let mid = 0.5 * (x0 + x1);
            // Each active term is linear on (x0, x1): its values at the two ends.
            for (slot, (term, w)) in lines.iter_mut().zip(self.active()) {
                let TermC::Pl(ref p) = *term else {
                    *slot = (0.0, 0.0);
                    continue;
                };
                let (a, b) = pl_line_ends(p, mid, x0, x1);
                *slot = match self.implication {
                    Implication::Product => (w * a, w * b),
                    Implication::Min => {
                        if 0.5 * (a + b) < w {
                            (a.min(w), b.min(w))
                        } else {
                            (w, w)
                        }
                    }
                };
            }
            let get = |k: usize| lines[k];
            match self.aggregation {
                Aggregation::Sum | Aggregation::ProbabilisticSum => {
                    let (mut a, mut b) = (0.0, 0.0);
                    for k in 0..n_active {
                        let (ta, tb) = get(k);
                        a += ta;
                        b += tb;
                    }
                    emit(x0, a, x1, b);
                }
                Aggregation::Max => {
                    // Walk the upper envelope of the lines over t in [0, 1]: start on the
                    // highest line at t = 0 (the steeper one on ties), then repeatedly jump to
                    // the first steeper line that overtakes it. Slopes only increase, so this
                    // ends after at most n_active pieces.
                    let h = x1 - x0;
                    let mut cur: Option<(f64, f64)> = None;
                    for k in 0..n_active {
                        let (a, b) = get(k);
                        let better = match cur {
                            None => true,
                            Some((ca, cb)) => a > ca || (a == ca && b - a > cb - ca),
                        };
                        if better {
                            cur = Some((a, b));
                        }
                    }
                    let Some((mut ca, mut cb)) = cur else {
                        emit(x0, 0.0, x1, 0.0);
                        continue;
                    };
                    let mut t = 0.0;
                    loop {
                        let cs = cb - ca;
                        let mut next: Option<(f64, f64, f64)> = None;
                        for k in 0..n_active {
                            let (a, b) = get(k);
                            let s = b - a;
                            if s > cs {
                                let tj = (ca - a) / (s - cs);
                                if tj > t && tj < 1.0 {
                                    let take = match next {
                                        None => true,
                                        Some((nt, na, nb)) => tj < nt || (tj == nt && s > nb - na),
                                    };
                                    if take {
                                        next = Some((tj, a, b));
                                    }
                                }
                            }
                        }
                        let t_end = next.map_or(1.0, |n| n.0);
                        emit(
                            x0 + t * h,
                            ca + cs * t,
                            if t_end >= 1.0 { x1 } else { x0 + t_end * h },
                            ca + cs * t_end,
                        );
                        match next {
                            Some((nt, na, nb)) => {
                                t = nt;
                                ca = na;
                                cb = nb;
                            }
                            None => break,
                        }
                    }
                }
            }
        }
    }

    /// Defuzzifies on the exact piecewise-linear path; `None` when the set is empty (no rule
    /// fired, or the active terms have no area in the range).
    pub fn exact(
        &self,
        d: Defuzzifier,
        cand: &mut Vec<f64>,
        lines: &mut [(f64, f64)],
    ) -> Option<f64> {
        self.candidates(cand);
        let cand = &cand[..];
        match d {
            Defuzzifier::Centroid => {
                let (mut area, mut moment) = (0.0, 0.0);
                self.pieces(cand, lines, |x0, y0, x1, y1| {
                    let h = x1 - x0;
                    area += h * (y0 + y1) * 0.5;
                    moment += h * (x0 * (2.0 * y0 + y1) + x1 * (y0 + 2.0 * y1)) / 6.0;
                });
                (area > 0.0).then(|| moment / area)
            }
            Defuzzifier::Bisector => {
                let mut area = 0.0;
                self.pieces(cand, lines, |x0, y0, x1, y1| area += (x1 - x0) * (y0 + y1) * 0.5);
                if area <= 0.0 {
                    return None;
                }
                let half = 0.5 * area;
                let eps = 1e-14 * area;
                let (mut acc, mut left, mut right) = (0.0, None, self.lo);
                self.pieces(cand, lines, |x0, y0, x1, y1| {
                    let piece = (x1 - x0) * (y0 + y1) * 0.5;
                    let (c0, c1) = (acc, acc + piece);
                    if left.is_none() && c1 >= half - eps {
                        left = Some(x0 + linear_area_inverse(y0, (y1 - y0) / (x1 - x0), half - c0));
                    }
                    if c1 <= half + eps {
                        right = x1;
                    } else if c0 <= half + eps {
                        right = x0 + linear_area_inverse(y0, (y1 - y0) / (x1 - x0), half - c0);
                    }
                    acc = c1;
                });
                let left = left.unwrap_or(self.hi);
                Some(0.5 * (left + right.max(left)))
            }
            Defuzzifier::SmallestOfMaximum
            | Defuzzifier::MeanOfMaximum
            | Defuzzifier::LargestOfMaximum => {
                let mut ymax = 0.0f64;
                self.pieces(cand, lines, |_, y0, _, y1| ymax = ymax.max(y0).max(y1));
                if ymax <= 0.0 {
                    return None;
                }
                let floor = ymax * (1.0 - 1e-12);
                let mut m = MaxSet::new();
                self.pieces(cand, lines, |x0, y0, x1, y1| {
                    m.piece(x0, y0 >= floor, x1, y1 >= floor);
                });
                Some(m.pick(d))
            }
            Defuzzifier::WeightedAverage => None,
        }
    }

    /// Adds to `cand` the points where two active (implied) terms cross, so that under max
    /// aggregation the set is smooth between consecutive candidates and the adaptive rule's
    /// error estimate can be trusted. A kink between two Gauss–Kronrod nodes is otherwise
    /// invisible to it: a Gaussian tail crossing a triangle's foot 4e-4 from an interval end
    /// cost 2.7e-7 of centroid before this existed (see the tests).
    ///
    /// Each interval is scanned at [`CROSSING_SCAN`] points per pair of terms and every sign
    /// change is bisected to full precision; at most [`MAX_CROSSINGS`] are kept per interval.
    fn add_crossings(&self, cand: &mut Vec<f64>) {
        if self.aggregation != Aggregation::Max {
            return; // sums of smooth terms are smooth
        }
        let n = cand.len();
        for k in 0..n.saturating_sub(1) {
            let (x0, x1) = (cand[k], cand[k + 1]);
            let mut found = 0;
            for (i, (ti, wi)) in self.active().enumerate() {
                for (tj, wj) in self.active().skip(i + 1) {
                    let d = |x: f64| {
                        self.implication.apply(wi, ti.mu(x)) - self.implication.apply(wj, tj.mu(x))
                    };
                    let (mut xa, mut da) = (x0, d(x0));
                    for s in 1..=CROSSING_SCAN {
                        let xb = if s == CROSSING_SCAN {
                            x1
                        } else {
                            x0 + (x1 - x0) * s as f64 / CROSSING_SCAN as f64
                        };
                        let db = d(xb);
                        if da * db < 0.0 && found < MAX_CROSSINGS {
                            cand.push(bisect_root(d, xa, xb, da));
                            found += 1;
                        }
                        (xa, da) = (xb, db);
                    }
                }
            }
        }
        cand.sort_unstable_by(f64::total_cmp);
        cand.dedup();
    }

    /// Defuzzifies on the general path (adaptive integration between breakpoints).
    pub fn adaptive(&self, d: Defuzzifier, cand: &mut Vec<f64>, tolerance: f64) -> Option<f64> {
        self.candidates(cand);
        self.add_crossings(cand);
        let cand = &cand[..];
        match d {
            Defuzzifier::Centroid | Defuzzifier::Bisector => {
                let (mut area, mut moment) = (0.0, 0.0);
                for iv in cand.windows(2) {
                    let (a, m) = self.integrate(iv[0], iv[1], tolerance);
                    area += a;
                    moment += m;
                }
                if area <= 0.0 {
                    return None;
                }
                if d == Defuzzifier::Centroid {
                    return Some(moment / area);
                }
                let half = 0.5 * area;
                let mut acc = 0.0;
                for iv in cand.windows(2) {
                    let (a, _) = self.integrate(iv[0], iv[1], tolerance);
                    if acc + a >= half {
                        // Bisection on the cumulative area inside this interval.
                        let (mut l, mut r) = (iv[0], iv[1]);
                        for _ in 0..200 {
                            let m = 0.5 * (l + r);
                            if m <= l || m >= r {
                                break;
                            }
                            if acc + self.integrate(iv[0], m, tolerance).0 < half {
                                l = m;
                            } else {
                                r = m;
                            }
                        }
                        return Some(0.5 * (l + r));
                    }
                    acc += a;
                }
                Some(self.hi)
            }
            Defuzzifier::SmallestOfMaximum
            | Defuzzifier::MeanOfMaximum
            | Defuzzifier::LargestOfMaximum => {
                // Maxima sit at breakpoints (term peaks, clip points) or, for sums of smooth
                // terms, between them: sample each interval, then refine by golden section.
                const SAMPLES: usize = 256;
                let (mut ymax, mut xbest) = (0.0f64, self.lo);
                let mut scan = |x: f64| {
                    let y = self.mu(x);
                    if y > ymax {
                        ymax = y;
                        xbest = x;
                    }
                };
                for iv in cand.windows(2) {
                    for i in 0..SAMPLES {
                        scan(iv[0] + (iv[1] - iv[0]) * i as f64 / SAMPLES as f64);
                    }
                }
                scan(self.hi);
                if ymax <= 0.0 {
                    return None;
                }
                let step = (self.hi - self.lo) / (SAMPLES * cand.len().max(2)) as f64;
                let (xr, yr) = golden_max(
                    |x| self.mu(x),
                    (xbest - step).max(self.lo),
                    (xbest + step).min(self.hi),
                );
                if yr > ymax {
                    ymax = yr;
                    xbest = xr;
                }
                let floor = ymax * (1.0 - 1e-12);
                let mut m = MaxSet::new();
                m.point(xbest);
                for iv in cand.windows(2) {
                    let h = (iv[1] - iv[0]) / SAMPLES as f64;
                    for i in 0..SAMPLES {
                        let (x0, x1) = (iv[0] + h * i as f64, iv[0] + h * (i + 1) as f64);
                        m.piece(x0, self.mu(x0) >= floor, x1, self.mu(x1) >= floor);
                    }
                }
                Some(m.pick(d))
            }
            Defuzzifier::WeightedAverage => None,
        }
    }

    /// Defuzzifies with fuzzylite's midpoint sampling (`resolution` samples).
    pub fn midpoint(&self, d: Defuzzifier, resolution: usize) -> Option<f64> {
        let (lo, hi) = (self.lo, self.hi);
        let n = resolution.max(1);
        let dx = (hi - lo) / n as f64;
        match d {
            Defuzzifier::Centroid => {
                let (mut area, mut moment) = (0.0, 0.0);
                for i in 0..n {
                    let x = lo + (i as f64 + 0.5) * dx;
                    let y = self.mu(x);
                    area += y;
                    moment += x * y;
                }
                (area > 0.0).then(|| moment / area)
            }
            Defuzzifier::Bisector => {
                // pyfuzzylite 8's Bisector: the sample(s) where the normalised cumulative
                // area is closest to one half, averaged.
                let mut total = 0.0;
                for i in 0..n {
                    total += self.mu(lo + (i as f64 + 0.5) * dx);
                }
                if total <= 0.0 {
                    return None;
                }
                let (mut cum, mut best, mut sum_x, mut count) = (0.0, f64::INFINITY, 0.0, 0usize);
                for i in 0..n {
                    let x = lo + (i as f64 + 0.5) * dx;
                    cum += self.mu(x);
                    let d = (cum / total - 0.5).abs();
                    if d < best {
                        (best, sum_x, count) = (d, x, 1);
                    } else if d == best {
                        sum_x += x;
                        count += 1;
                    }
                }
                Some(sum_x / count as f64)
            }
            Defuzzifier::SmallestOfMaximum
            | Defuzzifier::MeanOfMaximum
            | Defuzzifier::LargestOfMaximum => {
                // pyfuzzylite 8: the samples with y > 0 and y equal to the largest sample.
                let mut ymax = 0.0f64;
                for i in 0..n {
                    ymax = ymax.max(self.mu(lo + (i as f64 + 0.5) * dx));
                }
                if ymax <= 0.0 {
                    return None;
                }
                let (mut first, mut last, mut sum_x, mut count) = (hi, lo, 0.0, 0usize);
                for i in 0..n {
                    let x = lo + (i as f64 + 0.5) * dx;
                    if self.mu(x) == ymax {
                        first = first.min(x);
                        last = last.max(x);
                        sum_x += x;
                        count += 1;
                    }
                }
                Some(match d {
                    Defuzzifier::SmallestOfMaximum => first,
                    Defuzzifier::LargestOfMaximum => last,
                    _ => sum_x / count as f64,
                })
            }
            Defuzzifier::WeightedAverage => None,
        }
    }

    /// Area and first moment on `[a, b]` by adaptive Gauss–Kronrod 7/15.
    fn integrate(&self, a: f64, b: f64, tolerance: f64) -> (f64, f64) {
        if b <= a {
            return (0.0, 0.0);
        }
        let whole = gk15(|x| self.mu(x), a, b);
        adapt(&|x| self.mu(x), a, b, whole, tolerance, 0)
    }
}

/// Sorts finite values ascending: insertion sort for the handful of breakpoints a typical
/// output has (cheaper than the library sort's general machinery there), the library's
/// unstable sort beyond.
fn sort_small(v: &mut [f64]) {
    const INSERTION_MAX: usize = 24;
    if v.len() > INSERTION_MAX {
        v.sort_unstable_by(f64::total_cmp);
        return;
    }
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1] > x {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

/// Points per interval and pair of terms at which [`Set::add_crossings`] looks for a sign
/// change.
pub(crate) const CROSSING_SCAN: usize = 32;
/// Crossings kept per interval (the engine reserves room for them).
pub(crate) const MAX_CROSSINGS: usize = 16;

/// A root of `d` in `[a, b]`, given `d(a) = da` and a sign change over the interval.
fn bisect_root(d: impl Fn(f64) -> f64, mut a: f64, mut b: f64, mut da: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let dm = d(m);
        if dm == 0.0 {
            return m;
        }
        if (dm < 0.0) == (da < 0.0) {
            a = m;
            da = dm;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The set where the aggregated membership reaches its maximum, collected left to right as
/// segments (plateaus) and isolated points (peaks).
struct MaxSet {
    first: f64,
    last: f64,
    length: f64,
    moment: f64,
    points: usize,
    point_sum: f64,
    last_point: f64,
}

impl MaxSet {
    fn new() -> Self {
        MaxSet {
            first: f64::INFINITY,
            last: f64::NEG_INFINITY,
            length: 0.0,
            moment: 0.0,
            points: 0,
            point_sum: 0.0,
            last_point: f64::NAN,
        }
    }

    /// A linear piece from `x0` to `x1`, with whether each end is at the maximum: both, a
    /// plateau; one, a peak at that end.
    fn piece(&mut self, x0: f64, max0: bool, x1: f64, max1: bool) {
        match (max0, max1) {
            (true, true) => self.segment(x0, x1),
            (true, false) => self.point(x0),
            (false, true) => self.point(x1),
            (false, false) => {}
        }
    }

    fn segment(&mut self, x0: f64, x1: f64) {
        self.first = self.first.min(x0);
        self.last = self.last.max(x1);
        self.length += x1 - x0;
        self.moment += (x1 - x0) * 0.5 * (x0 + x1);
    }

    fn point(&mut self, x: f64) {
        self.first = self.first.min(x);
        self.last = self.last.max(x);
        // consecutive pieces share their ends: count a peak once
        if x != self.last_point {
            self.points += 1;
            self.point_sum += x;
            self.last_point = x;
        }
    }

    /// Smallest, largest, or mean of maximum: the mean over the set's length where it has
    /// plateaus (MATLAB's and pyfuzzylite's definition in the limit of fine sampling), else the
    /// mean of its peaks.
    fn pick(&self, d: Defuzzifier) -> f64 {
        match d {
            Defuzzifier::SmallestOfMaximum => self.first,
            Defuzzifier::LargestOfMaximum => self.last,
            _ if self.length > 0.0 => self.moment / self.length,
            _ => self.point_sum / self.points.max(1) as f64,
        }
    }
}

/// Values at `x0` and `x1` of the segment of `p` that contains `mid` (an open interval with
/// no breakpoint of `p` inside).
#[inline]
fn pl_line_ends(p: &[(f64, f64)], mid: f64, x0: f64, x1: f64) -> (f64, f64) {
    let (first, last) = (p[0], p[p.len() - 1]);
    if mid <= first.0 {
        return (first.1, first.1);
    }
    if mid >= last.0 {
        return (last.1, last.1);
    }
    for s in p.windows(2) {
        let ((sx0, sy0), (sx1, sy1)) = (s[0], s[1]);
        if sx0 <= mid && mid <= sx1 && sx1 > sx0 {
            let k = (sy1 - sy0) / (sx1 - sx0);
            return (sy0 + k * (x0 - sx0), sy0 + k * (x1 - sx0));
        }
    }
    (0.0, 0.0)
}

/// The width `s` over which a linear function `y0 + k t` (t from 0) accumulates `area`,
/// computed without cancellation: `s = 2 area / (y0 + sqrt(y0² + 2 k area))`.
#[inline]
fn linear_area_inverse(y0: f64, k: f64, area: f64) -> f64 {
    let area = area.max(0.0);
    let disc = (y0 * y0 + 2.0 * k * area).max(0.0);
    let den = y0 + disc.sqrt();
    if den > 0.0 { 2.0 * area / den } else { 0.0 }
}

// Gauss–Kronrod 7/15 nodes and weights on [-1, 1] (QUADPACK's qk15).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
// Gauss 7-point weights, for the nodes XGK[1], XGK[3], XGK[5], XGK[7].
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// (Kronrod area, Kronrod moment, Gauss area, Gauss moment) on [a, b].
#[inline]
fn gk15(f: impl Fn(f64) -> f64, a: f64, b: f64) -> [f64; 4] {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = [WGK[7] * fc, WGK[7] * fc * c];
    let mut g = [WG[3] * fc, WG[3] * fc * c];
    for j in 0..7 {
        let dx = h * XGK[j];
        let (xl, xr) = (c - dx, c + dx);
        let (fl, fr) = (f(xl), f(xr));
        k[0] += WGK[j] * (fl + fr);
        k[1] += WGK[j] * (fl * xl + fr * xr);
        if j % 2 == 1 {
            g[0] += WG[j / 2] * (fl + fr);
            g[1] += WG[j / 2] * (fl * xl + fr * xr);
        }
    }
    [k[0] * h, k[1] * h, g[0] * h, g[1] * h]
}

/// Maximum bisection depth of the adaptive integration: 2^-50 of an interval is below the
/// resolution of f64 for any range worth integrating.
const MAX_DEPTH: u32 = 50;

fn adapt(
    f: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    whole: [f64; 4],
    tol: f64,
    depth: u32,
) -> (f64, f64) {
    let scale = whole[0].abs() + (whole[1].abs() / (a.abs() + b.abs()).max(f64::MIN_POSITIVE));
    let err = (whole[0] - whole[2]).abs()
        + (whole[1] - whole[3]).abs() / (a.abs() + b.abs()).max(f64::MIN_POSITIVE);
    if err <= tol * scale || err <= 1e-300 || depth >= MAX_DEPTH {
        return (whole[0], whole[1]);
    }
    let m = 0.5 * (a + b);
    let (l, r) = (gk15(f, a, m), gk15(f, m, b));
    let (la, lm) = adapt(f, a, m, l, tol, depth + 1);
    let (ra, rm) = adapt(f, m, b, r, tol, depth + 1);
    (la + ra, lm + rm)
}

/// Golden-section search for the maximum of `f` on `[a, b]`.
fn golden_max(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..80 {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d);
        }
    }
    let x = 0.5 * (a + b);
    (x, f(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_kronrod_is_exact_on_polynomials() {
        // Kronrod 15 integrates degree <= 22 exactly (we integrate x^k and x^(k+1));
        // Gauss 7 degree <= 13. Tolerance: rounding of ~15 terms of size 1.
        for k in 0..=20 {
            let [ka, km, ga, gm] = gk15(|x| x.powi(k), -1.0, 1.0);
            let exact = |p: i32| if p % 2 == 0 { 2.0 / f64::from(p + 1) } else { 0.0 };
            assert!((ka - exact(k)).abs() < 1e-14, "kronrod x^{k}: {ka}");
            assert!((km - exact(k + 1)).abs() < 1e-14, "kronrod x^{}: {km}", k + 1);
            if k < 13 {
                assert!((ga - exact(k)).abs() < 1e-14, "gauss x^{k}: {ga}");
                assert!((gm - exact(k + 1)).abs() < 1e-14, "gauss x^{}: {gm}", k + 1);
            }
        }
    }

    #[test]
    fn area_inverse_recovers_the_width() {
        for &(y0, k, s) in &[(0.5, 0.0, 0.3), (0.2, 2.0, 0.4), (1.0, -1.5, 0.6), (0.0, 3.0, 0.2)] {
            let area = y0 * s + 0.5 * k * s * s;
            let got = linear_area_inverse(y0, k, area);
            assert!((got - s).abs() < 1e-14, "{y0} {k} {s}: {got}");
        }
    }
}
