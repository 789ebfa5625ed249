//! The parameter table shared by every parameter struct of the workspace.
//!
//! Each parameter struct (plant, fault, gains, …) declares its settable fields once, in
//! a [`Parameters::FIELDS`] table: the key used in files, the unit, the meaning, the
//! element names of a vector, the accepted range, and an accessor that hands out a
//! typed [`Slot`] for the field. Everything else that needs the list of parameters —
//! dotted-path overrides, sweep axes, range checks, the Parquet column of a swept
//! parameter, `wmr params` — reads this one table, so a new field is declared in one
//! place, next to the struct it belongs to.
//!
//! A range violation names the parameter by its dotted path, the offending value and
//! the accepted range.

use std::borrow::Cow;
use std::fmt;

/// One parameter outside its accepted range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path} = {value}: expected {expected}")]
pub struct InvalidParameter {
    /// Dotted path of the parameter, for example `surface.alpha` or `fault.loss[1]`.
    pub path: String,
    /// The offending value as written.
    pub value: String,
    /// The accepted range, in words.
    pub expected: String,
}

/// A list of violations collected while validating one set of parameters.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Violations(pub Vec<InvalidParameter>);

impl Violations {
    /// Records a violation at `path` unless `ok` holds.
    pub fn check(&mut self, ok: bool, path: &str, value: f64, expected: &str) {
        if !ok {
            self.0.push(InvalidParameter {
                path: path.to_owned(),
                value: show_number(value),
                expected: expected.to_owned(),
            });
        }
    }

    /// True if nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// `Ok(())` if nothing was recorded.
    pub fn into_result(self) -> Result<(), Vec<InvalidParameter>> {
        if self.0.is_empty() { Ok(()) } else { Err(self.0) }
    }
}

/// A number as messages show it: `0.5`, `1.0`, `1e-5`, and `nan`, `inf`, `-inf` for the
/// non-finite values.
pub fn show_number(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

/// True for a finite, strictly positive number (the most common range check).
pub fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// True for a finite number `≥ 0`.
pub fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

/// A closed set of named alternatives (a reference trajectory, a switching function, a
/// preset, …): the one list from which parsing, printing, serde and command-line value
/// lists all come.
pub trait Named: Copy + PartialEq + Sized + 'static {
    /// Every alternative, in a stable order.
    fn variants() -> Vec<Self>;

    /// The name used in files, tables and on the command line.
    fn name(self) -> Cow<'static, str>;

    /// The alternative called `name`, if there is one.
    fn from_name(name: &str) -> Option<Self> {
        Self::variants().into_iter().find(|v| v.name() == name)
    }

    /// Every name, in the order of [`Named::variants`].
    fn names() -> Vec<String> {
        Self::variants().into_iter().map(|v| v.name().into_owned()).collect()
    }

    /// The names as a message lists them: `` `a`, `b`, `c` ``.
    fn name_list() -> String {
        Self::names().iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
    }
}

/// Implements `Display`, `FromStr`, `Serialize` and `Deserialize` for a [`Named`] type
/// through its names, so that files, tables and messages agree.
#[macro_export]
macro_rules! by_name {
    ($t:ty) => {
        impl ::std::fmt::Display for $t {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(&$crate::Named::name(*self))
            }
        }
        impl ::std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                <$t as $crate::Named>::from_name(s).ok_or_else(|| {
                    let names = <$t as $crate::Named>::names();
                    let near = $crate::closest(s, names.iter().map(String::as_str));
                    format!(
                        "unknown variant `{s}`, expected one of {}{}",
                        <$t as $crate::Named>::name_list(),
                        $crate::did_you_mean(near)
                    )
                })
            }
        }
        impl ::serde::Serialize for $t {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(&$crate::Named::name(*self))
            }
        }
        impl<'de> ::serde::Deserialize<'de> for $t {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = <::std::borrow::Cow<'de, str> as ::serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(<D::Error as ::serde::de::Error>::custom)
            }
        }
    };
}

/// A named alternative behind a trait object, so that a [`Slot`] can set any [`Named`]
/// field by name.
pub trait Choice {
    /// The current alternative's name.
    fn current(&self) -> String;
    /// Every alternative's name.
    fn options(&self) -> Vec<String>;
    /// Sets the alternative called `name`; false (and nothing changed) if there is none.
    fn choose(&mut self, name: &str) -> bool;
}

impl<T: Named> Choice for T {
    fn current(&self) -> String {
        self.name().into_owned()
    }
    fn options(&self) -> Vec<String> {
        T::names()
    }
    fn choose(&mut self, name: &str) -> bool {
        match T::from_name(name) {
            Some(v) => {
                *self = v;
                true
            }
            None => false,
        }
    }
}

/// Typed access to one field of a parameter struct.
pub enum Slot<'a> {
    /// A number.
    Real(&'a mut f64),
    /// A number that may be unset (`none`).
    OptionalReal(&'a mut Option<f64>),
    /// A fixed-length vector of numbers.
    Vector(&'a mut [f64]),
    /// A switch.
    Switch(&'a mut bool),
    /// One of a closed set of names.
    Choice(&'a mut dyn Choice),
}

impl fmt::Debug for Slot<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Slot::Real(x) => write!(f, "Real({x})"),
            Slot::OptionalReal(x) => write!(f, "OptionalReal({x:?})"),
            Slot::Vector(v) => write!(f, "Vector({v:?})"),
            Slot::Switch(b) => write!(f, "Switch({b})"),
            Slot::Choice(c) => write!(f, "Choice({})", c.current()),
        }
    }
}

/// The accepted range of a number (each element, for vectors): a predicate and its
/// description in words, as messages show it after "expected".
pub type Range = (fn(f64) -> bool, &'static str);

/// One settable field of a parameter struct `S`.
pub struct Field<S: 'static> {
    /// Key in files (`alpha`), the last part of the dotted path (`surface.alpha`).
    pub key: &'static str,
    /// SI unit (empty for dimensionless and for names).
    pub unit: &'static str,
    /// What it is, in a few words.
    pub doc: &'static str,
    /// Names of the elements of a vector (column suffixes), empty otherwise.
    pub elements: &'static [&'static str],
    /// Accepted range of the value (each element of a vector); `None` accepts any finite
    /// number. Switches and names have no range.
    pub range: Option<Range>,
    /// The field.
    pub slot: for<'a> fn(&'a mut S) -> Slot<'a>,
}

impl<S> Field<S> {
    /// A numeric field (or vector of numbers, or optional number) with a range.
    pub const fn number(
        key: &'static str,
        unit: &'static str,
        doc: &'static str,
        range: Range,
        slot: for<'a> fn(&'a mut S) -> Slot<'a>,
    ) -> Self {
        Self { key, unit, doc, elements: &[], range: Some(range), slot }
    }

    /// A vector field with named elements and a range for each element.
    pub const fn vector(
        key: &'static str,
        unit: &'static str,
        doc: &'static str,
        elements: &'static [&'static str],
        range: Range,
        slot: for<'a> fn(&'a mut S) -> Slot<'a>,
    ) -> Self {
        Self { key, unit, doc, elements, range: Some(range), slot }
    }

    /// A switch or a name: no unit, no range.
    pub const fn other(key: &'static str, doc: &'static str, slot: for<'a> fn(&'a mut S) -> Slot<'a>) -> Self {
        Self { key, unit: "", doc, elements: &[], range: None, slot }
    }
}

/// Element names of the two velocity channels `[v, ω]`.
pub const CHANNELS: &[&str] = &["v", "omega"];
/// Element names of the two wheels `[right, left]`.
pub const WHEELS: &[&str] = &["right", "left"];

/// A parameter struct with a table of its fields.
pub trait Parameters: Sized + 'static {
    /// Every settable field, in declaration order.
    const FIELDS: &'static [Field<Self>];

    /// Records every field outside its range, under the table name `table` (the
    /// couplings between fields, such as `0 < h < T`, are checked by their owners).
    fn check_ranges(&mut self, table: &str, out: &mut Violations) {
        for field in Self::FIELDS {
            let path = if table.is_empty() { field.key.to_owned() } else { format!("{table}.{}", field.key) };
            check_slot(&path, field.range, (field.slot)(self), out);
        }
    }
}

/// Checks one slot against a range (finite numbers when there is none).
pub fn check_slot(path: &str, range: Option<Range>, slot: Slot<'_>, out: &mut Violations) {
    let (ok, expected): (fn(f64) -> bool, &str) = range.unwrap_or((f64::is_finite, "a finite number"));
    match slot {
        Slot::Real(x) => out.check(ok(*x), path, *x, expected),
        Slot::OptionalReal(Some(x)) => out.check(ok(*x), path, *x, expected),
        Slot::Vector(v) => {
            for (i, x) in v.iter().enumerate() {
                // The element's path is only written out for a violation.
                if !ok(*x) {
                    out.check(false, &format!("{path}[{i}]"), *x, expected);
                }
            }
        }
        Slot::OptionalReal(None) | Slot::Switch(_) | Slot::Choice(_) => {}
    }
}

/// Replaces `-0.0` by `0.0` in every number of a slot, so that equal values are one
/// scenario (and one run id) whatever their sign bit.
pub fn normalize_zero(slot: Slot<'_>) {
    let fix = |x: &mut f64| {
        if *x == 0.0 {
            *x = 0.0;
        }
    };
    match slot {
        Slot::Real(x) => fix(x),
        Slot::OptionalReal(Some(x)) => fix(x),
        Slot::Vector(v) => v.iter_mut().for_each(fix),
        Slot::OptionalReal(None) | Slot::Switch(_) | Slot::Choice(_) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_show_as_written_and_non_finite_values_by_name() {
        assert_eq!(show_number(1.0), "1.0");
        assert_eq!(show_number(0.25), "0.25");
        assert_eq!(show_number(1e-5), "1e-5");
        assert_eq!(show_number(f64::NAN), "nan");
        assert_eq!(show_number(f64::INFINITY), "inf");
        assert_eq!(show_number(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn vectors_are_checked_element_by_element_and_non_finite_values_are_refused() {
        let mut out = Violations::default();
        let mut v = [1.0, -2.0, f64::NAN];
        check_slot("g", Some((positive, "a positive gain")), Slot::Vector(&mut v), &mut out);
        let shown: Vec<String> = out.0.iter().map(|e| e.to_string()).collect();
        assert_eq!(shown, ["g[1] = -2.0: expected a positive gain", "g[2] = nan: expected a positive gain"]);
        let mut out = Violations::default();
        let mut x = f64::INFINITY;
        check_slot("x", None, Slot::Real(&mut x), &mut out);
        assert_eq!(out.0[0].to_string(), "x = inf: expected a finite number");
    }

    #[test]
    fn negative_zero_becomes_zero() {
        let mut v = [-0.0, 1.0];
        normalize_zero(Slot::Vector(&mut v));
        assert!(v[0].is_sign_positive());
    }
}
