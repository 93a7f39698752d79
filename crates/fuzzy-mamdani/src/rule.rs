//! The rule language.
//!
//! ```text
//! rule       := "if" expr "then" consequent ("and" consequent)* ("with" weight)?
//! expr       := conj ("or" conj)*
//! conj       := unary ("and" unary)*
//! unary      := "not" unary | "(" expr ")" | input "is" ["not"] term
//! consequent := output "is" term
//! ```
//!
//! `and` binds tighter than `or`; `not x` is `1 - x`. Keywords are case-insensitive; names are
//! `[A-Za-z_][A-Za-z0-9_]*` and case-sensitive. The weight, in `[0, 1]`, multiplies the
//! rule's firing strength.

use crate::Error;

/// One step of a compiled antecedent, evaluated on a stack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Node {
    /// Push the membership at this index of the engine's membership table (optionally
    /// complemented).
    Prop {
        mu: usize,
        negate: bool,
    },
    Not,
    And,
    Or,
}

#[derive(Debug, Clone)]
pub(crate) struct CompiledRule {
    pub program: Vec<Node>,
    pub depth: usize,
    pub weight: f64,
    /// (output index, term index) per consequent.
    pub consequents: Vec<(usize, usize)>,
}

/// What the parser needs to know about a variable.
pub(crate) struct VarNames<'a> {
    pub name: &'a str,
    pub terms: Vec<&'a str>,
    /// Offset of this variable's first term in the membership table (inputs only).
    pub mu_offset: usize,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Word(String),
    Number(f64),
    Open,
    Close,
}

struct Lexer {
    toks: Vec<(Tok, usize)>,
}

fn lex(text: &str) -> Result<Lexer, (usize, String)> {
    let chars: Vec<char> = text.chars().collect();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c == '(' {
            toks.push((Tok::Open, col));
            i += 1;
        } else if c == ')' {
            toks.push((Tok::Close, col));
            i += 1;
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            toks.push((Tok::Word(chars[start..i].iter().collect()), col));
        } else if c.is_ascii_digit() || c == '.' || c == '-' || c == '+' {
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_digit() || matches!(chars[i], '.' | 'e' | 'E' | '-' | '+'))
            {
                i += 1;
            }
            let s: String = chars[start..i].iter().collect();
            match s.parse::<f64>() {
                Ok(v) => toks.push((Tok::Number(v), col)),
                Err(_) => return Err((col, format!("`{s}` is not a number"))),
            }
        } else {
            return Err((col, format!("unexpected character `{c}`")));
        }
    }
    Ok(Lexer { toks })
}

struct Parser<'a> {
    toks: Vec<(Tok, usize)>,
    pos: usize,
    end_col: usize,
    inputs: &'a [VarNames<'a>],
    outputs: &'a [VarNames<'a>],
    program: Vec<Node>,
    depth: usize,
    max_depth: usize,
}

type PResult<T> = Result<T, (usize, String)>;

fn is_kw(tok: &Tok, kw: &str) -> bool {
    matches!(tok, Tok::Word(w) if w.eq_ignore_ascii_case(kw))
}

const KEYWORDS: [&str; 7] = ["if", "then", "and", "or", "not", "is", "with"];

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<&(Tok, usize)> {
        self.toks.get(self.pos)
    }

    fn col(&self) -> usize {
        self.peek().map_or(self.end_col, |t| t.1)
    }

    fn describe(&self) -> String {
        match self.peek() {
            None => "the end of the rule".into(),
            Some((Tok::Word(w), _)) => format!("`{w}`"),
            Some((Tok::Number(v), _)) => format!("`{v}`"),
            Some((Tok::Open, _)) => "`(`".into(),
            Some((Tok::Close, _)) => "`)`".into(),
        }
    }

    fn expect_kw(&mut self, kw: &str) -> PResult<()> {
        match self.peek() {
            Some((t, _)) if is_kw(t, kw) => {
                self.pos += 1;
                Ok(())
            }
            _ => Err((self.col(), format!("expected `{kw}`, found {}", self.describe()))),
        }
    }

    fn accept_kw(&mut self, kw: &str) -> bool {
        if self.peek().is_some_and(|(t, _)| is_kw(t, kw)) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn name(&mut self, what: &str) -> PResult<(String, usize)> {
        match self.peek().cloned() {
            Some((Tok::Word(w), col)) if !KEYWORDS.iter().any(|k| w.eq_ignore_ascii_case(k)) => {
                self.pos += 1;
                Ok((w, col))
            }
            _ => Err((self.col(), format!("expected {what}, found {}", self.describe()))),
        }
    }

    fn push(&mut self, node: Node) {
        match node {
            Node::Prop { .. } => {
                self.depth += 1;
                self.max_depth = self.max_depth.max(self.depth);
            }
            Node::And | Node::Or => self.depth -= 1,
            Node::Not => {}
        }
        self.program.push(node);
    }

    fn expr(&mut self) -> PResult<()> {
        self.conj()?;
        while self.accept_kw("or") {
            self.conj()?;
            self.push(Node::Or);
        }
        Ok(())
    }

    fn conj(&mut self) -> PResult<()> {
        self.unary()?;
        while self.peek().is_some_and(|(t, _)| is_kw(t, "and")) {
            self.pos += 1;
            self.unary()?;
            self.push(Node::And);
        }
        Ok(())
    }

    fn unary(&mut self) -> PResult<()> {
        if self.accept_kw("not") {
            self.unary()?;
            self.push(Node::Not);
            return Ok(());
        }
        if let Some((Tok::Open, col)) = self.peek().cloned() {
            self.pos += 1;
            self.expr()?;
            return match self.peek() {
                Some((Tok::Close, _)) => {
                    self.pos += 1;
                    Ok(())
                }
                _ => Err((
                    self.col(),
                    format!(
                        "expected `)` to close the `(` at column {col}, found {}",
                        self.describe()
                    ),
                )),
            };
        }
        let (var, vcol) = self.name("an input variable")?;
        let Some(v) = self.inputs.iter().find(|v| v.name == var) else {
            let msg = if self.outputs.iter().any(|o| o.name == var) {
                format!("`{var}` is an output variable; antecedents name input variables")
            } else {
                format!(
                    "unknown input variable `{var}` (inputs: {})",
                    self.inputs.iter().map(|v| v.name).collect::<Vec<_>>().join(", ")
                )
            };
            return Err((vcol, msg));
        };
        self.expect_kw("is")?;
        let negate = self.accept_kw("not");
        let (term, tcol) = self.name("a term name")?;
        let Some(t) = v.terms.iter().position(|t| *t == term) else {
            return Err((
                tcol,
                format!("unknown term `{term}` of `{var}` (terms: {})", v.terms.join(", ")),
            ));
        };
        self.push(Node::Prop { mu: v.mu_offset + t, negate });
        Ok(())
    }

    fn consequent(&mut self) -> PResult<(usize, usize)> {
        let (var, vcol) = self.name("an output variable")?;
        let Some(o) = self.outputs.iter().position(|v| v.name == var) else {
            let msg = if self.inputs.iter().any(|i| i.name == var) {
                format!("`{var}` is an input variable; consequents name output variables")
            } else {
                format!(
                    "unknown output variable `{var}` (outputs: {})",
                    self.outputs.iter().map(|v| v.name).collect::<Vec<_>>().join(", ")
                )
            };
            return Err((vcol, msg));
        };
        self.expect_kw("is")?;
        let (term, tcol) = self.name("a term name")?;
        let Some(t) = self.outputs[o].terms.iter().position(|t| *t == term) else {
            return Err((
                tcol,
                format!(
                    "unknown term `{term}` of `{var}` (terms: {})",
                    self.outputs[o].terms.join(", ")
                ),
            ));
        };
        Ok((o, t))
    }
}

/// Parses and resolves one rule. `path` is its key path (`rules[3]`).
pub(crate) fn compile(
    text: &str,
    path: &str,
    inputs: &[VarNames<'_>],
    outputs: &[VarNames<'_>],
) -> Result<CompiledRule, Error> {
    let fail = |(column, message): (usize, String)| Error::Rule {
        path: path.to_string(),
        text: text.to_string(),
        column,
        message,
    };
    let lexer = lex(text).map_err(fail)?;
    let mut p = Parser {
        toks: lexer.toks,
        pos: 0,
        end_col: text.chars().count() + 1,
        inputs,
        outputs,
        program: Vec::new(),
        depth: 0,
        max_depth: 0,
    };
    let body = (|| -> PResult<CompiledRule> {
        p.expect_kw("if")?;
        p.expr()?;
        p.expect_kw("then")?;
        let mut consequents = vec![p.consequent()?];
        while p.accept_kw("and") {
            let c = p.consequent()?;
            if consequents.contains(&c) {
                return Err((p.col(), "the same consequent appears twice".into()));
            }
            consequents.push(c);
        }
        let mut weight = 1.0;
        if p.accept_kw("with") {
            let col = p.col();
            match p.peek().cloned() {
                Some((Tok::Number(w), _)) => {
                    p.pos += 1;
                    if !(0.0..=1.0).contains(&w) {
                        return Err((col, format!("weight must be in [0, 1], found {w}")));
                    }
                    weight = w;
                }
                _ => return Err((col, format!("expected a weight, found {}", p.describe()))),
            }
        }
        if p.peek().is_some() {
            return Err((p.col(), format!("expected the end of the rule, found {}", p.describe())));
        }
        Ok(CompiledRule {
            program: std::mem::take(&mut p.program),
            depth: p.max_depth,
            weight,
            consequents,
        })
    })();
    body.map_err(fail)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars() -> (Vec<VarNames<'static>>, Vec<VarNames<'static>>) {
        (
            vec![
                VarNames { name: "time", terms: vec!["low", "high"], mu_offset: 0 },
                VarNames { name: "error", terms: vec!["low", "high"], mu_offset: 2 },
            ],
            vec![VarNames { name: "performance", terms: vec!["bad", "good"], mu_offset: 0 }],
        )
    }

    fn ok(text: &str) -> CompiledRule {
        let (i, o) = vars();
        match compile(text, "rules[0]", &i, &o) {
            Ok(r) => r,
            Err(e) => panic!("{text}: {e}"),
        }
    }

    /// Asserts the rule is refused at `column` with a message containing `needle`.
    fn bad(text: &str, column: usize, needle: &str) {
        let (i, o) = vars();
        match compile(text, "rules[0]", &i, &o) {
            Err(Error::Rule { column: c, message, .. }) => {
                assert_eq!(c, column, "{text}: {message}");
                assert!(message.contains(needle), "{text}: `{message}` lacks `{needle}`");
            }
            other => panic!("{text}: expected a rule error, got {other:?}"),
        }
    }

    #[test]
    fn precedence_and_binds_tighter_than_or() {
        let r = ok("if time is low or error is low and time is high then performance is good");
        use Node::*;
        assert_eq!(
            r.program,
            vec![
                Prop { mu: 0, negate: false },
                Prop { mu: 2, negate: false },
                Prop { mu: 1, negate: false },
                And,
                Or
            ]
        );
        assert_eq!(r.depth, 3);
    }

    #[test]
    fn not_parentheses_weight_and_several_consequents() {
        let r = ok("IF not (time is low or error is not high) THEN performance is bad and \
                    performance is good WITH 0.5");
        assert_eq!(r.weight, 0.5);
        assert_eq!(r.consequents, vec![(0, 0), (0, 1)]);
        assert_eq!(r.program.last(), Some(&Node::Not));
        assert!(r.program.contains(&Node::Prop { mu: 3, negate: true }));
    }

    #[test]
    fn errors_name_the_column() {
        bad("if tme is low then performance is good", 4, "unknown input variable `tme`");
        bad("if time is lo then performance is good", 12, "unknown term `lo` of `time`");
        bad("if time is low then performance is great", 36, "unknown term `great`");
        bad("if time is low then speed is good", 21, "unknown output variable `speed`");
        bad("if performance is good then performance is good", 4, "is an output variable");
        bad("if time is low then time is low", 21, "is an input variable");
        bad("time is low then performance is good", 1, "expected `if`");
        bad("if time low then performance is good", 9, "expected `is`");
        bad("if (time is low then performance is good", 17, "expected `)`");
        bad("if time is low then performance is good with 2", 46, "weight must be in [0, 1]");
        bad("if time is low then performance is good with", 45, "expected a weight");
        bad("if time is low then performance is good extra", 41, "expected the end");
        bad("if time is low # then", 16, "unexpected character `#`");
        bad("if time is low and then performance is good", 20, "expected an input variable");
    }
}
