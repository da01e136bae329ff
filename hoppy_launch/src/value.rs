//! Parameter values as ROS 2 launch types them, and the YAML it writes for them.
//!
//! `ros2 launch` reads an untyped `<param value="...">` with PyYAML's `safe_load` (YAML 1.1
//! rules: `yes`/`on` are booleans, `1e3` is a string, `1.0e+3` a float, `0755` octal), keeps
//! strings as strings, and accepts flat lists of one type. `type="float|int|bool|str"` coerces
//! instead, as Python's `float()`/`int()` do. The temporary parameter files it hands to nodes
//! are `yaml.dump` output; we write the same values (strings always single-quoted).
//!
//! ```
//! use hoppy_launch::value::{ParamType, ParamValue};
//! assert_eq!(ParamValue::from_yaml("1000"), Ok(ParamValue::Int(1000)));
//! assert_eq!(ParamValue::from_yaml("1.5"), Ok(ParamValue::Float(1.5)));
//! assert_eq!(ParamValue::from_yaml("1e3"), Ok(ParamValue::Str("1e3".into())));
//! assert_eq!(ParamValue::coerce("1", Some(ParamType::Float)), Ok(ParamValue::Float(1.0)));
//! assert_eq!(ParamValue::Float(1e-5).to_yaml(), "1.0e-05");
//! ```

use std::fmt::Write as _;

use serde::Serialize;

/// A typed parameter value (what a ROS 2 parameter can hold, byte arrays excepted).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// `bool`
    Bool(bool),
    /// `int64`
    Int(i64),
    /// `double`
    Float(f64),
    /// `string`
    Str(String),
    /// `bool[]`
    BoolList(Vec<bool>),
    /// `int64[]`
    IntList(Vec<i64>),
    /// `double[]`
    FloatList(Vec<f64>),
    /// `string[]`
    StrList(Vec<String>),
}

/// The `type` attribute of `<param>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ParamType {
    /// `str`
    Str,
    /// `int`
    Int,
    /// `float`
    Float,
    /// `bool`
    Bool,
    /// `list_of_str`
    ListOfStr,
    /// `list_of_int`
    ListOfInt,
    /// `list_of_float`
    ListOfFloat,
    /// `list_of_bool`
    ListOfBool,
}

impl ParamType {
    /// Parses a `type` attribute (`yaml` means "untyped", i.e. `None`).
    pub fn parse(s: &str) -> Result<Option<ParamType>, String> {
        Ok(Some(match s {
            "str" => Self::Str,
            "int" => Self::Int,
            "float" => Self::Float,
            "bool" => Self::Bool,
            "list_of_str" => Self::ListOfStr,
            "list_of_int" => Self::ListOfInt,
            "list_of_float" => Self::ListOfFloat,
            "list_of_bool" => Self::ListOfBool,
            "yaml" => return Ok(None),
            other => {
                return Err(format!(
                    "`{other}` (expected str, int, float, bool, list_of_str, list_of_int, \
                     list_of_float, list_of_bool or yaml)"
                ))
            }
        }))
    }
}

/// A scalar as PyYAML resolves it.
#[derive(Debug, Clone, PartialEq)]
enum Scalar {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
}

fn is_digits(s: &str, radix: u32) -> bool {
    !s.is_empty() && s.chars().all(|c| c == '_' || c.is_digit(radix))
}

fn strip_sign(s: &str) -> (bool, &str) {
    match s.as_bytes().first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    }
}

/// PyYAML's int resolver (sexagesimal excepted).
fn yaml_int(s: &str) -> Option<i64> {
    let (neg, body) = strip_sign(s);
    let clean = |t: &str| t.replace('_', "");
    let magnitude = if let Some(b) = body.strip_prefix("0b") {
        if !is_digits(b, 2) {
            return None;
        }
        i64::from_str_radix(&clean(b), 2).ok()?
    } else if let Some(h) = body.strip_prefix("0x") {
        if !is_digits(h, 16) {
            return None;
        }
        i64::from_str_radix(&clean(h), 16).ok()?
    } else if body == "0" {
        0
    } else if let Some(o) = body.strip_prefix('0') {
        if !is_digits(o, 8) {
            return None;
        }
        i64::from_str_radix(&clean(o), 8).ok()?
    } else {
        let first = body.chars().next()?;
        if !('1'..='9').contains(&first) || !is_digits(body, 10) {
            return None;
        }
        clean(body).parse().ok()?
    };
    Some(if neg { -magnitude } else { magnitude })
}

/// PyYAML's float resolver (sexagesimal excepted): a dot is required, an exponent needs a sign.
fn yaml_float(s: &str) -> Option<f64> {
    match s {
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" => return Some(f64::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => return Some(f64::NEG_INFINITY),
        ".nan" | ".NaN" | ".NAN" => return Some(f64::NAN),
        _ => {}
    }
    let (neg, body) = if s.starts_with('.') {
        (false, s)
    } else {
        strip_sign(s)
    };
    let (mantissa, exponent) = match body.find(['e', 'E']) {
        Some(i) => (&body[..i], Some(&body[i + 1..])),
        None => (body, None),
    };
    let (int_part, frac_part) = mantissa.split_once('.')?;
    let int_ok = if s.starts_with('.') {
        int_part.is_empty() && frac_part.starts_with(|c: char| c.is_ascii_digit())
    } else {
        int_part.starts_with(|c: char| c.is_ascii_digit()) && is_digits(int_part, 10)
    };
    if !int_ok || !(frac_part.is_empty() || is_digits(frac_part, 10)) {
        return None;
    }
    if let Some(e) = exponent {
        let (_, digits) = strip_sign(e);
        if !(e.starts_with(['+', '-'])
            && !digits.is_empty()
            && digits.chars().all(|c| c.is_ascii_digit()))
        {
            return None;
        }
    }
    let v: f64 = body.replace('_', "").parse().ok()?;
    Some(if neg { -v } else { v })
}

fn resolve_plain(s: &str) -> Scalar {
    match s {
        "" | "~" | "null" | "Null" | "NULL" => return Scalar::Null,
        "yes" | "Yes" | "YES" | "true" | "True" | "TRUE" | "on" | "On" | "ON" => {
            return Scalar::Bool(true)
        }
        "no" | "No" | "NO" | "false" | "False" | "FALSE" | "off" | "Off" | "OFF" => {
            return Scalar::Bool(false)
        }
        _ => {}
    }
    if let Some(i) = yaml_int(s) {
        return Scalar::Int(i);
    }
    if let Some(f) = yaml_float(s) {
        return Scalar::Float(f);
    }
    Scalar::Str(s.to_string())
}

/// A quoted YAML scalar ('...' with '' escapes, "..." with backslash escapes), if `s` is one.
fn unquote(s: &str) -> Option<Result<String, String>> {
    let q = s.chars().next()?;
    if (q != '\'' && q != '"') || s.len() < 2 || !s.ends_with(q) {
        return None;
    }
    let inner = &s[1..s.len() - 1];
    Some(if q == '\'' {
        Ok(inner.replace("''", "'"))
    } else {
        let mut out = String::new();
        let mut it = inner.chars();
        while let Some(c) = it.next() {
            if c != '\\' {
                out.push(c);
                continue;
            }
            match it.next() {
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some('"') => out.push('"'),
                Some('\\') => out.push('\\'),
                Some('/') => out.push('/'),
                Some(o) => return Some(Err(format!("unsupported escape `\\{o}` in {s}"))),
                None => return Some(Err(format!("dangling backslash in {s}"))),
            }
        }
        Ok(out)
    })
}

fn scalar(s: &str) -> Result<Scalar, String> {
    let s = s.trim();
    match unquote(s) {
        Some(r) => r.map(Scalar::Str),
        None => Ok(resolve_plain(s)),
    }
}

/// Splits a flow sequence body at top-level commas (quotes respected).
fn split_flow(body: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut quote = None;
    let mut start = 0;
    for (i, c) in body.char_indices() {
        match (quote, c) {
            (None, '\'' | '"') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, ',') => {
                out.push(&body[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&body[start..]);
    out
}

impl ParamValue {
    /// Types `text` as `yaml.safe_load` would, accepting what launch accepts for a parameter:
    /// a bool, int, float or string scalar, or a non-empty flat list of one of those.
    pub fn from_yaml(text: &str) -> Result<ParamValue, String> {
        let t = text.trim();
        if let Some(q) = unquote(t) {
            return q.map(ParamValue::Str);
        }
        if t.starts_with('{') || t.ends_with(':') || t.contains(": ") || t.starts_with("- ") {
            return Err(format!(
                "`{text}` is a YAML mapping or block list, not a parameter value"
            ));
        }
        if let Some(body) = t.strip_prefix('[') {
            let body = body
                .strip_suffix(']')
                .ok_or_else(|| format!("`{text}`: unclosed `[`"))?;
            let items: Vec<Scalar> = if body.trim().is_empty() {
                Vec::new()
            } else {
                split_flow(body)
                    .into_iter()
                    .map(scalar)
                    .collect::<Result<_, _>>()?
            };
            return list(items).ok_or_else(|| {
                format!(
                    "`{text}`: expected a non-empty list whose items are all bool, int, float or \
                     string"
                )
            });
        }
        match scalar(t)? {
            Scalar::Null => Err(format!("`{text}` is YAML null, not a parameter value")),
            Scalar::Bool(b) => Ok(ParamValue::Bool(b)),
            Scalar::Int(i) => Ok(ParamValue::Int(i)),
            Scalar::Float(f) => Ok(ParamValue::Float(f)),
            Scalar::Str(s) => Ok(ParamValue::Str(s)),
        }
    }

    /// Coerces the text of an evaluated value: untyped (`None`) by YAML rules, with an empty
    /// string kept as the empty string (as launch does); typed as launch's `coerce_to_type`.
    pub fn coerce(text: &str, ty: Option<ParamType>) -> Result<ParamValue, String> {
        let Some(ty) = ty else {
            if text.is_empty() {
                return Ok(ParamValue::Str(String::new()));
            }
            return ParamValue::from_yaml(text);
        };
        let fail = |what: &str| format!("cannot convert `{text}` to {what}");
        match ty {
            ParamType::Str => Ok(ParamValue::Str(text.to_string())),
            ParamType::Int => python_int(text)
                .map(ParamValue::Int)
                .ok_or_else(|| fail("int")),
            ParamType::Float => python_float(text)
                .map(ParamValue::Float)
                .ok_or_else(|| fail("float")),
            ParamType::Bool => {
                let t = match text {
                    "1" => "true",
                    "0" => "false",
                    t => t,
                };
                match ParamValue::from_yaml(t) {
                    Ok(ParamValue::Bool(b)) => Ok(ParamValue::Bool(b)),
                    _ => Err(fail("bool")),
                }
            }
            ParamType::ListOfStr
            | ParamType::ListOfInt
            | ParamType::ListOfFloat
            | ParamType::ListOfBool => {
                let v = ParamValue::from_yaml(text)?;
                let ok = matches!(
                    (ty, &v),
                    (ParamType::ListOfStr, ParamValue::StrList(_))
                        | (ParamType::ListOfInt, ParamValue::IntList(_))
                        | (ParamType::ListOfFloat, ParamValue::FloatList(_))
                        | (ParamType::ListOfBool, ParamValue::BoolList(_))
                );
                if ok {
                    Ok(v)
                } else if let (ParamType::ListOfFloat, ParamValue::IntList(xs)) = (ty, &v) {
                    Ok(ParamValue::FloatList(
                        xs.iter().map(|&x| x as f64).collect(),
                    ))
                } else {
                    Err(fail("a list of that type"))
                }
            }
        }
    }

    /// The value as `yaml.dump` writes it in a parameter file (flow style for lists).
    pub fn to_yaml(&self) -> String {
        fn join<T>(xs: &[T], f: impl Fn(&T) -> String) -> String {
            let items: Vec<String> = xs.iter().map(f).collect();
            format!("[{}]", items.join(", "))
        }
        match self {
            ParamValue::Bool(b) => b.to_string(),
            ParamValue::Int(i) => i.to_string(),
            ParamValue::Float(f) => yaml_float_repr(*f),
            ParamValue::Str(s) => yaml_quote(s),
            ParamValue::BoolList(xs) => join(xs, |b| b.to_string()),
            ParamValue::IntList(xs) => join(xs, |i| i.to_string()),
            ParamValue::FloatList(xs) => join(xs, |f| yaml_float_repr(*f)),
            ParamValue::StrList(xs) => join(xs, |s| yaml_quote(s)),
        }
    }

    /// The value as Python's `str()` shows it: what `ros2 launch` writes after `-p name:=`
    /// for `<set_parameter>` (`True`, `1.0`, `abc`, `[1, 2]`, `['a', 'b']`).
    pub fn to_python(&self) -> String {
        fn join<T>(xs: &[T], f: impl Fn(&T) -> String) -> String {
            let items: Vec<String> = xs.iter().map(f).collect();
            format!("[{}]", items.join(", "))
        }
        let py_bool = |b: &bool| if *b { "True" } else { "False" }.to_string();
        let py_str = |s: &String| format!("'{}'", s.replace('\\', "\\\\").replace('\'', "\\'"));
        match self {
            ParamValue::Bool(b) => py_bool(b),
            ParamValue::Int(i) => i.to_string(),
            ParamValue::Float(f) => python_float_repr(*f),
            ParamValue::Str(s) => s.clone(),
            ParamValue::BoolList(xs) => join(xs, py_bool),
            ParamValue::IntList(xs) => join(xs, |i| i.to_string()),
            ParamValue::FloatList(xs) => join(xs, |f| python_float_repr(*f)),
            ParamValue::StrList(xs) => join(xs, py_str),
        }
    }
}

fn list(items: Vec<Scalar>) -> Option<ParamValue> {
    let first = items.first()?;
    macro_rules! all {
        ($variant:ident, $out:ident) => {{
            let mut v = Vec::new();
            for it in &items {
                match it {
                    Scalar::$variant(x) => v.push(x.clone()),
                    _ => return None,
                }
            }
            Some(ParamValue::$out(v))
        }};
    }
    match first {
        Scalar::Bool(_) => all!(Bool, BoolList),
        Scalar::Int(_) => all!(Int, IntList),
        Scalar::Float(_) => all!(Float, FloatList),
        Scalar::Str(_) => all!(Str, StrList),
        Scalar::Null => None,
    }
}

/// Python's `int(text)` for the decimal strings it accepts.
fn python_int(text: &str) -> Option<i64> {
    let t = text.trim();
    let (neg, body) = strip_sign(t);
    if body.is_empty()
        || body.starts_with('_')
        || body.ends_with('_')
        || body.contains("__")
        || !is_digits(body, 10)
    {
        return None;
    }
    let v: i64 = body.replace('_', "").parse().ok()?;
    Some(if neg { -v } else { v })
}

/// Python's `float(text)`.
fn python_float(text: &str) -> Option<f64> {
    let t = text.trim();
    let lower = t.to_ascii_lowercase();
    let (neg, body) = strip_sign(&lower);
    let v = match body {
        "inf" | "infinity" => f64::INFINITY,
        "nan" => f64::NAN,
        _ => {
            if body.is_empty()
                || !body
                    .chars()
                    .all(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '+' | '-' | '_'))
            {
                return None;
            }
            body.replace('_', "").parse().ok()?
        }
    };
    Some(if neg { -v } else { v })
}

/// Python's `repr(float)`: shortest round-trip digits, exponent form below 1e-4 and from 1e16.
pub fn python_float_repr(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    let a = x.abs();
    if a == 0.0 || (1e-4..1e16).contains(&a) {
        let s = format!("{x}");
        return if s.contains('.') { s } else { format!("{s}.0") };
    }
    let s = format!("{x:e}");
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let (sign, digits) = match exp.strip_prefix('-') {
        Some(d) => ('-', d),
        None => ('+', exp),
    };
    let mut out = String::new();
    let _ = write!(out, "{mantissa}e{sign}{digits:0>2}");
    out
}

/// PyYAML's float representer: `repr` lowercased, `.0` inserted before a bare exponent.
fn yaml_float_repr(x: f64) -> String {
    if x.is_nan() {
        return ".nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { ".inf" } else { "-.inf" }.into();
    }
    let r = python_float_repr(x);
    if !r.contains('.') && r.contains('e') {
        r.replacen('e', ".0e", 1)
    } else {
        r
    }
}

/// A single-quoted YAML string.
pub fn yaml_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "''"))
}

/// A YAML mapping key: plain when it is a simple name, otherwise single-quoted.
pub fn yaml_key(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '/' | '*'))
        && !s.starts_with('*')
        && !matches!(
            resolve_plain(s),
            Scalar::Bool(_) | Scalar::Null | Scalar::Int(_) | Scalar::Float(_)
        );
    if plain {
        s.to_string()
    } else {
        yaml_quote(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pyyaml_scalar_typing() {
        use ParamValue::*;
        let cases: &[(&str, ParamValue)] = &[
            ("1000", Int(1000)),
            ("-3", Int(-3)),
            ("0x1f", Int(31)),
            ("0755", Int(493)),
            ("1_000", Int(1000)),
            ("1.0", Float(1.0)),
            ("1.", Float(1.0)),
            (".5", Float(0.5)),
            ("-2.5", Float(-2.5)),
            ("1.0e-3", Float(1e-3)),
            ("1.0e+3", Float(1e3)),
            ("1e3", Str("1e3".into())),
            ("1.0e3", Str("1.0e3".into())),
            ("09", Str("09".into())),
            ("true", Bool(true)),
            ("Yes", Bool(true)),
            ("off", Bool(false)),
            ("FALSE", Bool(false)),
            ("tRue", Str("tRue".into())),
            ("reference", Str("reference".into())),
            ("/dev/ttyACM0", Str("/dev/ttyACM0".into())),
            ("'1'", Str("1".into())),
            ("\"a b\"", Str("a b".into())),
            ("  7 ", Int(7)),
            ("[1, 2, 3]", IntList(vec![1, 2, 3])),
            ("[a, 'b c']", StrList(vec!["a".into(), "b c".into()])),
            ("[true, off]", BoolList(vec![true, false])),
        ];
        for (text, want) in cases {
            assert_eq!(&ParamValue::from_yaml(text).unwrap(), want, "{text}");
        }
        assert!(matches!(ParamValue::from_yaml(".nan"), Ok(Float(f)) if f.is_nan()));
        assert_eq!(ParamValue::from_yaml("-.inf"), Ok(Float(f64::NEG_INFINITY)));
    }

    #[test]
    fn invalid_parameter_values() {
        for bad in ["null", "~", "[1, a]", "[]", "{a: 1}", "a: b", "[1, 2"] {
            assert!(ParamValue::from_yaml(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn typed_coercion_as_python() {
        use ParamValue::*;
        assert_eq!(
            ParamValue::coerce("1", Some(ParamType::Float)),
            Ok(Float(1.0))
        );
        assert_eq!(
            ParamValue::coerce("1e3", Some(ParamType::Float)),
            Ok(Float(1000.0))
        );
        assert_eq!(ParamValue::coerce(" 2 ", Some(ParamType::Int)), Ok(Int(2)));
        assert!(ParamValue::coerce("2.0", Some(ParamType::Int)).is_err());
        assert_eq!(
            ParamValue::coerce("1", Some(ParamType::Bool)),
            Ok(Bool(true))
        );
        assert_eq!(
            ParamValue::coerce("False", Some(ParamType::Bool)),
            Ok(Bool(false))
        );
        assert!(ParamValue::coerce("2", Some(ParamType::Bool)).is_err());
        assert_eq!(
            ParamValue::coerce("007", Some(ParamType::Str)),
            Ok(Str("007".into()))
        );
        assert_eq!(ParamValue::coerce("", None), Ok(Str(String::new())));
        assert_eq!(
            ParamValue::coerce("[1, 2]", Some(ParamType::ListOfFloat)),
            Ok(FloatList(vec![1.0, 2.0]))
        );
        assert!(ParamValue::coerce("[a]", Some(ParamType::ListOfInt)).is_err());
        assert_eq!(ParamType::parse("yaml"), Ok(None));
        assert!(ParamType::parse("double").is_err());
    }

    #[test]
    fn python_float_repr_matches_cpython() {
        let cases = [
            (1.0, "1.0"),
            (0.1, "0.1"),
            (1e-5, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (1e16, "1e+16"),
            (123456789.125, "123456789.125"),
            (0.0001, "0.0001"),
            (-2.5, "-2.5"),
            (1e300, "1e+300"),
        ];
        for (x, want) in cases {
            assert_eq!(python_float_repr(x), want, "{x}");
        }
        assert_eq!(ParamValue::Float(1e-5).to_yaml(), "1.0e-05");
        assert_eq!(ParamValue::Float(2.0).to_yaml(), "2.0");
        assert_eq!(ParamValue::Float(f64::INFINITY).to_yaml(), ".inf");
    }

    #[test]
    fn yaml_output_reads_back_as_the_same_value() {
        let values = [
            ParamValue::Str("it's".into()),
            ParamValue::Str("1".into()),
            ParamValue::Str("yes".into()),
            ParamValue::Float(0.35),
            ParamValue::Float(1e-5),
            ParamValue::Int(-7),
            ParamValue::Bool(false),
            ParamValue::StrList(vec!["a".into(), "b, c".into()]),
            ParamValue::FloatList(vec![1.0, 2.5]),
        ];
        for v in values {
            assert_eq!(ParamValue::from_yaml(&v.to_yaml()), Ok(v.clone()), "{v:?}");
        }
    }

    #[test]
    fn python_str_of_values() {
        assert_eq!(ParamValue::Bool(true).to_python(), "True");
        assert_eq!(ParamValue::Str("abc".into()).to_python(), "abc");
        assert_eq!(ParamValue::StrList(vec!["a".into()]).to_python(), "['a']");
        assert_eq!(
            ParamValue::FloatList(vec![1.0, 0.5]).to_python(),
            "[1.0, 0.5]"
        );
    }

    #[test]
    fn keys() {
        assert_eq!(yaml_key("speed"), "speed");
        assert_eq!(yaml_key("stance.duration"), "stance.duration");
        assert_eq!(yaml_key("/**"), "/**");
        assert_eq!(yaml_key("yes"), "'yes'");
        assert_eq!(yaml_key("a b"), "'a b'");
    }
}
