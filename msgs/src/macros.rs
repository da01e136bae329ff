//! The macro that declares a message struct together with its introspection.

/// Declares a message struct (serde, field order = IDL order) and implements
/// [`RosMessage`](crate::RosMessage) and [`RosField`](crate::RosField) for it.
///
/// A field may be followed by `as byte` / `as char` (a `u8` that the definition declares
/// `byte`/`char`) or `as bounded N` (a `Vec` limited to N elements). Constants go in an
/// optional `consts { NAME: type = value; }` block. `Default` is derived unless the struct is
/// preceded by `manual_default;` (for definitions with non-zero defaults).
macro_rules! ros_message {
    (manual_default; $($rest:tt)*) => {
        ros_message!(@impl [Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize] $($rest)*);
    };
    (pub struct $($rest:tt)*) => {
        ros_message!(@impl [Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize]
            pub struct $($rest)*);
    };
    (#[$first:meta] $($rest:tt)*) => {
        ros_message!(@attrs [#[$first]] $($rest)*);
    };
    (@attrs [$($a:tt)*] #[$next:meta] $($rest:tt)*) => {
        ros_message!(@attrs [$($a)* #[$next]] $($rest)*);
    };
    (@attrs [$($a:tt)*] pub struct $($rest:tt)*) => {
        ros_message!(@impl [Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize]
            $($a)* pub struct $($rest)*);
    };
    (
        @impl [$($derive:path),*]
        $(#[$meta:meta])*
        pub struct $name:ident = $ros:literal {
            $(
                $(#[$fmeta:meta])*
                pub $field:ident : $fty:ty $(as $kw:ident $($bound:literal)?)?
            ),* $(,)?
        }
        $(consts {
            $( $(#[$cmeta:meta])* $cname:ident : $cty:ty = $cval:expr; )*
        })?
    ) => {
        $(#[$meta])*
        #[derive($($derive),*)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $fty, )*
        }

        impl $name {
            $($( $(#[$cmeta])* pub const $cname: $cty = $cval; )*)?
        }

        impl $crate::RosMessage for $name {
            const TYPE_NAME: &'static str = $ros;

            fn rust_fields() -> Vec<$crate::RustField> {
                vec![$(
                    $crate::RustField {
                        name: stringify!($field).trim_start_matches("r#"),
                        ty: ros_message!(@ty $fty $(, $kw $($bound)?)?),
                    }
                ),*]
            }

            fn rust_constants() -> Vec<(&'static str, ::std::string::String)> {
                vec![$($( (stringify!($cname), $name::$cname.to_string()) ),*)?]
            }
        }

        impl $crate::RosField for $name {
            fn field_type() -> $crate::msg_spec::FieldType {
                $crate::msg_spec::FieldType::nested($ros)
            }
        }
    };
    (@ty $fty:ty) => { <$fty as $crate::RosField>::field_type() };
    (@ty $fty:ty, bounded $bound:literal) => {
        $crate::field::with_bound(<$fty as $crate::RosField>::field_type(), $bound)
    };
    (@ty $fty:ty, $kw:ident) => {
        $crate::field::with_keyword(<$fty as $crate::RosField>::field_type(), stringify!($kw))
    };
}
