//! Reading one TOML section with key-path errors: unknown keys refused, types and ranges
//! checked, every message naming `section.key` and the bad value.

use toml::{Table, Value};

/// A configuration error: the key path and what is wrong with its value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct KeyError {
    /// Dotted key path, e.g. `ekf.gate_nis`.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl KeyError {
    /// An error at `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        KeyError { path: path.into(), message: message.into() }
    }
}

/// A view of one table at a key path.
#[derive(Debug, Clone)]
pub struct Section<'a> {
    /// `None` when the section is absent (every key takes its default).
    table: Option<&'a Table>,
    /// Dotted path of the section (`surf`, `surf.tracker`).
    path: String,
}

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

impl<'a> Section<'a> {
    /// The section `path` (its table, or an empty one when absent, so defaults apply).
    pub fn of(root: &'a Table, path: &str) -> Result<Self, KeyError> {
        Self::at(Some(root), path.to_string(), path)
    }

    /// The sub-table `key` of this section (`[surf.tracker]` inside `[surf]`), absent when
    /// this section or the key is.
    pub fn child(&self, key: &str) -> Result<Section<'a>, KeyError> {
        Self::at(self.table, self.key_path(key), key)
    }

    fn at(parent: Option<&'a Table>, path: String, key: &str) -> Result<Self, KeyError> {
        match parent.and_then(|t| t.get(key)) {
            None => Ok(Section { table: None, path }),
            Some(Value::Table(t)) => Ok(Section { table: Some(t), path }),
            Some(v) => {
                let message = format!("expected a table, found {}", type_name(v));
                Err(KeyError::new(path, message))
            }
        }
    }

    /// The section's dotted path.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Whether the section is present with at least one key.
    pub fn is_present(&self) -> bool {
        self.table.is_some_and(|t| !t.is_empty())
    }

    /// The raw table, when present.
    pub fn table(&self) -> Option<&'a Table> {
        self.table
    }

    fn get(&self, key: &str) -> Option<&'a Value> {
        self.table.and_then(|t| t.get(key))
    }

    /// The key path of `key` in this section.
    pub fn key_path(&self, key: &str) -> String {
        format!("{}.{key}", self.path)
    }

    /// Refuses keys not in `allowed`.
    pub fn only(&self, allowed: &[&str]) -> Result<(), KeyError> {
        match self.table.and_then(|t| t.keys().find(|k| !allowed.contains(&k.as_str()))) {
            Some(k) => Err(KeyError::new(
                self.key_path(k),
                format!("unknown key (expected one of: {})", allowed.join(", ")),
            )),
            None => Ok(()),
        }
    }

    /// A number (integers accepted), or `default` when absent. Must be finite.
    pub fn f64_or(&self, key: &str, default: f64) -> Result<f64, KeyError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Float(f)) if f.is_finite() => Ok(*f),
            Some(Value::Float(f)) => {
                Err(KeyError::new(self.key_path(key), format!("must be finite, found {f}")))
            }
            #[allow(clippy::cast_precision_loss, reason = "configuration integers are small")]
            Some(Value::Integer(i)) => Ok(*i as f64),
            Some(v) => Err(KeyError::new(
                self.key_path(key),
                format!("expected a number, found {}", type_name(v)),
            )),
        }
    }

    /// A number that must lie in `(lo, hi)` (open) when `open`, else `[lo, hi]`.
    pub fn f64_in(
        &self,
        key: &str,
        default: f64,
        lo: f64,
        hi: f64,
        open: bool,
    ) -> Result<f64, KeyError> {
        let v = self.f64_or(key, default)?;
        let ok = if open { v > lo && v < hi } else { v >= lo && v <= hi };
        if !ok {
            let (l, r) = if open { ('(', ')') } else { ('[', ']') };
            return Err(KeyError::new(
                self.key_path(key),
                format!("must be in {l}{lo}, {hi}{r}, found {v}"),
            ));
        }
        Ok(v)
    }

    /// A positive number (> 0).
    pub fn positive(&self, key: &str, default: f64) -> Result<f64, KeyError> {
        let v = self.f64_or(key, default)?;
        if v <= 0.0 {
            return Err(KeyError::new(self.key_path(key), format!("must be > 0, found {v}")));
        }
        Ok(v)
    }

    /// A non-negative integer, or `default` when absent.
    pub fn usize_or(&self, key: &str, default: usize) -> Result<usize, KeyError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Integer(i)) => usize::try_from(*i).map_err(|_| {
                KeyError::new(
                    self.key_path(key),
                    format!("must be a non-negative integer, found {i}"),
                )
            }),
            Some(v) => Err(KeyError::new(
                self.key_path(key),
                format!("expected an integer, found {}", type_name(v)),
            )),
        }
    }

    /// An optional non-negative integer (absent: `None`).
    pub fn usize_opt(&self, key: &str) -> Result<Option<usize>, KeyError> {
        if self.get(key).is_some() { self.usize_or(key, 0).map(Some) } else { Ok(None) }
    }

    /// An optional number (absent: `None`).
    pub fn f64_opt(&self, key: &str) -> Result<Option<f64>, KeyError> {
        if self.get(key).is_some() { self.f64_or(key, 0.0).map(Some) } else { Ok(None) }
    }

    /// An optional number with a default: absent gives `default`, `false` turns it off
    /// (`None`), a number sets it.
    pub fn f64_or_off(&self, key: &str, default: Option<f64>) -> Result<Option<f64>, KeyError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Boolean(false)) => Ok(None),
            Some(Value::Boolean(true)) => Err(KeyError::new(
                self.key_path(key),
                "expected a number, or false to turn it off, found true",
            )),
            Some(_) => self.f64_or(key, 0.0).map(Some),
        }
    }

    /// A boolean, or `default` when absent.
    pub fn bool_or(&self, key: &str, default: bool) -> Result<bool, KeyError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Boolean(b)) => Ok(*b),
            Some(v) => Err(KeyError::new(
                self.key_path(key),
                format!("expected true or false, found {}", type_name(v)),
            )),
        }
    }

    /// A string that must be one of `choices`, or `default` when absent.
    pub fn choice<'c>(
        &self,
        key: &str,
        default: &'c str,
        choices: &[&'c str],
    ) -> Result<&'c str, KeyError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::String(s)) => choices.iter().copied().find(|c| c == s).ok_or_else(|| {
                KeyError::new(
                    self.key_path(key),
                    format!("unknown value `{s}` (expected one of: {})", choices.join(", ")),
                )
            }),
            Some(v) => Err(KeyError::new(
                self.key_path(key),
                format!("expected a string, found {}", type_name(v)),
            )),
        }
    }

    /// A list of strings, or `default` when absent.
    pub fn strings_or(&self, key: &str, default: &[&str]) -> Result<Vec<String>, KeyError> {
        match self.get(key) {
            None => Ok(default.iter().map(|s| (*s).to_string()).collect()),
            Some(Value::Array(a)) => a
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    v.as_str().map(str::to_string).ok_or_else(|| {
                        KeyError::new(
                            format!("{}[{i}]", self.key_path(key)),
                            format!("expected a string, found {}", type_name(v)),
                        )
                    })
                })
                .collect(),
            Some(v) => Err(KeyError::new(
                self.key_path(key),
                format!("expected an array of strings, found {}", type_name(v)),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(text: &str) -> Table {
        text.parse().unwrap()
    }

    #[test]
    fn errors_name_the_key_path_and_value() {
        let t = section("[ekf]\ngate_nis = -1.0\nmode = \"fast\"\nlist = [1]\nn = -3\n");
        let s = Section::of(&t, "ekf").unwrap();
        assert_eq!(
            s.positive("gate_nis", 1.0).unwrap_err().to_string(),
            "ekf.gate_nis: must be > 0, found -1"
        );
        assert_eq!(
            s.choice("mode", "slow", &["slow", "exact"]).unwrap_err().to_string(),
            "ekf.mode: unknown value `fast` (expected one of: slow, exact)"
        );
        assert_eq!(
            s.strings_or("list", &[]).unwrap_err().to_string(),
            "ekf.list[0]: expected a string, found an integer"
        );
        assert_eq!(
            s.usize_or("n", 0).unwrap_err().to_string(),
            "ekf.n: must be a non-negative integer, found -3"
        );
        assert_eq!(
            s.only(&["gate_nis", "mode", "list"]).unwrap_err().to_string(),
            "ekf.n: unknown key (expected one of: gate_nis, mode, list)"
        );
        assert_eq!(
            s.f64_in("gate_nis", 0.0, 0.0, 1.0, true).unwrap_err().to_string(),
            "ekf.gate_nis: must be in (0, 1), found -1"
        );
    }

    #[test]
    fn absent_sections_and_keys_take_defaults() {
        let t = section("");
        let s = Section::of(&t, "reconf").unwrap();
        assert!(!s.is_present());
        assert_eq!(s.f64_or("threshold", 0.5).unwrap(), 0.5);
        assert_eq!(s.usize_opt("x").unwrap(), None);
        assert_eq!(s.strings_or("order", &["surf", "saliency"]).unwrap(), vec!["surf", "saliency"]);
        let t = section("reconf = 3\n");
        assert_eq!(
            Section::of(&t, "reconf").unwrap_err().to_string(),
            "reconf: expected a table, found an integer"
        );
    }
}
