//! Loading engine definitions from TOML (feature `toml`, on by default).
//!
//! ```toml
//! name = "paper"
//! and = "min"                 # min | product | bounded_difference
//! or = "max"                  # max | probabilistic_sum | bounded_sum
//! implication = "min"         # min | product
//! rules = [
//!     "if time is low and error is low then performance is good",
//!     "if time is high or error is high then performance is bad",
//! ]
//!
//! [[input]]
//! name = "time"
//! range = [0.0, 0.3]
//! out_of_range = "clamp"      # error (default) | clamp
//! terms = [
//!     { name = "low", falling = [0.05, 0.25] },
//!     { name = "high", rising = [0.05, 0.25] },
//! ]
//!
//! [[output]]
//! name = "performance"
//! range = [0.0, 1.0]
//! aggregation = "max"         # max (default) | sum | probabilistic_sum
//! defuzzifier = "centroid"    # centroid (default) | bisector | smallest_of_maximum
//!                             # | mean_of_maximum | largest_of_maximum | weighted_average
//! integration = "exact"       # exact (default) | midpoint (needs resolution = N)
//! no_rule = "error"           # error (default) | nan | default (needs default = x)
//!                             # | hold_previous (default = x: the value before any is held)
//! terms = [
//!     { name = "bad", falling = [0.0, 0.5] },
//!     { name = "good", rising = [0.5, 1.0] },
//! ]
//! ```
//!
//! Term shapes, one key per term: `falling = [start, end]`, `rising = [start, end]`,
//! `triangle = [a, b, c]`, `trapezoid = [a, b, c, d]`, `rectangle = [start, end]`,
//! `points = [[x, y], ...]`, `singleton = x`, `gaussian = [mean, sigma]`,
//! `bell = [center, width, slope]`, `sigmoid = [center, slope]`.
//!
//! Unknown keys are refused. Errors name the key path, e.g.
//! `input[time].terms[low].falling: needs start < end, found start 0.25 >= end 0.05`.

use crate::def::{EngineDef, InputVariable, OutputVariable, Term};
use crate::ops::{
    Aggregation, AndOp, DEFAULT_TOLERANCE, Defuzzifier, Implication, Integration, NoRuleFired,
    OrOp, OutOfRange,
};
use crate::shape::Shape;
use crate::{Engine, Error};
use toml::{Table, Value};

const ENGINE_KEYS: &[&str] =
    &["name", "description", "and", "or", "implication", "rules", "input", "output"];
const INPUT_KEYS: &[&str] = &["name", "range", "out_of_range", "terms"];
const OUTPUT_KEYS: &[&str] = &[
    "name",
    "range",
    "aggregation",
    "defuzzifier",
    "integration",
    "resolution",
    "tolerance",
    "no_rule",
    "default",
    "terms",
];
const SHAPE_KEYS: &[&str] = &[
    "falling",
    "rising",
    "triangle",
    "trapezoid",
    "rectangle",
    "points",
    "singleton",
    "gaussian",
    "bell",
    "sigmoid",
];

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

fn wrong(path: &str, want: &str, v: &Value) -> Error {
    Error::def(path, format!("expected {want}, found {}", type_name(v)))
}

fn only_keys(t: &Table, path: &str, allowed: &[&str]) -> Result<(), Error> {
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            let at = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
            return Err(Error::def(
                at,
                format!("unknown key (expected one of: {})", allowed.join(", ")),
            ));
        }
    }
    Ok(())
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() { key.to_string() } else { format!("{path}.{key}") }
}

fn num(v: &Value, path: &str) -> Result<f64, Error> {
    match v {
        Value::Float(f) => Ok(*f),
        // Integers are accepted where numbers are expected (`range = [0, 1]`).
        #[allow(clippy::cast_precision_loss)]
        Value::Integer(i) => Ok(*i as f64),
        other => Err(wrong(path, "a number", other)),
    }
}

fn string<'a>(v: &'a Value, path: &str) -> Result<&'a str, Error> {
    v.as_str().ok_or_else(|| wrong(path, "a string", v))
}

fn numbers(v: &Value, path: &str, n: usize, what: &str) -> Result<Vec<f64>, Error> {
    let arr = v.as_array().ok_or_else(|| wrong(path, &format!("an array {what}"), v))?;
    if arr.len() != n {
        return Err(Error::def(path, format!("expected {n} numbers {what}, found {}", arr.len())));
    }
    arr.iter().enumerate().map(|(i, x)| num(x, &format!("{path}[{i}]"))).collect()
}

fn named<T>(
    t: &Table,
    path: &str,
    key: &str,
    parse: impl Fn(&str) -> Option<T>,
    names: &str,
) -> Result<Option<T>, Error> {
    let Some(v) = t.get(key) else { return Ok(None) };
    let at = join(path, key);
    let s = string(v, &at)?;
    parse(s)
        .map(Some)
        .ok_or_else(|| Error::def(at, format!("unknown value `{s}` (expected one of: {names})")))
}

fn shape(t: &Table, path: &str) -> Result<Shape, Error> {
    let present: Vec<&str> = SHAPE_KEYS.iter().copied().filter(|k| t.contains_key(*k)).collect();
    let key = match present.as_slice() {
        [k] => *k,
        [] => {
            return Err(Error::def(
                path,
                format!("a term needs one shape key (one of: {})", SHAPE_KEYS.join(", ")),
            ));
        }
        many => {
            return Err(Error::def(
                path,
                format!("a term has one shape, found {}", many.join(" and ")),
            ));
        }
    };
    let at = join(path, key);
    let v = &t[key];
    let s = match key {
        "falling" | "rising" | "rectangle" => {
            let p = numbers(v, &at, 2, "[start, end]")?;
            let (start, end) = (p[0], p[1]);
            match key {
                "falling" => Shape::Falling { start, end },
                "rising" => Shape::Rising { start, end },
                _ => Shape::Rectangle { start, end },
            }
        }
        "triangle" => {
            let p = numbers(v, &at, 3, "[a, b, c]")?;
            Shape::Triangle { a: p[0], b: p[1], c: p[2] }
        }
        "trapezoid" => {
            let p = numbers(v, &at, 4, "[a, b, c, d]")?;
            Shape::Trapezoid { a: p[0], b: p[1], c: p[2], d: p[3] }
        }
        "points" => {
            let arr = v.as_array().ok_or_else(|| wrong(&at, "an array of [x, y] pairs", v))?;
            let mut pts = Vec::with_capacity(arr.len());
            for (i, p) in arr.iter().enumerate() {
                let xy = numbers(p, &format!("{at}[{i}]"), 2, "[x, y]")?;
                pts.push((xy[0], xy[1]));
            }
            Shape::Points(pts)
        }
        "singleton" => Shape::Singleton(num(v, &at)?),
        "gaussian" => {
            let p = numbers(v, &at, 2, "[mean, sigma]")?;
            Shape::Gaussian { mean: p[0], sigma: p[1] }
        }
        "bell" => {
            let p = numbers(v, &at, 3, "[center, width, slope]")?;
            Shape::Bell { center: p[0], width: p[1], slope: p[2] }
        }
        _ => {
            let p = numbers(v, &at, 2, "[center, slope]")?;
            Shape::Sigmoid { center: p[0], slope: p[1] }
        }
    };
    s.validate().map_err(|m| Error::def(at, m))?;
    Ok(s)
}

/// Common part of inputs and outputs: name, range, terms. Returns the path by name.
fn variable(t: &Table, path: &str) -> Result<(String, String, f64, f64, Vec<Term>), Error> {
    let name = string(
        t.get("name").ok_or_else(|| Error::def(join(path, "name"), "missing key"))?,
        &join(path, "name"),
    )?
    .to_string();
    // Once the name is known, paths use it: `input[time]` rather than `input[0]`.
    let base =
        path.rsplit_once('[').map_or(path.to_string(), |(head, _)| format!("{head}[{name}]"));
    let range_path = join(&base, "range");
    let range = t.get("range").ok_or_else(|| Error::def(&range_path, "missing key"))?;
    let r = numbers(range, &range_path, 2, "[min, max]")?;
    let terms_path = join(&base, "terms");
    let terms_v = t.get("terms").ok_or_else(|| Error::def(&terms_path, "missing key"))?;
    let arr = terms_v.as_array().ok_or_else(|| wrong(&terms_path, "an array of terms", terms_v))?;
    let mut terms = Vec::with_capacity(arr.len());
    for (i, tv) in arr.iter().enumerate() {
        let ipath = format!("{terms_path}[{i}]");
        let tt = tv.as_table().ok_or_else(|| wrong(&ipath, "a table", tv))?;
        let mut keys = vec!["name"];
        keys.extend_from_slice(SHAPE_KEYS);
        let tname = string(
            tt.get("name").ok_or_else(|| Error::def(join(&ipath, "name"), "missing key"))?,
            &join(&ipath, "name"),
        )?;
        let tpath = format!("{terms_path}[{tname}]");
        only_keys(tt, &tpath, &keys)?;
        terms.push(Term { name: tname.to_string(), shape: shape(tt, &tpath)? });
    }
    Ok((base, name, r[0], r[1], terms))
}

fn tables<'a>(root: &'a Table, key: &str) -> Result<Vec<&'a Table>, Error> {
    match root.get(key) {
        None => Ok(Vec::new()),
        Some(Value::Array(a)) => a
            .iter()
            .enumerate()
            .map(|(i, v)| v.as_table().ok_or_else(|| wrong(&format!("{key}[{i}]"), "a table", v)))
            .collect(),
        Some(Value::Table(t)) => Ok(vec![t]),
        Some(other) => Err(wrong(key, &format!("an array of tables ([[{key}]])"), other)),
    }
}

impl EngineDef {
    /// Parses a definition from TOML text (see the [format](crate::load)).
    pub fn from_toml_str(text: &str) -> Result<EngineDef, Error> {
        let table: Table = text.parse().map_err(|e: toml::de::Error| Error::Toml {
            message: e.to_string().trim_end().to_string(),
        })?;
        EngineDef::from_toml_table(&table)
    }

    /// Reads a definition from an already-parsed TOML table, e.g. the `[fis]` section of a
    /// larger configuration (prefix errors with [`Error::in_section`]).
    pub fn from_toml_table(root: &Table) -> Result<EngineDef, Error> {
        only_keys(root, "", ENGINE_KEYS)?;
        let mut def = EngineDef::new(match root.get("name") {
            Some(v) => string(v, "name")?,
            None => "engine",
        });
        if let Some(v) = root.get("description") {
            string(v, "description")?;
        }
        if let Some(op) = named(root, "", "and", AndOp::from_name, &AndOp::names())? {
            def.and = op;
        }
        if let Some(op) = named(root, "", "or", OrOp::from_name, &OrOp::names())? {
            def.or = op;
        }
        if let Some(op) =
            named(root, "", "implication", Implication::from_name, &Implication::names())?
        {
            def.implication = op;
        }
        if let Some(v) = root.get("rules") {
            let arr = v.as_array().ok_or_else(|| wrong("rules", "an array of strings", v))?;
            for (i, r) in arr.iter().enumerate() {
                def.rules.push(string(r, &format!("rules[{i}]"))?.to_string());
            }
        }
        for (i, t) in tables(root, "input")?.into_iter().enumerate() {
            let path = format!("input[{i}]");
            only_keys(t, &path, INPUT_KEYS)?;
            let (base, name, min, max, terms) = variable(t, &path)?;
            let mut v = InputVariable::new(name, min, max);
            v.terms = terms;
            if let Some(p) =
                named(t, &base, "out_of_range", OutOfRange::from_name, &OutOfRange::names())?
            {
                v.out_of_range = p;
            }
            def.inputs.push(v);
        }
        for (i, t) in tables(root, "output")?.into_iter().enumerate() {
            let path = format!("output[{i}]");
            only_keys(t, &path, OUTPUT_KEYS)?;
            let (base, name, min, max, terms) = variable(t, &path)?;
            let mut v = OutputVariable::new(name, min, max);
            v.terms = terms;
            if let Some(a) =
                named(t, &base, "aggregation", Aggregation::from_name, &Aggregation::names())?
            {
                v.aggregation = a;
            }
            if let Some(d) =
                named(t, &base, "defuzzifier", Defuzzifier::from_name, &Defuzzifier::names())?
            {
                v.defuzzifier = d;
            }
            let resolution = match t.get("resolution") {
                None => None,
                Some(Value::Integer(n)) if *n >= 1 => usize::try_from(*n).ok(),
                Some(other) => {
                    return Err(Error::def(
                        join(&base, "resolution"),
                        format!("expected a positive integer, found {other}"),
                    ));
                }
            };
            let tolerance =
                t.get("tolerance").map(|x| num(x, &join(&base, "tolerance"))).transpose()?;
            let integration =
                t.get("integration").map(|x| string(x, &join(&base, "integration"))).transpose()?;
            v.integration = match integration.unwrap_or("exact") {
                "exact" => {
                    if resolution.is_some() {
                        return Err(Error::def(
                            join(&base, "resolution"),
                            "only used with integration = \"midpoint\"",
                        ));
                    }
                    Integration::Exact { tolerance: tolerance.unwrap_or(DEFAULT_TOLERANCE) }
                }
                "midpoint" => {
                    if tolerance.is_some() {
                        return Err(Error::def(
                            join(&base, "tolerance"),
                            "only used with integration = \"exact\"",
                        ));
                    }
                    Integration::Midpoint {
                        resolution: resolution.ok_or_else(|| {
                            Error::def(join(&base, "resolution"), "integration = \"midpoint\" needs a resolution (fuzzylite's default is 1000)")
                        })?,
                    }
                }
                other => {
                    return Err(Error::def(
                        join(&base, "integration"),
                        format!("unknown value `{other}` (expected one of: exact, midpoint)"),
                    ));
                }
            };
            let default = t.get("default").map(|x| num(x, &join(&base, "default"))).transpose()?;
            let policy =
                t.get("no_rule").map(|x| string(x, &join(&base, "no_rule"))).transpose()?;
            v.no_rule = match policy.unwrap_or("error") {
                "error" => NoRuleFired::Error,
                "nan" => NoRuleFired::Nan,
                "default" => NoRuleFired::Default(default.ok_or_else(|| {
                    Error::def(
                        join(&base, "default"),
                        "no_rule = \"default\" needs a default value",
                    )
                })?),
                "hold_previous" => NoRuleFired::HoldPrevious { initial: default },
                other => {
                    return Err(Error::def(
                        join(&base, "no_rule"),
                        format!(
                            "unknown value `{other}` (expected one of: error, nan, default, hold_previous)"
                        ),
                    ));
                }
            };
            if default.is_some() && matches!(v.no_rule, NoRuleFired::Error | NoRuleFired::Nan) {
                return Err(Error::def(
                    join(&base, "default"),
                    format!("not used with no_rule = \"{}\"", v.no_rule.name()),
                ));
            }
            def.outputs.push(v);
        }
        Ok(def)
    }
}

impl Engine {
    /// Parses, validates and compiles an engine from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Engine, Error> {
        Engine::new(EngineDef::from_toml_str(text)?)
    }

    /// Reads, validates and compiles an engine from a parsed TOML table; errors are prefixed
    /// with `section` (e.g. `fis`) so they name the key in the enclosing file.
    pub fn from_toml_table(table: &Table, section: &str) -> Result<Engine, Error> {
        EngineDef::from_toml_table(table).and_then(Engine::new).map_err(|e| e.in_section(section))
    }
}
