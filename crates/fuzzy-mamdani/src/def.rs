//! Engine definitions: plain data, built in code or loaded from TOML, validated by
//! [`crate::Engine::new`].

use crate::ops::{
    Aggregation, AndOp, Defuzzifier, Implication, Integration, NoRuleFired, OrOp, OutOfRange,
};
use crate::shape::Shape;

/// A named term of a linguistic variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    /// Name used in rules.
    pub name: String,
    /// Membership function.
    pub shape: Shape,
}

/// An input linguistic variable.
#[derive(Debug, Clone, PartialEq)]
pub struct InputVariable {
    /// Name used in rules.
    pub name: String,
    /// Lower end of the range.
    pub min: f64,
    /// Upper end of the range.
    pub max: f64,
    /// Terms, in order.
    pub terms: Vec<Term>,
    /// What a value outside `[min, max]` does (default: error).
    pub out_of_range: OutOfRange,
}

/// An output linguistic variable with its aggregation, defuzzifier and policies.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputVariable {
    /// Name used in rules.
    pub name: String,
    /// Lower end of the range: the aggregated set is considered on `[min, max]`.
    pub min: f64,
    /// Upper end of the range.
    pub max: f64,
    /// Terms, in order.
    pub terms: Vec<Term>,
    /// How the rules' implied sets combine (default: max).
    pub aggregation: Aggregation,
    /// How the set becomes a number (default: centroid).
    pub defuzzifier: Defuzzifier,
    /// What the output is when no rule fires (default: error).
    pub no_rule: NoRuleFired,
    /// Exact (default) or fuzzylite-compatible sampled integration.
    pub integration: Integration,
}

/// A whole Mamdani engine: variables, operators and rules.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineDef {
    /// A name for messages and reports.
    pub name: String,
    /// t-norm for `and` (default: min).
    pub and: AndOp,
    /// t-conorm for `or` (default: max).
    pub or: OrOp,
    /// Implication (default: min).
    pub implication: Implication,
    /// Input variables, in the order values are passed to [`crate::Engine::evaluate`].
    pub inputs: Vec<InputVariable>,
    /// Output variables, in the order results come back.
    pub outputs: Vec<OutputVariable>,
    /// Rules in the text form of [`crate::rule`](crate#rules).
    pub rules: Vec<String>,
}

impl InputVariable {
    /// An input on `[min, max]` with no terms yet, refusing out-of-range values.
    pub fn new(name: impl Into<String>, min: f64, max: f64) -> Self {
        InputVariable {
            name: name.into(),
            min,
            max,
            terms: Vec::new(),
            out_of_range: OutOfRange::Error,
        }
    }

    /// Adds a term.
    pub fn term(mut self, name: impl Into<String>, shape: Shape) -> Self {
        self.terms.push(Term { name: name.into(), shape });
        self
    }

    /// Sets the out-of-range policy.
    pub fn out_of_range(mut self, policy: OutOfRange) -> Self {
        self.out_of_range = policy;
        self
    }
}

impl OutputVariable {
    /// An output on `[min, max]` with no terms yet: max aggregation, exact centroid, and an
    /// error when no rule fires.
    pub fn new(name: impl Into<String>, min: f64, max: f64) -> Self {
        OutputVariable {
            name: name.into(),
            min,
            max,
            terms: Vec::new(),
            aggregation: Aggregation::Max,
            defuzzifier: Defuzzifier::Centroid,
            no_rule: NoRuleFired::Error,
            integration: Integration::default(),
        }
    }

    /// Adds a term.
    pub fn term(mut self, name: impl Into<String>, shape: Shape) -> Self {
        self.terms.push(Term { name: name.into(), shape });
        self
    }

    /// Sets the aggregation.
    pub fn aggregation(mut self, aggregation: Aggregation) -> Self {
        self.aggregation = aggregation;
        self
    }

    /// Sets the defuzzifier.
    pub fn defuzzifier(mut self, defuzzifier: Defuzzifier) -> Self {
        self.defuzzifier = defuzzifier;
        self
    }

    /// Sets the no-rule-fired policy.
    pub fn no_rule(mut self, policy: NoRuleFired) -> Self {
        self.no_rule = policy;
        self
    }

    /// Sets the integration.
    pub fn integration(mut self, integration: Integration) -> Self {
        self.integration = integration;
        self
    }
}

impl EngineDef {
    /// An empty engine with the paper's operators (min, max, min).
    pub fn new(name: impl Into<String>) -> Self {
        EngineDef {
            name: name.into(),
            and: AndOp::Min,
            or: OrOp::Max,
            implication: Implication::Min,
            inputs: Vec::new(),
            outputs: Vec::new(),
            rules: Vec::new(),
        }
    }

    /// Adds an input variable.
    pub fn input(mut self, v: InputVariable) -> Self {
        self.inputs.push(v);
        self
    }

    /// Adds an output variable.
    pub fn output(mut self, v: OutputVariable) -> Self {
        self.outputs.push(v);
        self
    }

    /// Adds a rule.
    pub fn rule(mut self, text: impl Into<String>) -> Self {
        self.rules.push(text.into());
        self
    }

    /// Sets the `and` operator.
    pub fn and(mut self, op: AndOp) -> Self {
        self.and = op;
        self
    }

    /// Sets the `or` operator.
    pub fn or(mut self, op: OrOp) -> Self {
        self.or = op;
        self
    }

    /// Sets the implication.
    pub fn implication(mut self, op: Implication) -> Self {
        self.implication = op;
        self
    }

    /// The paper's FIS (§3.2, Eqs. 5-10) with the thresholds of the peers' harness:
    /// `time` (s) low/high ramps between a = 0.05 and b = 0.25 on [0, 0.3], clamped;
    /// `error` (m) between c = 0.5 and d = 2.0 on [0, 2.5], clamped; `performance` bad
    /// falling from e = 0 to g = 0.5, good rising from g = 0.5 to f = 1 on [0, 1]; min/max/min,
    /// max aggregation, exact centroid; rules R1 (both low → good) and R2 (either high → bad).
    pub fn paper() -> Self {
        let (a, b, c, d, e, g, f) = (0.05, 0.25, 0.5, 2.0, 0.0, 0.5, 1.0);
        EngineDef::new("paper")
            .input(
                InputVariable::new("time", 0.0, 0.3)
                    .term("low", Shape::Falling { start: a, end: b })
                    .term("high", Shape::Rising { start: a, end: b })
                    .out_of_range(OutOfRange::Clamp),
            )
            .input(
                InputVariable::new("error", 0.0, 2.5)
                    .term("low", Shape::Falling { start: c, end: d })
                    .term("high", Shape::Rising { start: c, end: d })
                    .out_of_range(OutOfRange::Clamp),
            )
            .output(
                OutputVariable::new("performance", 0.0, 1.0)
                    .term("bad", Shape::Falling { start: e, end: g })
                    .term("good", Shape::Rising { start: g, end: f }),
            )
            .rule("if time is low and error is low then performance is good")
            .rule("if time is high or error is high then performance is bad")
    }
}
