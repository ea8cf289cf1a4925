//! The JSON report: the same results as the text, full precision, a unit on every quantity,
//! and a schema version so scripts can rely on its shape.

use crate::driver::Outcome;
use serde_json::{json, Value};

pub const SCHEMA: &str = "vib/1";

pub fn render(out: &Outcome) -> String {
    let analyses: Vec<Value> = out
        .runs
        .iter()
        .map(|r| {
            json!({
                "kind": r.def.kind.word(),
                "title": r.title,
                "label": r.def.label,
                "number": r.def.number,
                "quantities": r.quantities,
                "untrusted": r.untrusted,
            })
        })
        .collect();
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
    let doc = json!({
        "schema": SCHEMA,
        "file": out.name,
        "title": out.program.as_ref().and_then(|p| p.title.clone()),
        "coordinates": coordinates,
        "shows": shows,
        "analyses": analyses,
        "expects": out.expects,
        "diagnostics": diagnostics,
    });
    serde_json::to_string_pretty(&doc).unwrap_or_else(|_| "{}".into())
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
