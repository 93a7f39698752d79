//! The validated, compiled engine and its evaluation state.

use crate::Error;
use crate::def::{EngineDef, Term};
use crate::defuzz::{Set, TermC};
use crate::ops::{Defuzzifier, Integration, NoRuleFired, OutOfRange};
use crate::rule::{self, CompiledRule, Node, VarNames};
use crate::shape::Shape;

/// A validated Mamdani engine, ready to evaluate.
///
/// Build one with [`Engine::new`] from an [`EngineDef`] (or from TOML with
/// [`Engine::from_toml_str`](crate::Engine::from_toml_str)); evaluate with a [`State`] from
/// [`Engine::state`]. The engine is immutable and `Sync`: share it across threads, one
/// `State` per thread.
#[derive(Debug, Clone)]
pub struct Engine {
    def: EngineDef,
    /// Every input term, compiled, in membership-table order.
    input_terms: Vec<TermC>,
    /// Offset of each input's first term in the membership table.
    mu_offset: Vec<usize>,
    n_mu: usize,
    rules: Vec<CompiledRule>,
    /// Per rule: range into `rule_slot_list`.
    rule_slots: Vec<(usize, usize)>,
    rule_slot_list: Vec<usize>,
    outputs: Vec<OutputC>,
    stack_capacity: usize,
    cand_capacity: usize,
    /// Largest number of consequent slots of one output.
    max_slots: usize,
}

#[derive(Debug, Clone)]
struct OutputC {
    terms: Vec<TermC>,
    /// Range of this output's activation slots in the global slot arrays.
    slots: (usize, usize),
    /// Term index per slot of this output.
    slot_terms: Vec<usize>,
}

/// Scratch space and introspection for evaluations: membership degrees, firing strengths,
/// activation levels, outputs, and the values held for `hold_previous`.
///
/// Made by [`Engine::state`] with every buffer sized for that engine, so evaluating allocates
/// nothing. A state belongs to the engine that made it.
#[derive(Debug, Clone)]
pub struct State {
    mu: Vec<f64>,
    stack: Vec<f64>,
    firing: Vec<f64>,
    levels: Vec<f64>,
    /// (term, level) of the consequents that fired, for the output being defuzzified.
    active: Vec<(usize, f64)>,
    /// One line per active term on the interval being integrated.
    lines: Vec<(f64, f64)>,
    cand: Vec<f64>,
    outputs: Vec<f64>,
    previous: Vec<f64>,
}

impl State {
    /// Each rule's firing strength (weight × antecedent) in the last evaluation.
    pub fn firing_strengths(&self) -> &[f64] {
        &self.firing
    }

    /// The membership degree of every input term in the last evaluation, input by input
    /// and term by term in definition order.
    pub fn memberships(&self) -> &[f64] {
        &self.mu
    }

    /// The outputs of the last successful evaluation.
    pub fn outputs(&self) -> &[f64] {
        &self.outputs
    }
}

/// The output of [`Engine::surface`]: values on a grid of two inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Grid values of the first input (columns).
    pub x: Vec<f64>,
    /// Grid values of the second input (rows).
    pub y: Vec<f64>,
    /// `z[j * x.len() + i]` is the output at `(x[i], y[j])`.
    pub z: Vec<f64>,
}

fn valid_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !["if", "then", "and", "or", "not", "is", "with"]
            .iter()
            .any(|k| s.eq_ignore_ascii_case(k))
}

fn check_terms(path: &str, terms: &[Term]) -> Result<(), Error> {
    if terms.is_empty() {
        return Err(Error::def(format!("{path}.terms"), "a variable needs at least one term"));
    }
    for (i, t) in terms.iter().enumerate() {
        if !valid_name(&t.name) {
            return Err(Error::def(
                format!("{path}.terms[{i}].name"),
                format!("`{}` is not a valid name (letters, digits, `_`, not a keyword)", t.name),
            ));
        }
        if terms[..i].iter().any(|o| o.name == t.name) {
            return Err(Error::def(
                format!("{path}.terms[{}]", t.name),
                "duplicate term name in this variable",
            ));
        }
        t.shape
            .validate()
            .map_err(|m| Error::def(format!("{path}.terms[{}].{}", t.name, t.shape.kind()), m))?;
    }
    Ok(())
}

fn check_range(path: &str, min: f64, max: f64) -> Result<(), Error> {
    if !(min.is_finite() && max.is_finite()) {
        return Err(Error::def(
            format!("{path}.range"),
            format!("must be finite, found [{min}, {max}]"),
        ));
    }
    if min >= max {
        return Err(Error::def(
            format!("{path}.range"),
            format!("needs min < max, found [{min}, {max}]"),
        ));
    }
    Ok(())
}

impl Engine {
    /// Validates a definition and compiles it. Every error names the key path of the problem.
    pub fn new(def: EngineDef) -> Result<Engine, Error> {
        if def.inputs.is_empty() {
            return Err(Error::def("input", "an engine needs at least one input variable"));
        }
        if def.outputs.is_empty() {
            return Err(Error::def("output", "an engine needs at least one output variable"));
        }
        if def.rules.is_empty() {
            return Err(Error::def("rules", "an engine needs at least one rule"));
        }
        let mut names: Vec<&str> = Vec::new();
        let check_name = |kind: &str, i: usize, name: &str| -> Result<String, Error> {
            if !valid_name(name) {
                return Err(Error::def(
                    format!("{kind}[{i}].name"),
                    format!("`{name}` is not a valid name (letters, digits, `_`, not a keyword)"),
                ));
            }
            Ok(format!("{kind}[{name}]"))
        };
        for (i, v) in def.inputs.iter().enumerate() {
            let path = check_name("input", i, &v.name)?;
            if names.contains(&v.name.as_str()) {
                return Err(Error::def(path, "duplicate variable name"));
            }
            names.push(&v.name);
            check_range(&path, v.min, v.max)?;
            check_terms(&path, &v.terms)?;
        }
        for (i, v) in def.outputs.iter().enumerate() {
            let path = check_name("output", i, &v.name)?;
            if names.contains(&v.name.as_str()) {
                return Err(Error::def(path, "duplicate variable name"));
            }
            names.push(&v.name);
            check_range(&path, v.min, v.max)?;
            check_terms(&path, &v.terms)?;
            let singletons = v.terms.iter().filter(|t| matches!(t.shape, Shape::Singleton(_)));
            let n_single = singletons.count();
            if v.defuzzifier == Defuzzifier::WeightedAverage {
                if let Some(t) = v.terms.iter().find(|t| !matches!(t.shape, Shape::Singleton(_))) {
                    return Err(Error::def(
                        format!("{path}.terms[{}]", t.name),
                        "weighted_average needs singleton terms only",
                    ));
                }
            } else if n_single > 0 {
                return Err(Error::def(
                    format!("{path}.defuzzifier"),
                    format!(
                        "{} needs terms with area; singleton terms need weighted_average",
                        v.defuzzifier.name()
                    ),
                ));
            }
            match v.integration {
                Integration::Exact { tolerance } => {
                    if !(tolerance > 0.0 && tolerance < 1e-3) {
                        return Err(Error::def(
                            format!("{path}.tolerance"),
                            format!("must be in (0, 1e-3), found {tolerance}"),
                        ));
                    }
                }
                Integration::Midpoint { resolution } => {
                    if resolution == 0 {
                        return Err(Error::def(format!("{path}.resolution"), "must be at least 1"));
                    }
                }
            }
            match v.no_rule {
                NoRuleFired::Default(x) | NoRuleFired::HoldPrevious { initial: Some(x) }
                    if !x.is_finite() =>
                {
                    return Err(Error::def(
                        format!("{path}.default"),
                        format!("must be finite, found {x}"),
                    ));
                }
                _ => {}
            }
        }

        let mut mu_offset = Vec::with_capacity(def.inputs.len());
        let mut n_mu = 0;
        for v in &def.inputs {
            mu_offset.push(n_mu);
            n_mu += v.terms.len();
        }
        let in_names: Vec<VarNames<'_>> = def
            .inputs
            .iter()
            .zip(&mu_offset)
            .map(|(v, &o)| VarNames {
                name: &v.name,
                terms: v.terms.iter().map(|t| t.name.as_str()).collect(),
                mu_offset: o,
            })
            .collect();
        let out_names: Vec<VarNames<'_>> = def
            .outputs
            .iter()
            .map(|v| VarNames {
                name: &v.name,
                terms: v.terms.iter().map(|t| t.name.as_str()).collect(),
                mu_offset: 0,
            })
            .collect();
        let mut rules = Vec::with_capacity(def.rules.len());
        for (i, text) in def.rules.iter().enumerate() {
            rules.push(rule::compile(text, &format!("rules[{i}]"), &in_names, &out_names)?);
        }

        // Activation slots, grouped by output.
        let mut outputs = Vec::with_capacity(def.outputs.len());
        let mut slot_of = vec![Vec::new(); rules.len()];
        let mut next_slot = 0;
        let mut cand_capacity = 0;
        for (o, v) in def.outputs.iter().enumerate() {
            let start = next_slot;
            let mut slot_terms = Vec::new();
            for (r, rule) in rules.iter().enumerate() {
                for &(ro, t) in &rule.consequents {
                    if ro == o {
                        slot_of[r].push(next_slot);
                        slot_terms.push(t);
                        next_slot += 1;
                    }
                }
            }
            if slot_terms.is_empty() {
                return Err(Error::def(
                    format!("output[{}]", v.name),
                    "no rule names this output, so it could never be computed",
                ));
            }
            let terms: Vec<TermC> = v.terms.iter().map(|t| TermC::new(&t.shape)).collect();
            let mut cands =
                2 + slot_terms.iter().map(|&t| terms[t].max_candidates()).sum::<usize>();
            if slot_terms.iter().any(|&t| !terms[t].is_pl()) {
                // room for the crossings the general path adds on every interval
                cands *= 1 + crate::defuzz::MAX_CROSSINGS;
            }
            cand_capacity = cand_capacity.max(cands);
            outputs.push(OutputC { terms, slots: (start, next_slot), slot_terms });
        }
        let mut rule_slots = Vec::with_capacity(rules.len());
        let mut rule_slot_list = Vec::with_capacity(next_slot);
        for s in slot_of {
            rule_slots.push((rule_slot_list.len(), rule_slot_list.len() + s.len()));
            rule_slot_list.extend(s);
        }
        let stack_capacity = rules.iter().map(|r| r.depth).max().unwrap_or(0);
        let max_slots = outputs.iter().map(|o| o.slot_terms.len()).max().unwrap_or(0);
        let input_terms =
            def.inputs.iter().flat_map(|v| v.terms.iter().map(|t| TermC::new(&t.shape))).collect();
        Ok(Engine {
            def,
            input_terms,
            mu_offset,
            n_mu,
            rules,
            rule_slots,
            rule_slot_list,
            outputs,
            stack_capacity,
            cand_capacity,
            max_slots,
        })
    }

    /// The definition this engine was built from.
    pub fn definition(&self) -> &EngineDef {
        &self.def
    }

    /// Number of input variables.
    pub fn num_inputs(&self) -> usize {
        self.def.inputs.len()
    }

    /// Number of output variables.
    pub fn num_outputs(&self) -> usize {
        self.def.outputs.len()
    }

    /// Index of the input variable called `name`.
    pub fn input_index(&self, name: &str) -> Result<usize, Error> {
        self.def
            .inputs
            .iter()
            .position(|v| v.name == name)
            .ok_or_else(|| Error::UnknownName { kind: "input variable", name: name.into() })
    }

    /// Index of the output variable called `name`.
    pub fn output_index(&self, name: &str) -> Result<usize, Error> {
        self.def
            .outputs
            .iter()
            .position(|v| v.name == name)
            .ok_or_else(|| Error::UnknownName { kind: "output variable", name: name.into() })
    }

    /// A fresh evaluation state, with every buffer sized for this engine.
    pub fn state(&self) -> State {
        let n_slots = self.rule_slot_list.len();
        let n_out = self.def.outputs.len();
        State {
            mu: vec![0.0; self.n_mu],
            stack: vec![0.0; self.stack_capacity.max(1)],
            firing: vec![0.0; self.rules.len()],
            levels: vec![0.0; n_slots],
            active: Vec::with_capacity(self.max_slots),
            lines: vec![(0.0, 0.0); self.max_slots],
            cand: Vec::with_capacity(self.cand_capacity),
            outputs: vec![f64::NAN; n_out],
            previous: vec![f64::NAN; n_out],
        }
    }

    /// Evaluates the engine on one input vector (values in definition order) and returns the
    /// outputs (in definition order), which stay readable in `state` until the next call.
    ///
    /// Allocates nothing. A NaN input is always an error; out-of-range inputs follow each
    /// variable's policy; an output no rule fires for follows its own policy. On error the
    /// held previous outputs are unchanged.
    pub fn evaluate<'s>(&self, state: &'s mut State, inputs: &[f64]) -> Result<&'s [f64], Error> {
        if inputs.len() != self.def.inputs.len() {
            return Err(Error::Arity {
                what: "inputs",
                expected: self.def.inputs.len(),
                found: inputs.len(),
            });
        }
        if state.mu.len() != self.n_mu || state.levels.len() != self.rule_slot_list.len() {
            return Err(Error::Arity {
                what: "state slots (a state from another engine?)",
                expected: self.rule_slot_list.len(),
                found: state.levels.len(),
            });
        }
        for (i, (v, &x)) in self.def.inputs.iter().zip(inputs).enumerate() {
            if x.is_nan() {
                return Err(Error::NanInput { input: v.name.clone() });
            }
            let x = if x < v.min || x > v.max {
                match v.out_of_range {
                    OutOfRange::Clamp => x.clamp(v.min, v.max),
                    OutOfRange::Error => {
                        return Err(Error::OutOfRange {
                            input: v.name.clone(),
                            value: x,
                            min: v.min,
                            max: v.max,
                        });
                    }
                }
            } else {
                x
            };
            let (off, n) = (self.mu_offset[i], v.terms.len());
            for (m, term) in state.mu[off..off + n].iter_mut().zip(&self.input_terms[off..off + n])
            {
                *m = term.mu(x);
            }
        }
        let (and, or) = (self.def.and, self.def.or);
        for (r, rule) in self.rules.iter().enumerate() {
            // The program was compiled from a parsed rule: every operator finds its operands,
            // and the stack was sized for the deepest rule.
            let stack = &mut state.stack[..];
            let mut sp = 0;
            for node in &rule.program {
                match *node {
                    Node::Prop { mu, negate } => {
                        let m = state.mu[mu];
                        stack[sp] = if negate { 1.0 - m } else { m };
                        sp += 1;
                    }
                    Node::Not => stack[sp - 1] = 1.0 - stack[sp - 1],
                    Node::And => {
                        sp -= 1;
                        stack[sp - 1] = and.apply(stack[sp - 1], stack[sp]);
                    }
                    Node::Or => {
                        sp -= 1;
                        stack[sp - 1] = or.apply(stack[sp - 1], stack[sp]);
                    }
                }
            }
            let strength = rule.weight * stack[0];
            state.firing[r] = strength;
            let (s0, s1) = self.rule_slots[r];
            for &slot in &self.rule_slot_list[s0..s1] {
                state.levels[slot] = strength;
            }
        }
        for o in 0..self.outputs.len() {
            self.fill_active(o, &state.levels, &mut state.active);
            let v = self.defuzzify(o, &state.active, &mut state.cand, &mut state.lines);
            let spec = &self.def.outputs[o];
            state.outputs[o] = match v {
                Some(v) => v,
                None => match spec.no_rule {
                    NoRuleFired::Error => {
                        return Err(Error::NoRuleFired { output: spec.name.clone() });
                    }
                    NoRuleFired::Nan => f64::NAN,
                    NoRuleFired::Default(d) => d,
                    NoRuleFired::HoldPrevious { initial } => {
                        let held = state.previous[o];
                        if !held.is_nan() {
                            held
                        } else if let Some(init) = initial {
                            init
                        } else {
                            return Err(Error::NoRuleFired { output: spec.name.clone() });
                        }
                    }
                },
            };
        }
        for (p, &v) in state.previous.iter_mut().zip(&state.outputs) {
            if !v.is_nan() {
                *p = v;
            }
        }
        Ok(&state.outputs)
    }

    /// The (term, level) pairs of output `o`'s consequents that fired.
    fn fill_active(&self, o: usize, levels: &[f64], active: &mut Vec<(usize, f64)>) {
        let out = &self.outputs[o];
        active.clear();
        for (&t, &w) in out.slot_terms.iter().zip(&levels[out.slots.0..out.slots.1]) {
            if w > 0.0 {
                active.push((t, w));
            }
        }
    }

    fn set<'a>(&'a self, o: usize, active: &'a [(usize, f64)]) -> Set<'a> {
        let spec = &self.def.outputs[o];
        Set {
            lo: spec.min,
            hi: spec.max,
            terms: &self.outputs[o].terms,
            active,
            implication: self.def.implication,
            aggregation: spec.aggregation,
        }
    }

    fn defuzzify(
        &self,
        o: usize,
        active: &[(usize, f64)],
        cand: &mut Vec<f64>,
        lines: &mut [(f64, f64)],
    ) -> Option<f64> {
        let spec = &self.def.outputs[o];
        if active.is_empty() {
            return None;
        }
        if spec.defuzzifier == Defuzzifier::WeightedAverage {
            let (mut num, mut den) = (0.0, 0.0);
            for (t, term) in self.outputs[o].terms.iter().enumerate() {
                let mut level = 0.0;
                for &(at, w) in active {
                    if at == t {
                        level = spec.aggregation.apply(level, w);
                    }
                }
                if let (TermC::Singleton(z), true) = (term, level > 0.0) {
                    num += level * z;
                    den += level;
                }
            }
            return (den > 0.0).then(|| num / den);
        }
        let set = self.set(o, active);
        match spec.integration {
            Integration::Midpoint { resolution } => set.midpoint(spec.defuzzifier, resolution),
            Integration::Exact { tolerance } => {
                if set.is_exact() {
                    set.exact(spec.defuzzifier, cand, lines)
                } else {
                    set.adaptive(spec.defuzzifier, cand, tolerance)
                }
            }
        }
    }

    /// Evaluates many input vectors: `inputs` holds `n` rows of [`Engine::num_inputs`] values,
    /// `outputs` receives `n` rows of [`Engine::num_outputs`] values. Allocates nothing; stops
    /// at the first failing row with [`Error::Batch`].
    pub fn evaluate_batch(
        &self,
        state: &mut State,
        inputs: &[f64],
        outputs: &mut [f64],
    ) -> Result<(), Error> {
        let (ni, no) = (self.num_inputs(), self.num_outputs());
        if !inputs.len().is_multiple_of(ni) {
            return Err(Error::Arity {
                what: "batch inputs (a whole number of rows)",
                expected: inputs.len().div_ceil(ni) * ni,
                found: inputs.len(),
            });
        }
        let rows = inputs.len() / ni;
        if outputs.len() != rows * no {
            return Err(Error::Arity {
                what: "batch outputs",
                expected: rows * no,
                found: outputs.len(),
            });
        }
        for (row, (x, y)) in inputs.chunks_exact(ni).zip(outputs.chunks_exact_mut(no)).enumerate() {
            let out =
                self.evaluate(state, x).map_err(|e| Error::Batch { row, source: Box::new(e) })?;
            y.copy_from_slice(out);
        }
        Ok(())
    }

    /// The aggregated set of output `output` from the last evaluation in `state`, as a polygon
    /// of `[x, membership]` vertices from the range's start to its end. Exact for
    /// piecewise-linear sets; for smooth terms the set is sampled at its breakpoints and 64
    /// points between each pair.
    pub fn aggregated_polygon(&self, state: &State, output: usize) -> Result<Vec<[f64; 2]>, Error> {
        if output >= self.outputs.len() {
            return Err(Error::Arity {
                what: "output index bound",
                expected: self.outputs.len(),
                found: output,
            });
        }
        let mut active = Vec::with_capacity(self.max_slots);
        self.fill_active(output, &state.levels, &mut active);
        let set = self.set(output, &active);
        let mut lines = vec![(0.0, 0.0); active.len()];
        let mut cand = Vec::with_capacity(self.cand_capacity);
        set.candidates(&mut cand);
        let mut poly: Vec<[f64; 2]> = Vec::new();
        let mut push = |x: f64, y: f64| {
            // Consecutive pieces meet at the same x; their ends may differ by rounding.
            if poly.last().is_some_and(|l| l[0] == x && (l[1] - y).abs() <= 1e-12) {
                return;
            }
            poly.push([x, y]);
        };
        if set.is_exact() {
            set.pieces(&cand, &mut lines, |x0, y0, x1, y1| {
                push(x0, y0);
                push(x1, y1);
            });
        } else {
            const BETWEEN: usize = 64;
            for iv in cand.windows(2) {
                for i in 0..BETWEEN {
                    let x = iv[0] + (iv[1] - iv[0]) * i as f64 / BETWEEN as f64;
                    push(x, set.mu(x));
                }
            }
            push(set.hi, set.mu(set.hi));
        }
        Ok(poly)
    }

    /// Samples output `output` over an `nx` × `ny` grid spanning the ranges of inputs `x` and
    /// `y` (the paper's Figure 7). Other inputs take their value from `others` (a full input
    /// vector; its entries at `x` and `y` are ignored). Points where evaluation fails are NaN.
    pub fn surface(
        &self,
        x: usize,
        y: usize,
        nx: usize,
        ny: usize,
        output: usize,
        others: &[f64],
    ) -> Result<Surface, Error> {
        let n = self.num_inputs();
        for (what, i, bound) in [
            ("x input index", x, n),
            ("y input index", y, n),
            ("output index", output, self.num_outputs()),
        ] {
            if i >= bound {
                return Err(Error::Arity { what, expected: bound, found: i });
            }
        }
        if others.len() != n {
            return Err(Error::Arity {
                what: "inputs in `others`",
                expected: n,
                found: others.len(),
            });
        }
        let grid = |v: usize, k: usize| -> Vec<f64> {
            let (lo, hi) = (self.def.inputs[v].min, self.def.inputs[v].max);
            if k <= 1 {
                return vec![lo];
            }
            (0..k).map(|i| lo + (hi - lo) * i as f64 / (k - 1) as f64).collect()
        };
        let (xs, ys) = (grid(x, nx), grid(y, ny));
        let mut state = self.state();
        let mut input = others.to_vec();
        let mut z = Vec::with_capacity(xs.len() * ys.len());
        for &yv in &ys {
            for &xv in &xs {
                input[x] = xv;
                input[y] = yv;
                z.push(self.evaluate(&mut state, &input).map_or(f64::NAN, |o| o[output]));
            }
        }
        Ok(Surface { x: xs, y: ys, z })
    }
}
