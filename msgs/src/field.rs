//! Rust-side field introspection: which ROS type each Rust field type encodes as.

use crate::msg_spec::{Arity, BaseType, FieldType, Primitive};

/// A Rust type that is encoded in CDR like a ROS field type.
///
/// ```
/// use hoppy_msgs::RosField;
/// assert_eq!(<Vec<f64>>::field_type().to_string(), "float64[]");
/// assert_eq!(<[u8; 16]>::field_type().to_string(), "uint8[16]");
/// assert_eq!(hoppy_msgs::std_msgs::Header::field_type().to_string(), "std_msgs/msg/Header");
/// ```
pub trait RosField {
    /// The ROS field type of this Rust type.
    fn field_type() -> FieldType;
}

macro_rules! primitive_field {
    ($($t:ty => $p:ident),* $(,)?) => {$(
        impl RosField for $t {
            fn field_type() -> FieldType {
                FieldType::primitive(Primitive::$p)
            }
        }
    )*};
}

primitive_field! {
    bool => Bool, u8 => UInt8, i8 => Int8, u16 => UInt16, i16 => Int16, u32 => UInt32,
    i32 => Int32, u64 => UInt64, i64 => Int64, f32 => Float32, f64 => Float64, String => String,
}

impl<T: RosField> RosField for Vec<T> {
    fn field_type() -> FieldType {
        FieldType {
            arity: Arity::Unbounded,
            ..T::field_type()
        }
    }
}

impl<T: RosField, const N: usize> RosField for [T; N] {
    fn field_type() -> FieldType {
        FieldType {
            arity: Arity::Fixed(N as u64),
            ..T::field_type()
        }
    }
}

/// One field of a Rust message struct.
#[derive(Debug, Clone, PartialEq)]
pub struct RustField {
    /// Field name (without a raw-identifier `r#`).
    pub name: &'static str,
    /// The ROS type it encodes as.
    pub ty: FieldType,
}

/// Renames the primitive of `ty` to `keyword` (a field declared `as byte` in the message
/// macro), if the two have the same wire encoding; otherwise leaves `ty` unchanged so that the
/// definition check reports the mismatch.
pub(crate) fn with_keyword(mut ty: FieldType, keyword: &str) -> FieldType {
    if let (BaseType::Primitive(p), Some(k)) = (&ty.base, Primitive::from_keyword(keyword)) {
        if p.same_wire_type(k) {
            ty.base = BaseType::Primitive(k);
        }
    }
    ty
}

/// Bounds the array of `ty` (a field declared `as bounded N` in the message macro: a `Vec`
/// that the definition limits to N elements).
pub(crate) fn with_bound(mut ty: FieldType, bound: u64) -> FieldType {
    if ty.arity == Arity::Unbounded {
        ty.arity = Arity::Bounded(bound);
    }
    ty
}
