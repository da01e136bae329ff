//! Parameter values: the `rcl_interfaces/ParameterValue` variant as a Rust enum, YAML parsing
//! of values the way rcl reads `-p name:=value` and parameter files, and typed access.

use hoppy_msgs::rcl_interfaces::{self as rcl, ParameterType};

/// The type of a parameter (`rcl_interfaces/msg/ParameterType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamType {
    /// `bool`
    Bool,
    /// `int64`
    Integer,
    /// `float64`
    Double,
    /// `string`
    String,
    /// `byte[]`
    ByteArray,
    /// `bool[]`
    BoolArray,
    /// `int64[]`
    IntegerArray,
    /// `float64[]`
    DoubleArray,
    /// `string[]`
    StringArray,
}

impl ParamType {
    /// The `ParameterType.PARAMETER_*` constant.
    pub fn to_wire(self) -> u8 {
        match self {
            Self::Bool => ParameterType::PARAMETER_BOOL,
            Self::Integer => ParameterType::PARAMETER_INTEGER,
            Self::Double => ParameterType::PARAMETER_DOUBLE,
            Self::String => ParameterType::PARAMETER_STRING,
            Self::ByteArray => ParameterType::PARAMETER_BYTE_ARRAY,
            Self::BoolArray => ParameterType::PARAMETER_BOOL_ARRAY,
            Self::IntegerArray => ParameterType::PARAMETER_INTEGER_ARRAY,
            Self::DoubleArray => ParameterType::PARAMETER_DOUBLE_ARRAY,
            Self::StringArray => ParameterType::PARAMETER_STRING_ARRAY,
        }
    }

    /// Name as `ros2 param describe` prints it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Bool => "boolean",
            Self::Integer => "integer",
            Self::Double => "double",
            Self::String => "string",
            Self::ByteArray => "byte array",
            Self::BoolArray => "boolean array",
            Self::IntegerArray => "integer array",
            Self::DoubleArray => "double array",
            Self::StringArray => "string array",
        }
    }
}

/// A parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// `bool`
    Bool(bool),
    /// `int64`
    Integer(i64),
    /// `float64`
    Double(f64),
    /// `string`
    String(String),
    /// `byte[]`
    ByteArray(Vec<u8>),
    /// `bool[]`
    BoolArray(Vec<bool>),
    /// `int64[]`
    IntegerArray(Vec<i64>),
    /// `float64[]`
    DoubleArray(Vec<f64>),
    /// `string[]`
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The value's type.
    pub fn param_type(&self) -> ParamType {
        match self {
            Self::Bool(_) => ParamType::Bool,
            Self::Integer(_) => ParamType::Integer,
            Self::Double(_) => ParamType::Double,
            Self::String(_) => ParamType::String,
            Self::ByteArray(_) => ParamType::ByteArray,
            Self::BoolArray(_) => ParamType::BoolArray,
            Self::IntegerArray(_) => ParamType::IntegerArray,
            Self::DoubleArray(_) => ParamType::DoubleArray,
            Self::StringArray(_) => ParamType::StringArray,
        }
    }

    /// Parses a value the way rcl does for `-p name:=value`: as YAML, so `true` is a bool,
    /// `3` an integer, `3.0` a double, `[1, 2]` an integer array, `'3'` a string and anything
    /// else a plain string.
    ///
    /// ```
    /// use hoppy_ros::ParamValue;
    /// assert_eq!(ParamValue::from_yaml_str("true")?, ParamValue::Bool(true));
    /// assert_eq!(ParamValue::from_yaml_str("42")?, ParamValue::Integer(42));
    /// assert_eq!(ParamValue::from_yaml_str("0.5")?, ParamValue::Double(0.5));
    /// assert_eq!(ParamValue::from_yaml_str("'42'")?, ParamValue::String("42".into()));
    /// assert_eq!(ParamValue::from_yaml_str("[1.0, 2.5]")?, ParamValue::DoubleArray(vec![1.0, 2.5]));
    /// assert!(ParamValue::from_yaml_str("[1, true]").is_err());
    /// # Ok::<(), String>(())
    /// ```
    pub fn from_yaml_str(text: &str) -> Result<ParamValue, String> {
        if text.trim().is_empty() {
            return Ok(ParamValue::String(String::new()));
        }
        match serde_yaml::from_str::<serde_yaml::Value>(text) {
            Ok(v) => Self::from_yaml(&v),
            // Not valid YAML (e.g. `a: b: c`): rcl takes it as a string.
            Err(_) => Ok(ParamValue::String(text.to_string())),
        }
    }

    /// Converts a parsed YAML value (from a parameter file).
    pub fn from_yaml(value: &serde_yaml::Value) -> Result<ParamValue, String> {
        use serde_yaml::Value as Y;
        match value {
            Y::Bool(b) => Ok(ParamValue::Bool(*b)),
            Y::Number(n) => {
                if let Some(i) = n.as_i64() {
                    Ok(ParamValue::Integer(i))
                } else if n.is_u64() {
                    Err(format!("integer {n} does not fit in int64"))
                } else {
                    n.as_f64()
                        .map(ParamValue::Double)
                        .ok_or_else(|| format!("bad number {n}"))
                }
            }
            Y::String(s) => Ok(ParamValue::String(s.clone())),
            Y::Sequence(items) => Self::array_from_yaml(items),
            Y::Null => Err("null is not a parameter value".into()),
            Y::Mapping(_) => Err("a mapping is not a parameter value".into()),
            Y::Tagged(t) => Self::from_yaml(&t.value),
        }
    }

    fn array_from_yaml(items: &[serde_yaml::Value]) -> Result<ParamValue, String> {
        let scalars: Vec<ParamValue> = items
            .iter()
            .map(|item| match Self::from_yaml(item)? {
                v @ (ParamValue::Bool(_)
                | ParamValue::Integer(_)
                | ParamValue::Double(_)
                | ParamValue::String(_)) => Ok(v),
                _ => Err("nested arrays are not parameter values".to_string()),
            })
            .collect::<Result<_, _>>()?;
        let Some(first) = scalars.first() else {
            // rcl cannot type an empty array; a string array is what the services accept.
            return Ok(ParamValue::StringArray(Vec::new()));
        };
        let mixed = || "array elements must all have the same type".to_string();
        Ok(match first {
            ParamValue::Bool(_) => ParamValue::BoolArray(
                scalars
                    .iter()
                    .map(|v| match v {
                        ParamValue::Bool(b) => Ok(*b),
                        _ => Err(mixed()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            ParamValue::Integer(_) => ParamValue::IntegerArray(
                scalars
                    .iter()
                    .map(|v| match v {
                        ParamValue::Integer(i) => Ok(*i),
                        _ => Err(mixed()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            ParamValue::Double(_) => ParamValue::DoubleArray(
                scalars
                    .iter()
                    .map(|v| match v {
                        ParamValue::Double(d) => Ok(*d),
                        _ => Err(mixed()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            _ => ParamValue::StringArray(
                scalars
                    .iter()
                    .map(|v| match v {
                        ParamValue::String(s) => Ok(s.clone()),
                        _ => Err(mixed()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
        })
    }

    /// To the wire form.
    pub fn to_wire(&self) -> rcl::ParameterValue {
        let mut w = rcl::ParameterValue {
            r#type: self.param_type().to_wire(),
            ..Default::default()
        };
        match self {
            Self::Bool(v) => w.bool_value = *v,
            Self::Integer(v) => w.integer_value = *v,
            Self::Double(v) => w.double_value = *v,
            Self::String(v) => w.string_value = v.clone(),
            Self::ByteArray(v) => w.byte_array_value = v.clone(),
            Self::BoolArray(v) => w.bool_array_value = v.clone(),
            Self::IntegerArray(v) => w.integer_array_value = v.clone(),
            Self::DoubleArray(v) => w.double_array_value = v.clone(),
            Self::StringArray(v) => w.string_array_value = v.clone(),
        }
        w
    }

    /// From the wire form; `Ok(None)` for `PARAMETER_NOT_SET`, `Err` for an unknown type code.
    pub fn from_wire(w: &rcl::ParameterValue) -> Result<Option<ParamValue>, String> {
        Ok(Some(match w.r#type {
            ParameterType::PARAMETER_NOT_SET => return Ok(None),
            ParameterType::PARAMETER_BOOL => Self::Bool(w.bool_value),
            ParameterType::PARAMETER_INTEGER => Self::Integer(w.integer_value),
            ParameterType::PARAMETER_DOUBLE => Self::Double(w.double_value),
            ParameterType::PARAMETER_STRING => Self::String(w.string_value.clone()),
            ParameterType::PARAMETER_BYTE_ARRAY => Self::ByteArray(w.byte_array_value.clone()),
            ParameterType::PARAMETER_BOOL_ARRAY => Self::BoolArray(w.bool_array_value.clone()),
            ParameterType::PARAMETER_INTEGER_ARRAY => {
                Self::IntegerArray(w.integer_array_value.clone())
            }
            ParameterType::PARAMETER_DOUBLE_ARRAY => {
                Self::DoubleArray(w.double_array_value.clone())
            }
            ParameterType::PARAMETER_STRING_ARRAY => {
                Self::StringArray(w.string_array_value.clone())
            }
            other => return Err(format!("unknown parameter type code {other}")),
        }))
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(v) => write!(f, "{v}"),
            Self::Integer(v) => write!(f, "{v}"),
            Self::Double(v) => write!(f, "{v:?}"),
            Self::String(v) => write!(f, "{v:?}"),
            Self::ByteArray(v) => write!(f, "{v:?}"),
            Self::BoolArray(v) => write!(f, "{v:?}"),
            Self::IntegerArray(v) => write!(f, "{v:?}"),
            Self::DoubleArray(v) => write!(f, "{v:?}"),
            Self::StringArray(v) => write!(f, "{v:?}"),
        }
    }
}

/// A Rust type that a parameter can hold; used by typed getters and declarations.
pub trait ParamKind: Sized + Clone + Default + Send + Sync + 'static {
    /// The parameter type.
    const TYPE: ParamType;
    /// Into a value.
    fn into_value(self) -> ParamValue;
    /// Out of a value of the right type.
    fn from_value(value: &ParamValue) -> Option<Self>;
}

macro_rules! param_kind {
    ($t:ty, $variant:ident) => {
        impl ParamKind for $t {
            const TYPE: ParamType = ParamType::$variant;
            fn into_value(self) -> ParamValue {
                ParamValue::$variant(self)
            }
            fn from_value(value: &ParamValue) -> Option<Self> {
                match value {
                    ParamValue::$variant(v) => Some(v.clone()),
                    _ => None,
                }
            }
        }
    };
}

param_kind!(bool, Bool);
param_kind!(i64, Integer);
param_kind!(f64, Double);
param_kind!(String, String);
param_kind!(Vec<u8>, ByteArray);
param_kind!(Vec<bool>, BoolArray);
param_kind!(Vec<i64>, IntegerArray);
param_kind!(Vec<f64>, DoubleArray);
param_kind!(Vec<String>, StringArray);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_round_trip_for_every_type() {
        let values = [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(2.5),
            ParamValue::String("x".into()),
            ParamValue::ByteArray(vec![1, 2]),
            ParamValue::BoolArray(vec![true]),
            ParamValue::IntegerArray(vec![1, 2]),
            ParamValue::DoubleArray(vec![0.5]),
            ParamValue::StringArray(vec!["a".into()]),
        ];
        for (i, v) in values.iter().enumerate() {
            let w = v.to_wire();
            assert_eq!(usize::from(w.r#type), i + 1);
            assert_eq!(ParamValue::from_wire(&w).unwrap().as_ref(), Some(v));
        }
        let mut unknown = ParamValue::Bool(true).to_wire();
        unknown.r#type = 42;
        assert!(ParamValue::from_wire(&unknown).is_err());
        unknown.r#type = 0;
        assert_eq!(ParamValue::from_wire(&unknown).unwrap(), None);
    }

    #[test]
    fn yaml_values_follow_rcl_typing() {
        assert_eq!(
            ParamValue::from_yaml_str("hello world").unwrap(),
            ParamValue::String("hello world".into())
        );
        assert_eq!(
            ParamValue::from_yaml_str("[a, b]").unwrap(),
            ParamValue::StringArray(vec!["a".into(), "b".into()])
        );
        assert_eq!(
            ParamValue::from_yaml_str("[true, false]").unwrap(),
            ParamValue::BoolArray(vec![true, false])
        );
        assert_eq!(
            ParamValue::from_yaml_str("-7").unwrap(),
            ParamValue::Integer(-7)
        );
        assert_eq!(
            ParamValue::from_yaml_str("1e3").unwrap(),
            ParamValue::Double(1000.0)
        );
        assert!(ParamValue::from_yaml_str("[[1], [2]]").is_err());
        assert!(ParamValue::from_yaml_str("~").is_err());
        assert!(ParamValue::from_yaml_str("18446744073709551615").is_err());
    }
}
