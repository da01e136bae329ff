//! Node parameters: declarations with type, range, description and read-only flag, typed
//! handles, validation callbacks that reject with a reason, and the logic of the
//! `rcl_interfaces` parameter services (list/get/set/set atomically/describe/types) with the
//! `/parameter_events` records they produce. No DDS here: [`crate::node`] wires this to the
//! service topics.
//!
//! ```
//! use hoppy_ros::params::{ParamDecl, ParamStore};
//! let store = ParamStore::new("/ctl", Default::default());
//! let kp = store.declare(ParamDecl::new("gains.kp", 10.0).range(0.0, 100.0, 0.0)
//!     .description("hip P gain (N m / rad)"))?;
//! assert_eq!(kp.get(), 10.0);
//! let ok = store.set(&[("gains.kp".into(), hoppy_ros::ParamValue::Double(20.0))]);
//! assert!(ok[0].successful);
//! assert_eq!(kp.get(), 20.0);
//! let bad = store.set(&[("gains.kp".into(), hoppy_ros::ParamValue::Double(500.0))]);
//! assert!(!bad[0].successful && bad[0].reason.contains("range"));
//! # Ok::<(), hoppy_ros::RosError>(())
//! ```

use std::collections::{BTreeMap, HashMap};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::rcl_interfaces::{
    FloatingPointRange, IntegerRange, ListParametersResult, Parameter, ParameterDescriptor,
    ParameterEvent, SetParametersResult,
};

use crate::param_value::{ParamKind, ParamType, ParamValue};
use crate::{Result, RosError};

/// A numeric range (inclusive). `step` 0 allows any value in the range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// For integer parameters.
    Integer {
        /// Lower bound.
        from: i64,
        /// Upper bound.
        to: i64,
        /// Step from `from` (0: any).
        step: u64,
    },
    /// For double parameters.
    Double {
        /// Lower bound.
        from: f64,
        /// Upper bound.
        to: f64,
        /// Step from `from` (0: any).
        step: f64,
    },
}

impl Range {
    fn check(&self, v: &ParamValue) -> std::result::Result<(), String> {
        match (self, v) {
            (Range::Integer { from, to, step }, ParamValue::Integer(x)) => {
                if x < from || x > to {
                    return Err(format!("value {x} is out of range [{from}, {to}]"));
                }
                if *step > 0 && *x != *to && (x.abs_diff(*from) % step) != 0 {
                    return Err(format!("value {x} is not on a step of {step} from {from}"));
                }
                Ok(())
            }
            (Range::Double { from, to, step }, ParamValue::Double(x)) => {
                if !x.is_finite() || x < from || x > to {
                    return Err(format!("value {x} is out of range [{from}, {to}]"));
                }
                if *step > 0.0 && (x - to).abs() > 1e-9 * step {
                    let k = (x - from) / step;
                    if (k - k.round()).abs() > 1e-6 {
                        return Err(format!("value {x} is not on a step of {step} from {from}"));
                    }
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }
}

type Validator = Box<dyn Fn(&ParamValue) -> std::result::Result<(), String> + Send + Sync>;

/// A declaration: name, default, and the rules for changing it.
pub struct ParamDecl<T: ParamKind> {
    name: String,
    default: T,
    description: String,
    additional_constraints: String,
    read_only: bool,
    range: Option<Range>,
    validator: Option<Validator>,
}

impl<T: ParamKind> ParamDecl<T> {
    /// A parameter `name` with default `default`.
    pub fn new(name: impl Into<String>, default: T) -> Self {
        ParamDecl {
            name: name.into(),
            default,
            description: String::new(),
            additional_constraints: String::new(),
            read_only: false,
            range: None,
            validator: None,
        }
    }

    /// Description shown by `ros2 param describe` (put the unit here).
    pub fn description(mut self, text: impl Into<String>) -> Self {
        self.description = text.into();
        self
    }

    /// Constraints in words, beyond the range.
    pub fn constraints(mut self, text: impl Into<String>) -> Self {
        self.additional_constraints = text.into();
        self
    }

    /// Only settable at start-up (command line, parameter file).
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }

    /// A check run on every new value (start-up ones included); `Err(reason)` rejects it.
    /// It runs with the parameter store locked: it must not read or set parameters.
    pub fn validate(
        mut self,
        check: impl Fn(&T) -> std::result::Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.validator = Some(Box::new(move |v: &ParamValue| match T::from_value(v) {
            Some(t) => check(&t),
            None => Err("wrong type".into()),
        }));
        self
    }
}

impl ParamDecl<f64> {
    /// Inclusive range; `step` 0 for any value.
    pub fn range(mut self, from: f64, to: f64, step: f64) -> Self {
        self.range = Some(Range::Double { from, to, step });
        self
    }
}

impl ParamDecl<i64> {
    /// Inclusive range; `step` 0 for any value.
    pub fn range(mut self, from: i64, to: i64, step: u64) -> Self {
        self.range = Some(Range::Integer { from, to, step });
        self
    }
}

struct Entry {
    ty: ParamType,
    value: ParamValue,
    description: String,
    additional_constraints: String,
    read_only: bool,
    range: Option<Range>,
    validator: Option<Validator>,
    generation: Arc<AtomicU64>,
}

impl Entry {
    fn check(&self, name: &str, v: &ParamValue) -> std::result::Result<(), String> {
        if v.param_type() != self.ty {
            return Err(format!(
                "wrong parameter type: {name} is of type {}, setting it to {} is not allowed",
                self.ty.name(),
                v.param_type().name()
            ));
        }
        if let Some(r) = &self.range {
            r.check(v)?;
        }
        if let Some(check) = &self.validator {
            check(v)?;
        }
        Ok(())
    }

    fn descriptor(&self, name: &str) -> ParameterDescriptor {
        let (floating_point_range, integer_range) = match self.range {
            Some(Range::Double { from, to, step }) => (
                vec![FloatingPointRange {
                    from_value: from,
                    to_value: to,
                    step,
                }],
                vec![],
            ),
            Some(Range::Integer { from, to, step }) => (
                vec![],
                vec![IntegerRange {
                    from_value: from,
                    to_value: to,
                    step,
                }],
            ),
            None => (vec![], vec![]),
        };
        ParameterDescriptor {
            name: name.to_string(),
            r#type: self.ty.to_wire(),
            description: self.description.clone(),
            additional_constraints: self.additional_constraints.clone(),
            read_only: self.read_only,
            dynamic_typing: false,
            floating_point_range,
            integer_range,
        }
    }
}

struct Inner {
    entries: BTreeMap<String, Entry>,
    events: Vec<ParameterEvent>,
}

/// Start-up values for parameters (from `-p` and `--params-file`), applied at declaration.
pub type Overrides = HashMap<String, ParamValue>;

/// The parameters of one node.
pub struct ParamStore {
    node: String,
    overrides: Overrides,
    inner: Mutex<Inner>,
    stamp: Box<dyn Fn() -> Time + Send + Sync>,
}

/// A typed handle on a declared parameter; cheap to clone and read in a loop.
pub struct Param<T: ParamKind> {
    store: Arc<ParamStore>,
    name: String,
    generation: Arc<AtomicU64>,
    seen: u64,
    _t: PhantomData<fn() -> T>,
}

impl<T: ParamKind> Clone for Param<T> {
    fn clone(&self) -> Self {
        Param {
            store: Arc::clone(&self.store),
            name: self.name.clone(),
            generation: Arc::clone(&self.generation),
            seen: self.seen,
            _t: PhantomData,
        }
    }
}

impl<T: ParamKind> std::fmt::Debug for Param<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Param").field("name", &self.name).finish()
    }
}

impl<T: ParamKind> Param<T> {
    /// The parameter name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The current value.
    pub fn get(&self) -> T {
        // Declared with this type, and types never change: the lookup cannot fail.
        self.store.get_typed::<T>(&self.name).unwrap_or_else(|| {
            tracing::error!(param = %self.name, "declared parameter missing; using default");
            T::default()
        })
    }

    /// The value if it changed since the last call of `changed` (or since declaration).
    pub fn changed(&mut self) -> Option<T> {
        let now = self.generation.load(Ordering::Acquire);
        if now == self.seen {
            return None;
        }
        self.seen = now;
        Some(self.get())
    }
}

impl ParamType {
    /// The zero value of this type.
    pub fn zero(self) -> ParamValue {
        match self {
            Self::Bool => ParamValue::Bool(false),
            Self::Integer => ParamValue::Integer(0),
            Self::Double => ParamValue::Double(0.0),
            Self::String => ParamValue::String(String::new()),
            Self::ByteArray => ParamValue::ByteArray(Vec::new()),
            Self::BoolArray => ParamValue::BoolArray(Vec::new()),
            Self::IntegerArray => ParamValue::IntegerArray(Vec::new()),
            Self::DoubleArray => ParamValue::DoubleArray(Vec::new()),
            Self::StringArray => ParamValue::StringArray(Vec::new()),
        }
    }
}

fn result(successful: bool, reason: impl Into<String>) -> SetParametersResult {
    SetParametersResult {
        successful,
        reason: reason.into(),
    }
}

impl ParamStore {
    /// A store for node `fqn` with start-up overrides.
    pub fn new(fqn: &str, overrides: Overrides) -> Arc<ParamStore> {
        Self::with_stamp(fqn, overrides, Box::new(crate::clock::wall_now))
    }

    /// Like [`Self::new`], stamping events with `stamp` (the node clock).
    pub fn with_stamp(
        fqn: &str,
        overrides: Overrides,
        stamp: Box<dyn Fn() -> Time + Send + Sync>,
    ) -> Arc<ParamStore> {
        Arc::new(ParamStore {
            node: fqn.to_string(),
            overrides,
            inner: Mutex::new(Inner {
                entries: BTreeMap::new(),
                events: Vec::new(),
            }),
            stamp,
        })
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        // A panic while holding the lock cannot leave an entry half-written (all writes are
        // single assignments), so the data is still consistent.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn event(&self) -> ParameterEvent {
        ParameterEvent {
            stamp: (self.stamp)(),
            node: self.node.clone(),
            ..Default::default()
        }
    }

    /// Declares a parameter. Its value is the start-up override if there is one (checked
    /// against the rules; a bad one is an error naming the reason), else the default.
    pub fn declare<T: ParamKind>(self: &Arc<Self>, decl: ParamDecl<T>) -> Result<Param<T>> {
        let name = decl.name.clone();
        let err = |reason: String| RosError::Parameter {
            name: name.clone(),
            reason,
        };
        if !crate::names::is_valid_param_name(&name) {
            return Err(err("not a valid parameter name".into()));
        }
        let entry = Entry {
            ty: T::TYPE,
            value: decl.default.clone().into_value(),
            description: decl.description,
            additional_constraints: decl.additional_constraints,
            read_only: decl.read_only,
            range: decl.range,
            validator: decl.validator,
            generation: Arc::new(AtomicU64::new(1)),
        };
        let value = match self.overrides.get(&name) {
            // An integer override for a double parameter is what YAML gives for `kp: 10`.
            Some(ParamValue::Integer(i)) if T::TYPE == ParamType::Double => {
                ParamValue::Double(*i as f64)
            }
            Some(v) => v.clone(),
            None => entry.value.clone(),
        };
        entry
            .check(&name, &value)
            .map_err(|r| err(format!("start-up value {value}: {r}")))?;
        let generation = Arc::clone(&entry.generation);
        {
            let mut inner = self.lock();
            if inner.entries.contains_key(&name) {
                return Err(err("already declared".into()));
            }
            let mut entry = entry;
            entry.value = value.clone();
            inner.entries.insert(name.clone(), entry);
            let mut ev = self.event();
            ev.new_parameters.push(Parameter {
                name: name.clone(),
                value: value.to_wire(),
            });
            inner.events.push(ev);
        }
        Ok(Param {
            store: Arc::clone(self),
            name,
            generation,
            seen: 0,
            _t: PhantomData,
        })
    }

    /// The current value of a parameter.
    pub fn get(&self, name: &str) -> Option<ParamValue> {
        self.lock().entries.get(name).map(|e| e.value.clone())
    }

    /// The current value, typed.
    pub fn get_typed<T: ParamKind>(&self, name: &str) -> Option<T> {
        self.lock()
            .entries
            .get(name)
            .and_then(|e| T::from_value(&e.value))
    }

    fn check_one(inner: &Inner, name: &str, value: &Option<ParamValue>) -> Result<(), String> {
        let entry = inner
            .entries
            .get(name)
            .ok_or_else(|| format!("parameter {name} is not declared"))?;
        let Some(value) = value else {
            return Err(format!(
                "cannot undeclare statically typed parameter {name}"
            ));
        };
        if entry.read_only {
            return Err(format!("trying to set read-only parameter {name}"));
        }
        entry.check(name, value)
    }

    fn apply(inner: &mut Inner, name: &str, value: ParamValue, ev: &mut ParameterEvent) {
        if let Some(entry) = inner.entries.get_mut(name) {
            ev.changed_parameters.push(Parameter {
                name: name.to_string(),
                value: value.to_wire(),
            });
            entry.value = value;
            entry.generation.fetch_add(1, Ordering::AcqRel);
        }
    }

    /// `SetParameters`: each parameter on its own; `None` values ask to undeclare.
    pub fn set_values(&self, params: &[(String, Option<ParamValue>)]) -> Vec<SetParametersResult> {
        let mut inner = self.lock();
        let mut ev = self.event();
        let results = params
            .iter()
            .map(|(name, value)| match Self::check_one(&inner, name, value) {
                Ok(()) => {
                    if let Some(v) = value {
                        Self::apply(&mut inner, name, v.clone(), &mut ev);
                    }
                    result(true, "")
                }
                Err(reason) => {
                    tracing::warn!(param = %name, %reason, "parameter set rejected");
                    result(false, reason)
                }
            })
            .collect();
        if !ev.changed_parameters.is_empty() {
            inner.events.push(ev);
        }
        results
    }

    /// Convenience form of [`Self::set_values`].
    pub fn set(&self, params: &[(String, ParamValue)]) -> Vec<SetParametersResult> {
        let params: Vec<_> = params
            .iter()
            .map(|(n, v)| (n.clone(), Some(v.clone())))
            .collect();
        self.set_values(&params)
    }

    /// `SetParametersAtomically`: all or none.
    pub fn set_atomically(&self, params: &[(String, Option<ParamValue>)]) -> SetParametersResult {
        let mut inner = self.lock();
        for (name, value) in params {
            if let Err(reason) = Self::check_one(&inner, name, value) {
                tracing::warn!(param = %name, %reason, "atomic parameter set rejected");
                return result(false, reason);
            }
        }
        let mut ev = self.event();
        for (name, value) in params {
            if let Some(v) = value {
                Self::apply(&mut inner, name, v.clone(), &mut ev);
            }
        }
        if !ev.changed_parameters.is_empty() {
            inner.events.push(ev);
        }
        result(true, "")
    }

    /// `GetParameters`: `None` for unknown names.
    pub fn get_many(&self, names: &[String]) -> Vec<Option<ParamValue>> {
        let inner = self.lock();
        names
            .iter()
            .map(|n| inner.entries.get(n).map(|e| e.value.clone()))
            .collect()
    }

    /// `GetParameterTypes`: `PARAMETER_NOT_SET` (0) for unknown names.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        let inner = self.lock();
        names
            .iter()
            .map(|n| inner.entries.get(n).map_or(0, |e| e.ty.to_wire()))
            .collect()
    }

    /// `DescribeParameters`: a `PARAMETER_NOT_SET` descriptor for unknown names.
    pub fn describe(&self, names: &[String]) -> Vec<ParameterDescriptor> {
        let inner = self.lock();
        names
            .iter()
            .map(|n| match inner.entries.get(n) {
                Some(e) => e.descriptor(n),
                None => ParameterDescriptor {
                    name: n.clone(),
                    ..Default::default()
                },
            })
            .collect()
    }

    /// `ListParameters` with rclcpp's prefix/depth semantics (`depth` 0: recursive).
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let inner = self.lock();
        let dots = |s: &str| s.matches('.').count() as u64;
        let mut out = ListParametersResult::default();
        for name in inner.entries.keys() {
            let all = prefixes.is_empty() && (depth == 0 || dots(name) < depth);
            let by_prefix = prefixes.iter().any(|p| {
                name == p
                    || name.strip_prefix(p.as_str()).is_some_and(|rest| {
                        rest.strip_prefix('.')
                            .is_some_and(|rest| depth == 0 || dots(rest) < depth)
                    })
            });
            if all || by_prefix {
                out.names.push(name.clone());
                if let Some((prefix, _)) = name.rsplit_once('.') {
                    if !out.prefixes.iter().any(|p| p == prefix) {
                        out.prefixes.push(prefix.to_string());
                    }
                }
            }
        }
        out
    }

    /// Names of all declared parameters.
    pub fn names(&self) -> Vec<String> {
        self.lock().entries.keys().cloned().collect()
    }

    /// Takes the `/parameter_events` records produced since the last call.
    pub fn take_events(&self) -> Vec<ParameterEvent> {
        std::mem::take(&mut self.lock().events)
    }

    /// The fully qualified node name.
    pub fn node(&self) -> &str {
        &self.node
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn store(overrides: &[(&str, ParamValue)]) -> Arc<ParamStore> {
        ParamStore::new(
            "/n",
            overrides
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
        )
    }

    #[test]
    fn overrides_apply_at_declaration_and_are_checked() {
        let s = store(&[
            ("rate", ParamValue::Integer(500)),
            ("kp", ParamValue::Integer(3)),
            ("bad", ParamValue::String("x".into())),
        ]);
        let rate = s
            .declare(ParamDecl::new("rate", 1000_i64).range(1, 2000, 1))
            .unwrap();
        assert_eq!(rate.get(), 500);
        let kp = s.declare(ParamDecl::new("kp", 1.0)).unwrap();
        assert_eq!(kp.get(), 3.0);
        let err = s
            .declare(ParamDecl::new("bad", 1.0))
            .unwrap_err()
            .to_string();
        assert!(err.contains("wrong parameter type"), "{err}");
        assert!(s.declare(ParamDecl::new("rate", 1_i64)).is_err());
    }

    #[test]
    fn set_rules_and_reasons() {
        let s = store(&[]);
        let mut kp = s
            .declare(
                ParamDecl::new("kp", 1.0)
                    .range(0.0, 10.0, 0.5)
                    .validate(|v| {
                        if *v == 7.0 {
                            Err("7 is unlucky".into())
                        } else {
                            Ok(())
                        }
                    }),
            )
            .unwrap();
        s.declare(ParamDecl::new("mode", String::from("a")).read_only())
            .unwrap();
        assert!(kp.changed().is_some());
        assert!(kp.changed().is_none());
        let cases: Vec<(&str, Option<ParamValue>, Option<&str>)> = vec![
            ("kp", Some(ParamValue::Double(2.5)), None),
            ("kp", Some(ParamValue::Double(2.6)), Some("step")),
            ("kp", Some(ParamValue::Double(11.0)), Some("range")),
            ("kp", Some(ParamValue::Double(f64::NAN)), Some("range")),
            ("kp", Some(ParamValue::Double(7.0)), Some("unlucky")),
            (
                "kp",
                Some(ParamValue::Integer(2)),
                Some("wrong parameter type"),
            ),
            ("kp", None, Some("undeclare")),
            (
                "mode",
                Some(ParamValue::String("b".into())),
                Some("read-only"),
            ),
            ("nope", Some(ParamValue::Bool(true)), Some("not declared")),
        ];
        for (name, value, want) in cases {
            let r = s.set_values(&[(name.to_string(), value.clone())]).remove(0);
            match want {
                None => assert!(r.successful, "{name} {value:?}: {}", r.reason),
                Some(w) => assert!(
                    !r.successful && r.reason.contains(w),
                    "{name}: {}",
                    r.reason
                ),
            }
        }
        assert_eq!(kp.changed(), Some(2.5));
    }

    #[test]
    fn atomic_sets_are_all_or_nothing_and_events_are_recorded() {
        let s = store(&[]);
        let a = s.declare(ParamDecl::new("a", 1_i64)).unwrap();
        let b = s
            .declare(ParamDecl::new("b", 1_i64).range(0, 5, 0))
            .unwrap();
        let declared = s.take_events();
        assert_eq!(declared.len(), 2);
        assert_eq!(declared[0].new_parameters[0].name, "a");
        let r = s.set_atomically(&[
            ("a".into(), Some(ParamValue::Integer(2))),
            ("b".into(), Some(ParamValue::Integer(9))),
        ]);
        assert!(!r.successful);
        assert_eq!((a.get(), b.get()), (1, 1));
        assert!(s.take_events().is_empty());
        let r = s.set_atomically(&[
            ("a".into(), Some(ParamValue::Integer(2))),
            ("b".into(), Some(ParamValue::Integer(3))),
        ]);
        assert!(r.successful);
        let ev = s.take_events();
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].changed_parameters.len(), 2);
        assert_eq!(ev[0].node, "/n");
    }

    #[test]
    fn list_follows_prefix_and_depth_rules() {
        let s = store(&[]);
        for n in ["a", "g.kp", "g.kd", "g.sub.x", "h.y"] {
            s.declare(ParamDecl::new(n, 0_i64)).unwrap();
        }
        let all = s.list(&[], 0);
        assert_eq!(all.names.len(), 5);
        assert_eq!(all.prefixes, ["g", "g.sub", "h"]);
        assert_eq!(s.list(&[], 1).names, ["a"]);
        assert_eq!(s.list(&["g".into()], 1).names, ["g.kd", "g.kp"]);
        assert_eq!(s.list(&["g".into()], 0).names.len(), 3);
        assert_eq!(s.types(&["g.kp".into(), "zz".into()]), [2, 0]);
        let d = s.describe(&["g.kp".into(), "zz".into()]);
        assert_eq!((d[0].r#type, d[1].r#type), (2, 0));
    }
}
