//! The substitution grammar of ROS 2 launch frontends (`$(name arg ...)`).
//!
//! Mirrors `launch/share/launch/frontend/grammar.lark` (Jazzy): a template is text and
//! substitutions; a substitution is `$(` identifier, then space-separated arguments, then `)`;
//! an argument is made of text and nested substitutions, or (at the top level) a single- or
//! double-quoted template, which may contain spaces and parentheses. A backslash escapes the
//! next character (`\$(` is literal text) and is removed, as `replace_escaped_characters` does.
//!
//! ```
//! use hoppy_launch::subst::{parse, Part};
//! let t = parse("$(find-pkg-share hoppy_description)/urdf/hoppy.urdf")?;
//! assert!(matches!(&t[0], Part::Sub(s) if s.name == "find-pkg-share"));
//! assert_eq!(t[1], Part::Text("/urdf/hoppy.urdf".into()));
//! # Ok::<(), String>(())
//! ```

use std::fmt;

/// A parsed template: text and substitutions, concatenated when evaluated.
pub type Template = Vec<Part>;

/// One piece of a template.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Part {
    /// Literal text (escapes already removed).
    Text(String),
    /// A substitution.
    Sub(Substitution),
}

/// A substitution `$(name arg1 arg2 ...)`; each argument is itself a template.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Substitution {
    /// The identifier, e.g. `var`, `env`, `find-pkg-share`.
    pub name: String,
    /// The arguments.
    pub args: Vec<Template>,
}

/// True if the template is plain text (no substitution).
pub fn is_literal(t: &[Part]) -> bool {
    t.iter().all(|p| matches!(p, Part::Text(_)))
}

/// The text of a template without substitutions (None if it has any).
pub fn literal_text(t: &[Part]) -> Option<String> {
    let mut s = String::new();
    for p in t {
        match p {
            Part::Text(x) => s.push_str(x),
            Part::Sub(_) => return None,
        }
    }
    Some(s)
}

/// Parses a template. Errors name the offset and what was expected.
pub fn parse(input: &str) -> Result<Template, String> {
    let chars: Vec<char> = input.chars().collect();
    let mut p = Parser { s: &chars, i: 0 };
    let t = p.fragments(None)?;
    if p.i != chars.len() {
        return Err(p.err("unexpected character"));
    }
    if t.is_empty() {
        return Ok(vec![Part::Text(String::new())]);
    }
    Ok(t)
}

struct Parser<'a> {
    s: &'a [char],
    i: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.s.get(self.i).copied()
    }

    fn at_sub(&self) -> bool {
        self.peek() == Some('$') && self.s.get(self.i + 1) == Some(&'(')
    }

    fn err(&self, what: &str) -> String {
        match self.peek() {
            Some(c) => format!("{what} `{c}` at offset {}", self.i),
            None => format!("{what}: unexpected end at offset {}", self.i),
        }
    }

    /// Text and substitutions until the end, or until the closing quote `quote`.
    fn fragments(&mut self, quote: Option<char>) -> Result<Template, String> {
        let mut out = Vec::new();
        let mut text = String::new();
        while let Some(c) = self.peek() {
            if self.at_sub() {
                flush(&mut text, &mut out);
                out.push(Part::Sub(self.substitution(quote)?));
                continue;
            }
            if Some(c) == quote {
                break;
            }
            self.i += 1;
            if c == '\\' {
                match self.peek() {
                    Some(n) => {
                        text.push(n);
                        self.i += 1;
                    }
                    None => text.push('\\'),
                }
            } else {
                text.push(c);
            }
        }
        flush(&mut text, &mut out);
        Ok(out)
    }

    /// `$(` IDENTIFIER (` ` value)* `)`; `quote` is the enclosing quoted template, if any.
    fn substitution(&mut self, quote: Option<char>) -> Result<Substitution, String> {
        self.i += 2; // "$("
        let start = self.i;
        while let Some(c) = self.peek() {
            let ok = if self.i == start {
                c.is_ascii_alphabetic()
            } else {
                c.is_ascii_alphanumeric() || c == '_' || c == '-'
            };
            if !ok {
                break;
            }
            self.i += 1;
        }
        if self.i == start {
            return Err(self.err("expected a substitution name after `$(`, found"));
        }
        let name: String = self.s[start..self.i].iter().collect();
        let mut args = Vec::new();
        loop {
            match self.peek() {
                Some(')') => {
                    self.i += 1;
                    return Ok(Substitution { name, args });
                }
                Some(' ') => {
                    while self.peek() == Some(' ') {
                        self.i += 1;
                    }
                    if self.peek() == Some(')') {
                        continue;
                    }
                    args.push(self.value(quote)?);
                }
                _ => {
                    return Err(self.err(&format!("in `$({name} ...)`: expected ` ` or `)`, found")))
                }
            }
        }
    }

    /// One substitution argument.
    fn value(&mut self, quote: Option<char>) -> Result<Template, String> {
        if quote.is_none() {
            if let Some(q @ ('\'' | '"')) = self.peek() {
                self.i += 1;
                let t = self.fragments(Some(q))?;
                if self.peek() != Some(q) {
                    return Err(self.err(&format!("expected closing {q}, found")));
                }
                self.i += 1;
                return Ok(t);
            }
        }
        let mut out = Vec::new();
        let mut text = String::new();
        while let Some(c) = self.peek() {
            if self.at_sub() {
                flush(&mut text, &mut out);
                out.push(Part::Sub(self.substitution(quote)?));
                continue;
            }
            let stop = c == ' '
                || c == '('
                || c == ')'
                || match quote {
                    None => c == '\'' || c == '"',
                    Some(q) => c == q,
                };
            if stop {
                break;
            }
            self.i += 1;
            if c == '\\' {
                match self.peek() {
                    Some(n) => {
                        text.push(n);
                        self.i += 1;
                    }
                    None => text.push('\\'),
                }
            } else {
                text.push(c);
            }
        }
        flush(&mut text, &mut out);
        if out.is_empty() {
            return Err(self.err("empty substitution argument before"));
        }
        Ok(out)
    }
}

fn flush(text: &mut String, out: &mut Template) {
    if !text.is_empty() {
        out.push(Part::Text(std::mem::take(text)));
    }
}

/// Shows a template back in launch syntax (for messages).
pub struct Show<'a>(pub &'a [Part]);

impl fmt::Display for Show<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for p in self.0 {
            match p {
                Part::Text(t) => f.write_str(t)?,
                Part::Sub(s) => {
                    write!(f, "$({}", s.name)?;
                    for a in &s.args {
                        if a.iter()
                            .any(|p| matches!(p, Part::Text(t) if t.contains(' ')))
                        {
                            write!(f, " '{}'", Show(a))?;
                        } else {
                            write!(f, " {}", Show(a))?;
                        }
                    }
                    f.write_str(")")?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(s: &str) -> Part {
        Part::Text(s.into())
    }

    fn sub(name: &str, args: Vec<Template>) -> Part {
        Part::Sub(Substitution {
            name: name.into(),
            args,
        })
    }

    #[test]
    fn plain_text_and_empty() {
        assert_eq!(parse("hello world").unwrap(), vec![text("hello world")]);
        assert_eq!(parse("").unwrap(), vec![text("")]);
        // A `$` not followed by `(` is text.
        assert_eq!(parse("a$b").unwrap(), vec![text("a$b")]);
    }

    #[test]
    fn nested_substitutions_and_text() {
        let t = parse("pre $(var a)-$(env HOME /tmp)/x").unwrap();
        assert_eq!(
            t,
            vec![
                text("pre "),
                sub("var", vec![vec![text("a")]]),
                text("-"),
                sub("env", vec![vec![text("HOME")], vec![text("/tmp")]]),
                text("/x"),
            ]
        );
        let t = parse("$(var $(var which))").unwrap();
        assert_eq!(
            t,
            vec![sub(
                "var",
                vec![vec![sub("var", vec![vec![text("which")]])]]
            )]
        );
    }

    #[test]
    fn quoted_arguments_keep_spaces_and_may_be_empty() {
        let t = parse("$(equals '$(var f)' '')").unwrap();
        assert_eq!(
            t,
            vec![sub(
                "equals",
                vec![vec![sub("var", vec![vec![text("f")]])], vec![]]
            )]
        );
        let t = parse("$(var x \"a (b) c\")").unwrap();
        assert_eq!(
            t,
            vec![sub("var", vec![vec![text("x")], vec![text("a (b) c")]])]
        );
    }

    #[test]
    fn escapes_are_removed() {
        assert_eq!(parse(r"\$(var a)").unwrap(), vec![text("$(var a)")]);
        assert_eq!(
            parse(r"$(var a\)b)").unwrap(),
            vec![sub("var", vec![vec![text("a)b")]])]
        );
    }

    #[test]
    fn malformed_substitutions_are_errors() {
        for bad in ["$(var a", "$(", "$( var a)", "$(var 'a)", "$(9x)"] {
            assert!(parse(bad).is_err(), "{bad} should not parse");
        }
    }

    #[test]
    fn show_round_trips() {
        for s in [
            "a $(var b) c",
            "$(equals $(var a) 'x y')",
            "$(dirname)/f.xml",
        ] {
            let t = parse(s).unwrap();
            assert_eq!(parse(&Show(&t).to_string()).unwrap(), t, "{s}");
        }
    }
}
