//! The scenario's parameter table: every settable path (`preset`, `surface.alpha`,
//! `reaching.k1`, …), composed from the tables that each parameter struct declares for
//! itself ([`wmr_model::Parameters::FIELDS`]), and typed values for them.
//!
//! A path written in a sweep file or on the command line is resolved once, when the
//! file is read, into a [`ParamRef`] (a parameter, and optionally one element of a
//! vector); a value written for it is converted once into a [`ParamValue`] of the
//! parameter's kind. Applying a value to a [`Scenario`] and reading a parameter back for
//! its Parquet column go through the same typed accessor; no untyped tree sits between
//! the file and the simulation.

use std::fmt;
use std::sync::OnceLock;

use wmr_model::{Field, Parameters, Range, Slot, closest, did_you_mean, show_number};

use crate::scenario::{Scenario, ScenarioError};

/// What kind of value a parameter holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// A number.
    Real,
    /// A number that may be unset (`none`).
    OptionalReal,
    /// A vector of this many numbers.
    Vector(usize),
    /// A switch.
    Switch,
    /// One of these names.
    Choice(Vec<String>),
}

type Accessor = Box<dyn for<'a> Fn(&'a mut Scenario) -> Slot<'a> + Send + Sync>;

/// One settable parameter of a [`Scenario`].
pub struct Parameter {
    /// Dotted path, for example `surface.alpha` (top-level keys have no dot).
    pub path: String,
    /// SI unit (empty for dimensionless values and names).
    pub unit: &'static str,
    /// What it is, in a few words.
    pub doc: &'static str,
    /// Names of a vector's elements, the suffixes of its Parquet columns.
    pub elements: &'static [&'static str],
    /// Accepted range of each number.
    pub range: Option<Range>,
    /// The kind of value.
    pub kind: Kind,
    access: Accessor,
}

impl fmt::Debug for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Parameter").field("path", &self.path).field("kind", &self.kind).finish()
    }
}

impl Parameter {
    /// The parameter's field in `scenario`.
    pub fn slot<'a>(&self, scenario: &'a mut Scenario) -> Slot<'a> {
        (self.access)(scenario)
    }

    /// The parameter's default value.
    pub fn default_value(&self) -> ParamValue {
        ParamValue::read(self.slot(&mut Scenario::default()))
    }
}

/// Forces a closure's signature to the higher-ranked accessor type.
fn accessor<F: for<'a> Fn(&'a mut Scenario) -> Slot<'a> + Send + Sync + 'static>(f: F) -> Accessor {
    Box::new(f)
}

fn kind_of(slot: Slot<'_>) -> Kind {
    match slot {
        Slot::Real(_) => Kind::Real,
        Slot::OptionalReal(_) => Kind::OptionalReal,
        Slot::Vector(v) => Kind::Vector(v.len()),
        Slot::Switch(_) => Kind::Switch,
        Slot::Choice(c) => Kind::Choice(c.options()),
    }
}

fn section<P: Parameters>(
    out: &mut Vec<Parameter>,
    table: &'static str,
    project: for<'a> fn(&'a mut Scenario) -> &'a mut P,
) {
    for field in P::FIELDS {
        let field: &'static Field<P> = field;
        let access = accessor(move |s| (field.slot)(project(s)));
        let kind = kind_of(access(&mut Scenario::default()));
        let path = if table.is_empty() { field.key.to_owned() } else { format!("{table}.{}", field.key) };
        out.push(Parameter {
            path,
            unit: field.unit,
            doc: field.doc,
            elements: field.elements,
            range: field.range,
            kind,
            access,
        });
    }
}

/// The tables of a scenario, in declaration order: the top-level keys, then one table per
/// parameter struct.
pub const TABLES: [&str; 13] = [
    "",
    "plant",
    "initial",
    "reference",
    "kinematic",
    "surface",
    "reaching",
    "observer",
    "fault",
    "solver",
    "control",
    "nominal",
    "noise",
];

/// Every parameter of a scenario, in declaration order.
pub fn parameters() -> &'static [Parameter] {
    static TABLE: OnceLock<Vec<Parameter>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut out = Vec::new();
        section::<Scenario>(&mut out, "", |s| s);
        section(&mut out, "plant", |s| &mut s.plant);
        section(&mut out, "initial", |s| &mut s.initial);
        section(&mut out, "reference", |s| &mut s.reference);
        section(&mut out, "kinematic", |s| &mut s.kinematic);
        section(&mut out, "surface", |s| &mut s.surface);
        section(&mut out, "reaching", |s| &mut s.reaching);
        section(&mut out, "observer", |s| &mut s.observer);
        section(&mut out, "fault", |s| &mut s.fault);
        section(&mut out, "solver", |s| &mut s.solver);
        section(&mut out, "control", |s| &mut s.control);
        section(&mut out, "nominal", |s| &mut s.nominal);
        section(&mut out, "noise", |s| &mut s.noise);
        out
    })
}

/// A typed value of a parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// A number (for a vector without an element index: every element).
    Real(f64),
    /// An unset optional number.
    Absent,
    /// A whole vector.
    Vector(Vec<f64>),
    /// A switch.
    Switch(bool),
    /// A name.
    Choice(String),
}

impl ParamValue {
    fn read(slot: Slot<'_>) -> Self {
        match slot {
            Slot::Real(x) => ParamValue::Real(*x),
            Slot::OptionalReal(x) => x.map_or(ParamValue::Absent, ParamValue::Real),
            Slot::Vector(v) => ParamValue::Vector(v.to_vec()),
            Slot::Switch(b) => ParamValue::Switch(*b),
            Slot::Choice(c) => ParamValue::Choice(c.current()),
        }
    }

    /// The number, for [`ParamValue::Real`].
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Real(x) => Some(*x),
            _ => None,
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Real(x) => f.write_str(&show_number(*x)),
            ParamValue::Absent => f.write_str("none"),
            ParamValue::Vector(v) => {
                let items: Vec<String> = v.iter().map(|x| show_number(*x)).collect();
                write!(f, "[{}]", items.join(", "))
            }
            ParamValue::Switch(b) => write!(f, "{b}"),
            ParamValue::Choice(name) => write!(f, "\"{name}\""),
        }
    }
}

/// A resolved parameter path: a parameter of [`parameters`], and optionally one element
/// of a vector (`reaching.k1[0]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ParamRef {
    index: usize,
    element: Option<usize>,
}

impl ParamRef {
    /// Resolves a dotted path: `table.key` or `table.key[i]`.
    pub fn parse(path: &str) -> Result<Self, ScenarioError> {
        let bad = |reason: &str| ScenarioError::BadPath { path: path.to_owned(), reason: reason.to_owned() };
        let (keys, element) = match path.split_once('[') {
            None => (path, None),
            Some((keys, rest)) => {
                let digits = rest.strip_suffix(']').ok_or_else(|| bad("an element index ends with `]`"))?;
                let i = digits.parse::<usize>().map_err(|_| bad("an element index is a non-negative integer"))?;
                (keys, Some(i))
            }
        };
        if keys.is_empty() || keys.split('.').any(str::is_empty) {
            return Err(bad("keys are separated by single dots"));
        }
        let table = parameters();
        let Some(index) = table.iter().position(|p| p.path == keys) else {
            return Err(unknown(path, keys));
        };
        match (element, &table[index].kind) {
            (Some(i), Kind::Vector(len)) if i >= *len => Err(ScenarioError::BadPath {
                path: path.to_owned(),
                reason: format!("index {i} is out of range for a vector of {len}"),
            }),
            (Some(_), Kind::Vector(_)) | (None, _) => Ok(Self { index, element }),
            (Some(_), _) => Err(bad("only vectors take an index")),
        }
    }

    /// The parameter.
    pub fn parameter(&self) -> &'static Parameter {
        &parameters()[self.index]
    }

    /// The element of a vector this path names, if any.
    pub fn element(&self) -> Option<usize> {
        self.element
    }

    /// The same parameter as a whole (without an element index).
    pub fn whole(&self) -> Self {
        Self { index: self.index, element: None }
    }

    /// The path as written: `surface.alpha`, `reaching.k1[0]`.
    pub fn path(&self) -> String {
        let p = &self.parameter().path;
        match self.element {
            Some(i) => format!("{p}[{i}]"),
            None => p.clone(),
        }
    }

    /// True if the two paths set overlapping values (equal, or a vector and one of its
    /// elements); two different elements of one vector do not overlap.
    pub fn overlaps(&self, other: &ParamRef) -> bool {
        self.index == other.index
            && (self.element.is_none() || other.element.is_none() || self.element == other.element)
    }

    /// Converts a value written in a TOML file (or on the command line) into a value of
    /// this parameter's kind: numbers (integers too) for numbers, a number (broadcast) or
    /// a list of numbers for a vector, `true`/`false` for switches, a name for choices,
    /// and the word `none` for an unset optional number. Non-finite numbers are refused.
    pub fn value_from_toml(&self, v: &toml::Value) -> Result<ParamValue, String> {
        let number = |v: &toml::Value| -> Result<f64, String> {
            let x = match v {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                other => return Err(format!("expected a number, got {}", show_toml(other))),
            };
            if x.is_finite() { Ok(x) } else { Err(format!("expected a finite number, got {}", show_number(x))) }
        };
        let kind = if self.element.is_some() { &Kind::Real } else { &self.parameter().kind };
        match kind {
            Kind::Real => number(v).map(ParamValue::Real),
            Kind::OptionalReal => match v {
                toml::Value::String(s) if s == "none" => Ok(ParamValue::Absent),
                _ => number(v).map(ParamValue::Real).map_err(|e| format!("{e} (or \"none\")")),
            },
            Kind::Vector(len) => match v {
                toml::Value::Array(items) if items.len() != *len => {
                    Err(format!("expected a vector of {len} numbers (or one number for all), got {}", items.len()))
                }
                toml::Value::Array(items) => items.iter().map(number).collect::<Result<_, _>>().map(ParamValue::Vector),
                _ => number(v).map(ParamValue::Real).map_err(|_| {
                    format!("expected a vector of {len} numbers or one number for all, got {}", show_toml(v))
                }),
            },
            Kind::Switch => match v {
                toml::Value::Boolean(b) => Ok(ParamValue::Switch(*b)),
                other => Err(format!("expected true or false, got {}", show_toml(other))),
            },
            Kind::Choice(options) => match v {
                toml::Value::String(s) if options.contains(s) => Ok(ParamValue::Choice(s.clone())),
                other => {
                    let list = options.iter().map(|o| format!("`{o}`")).collect::<Vec<_>>().join(", ");
                    match other {
                        toml::Value::String(s) => {
                            let near = closest(s, options.iter().map(String::as_str));
                            Err(format!("unknown variant `{s}`, expected one of {list}{}", did_you_mean(near)))
                        }
                        _ => Err(format!("expected one of {list}, got {}", show_toml(other))),
                    }
                }
            },
        }
    }

    /// Converts the text of a `--set PATH=VALUE` override: any TOML value (`0.6`,
    /// `[1, 2]`, `true`, `"eight"`), or a bare word taken as a name (`eight`, `none`).
    pub fn value_from_text(&self, text: &str) -> Result<ParamValue, String> {
        let text = text.trim();
        let value = match toml::from_str::<toml::Table>(&format!("v = {text}")) {
            Ok(mut table) => table.remove("v").unwrap_or(toml::Value::String(text.to_owned())),
            Err(_) => toml::Value::String(text.to_owned()),
        };
        self.value_from_toml(&value)
    }

    /// Sets this parameter of `scenario` to `value` (a value converted for this path).
    pub fn apply(&self, scenario: &mut Scenario, value: &ParamValue) {
        match (self.parameter().slot(scenario), value) {
            (Slot::Real(x), ParamValue::Real(v)) => *x = *v,
            (Slot::OptionalReal(x), ParamValue::Real(v)) => *x = Some(*v),
            (Slot::OptionalReal(x), ParamValue::Absent) => *x = None,
            (Slot::Vector(xs), ParamValue::Real(v)) => match self.element {
                Some(i) => xs[i] = *v,
                None => xs.iter_mut().for_each(|x| *x = *v),
            },
            (Slot::Vector(xs), ParamValue::Vector(v)) => xs.copy_from_slice(v),
            (Slot::Switch(b), ParamValue::Switch(v)) => *b = *v,
            (Slot::Choice(c), ParamValue::Choice(name)) => {
                let known = c.choose(name);
                debug_assert!(known, "{name} was checked when the value was read");
            }
            (slot, value) => unreachable!("{} = {value} does not fit {slot:?}", self.path()),
        }
    }

    /// This parameter's value in `scenario` (one element's, for an element path).
    pub fn read(&self, scenario: &Scenario) -> ParamValue {
        let mut copy = *scenario;
        match (ParamValue::read(self.parameter().slot(&mut copy)), self.element) {
            (ParamValue::Vector(v), Some(i)) => ParamValue::Real(v[i]),
            (value, _) => value,
        }
    }
}

fn show_toml(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => show_number(*f),
        other => other.to_string(),
    }
}

/// The error for a path that names no parameter: the keys known where the lookup failed,
/// and the parameter (or table) it was probably meant to be, with its element index.
fn unknown(path: &str, keys: &str) -> ScenarioError {
    let table = parameters();
    let names = table.iter().map(|p| p.path.as_str()).chain(TABLES[1..].iter().copied());
    let suggestion = closest(keys, names).map(|near| format!("{near}{}", &path[keys.len()..]));
    let (head, _) = keys.rsplit_once('.').unwrap_or(("", keys));
    let known: Vec<String> = if TABLES.contains(&keys) && !keys.is_empty() {
        // A table, not a parameter: list its parameters by their paths.
        table
            .iter()
            .filter(|p| p.path.strip_prefix(keys).is_some_and(|r| r.starts_with('.')))
            .map(|p| p.path.clone())
            .collect()
    } else if TABLES.contains(&head) && !head.is_empty() {
        table.iter().filter_map(|p| p.path.strip_prefix(&format!("{head}."))).map(str::to_owned).collect()
    } else {
        table
            .iter()
            .filter(|p| !p.path.contains('.'))
            .map(|p| p.path.clone())
            .chain(TABLES[1..].iter().map(|t| t.to_string()))
            .collect()
    };
    ScenarioError::UnknownKey { path: path.to_owned(), suggestion, known }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(path: &str, text: &str) -> Result<Scenario, String> {
        let p = ParamRef::parse(path).map_err(|e| e.to_string())?;
        let v = p.value_from_text(text)?;
        let mut s = Scenario::default();
        p.apply(&mut s, &v);
        Ok(s)
    }

    #[test]
    fn the_table_lists_every_parameter_once_in_declaration_order() {
        let paths: Vec<&str> = parameters().iter().map(|p| p.path.as_str()).collect();
        // Every field each parameter struct declares, once: the count is derived from the
        // structs' own tables, so a new field needs no change here.
        use wmr_controller::{KinematicGains, NominalParams, ObserverParams, ReachingParams, SurfaceParams};
        use wmr_model::{
            ControlParams, FaultParams, InitialState, NoiseParams, PlantParams, ReferenceParams, SolverParams,
        };
        let declared = Scenario::FIELDS.len()
            + PlantParams::FIELDS.len()
            + InitialState::FIELDS.len()
            + ReferenceParams::FIELDS.len()
            + KinematicGains::FIELDS.len()
            + SurfaceParams::FIELDS.len()
            + ReachingParams::FIELDS.len()
            + ObserverParams::FIELDS.len()
            + FaultParams::FIELDS.len()
            + SolverParams::FIELDS.len()
            + ControlParams::FIELDS.len()
            + NominalParams::FIELDS.len()
            + NoiseParams::FIELDS.len();
        assert_eq!(paths.len(), declared, "{paths:?}");
        assert_eq!(&paths[..3], ["preset", "trajectory", "plant.mass"]);
        // The tables in the order of TABLES, each one's keys together.
        let tables: Vec<&str> = paths.iter().map(|p| p.split_once('.').map_or("", |(t, _)| t)).collect();
        let mut order = tables.clone();
        order.dedup();
        assert_eq!(order, TABLES, "every table once, in the order of TABLES");
        let unique: std::collections::HashSet<_> = paths.iter().collect();
        assert_eq!(unique.len(), paths.len());
        for p in parameters() {
            assert!(!p.doc.is_empty(), "{} has no meaning", p.path);
            if let Kind::Vector(n) = p.kind {
                assert_eq!(p.elements.len(), n, "{} names its {n} elements", p.path);
            }
        }
    }

    #[test]
    fn values_are_typed_when_read_and_set_through_one_accessor() {
        assert_eq!(set("surface.alpha", "0.6").unwrap().surface.alpha, 0.6);
        assert_eq!(set("reaching.k1", "7").unwrap().reaching.k1, [7.0, 7.0]);
        assert_eq!(set("reaching.k1[1]", "7").unwrap().reaching.k1, [10.0, 7.0]);
        assert_eq!(set("fault.loss", "[0.1, 0.2]").unwrap().fault.loss, [0.1, 0.2]);
        assert_eq!(set("plant.torque_limit", "3").unwrap().plant.torque_limit, Some(3.0));
        assert_eq!(set("plant.torque_limit", "none").unwrap().plant.torque_limit, None);
        assert!(!set("fault.enabled", "false").unwrap().fault.enabled);
        assert_eq!(set("trajectory", "eight").unwrap().trajectory, wmr_model::Trajectory::Eight);
        assert_eq!(set("reaching.switching", "\"sign\"").unwrap().reaching.switching, wmr_controller::Switching::Sign);
        let p = ParamRef::parse("reaching.k2[0]").unwrap();
        assert_eq!(p.read(&Scenario::default()), ParamValue::Real(20.0));
        assert_eq!(p.path(), "reaching.k2[0]");
    }

    #[test]
    fn wrong_values_and_paths_are_refused_with_what_was_expected() {
        for (path, text, message) in [
            ("surface.alpha", "half", "expected a number, got \"half\""),
            ("surface.alpha", "nan", "expected a finite number, got nan"),
            ("surface.alpha", "inf", "expected a finite number, got inf"),
            ("reaching.k1", "[1, 2, 3]", "expected a vector of 2 numbers (or one number for all), got 3"),
            ("fault.enabled", "1", "expected true or false, got 1"),
            (
                "preset",
                "pid",
                "unknown variant `pid`, expected one of `ismc`, `ismc-era`, `ismc-sta`, `fosmc`, `fosmc-era`, `fosmc-sta`",
            ),
            (
                "preset",
                "fosmc_sta",
                "unknown variant `fosmc_sta`, expected one of `ismc`, `ismc-era`, `ismc-sta`, `fosmc`, `fosmc-era`, \
                 `fosmc-sta`; did you mean `fosmc-sta`?",
            ),
            ("plant.torque_limit", "big", "expected a number, got \"big\" (or \"none\")"),
        ] {
            assert_eq!(set(path, text).unwrap_err(), message, "{path} = {text}");
        }
        for (path, message) in [
            (
                "surface.alfa",
                "unknown key `surface.alfa`; did you mean `surface.alpha`? (expected one of: alpha, epsilon, lambda, \
                 method, memory)",
            ),
            (
                "fault.los[1]",
                "unknown key `fault.los[1]`; did you mean `fault.loss[1]`? (expected one of: enabled, onset, loss, \
                 bias, frequency, ramp)",
            ),
            ("surface.gain", "unknown key `surface.gain` (expected one of: alpha, epsilon, lambda, method, memory)"),
            ("reaching.k1[2]", "bad key `reaching.k1[2]`: index 2 is out of range for a vector of 2"),
            ("surface.alpha[0]", "bad key `surface.alpha[0]`: only vectors take an index"),
            ("surface..alpha", "bad key `surface..alpha`: keys are separated by single dots"),
            (
                "fault",
                "unknown key `fault` (expected one of: fault.enabled, fault.onset, fault.loss, fault.bias, fault.frequency, fault.ramp)",
            ),
        ] {
            assert_eq!(ParamRef::parse(path).unwrap_err().to_string(), message);
        }
    }

    #[test]
    fn a_vector_and_its_elements_overlap_but_two_elements_do_not() {
        let whole = ParamRef::parse("reaching.k1").unwrap();
        let first = ParamRef::parse("reaching.k1[0]").unwrap();
        let second = ParamRef::parse("reaching.k1[1]").unwrap();
        assert!(whole.overlaps(&first) && first.overlaps(&whole) && first.overlaps(&first));
        assert!(!first.overlaps(&second));
        assert!(!whole.overlaps(&ParamRef::parse("reaching.k2").unwrap()));
    }
}
