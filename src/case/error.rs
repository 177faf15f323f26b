use thiserror::Error;

/// Everything that can be wrong with a case.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CaseError {
    /// Occurs when a case file is not valid TOML.
    #[error("{source_name}: malformed TOML: {message}")]
    Malformed {
        /// File name or "--set" for a command-line override.
        source_name: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// Occurs when a key is not part of the case format (a typo, or a key of another version).
    #[error("{source_name}: unknown key `{key}`; allowed here: {allowed}")]
    UnknownKey {
        /// File name or "--set".
        source_name: String,
        /// Dotted path of the key.
        key: String,
        /// The keys allowed at that place.
        allowed: String,
    },
    /// Occurs when a value has the wrong type (e.g. a string where a number belongs).
    #[error("`{field}`: {message}")]
    WrongType {
        /// Dotted path of the field.
        field: String,
        /// What was expected.
        message: String,
    },
    /// Occurs when a `--set` argument is not of the form `key=value`.
    #[error("--set `{0}`: expected key=value, e.g. rail.bending_stiffness=1.89e5")]
    BadOverride(String),
    /// Occurs when a case path is malformed or does not fit the case's structure.
    #[error(
        "`{path}` is not a case path: {reason} (a path is keys joined by `.`, with indices \
`[0]`, `[1]`, … into lists, e.g. pantograph.masses[0])"
    )]
    BadPath {
        /// The path given.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Occurs when a value is outside its allowed range.
    #[error("`{field}` = {value}: {allowed}")]
    OutOfRange {
        /// Dotted path of the field.
        field: String,
        /// The value given.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// Occurs when a case file cannot be read.
    #[error("cannot read case file {path}: {message}")]
    Io {
        /// The path given.
        path: String,
        /// The operating system's message.
        message: String,
    },
}

impl CaseError {
    pub(crate) fn range(field: impl Into<String>, value: impl Shown, allowed: &str) -> Self {
        CaseError::OutOfRange {
            field: field.into(),
            value: value.shown(),
            allowed: allowed.to_string(),
        }
    }
}

/// A number as a message shows it: the shortest form that reads back to it, in exponent form
/// outside `1e-4 ≤ |x| < 1e9`, where `{}` would write every digit (301 of them for 1e300).
/// Exact, unlike `output::readable` (5 significant digits, for tables): an error shows the
/// value the user gave as given; and the case layer is below the output layer.
pub fn number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e9).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A value as an error message shows it (numbers through [`number`]).
pub(crate) trait Shown {
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        number(*self)
    }
}

macro_rules! shown_as_written {
    ($($t:ty),*) => {$(
        impl Shown for $t {
            fn shown(&self) -> String {
                self.to_string()
            }
        }
    )*};
}
shown_as_written!(i64, u64, usize, u32, &str, String);
