//! Property tests: memberships in [0, 1], outputs in range, exact vs sampled centroid,
//! bisector halves the area.
#![allow(clippy::unwrap_used, reason = "test helpers outside #[test] functions may unwrap")]

use fuzzy_mamdani::*;
use proptest::prelude::*;

/// A shape with its support inside about [0, 1]; widths >= 0.05 so that a 1e5-sample
/// midpoint rule resolves every feature (used as the independent reference below).
fn shape(smooth: bool) -> BoxedStrategy<Shape> {
    let pl = prop_oneof![
        (0.0..0.9f64, 0.05..1.0f64).prop_map(|(s, w)| Shape::Falling { start: s, end: s + w }),
        (0.0..0.9f64, 0.05..1.0f64).prop_map(|(s, w)| Shape::Rising { start: s, end: s + w }),
        (0.0..0.9f64, 0.0..0.5f64, 0.05..0.5f64).prop_map(|(a, p, w)| Shape::Triangle {
            a,
            b: a + p * w,
            c: a + w
        }),
        (0.0..0.8f64, 0.0..0.3f64, 0.0..0.3f64, 0.05..0.3f64).prop_map(|(a, u, v, w)| {
            Shape::Trapezoid { a, b: a + u, c: a + u + v, d: a + u + v + w }
        }),
        prop::collection::vec((0.0..1.0f64, 0.0..=1.0f64), 2..6).prop_map(|mut p| {
            p.sort_by(|a, b| a.0.total_cmp(&b.0));
            p[0].0 = 0.0;
            let n = p.len();
            p[n - 1].0 = 1.0;
            Shape::Points(p)
        }),
    ];
    if !smooth {
        return pl.boxed();
    }
    prop_oneof![
        pl,
        (0.0..1.0f64, 0.05..0.4f64).prop_map(|(m, s)| Shape::Gaussian { mean: m, sigma: s }),
        (0.0..1.0f64, 0.05..0.4f64, 0.5..4.0f64).prop_map(|(c, w, s)| Shape::Bell {
            center: c,
            width: w,
            slope: s
        }),
        (0.0..1.0f64, prop_oneof![-30.0..-3.0f64, 3.0..30.0f64])
            .prop_map(|(c, s)| Shape::Sigmoid { center: c, slope: s }),
    ]
    .boxed()
}

/// One input x on [0, 1] with three triangle terms; one output on [0, 1] with three random
/// terms; three rules mapping input term k to output term k.
fn engine(
    out_terms: Vec<Shape>,
    d: Defuzzifier,
    imp: Implication,
    agg: Aggregation,
    integration: Integration,
) -> Engine {
    let mut out = OutputVariable::new("y", 0.0, 1.0)
        .defuzzifier(d)
        .aggregation(agg)
        .integration(integration)
        .no_rule(NoRuleFired::Nan);
    for (k, s) in out_terms.into_iter().enumerate() {
        out = out.term(format!("o{k}"), s);
    }
    let def = EngineDef::new("prop")
        .input(
            InputVariable::new("x", 0.0, 1.0)
                .term("t0", Shape::Triangle { a: 0.0, b: 0.0, c: 0.6 })
                .term("t1", Shape::Triangle { a: 0.1, b: 0.5, c: 0.9 })
                .term("t2", Shape::Triangle { a: 0.4, b: 1.0, c: 1.0 }),
        )
        .output(out)
        .rule("if x is t0 then y is o0")
        .rule("if x is t1 then y is o1")
        .rule("if x is t2 then y is o2")
        .implication(imp);
    Engine::new(def).unwrap()
}

fn imp() -> impl Strategy<Value = Implication> {
    prop_oneof![Just(Implication::Min), Just(Implication::Product)]
}

fn agg() -> impl Strategy<Value = Aggregation> {
    prop_oneof![Just(Aggregation::Max), Just(Aggregation::Sum), Just(Aggregation::ProbabilisticSum)]
}

proptest! {
    #[test]
    fn memberships_are_in_unit_interval(s in shape(true), x in -1.0..2.0f64) {
        let m = s.membership(x);
        prop_assert!((0.0..=1.0).contains(&m), "{s:?} at {x}: {m}");
    }

    #[test]
    fn outputs_lie_in_the_output_range(
        terms in prop::collection::vec(shape(true), 3),
        d in prop::sample::select(vec![
            Defuzzifier::Centroid, Defuzzifier::Bisector, Defuzzifier::SmallestOfMaximum,
            Defuzzifier::MeanOfMaximum, Defuzzifier::LargestOfMaximum]),
        imp in imp(), agg in agg(), x in 0.0..=1.0f64,
    ) {
        let e = engine(terms, d, imp, agg, Integration::default());
        let y = e.evaluate(&mut e.state(), &[x]).unwrap()[0];
        // NaN only when the set is empty (a term with no area in [0, 1] can be hit).
        prop_assert!(y.is_nan() || (0.0..=1.0).contains(&y), "{y}");
    }

    #[test]
    fn exact_and_sampled_centroids_agree(
        terms in prop::collection::vec(shape(true), 3),
        imp in imp(), agg in agg(), x in 0.0..=1.0f64,
    ) {
        let exact = engine(terms.clone(), Defuzzifier::Centroid, imp, agg, Integration::default());
        let sampled = engine(terms, Defuzzifier::Centroid, imp, agg,
                             Integration::Midpoint { resolution: 100_000 });
        let a = exact.evaluate(&mut exact.state(), &[x]).unwrap()[0];
        let b = sampled.evaluate(&mut sampled.state(), &[x]).unwrap()[0];
        // The midpoint rule with h = 1e-5 errs by O(h^2) = 1e-10 per kink times the slopes
        // (<= 1/0.05 here) relative to the area; 1e-6 leaves room for small areas.
        if !(a.is_nan() && b.is_nan()) {
            prop_assert!((a - b).abs() < 1e-6, "exact {a} vs sampled {b}");
        }
    }

    #[test]
    fn bisector_splits_the_area_in_half(
        terms in prop::collection::vec(shape(false), 3),
        imp in imp(), x in 0.0..=1.0f64,
    ) {
        let e = engine(terms, Defuzzifier::Bisector, imp, Aggregation::Max, Integration::default());
        let mut s = e.state();
        let b = e.evaluate(&mut s, &[x]).unwrap()[0];
        prop_assume!(!b.is_nan());
        // Integrate the exact polygon left and right of the bisector.
        let poly = e.aggregated_polygon(&s, 0).unwrap();
        let (mut left, mut total) = (0.0, 0.0);
        for w in poly.windows(2) {
            let ([x0, y0], [x1, y1]) = (w[0], w[1]);
            let area = 0.5 * (x1 - x0) * (y0 + y1);
            total += area;
            if x1 <= b {
                left += area;
            } else if x0 < b {
                let yb = y0 + (y1 - y0) * (b - x0) / (x1 - x0);
                left += 0.5 * (b - x0) * (y0 + yb);
            }
        }
        // Rounding only: a few ulps of the total per piece.
        prop_assert!((left - 0.5 * total).abs() <= 1e-12 * total.max(1e-300) + 1e-15,
                     "left {left} of total {total}");
    }
}
