//! Operators, defuzzifiers and policies, each with the name used in TOML definitions.

macro_rules! named_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $variant:ident => $($text:literal)|+),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $($(#[$vm])* $variant),+
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The canonical name used in definitions.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => [$($text),+][0]),+
                }
            }

            /// Parses a name (canonical or alias).
            pub fn from_name(s: &str) -> Option<Self> {
                match s {
                    $($($text)|+ => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// The accepted names, for error messages.
            pub fn names() -> String {
                [$($name::$variant.name()),+].join(", ")
            }
        }
    };
}

named_enum! {
    /// The t-norm for `and` in antecedents.
    AndOp {
        /// `min(a, b)` (the paper's choice).
        Min => "min",
        /// `a * b`.
        Product => "product",
        /// Łukasiewicz: `max(0, a + b - 1)`.
        BoundedDifference => "bounded_difference",
    }
}

named_enum! {
    /// The t-conorm for `or` in antecedents.
    OrOp {
        /// `max(a, b)` (the paper's choice).
        Max => "max",
        /// `a + b - a b`.
        ProbabilisticSum => "probabilistic_sum",
        /// `min(1, a + b)`.
        BoundedSum => "bounded_sum",
    }
}

named_enum! {
    /// How a rule's firing strength shapes its consequent term.
    Implication {
        /// Clip the term at the strength (the paper's choice).
        Min => "min",
        /// Scale the term by the strength.
        Product => "product",
    }
}

named_enum! {
    /// How the implied terms of all rules combine into one output set.
    Aggregation {
        /// Pointwise maximum (the paper's choice).
        Max => "max",
        /// Pointwise sum, unbounded (as MATLAB's `sum`).
        Sum => "sum",
        /// Pointwise `a + b - a b`.
        ProbabilisticSum => "probabilistic_sum",
    }
}

named_enum! {
    /// How the aggregated output set becomes one number.
    Defuzzifier {
        /// Centre of the area (the paper's choice).
        Centroid => "centroid",
        /// The point that splits the area in two equal halves. Where a zero-membership gap
        /// makes that point an interval, its middle.
        Bisector => "bisector",
        /// The smallest point where the set reaches its maximum.
        SmallestOfMaximum => "smallest_of_maximum" | "som",
        /// The mean of the points where the set reaches its maximum: over their length where
        /// the maximum is a plateau (or several), as MATLAB and pyfuzzylite 8 (in the limit
        /// of fine sampling), else the mean of the peaks.
        MeanOfMaximum => "mean_of_maximum" | "mom",
        /// The largest point where the set reaches its maximum.
        LargestOfMaximum => "largest_of_maximum" | "lom",
        /// For singleton terms: the sum of level × position over the sum of levels, with each
        /// term's level aggregated over the rules that name it.
        WeightedAverage => "weighted_average",
    }
}

named_enum! {
    /// What an input outside its variable's range does.
    OutOfRange {
        /// Refuse the evaluation with [`crate::Error::OutOfRange`].
        Error => "error",
        /// Use the nearest end of the range.
        Clamp => "clamp",
    }
}

/// What an output is when no rule fires for it (its aggregated set is empty).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoRuleFired {
    /// Refuse the evaluation with [`crate::Error::NoRuleFired`].
    Error,
    /// Output NaN (fuzzylite's default).
    Nan,
    /// Output this value.
    Default(f64),
    /// Output the last value computed for this output by the same [`crate::State`]; before
    /// any, `initial`, or an error when `initial` is `None`.
    HoldPrevious {
        /// Value before anything is held.
        initial: Option<f64>,
    },
}

impl NoRuleFired {
    /// The policy's name in definitions.
    pub fn name(self) -> &'static str {
        match self {
            NoRuleFired::Error => "error",
            NoRuleFired::Nan => "nan",
            NoRuleFired::Default(_) => "default",
            NoRuleFired::HoldPrevious { .. } => "hold_previous",
        }
    }
}

/// How centroid, bisector and the maxima are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integration {
    /// Exact for piecewise-linear terms under min/product implication and max/sum aggregation
    /// (integration between breakpoints, no sampling); otherwise adaptive Gauss–Kronrod
    /// between the breakpoints with relative tolerance `tolerance`.
    Exact {
        /// Relative tolerance of the adaptive integration (used for smooth terms only).
        tolerance: f64,
    },
    /// fuzzylite's midpoint rule with `resolution` samples `x_i = lo + (i + ½)(hi − lo)/N`,
    /// for sample-for-sample comparison with fuzzylite, pyfuzzylite and their users. Every
    /// defuzzifier follows pyfuzzylite 8.0 on those samples (bisector: the sample where the
    /// normalised cumulative area is closest to ½; maxima: the samples equal to the largest).
    Midpoint {
        /// Number of samples.
        resolution: usize,
    },
}

/// Default relative tolerance of the adaptive integration for smooth terms.
pub const DEFAULT_TOLERANCE: f64 = 1e-12;

impl Default for Integration {
    fn default() -> Self {
        Integration::Exact { tolerance: DEFAULT_TOLERANCE }
    }
}

impl AndOp {
    #[inline]
    pub(crate) fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            AndOp::Min => a.min(b),
            AndOp::Product => a * b,
            AndOp::BoundedDifference => (a + b - 1.0).max(0.0),
        }
    }
}

impl OrOp {
    #[inline]
    pub(crate) fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            OrOp::Max => a.max(b),
            OrOp::ProbabilisticSum => a + b - a * b,
            OrOp::BoundedSum => (a + b).min(1.0),
        }
    }
}

impl Implication {
    #[inline]
    pub(crate) fn apply(self, level: f64, mu: f64) -> f64 {
        match self {
            Implication::Min => level.min(mu),
            Implication::Product => level * mu,
        }
    }
}

impl Aggregation {
    #[inline]
    pub(crate) fn apply(self, acc: f64, v: f64) -> f64 {
        match self {
            Aggregation::Max => acc.max(v),
            Aggregation::Sum => acc + v,
            Aggregation::ProbabilisticSum => acc + v - acc * v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for &op in AndOp::ALL {
            assert_eq!(AndOp::from_name(op.name()), Some(op));
        }
        for &d in Defuzzifier::ALL {
            assert_eq!(Defuzzifier::from_name(d.name()), Some(d));
        }
        assert_eq!(Defuzzifier::from_name("mom"), Some(Defuzzifier::MeanOfMaximum));
        assert_eq!(OrOp::from_name("maximum"), None);
    }

    #[test]
    fn operators_on_known_values() {
        assert_eq!(AndOp::BoundedDifference.apply(0.7, 0.6), 0.7 + 0.6 - 1.0);
        assert_eq!(AndOp::BoundedDifference.apply(0.2, 0.3), 0.0);
        assert_eq!(OrOp::BoundedSum.apply(0.7, 0.6), 1.0);
        assert!((OrOp::ProbabilisticSum.apply(0.5, 0.5) - 0.75).abs() < 1e-16);
        assert_eq!(Implication::Product.apply(0.5, 0.4), 0.2);
        assert_eq!(Aggregation::Sum.apply(0.5, 0.75), 1.25);
    }
}
