//! Reading analysis options: a quantity bound to its slot, a count, a word, an option's
//! span. One set of parsers for every analysis, so each option kind says the same thing
//! when it is wrong.

use crate::analysis::error::AnalysisError;
use crate::eval::{AnalysisDef, OptionValue, Value};
use crate::syntax::Span;
use crate::units::Dim;

/// Counts above this are refused: a scan or an iteration of 10^12 would not end. A run
/// may be held to fewer (`limits::active().max_count`, the fuzzer's small limits).
pub const MAX_COUNT: f64 = crate::limits::Limits::PRODUCTION.max_count as f64;

/// A quantity bound to `slot` (`what` names it in messages: "a time", "a frequency"),
/// with its span; `unit_help` is the help line for a value of the wrong unit.
pub fn quantity(
    def: &AnalysisDef,
    key: &str,
    slot: Dim,
    what: &str,
    unit_help: Option<&str>,
) -> Result<Option<(f64, Span)>, AnalysisError> {
    match def.option(key) {
        None => Ok(None),
        Some(OptionValue::Value(v)) => match &v.value {
            Value::Quantity(q) => {
                q.bind(slot)
                    .map(|x| Some((x, v.span)))
                    .map_err(|_| AnalysisError::Option {
                        span: v.span,
                        message: format!(
                            "`{key}` is {what}, found {}",
                            crate::eval::unit_label(q.dim)
                        ),
                        label: format!("not {what}"),
                        help: unit_help.map(str::to_string),
                    })
            }
            other => Err(AnalysisError::Option {
                span: v.span,
                message: format!("`{key}` is {what}, found {}", other.describe()),
                label: format!("not {what}"),
                help: None,
            }),
        },
        Some(_) => Err(AnalysisError::Option {
            span: def.span,
            message: format!("`{key}` is {what}"),
            label: "here".into(),
            help: None,
        }),
    }
}

/// A frequency option (rad/s; Hz and rpm convert), 0 or more: a negative frequency bound
/// (`frf`'s `from`, Holzer's scan) describes no sweep a user means.
pub fn frequency(def: &AnalysisDef, key: &str) -> Result<Option<(f64, Span)>, AnalysisError> {
    let w = quantity(
        def,
        key,
        Dim::new(0, 0, -1, 1),
        "a frequency",
        Some("e.g. `1 Hz`, `10 rad/s`, `600 rpm`"),
    )?;
    match w {
        Some((x, span)) if x < 0.0 => Err(AnalysisError::Option {
            span,
            message: format!("`{key}` is a frequency, 0 or more"),
            label: "negative".into(),
            help: Some("a frequency is a size: e.g. `1 Hz`, `10 rad/s`, `600 rpm`".into()),
        }),
        other => Ok(other),
    }
}

/// A whole number from `least` to `MAX_COUNT`, with its span (a sweep's `points` needs two
/// ends: one point is refused, never silently raised).
pub fn count_from(
    def: &AnalysisDef,
    key: &str,
    least: usize,
) -> Result<Option<(usize, Span)>, AnalysisError> {
    match count(def, key)? {
        Some((n, span)) if n < least => Err(AnalysisError::Option {
            span,
            message: format!("`{key}` is at least {least}: a sweep needs both its ends"),
            label: format!("{n}"),
            help: Some(format!("give `{key} = {least}` or more")),
        }),
        other => Ok(other),
    }
}

/// A whole number from 1 to `MAX_COUNT`, with its span.
pub fn count(def: &AnalysisDef, key: &str) -> Result<Option<(usize, Span)>, AnalysisError> {
    let most = crate::limits::active().max_count;
    let max = most as f64;
    match def.option(key) {
        None => Ok(None),
        Some(OptionValue::Value(v)) => match &v.value {
            Value::Quantity(q)
                if q.dim.is_none()
                    && q.value >= 1.0
                    && q.value.fract() == 0.0
                    && q.value <= max =>
            {
                Ok(Some((q.value as usize, v.span)))
            }
            Value::Quantity(q) if q.dim.is_none() && q.value > max => Err(AnalysisError::Option {
                span: v.span,
                message: format!("`{key}` is at most {}", crate::limits::grouped(most)),
                label: "too many".into(),
                help: None,
            }),
            _ => Err(AnalysisError::Option {
                span: v.span,
                message: format!(
                    "`{key}` is a whole number from 1 to {}",
                    crate::limits::grouped(most)
                ),
                label: "not a count".into(),
                help: None,
            }),
        },
        Some(_) => Err(AnalysisError::Option {
            span: def.span,
            message: format!("`{key}` is a whole number"),
            label: "here".into(),
            help: None,
        }),
    }
}

/// An option whose value is one of a fixed set of words, read into its own type. The
/// analysis's schema lists `T::WORDS`, so the words evaluation accepts and the words the
/// analysis reads are one list (see `option_words!`).
pub trait Words: Sized + Copy {
    const WORDS: &'static [&'static str];
    fn from_word(word: &str) -> Option<Self>;
}

/// Implements [`Words`] for a type: `option_words!(Hold { "linear" => Hold::Linear, ... })`.
macro_rules! option_words {
    ($ty:ty { $($word:literal => $value:expr),+ $(,)? }) => {
        impl $crate::analysis::options::Words for $ty {
            const WORDS: &'static [&'static str] = &[$($word),+];
            fn from_word(word: &str) -> Option<Self> {
                match word {
                    $($word => Some($value),)+
                    _ => None,
                }
            }
        }
    };
}

pub(crate) use option_words;

/// `true` or `false`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Flag(pub bool);

option_words!(Flag { "true" => Flag(true), "false" => Flag(false) });

/// The typed value of a word option, `default` when it is not given. A word outside
/// `T::WORDS` cannot come from a checked program (evaluation refuses it): reaching it is
/// an internal error, never the default.
pub fn choice<T: Words>(def: &AnalysisDef, key: &str, default: T) -> Result<T, AnalysisError> {
    match def.option(key) {
        None => Ok(default),
        Some(OptionValue::Word(w)) => {
            T::from_word(&w.text).ok_or_else(|| AnalysisError::Internal {
                span: w.span,
                message: format!("`{}` reached the analysis as a value of `{key}`", w.text),
            })
        }
        Some(_) => Err(AnalysisError::Option {
            span: span(def, key).unwrap_or(def.span),
            message: format!("`{key}` is one of {}", T::WORDS.join(", ")),
            label: "not one of those words".into(),
            help: None,
        }),
    }
}

/// Every key of `keys` that takes one of a set of words was given a word: a number or an
/// expression there (`hold = 3`) is an error before the analysis runs, whether or not the
/// analysis reads that key on this route, never read as the default.
pub fn check_words(
    def: &AnalysisDef,
    keys: &[crate::eval::AnalysisKey],
) -> Result<(), AnalysisError> {
    for (key, words) in keys {
        let Some(words) = words.words().filter(|w| !w.is_empty()) else {
            continue;
        };
        match def.option(key) {
            None | Some(OptionValue::Word(_)) => {}
            Some(_) => {
                return Err(AnalysisError::Option {
                    span: span(def, key).unwrap_or(def.span),
                    message: format!("`{key}` is one of {}", words.join(", ")),
                    label: "not one of those words".into(),
                    help: None,
                })
            }
        }
    }
    Ok(())
}

/// The word given for `key`, if a word was given.
pub fn word<'a>(def: &'a AnalysisDef, key: &str) -> Option<&'a str> {
    match def.option(key) {
        Some(OptionValue::Word(w)) => Some(w.text.as_str()),
        _ => None,
    }
}

/// The model target a `NAME` option resolved to (an analysis's `input` or `output`), found
/// by the option's span; `missing` is the error when the block does not give the key.
pub fn target<'a>(
    targets: &'a [crate::model::Target<crate::assembly::Dof>],
    def: &AnalysisDef,
    key: &str,
    missing: impl FnOnce() -> AnalysisError,
) -> Result<&'a crate::model::Target<crate::assembly::Dof>, AnalysisError> {
    let span = span(def, key).ok_or_else(missing)?;
    targets
        .iter()
        .find(|t| t.span == span)
        .ok_or_else(|| AnalysisError::Failed {
            span,
            message: format!("`{key}` could not be resolved"),
        })
}

/// Where `key`'s value is written.
pub fn span(def: &AnalysisDef, key: &str) -> Option<Span> {
    def.option(key)?.span()
}

/// The `times = [...]` option, in seconds.
pub fn times(def: &AnalysisDef) -> Result<Vec<f64>, AnalysisError> {
    let mut times = Vec::new();
    if let Some(OptionValue::Value(tv)) = def.option("times") {
        let items = match &tv.value {
            Value::List(items) => items.clone(),
            Value::Quantity(q) => vec![*q],
            other => {
                return Err(AnalysisError::Option {
                    span: tv.span,
                    message: format!("`times` is a list of times, found {}", other.describe()),
                    label: "not times".into(),
                    help: Some("e.g. `times = [0 s, 0.1 s]`".into()),
                })
            }
        };
        for q in items {
            match q.bind(Dim::TIME) {
                Ok(t) => times.push(t),
                Err(_) => {
                    return Err(AnalysisError::Option {
                        span: tv.span,
                        message: "`times` is a list of times".into(),
                        label: "not times".into(),
                        help: Some("e.g. `times = [0 s, 0.1 s]`".into()),
                    })
                }
            }
        }
    }
    Ok(times)
}
