//! Parameter validation shared by every parameter struct of the workspace: a violation
//! names the parameter by its dotted path, the offending value and the accepted range.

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
    pub fn check(&mut self, ok: bool, path: &str, value: impl fmt::Debug, expected: &str) {
        if !ok {
            self.0.push(InvalidParameter {
                path: path.to_owned(),
                value: format!("{value:?}"),
                expected: expected.to_owned(),
            });
        }
    }

    /// Checks that every element of a vector parameter satisfies `ok`, naming the element.
    pub fn check_each<const N: usize>(
        &mut self,
        values: &[f64; N],
        ok: impl Fn(f64) -> bool,
        path: &str,
        expected: &str,
    ) {
        for (i, &v) in values.iter().enumerate() {
            self.check(ok(v), &format!("{path}[{i}]"), v, expected);
        }
    }

    /// `Ok(())` if nothing was recorded.
    pub fn into_result(self) -> Result<(), Vec<InvalidParameter>> {
        if self.0.is_empty() { Ok(()) } else { Err(self.0) }
    }
}

/// True for a finite, strictly positive number (the most common range check).
pub fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}
