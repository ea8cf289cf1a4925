//! The JSON report: the same results as the text, full precision, a unit on every quantity,
//! and a schema version so scripts can rely on its shape.

use crate::analysis::{Quantities, Run};
use crate::driver::Outcome;
use serde::Serialize;
use serde_json::{json, Value};
use std::io::Write;

pub const SCHEMA: &str = "vib/1";

/// The document, keys in sorted order (the order `serde_json::Value` gave them when the
/// report was built as one `Value`). The results are streamed from their `Quantities`
/// rather than copied into a `Value`: a mode-shape matrix of 4 million entries was a
/// `Value` tree of gigabytes before a byte was written.
#[derive(Serialize)]
struct Doc<'a> {
    analyses: Vec<AnalysisDoc<'a>>,
    coordinates: Value,
    diagnostics: Value,
    expects: Value,
    file: &'a str,
    schema: &'a str,
    shows: Value,
    title: Value,
}

#[derive(Serialize)]
struct AnalysisDoc<'a> {
    kind: &'a str,
    label: &'a Option<String>,
    number: usize,
    quantities: &'a Quantities,
    title: &'a str,
    untrusted: &'a [String],
}

impl<'a> AnalysisDoc<'a> {
    fn of(r: &'a Run) -> Self {
        AnalysisDoc {
            kind: r.def.kind.word(),
            label: &r.def.label,
            number: r.def.number,
            quantities: &r.quantities,
            title: &r.title,
            untrusted: &r.untrusted,
        }
    }
}

/// The report as one string (tests, small outputs).
pub fn render(out: &Outcome) -> String {
    let mut buf = Vec::new();
    match write(out, &mut buf) {
        Ok(()) => String::from_utf8(buf).unwrap_or_else(|_| "{}".into()),
        Err(_) => "{}".into(),
    }
}

/// Write the report (pretty-printed, no trailing newline) to `w` as it is serialized, so a
/// large result is never held twice in memory.
pub fn write(out: &Outcome, w: &mut impl Write) -> std::io::Result<()> {
    let doc = document(out);
    serde_json::to_writer_pretty(w, &doc).map_err(std::io::Error::other)
}

fn document(out: &Outcome) -> Doc<'_> {
    let analyses: Vec<AnalysisDoc> = out.runs.iter().map(AnalysisDoc::of).collect();
    let diagnostics: Vec<Value> = out
        .items
        .iter()
        .map(|i| {
            let (start, end) = first_span(i);
            let (line, column) = line_col(&out.source, start);
            json!({
                "severity": if i.warning { "warning" } else { "error" },
                "code": i.code,
                "message": i.report.to_string(),
                "help": i.report.help().map(|h| h.to_string()),
                "span": { "start": start, "end": end, "line": line, "column": column },
            })
        })
        .collect();
    let coordinates: Vec<Value> = out
        .assembled
        .as_ref()
        .map(|a| {
            a.dofs
                .iter()
                .map(|d| json!({ "name": d.name, "kind": d.kind.word() }))
                .collect()
        })
        .unwrap_or_default();
    let shows: Vec<Value> = out
        .program
        .as_ref()
        .map(|p| {
            p.shows
                .iter()
                .flat_map(|s| s.items.iter())
                .map(|(text, v)| match &v.value {
                    crate::eval::Value::Quantity(q) => json!({
                        "expr": text,
                        "value": if q.value.is_finite() { json!(q.value) } else { Value::Null },
                        "unit": crate::units::unit_string(q.dim),
                    }),
                    other => json!({ "expr": text, "text": other.describe() }),
                })
                .collect()
        })
        .unwrap_or_default();
    Doc {
        analyses,
        coordinates: Value::Array(coordinates),
        diagnostics: Value::Array(diagnostics),
        expects: serde_json::to_value(&out.expects).unwrap_or(Value::Null),
        file: &out.name,
        schema: SCHEMA,
        shows: Value::Array(shows),
        title: json!(out.program.as_ref().and_then(|p| p.title.clone())),
    }
}

fn first_span(i: &crate::driver::Item) -> (usize, usize) {
    i.report
        .labels()
        .and_then(|mut l| l.next())
        .map(|l| (l.offset(), l.offset() + l.len()))
        .unwrap_or((0, 0))
}

/// 1-based line and column of a byte offset.
pub fn line_col(source: &str, offset: usize) -> (usize, usize) {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |p| before.len() - p - 1)
        + 1;
    (line, col)
}
