//! Splitting `cmd=`, `args=`, `ros_args=` and `launch-prefix=` into arguments, as launch's
//! `ExecuteProcess._parse_cmdline` does: the text between substitutions is split with POSIX
//! shell rules (`shlex.split`), a substitution's result is never split, and pieces that touch
//! (no whitespace between them) form one argument.

use crate::subst::{Part, Substitution, Template};

/// A piece of one argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Piece {
    /// Literal text.
    Text(String),
    /// A substitution, evaluated later.
    Sub(Substitution),
}

/// `shlex.split(s)` (POSIX mode, no comments).
pub fn shlex_split(s: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut in_word = false;
    let mut it = s.chars().peekable();
    while let Some(c) = it.next() {
        match c {
            c if c.is_whitespace() => {
                if in_word {
                    out.push(std::mem::take(&mut cur));
                    in_word = false;
                }
            }
            '\'' => {
                in_word = true;
                loop {
                    match it.next() {
                        Some('\'') => break,
                        Some(ch) => cur.push(ch),
                        None => return Err(format!("no closing quotation in `{s}`")),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match it.next() {
                        Some('"') => break,
                        Some('\\') => match it.next() {
                            Some(ch @ ('"' | '\\')) => cur.push(ch),
                            Some(ch) => {
                                cur.push('\\');
                                cur.push(ch);
                            }
                            None => return Err(format!("no closing quotation in `{s}`")),
                        },
                        Some(ch) => cur.push(ch),
                        None => return Err(format!("no closing quotation in `{s}`")),
                    }
                }
            }
            '\\' => {
                in_word = true;
                match it.next() {
                    Some(ch) => cur.push(ch),
                    None => return Err(format!("no escaped character in `{s}`")),
                }
            }
            ch => {
                in_word = true;
                cur.push(ch);
            }
        }
    }
    if in_word {
        out.push(cur);
    }
    Ok(out)
}

/// Splits a template into arguments (each a list of pieces to concatenate).
pub fn split(template: &Template) -> Result<Vec<Vec<Piece>>, String> {
    let mut result: Vec<Vec<Piece>> = Vec::new();
    let mut arg: Vec<Piece> = Vec::new();
    let push = |result: &mut Vec<Vec<Piece>>, arg: &mut Vec<Piece>| {
        if !arg.is_empty() {
            result.push(std::mem::take(arg));
        }
    };
    for part in template {
        match part {
            Part::Sub(s) => arg.push(Piece::Sub(s.clone())),
            Part::Text(text) => {
                let tokens = shlex_split(text)?;
                if tokens.is_empty() {
                    push(&mut result, &mut arg);
                    continue;
                }
                if text.starts_with(char::is_whitespace) {
                    push(&mut result, &mut arg);
                }
                arg.push(Piece::Text(tokens[0].clone()));
                if tokens.len() > 1 {
                    push(&mut result, &mut arg);
                    for middle in &tokens[1..tokens.len() - 1] {
                        result.push(vec![Piece::Text(middle.clone())]);
                    }
                    arg.push(Piece::Text(tokens[tokens.len() - 1].clone()));
                }
                if text.ends_with(char::is_whitespace) {
                    push(&mut result, &mut arg);
                }
            }
        }
    }
    push(&mut result, &mut arg);
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::subst::parse;

    fn shape(cmd: &str) -> Vec<String> {
        split(&parse(cmd).unwrap())
            .unwrap()
            .into_iter()
            .map(|pieces| {
                pieces
                    .into_iter()
                    .map(|p| match p {
                        Piece::Text(t) => t,
                        Piece::Sub(s) => format!("<{}>", s.name),
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn shlex_rules() {
        assert_eq!(
            shlex_split("a 'b c' \"d \\\" e\" f\\ g").unwrap(),
            ["a", "b c", "d \" e", "f g"]
        );
        assert_eq!(shlex_split("  ").unwrap(), Vec::<String>::new());
        assert_eq!(shlex_split("''").unwrap(), [""]);
        assert!(shlex_split("'open").is_err());
    }

    #[test]
    fn substitutions_glue_to_adjacent_text() {
        assert_eq!(
            shape("$(exec-in-pkg hoppy hoppy_cli) record -o $(var bag) -a"),
            ["<exec-in-pkg>", "record", "-o", "<var>", "-a"]
        );
        assert_eq!(
            shape("$(find-pkg-share p)/x.yaml --flag"),
            ["<find-pkg-share>/x.yaml", "--flag"]
        );
        assert_eq!(shape("pre$(var a)post b"), ["pre<var>post", "b"]);
        assert_eq!(shape("$(var a) $(var b)"), ["<var>", "<var>"]);
        // As in ROS 2 launch, quotes cannot span a substitution.
        assert!(split(&parse("sh -c 'echo $(var a) done'").unwrap()).is_err());
        assert_eq!(
            shape("sh -c 'echo a; echo b'"),
            ["sh", "-c", "echo a; echo b"]
        );
    }
}
