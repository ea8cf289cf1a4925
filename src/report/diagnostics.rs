//! Rendering diagnostics with miette. Under test (and with `NO_COLOR` or a pipe) the theme is
//! plain unicode with a fixed width, so snapshots do not churn across machines.

use crate::driver::{Item, Outcome};
use miette::{
    GraphicalReportHandler, GraphicalTheme, LabeledSpan, MietteError, SourceCode, SourceSpan,
    SpanContents,
};

pub struct Style {
    pub color: bool,
    pub width: usize,
}

impl Style {
    pub fn plain() -> Style {
        Style {
            color: false,
            width: 100,
        }
    }
}

pub fn render_item(item: &Item, out: &Outcome, style: &Style) -> String {
    let theme = if style.color {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(style.width)
        .with_links(false);
    let mut s = String::new();
    let diag: &dyn miette::Diagnostic = item.report.as_ref();
    let labels: Vec<LabeledSpan> = diag.labels().map(|l| l.collect()).unwrap_or_default();
    let view = View::new(out, &labels);
    struct WithSource<'a> {
        inner: &'a dyn miette::Diagnostic,
        view: &'a View,
    }
    impl std::fmt::Debug for WithSource<'_> {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            std::fmt::Debug::fmt(self.inner, f)
        }
    }
    impl std::fmt::Display for WithSource<'_> {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            std::fmt::Display::fmt(self.inner, f)
        }
    }
    impl std::error::Error for WithSource<'_> {}
    impl miette::Diagnostic for WithSource<'_> {
        fn code<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
            self.inner.code()
        }
        fn severity(&self) -> Option<miette::Severity> {
            self.inner.severity()
        }
        fn help<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
            self.inner.help()
        }
        fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
            if self.view.labels.is_empty() {
                None
            } else {
                Some(Box::new(self.view.labels.iter().cloned()))
            }
        }
        fn source_code(&self) -> Option<&dyn miette::SourceCode> {
            Some(self.view)
        }
    }
    let w = WithSource {
        inner: diag,
        view: &view,
    };
    if handler.render_report(&mut s, &w).is_err() {
        s = format!("{}\n", item.report);
    }
    s
}

/// A line longer than this is shown as a window around the span, not whole (a diagnostic
/// on a 10^6-character line would otherwise put megabytes on stderr).
const LONG_LINE: usize = 200;
/// Characters of a long line shown either side of the span.
const WINDOW_SIDE: usize = 60;
/// The most of a long line's span that is underlined.
const WINDOW_SPAN: usize = 120;
const CUT: &str = "...";

/// What one diagnostic is shown against: the few lines of the model around its labels
/// (long lines cut to a window), or, for a label in a `--set` binding, the command line's
/// `NAME=EXPR` under the name `--set`. `labels` are the diagnostic's, moved into `text`.
struct View {
    name: String,
    text: String,
    /// The original line number of `text`'s first line (0-based).
    first_line: usize,
    /// For each cut line of `text` (by its index in `text`): the columns the cut removed
    /// less the marker's, so a header's column is the file's.
    column_shift: Vec<(usize, isize)>,
    labels: Vec<LabeledSpan>,
}

fn floor_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn ceil_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i += 1;
    }
    i
}

fn line_start(s: &str, o: usize) -> usize {
    s[..o].rfind('\n').map_or(0, |p| p + 1)
}

fn line_end(s: &str, o: usize) -> usize {
    s[o..].find('\n').map_or(s.len(), |p| o + p)
}

impl View {
    fn new(out: &Outcome, labels: &[LabeledSpan]) -> View {
        let src = out.source.as_str();
        let clamp = |o: usize| floor_boundary(src, o);
        // The first label decides which text the diagnostic is shown against.
        let set = labels.first().and_then(|l| {
            out.sets
                .iter()
                .find(|t| (t.at..=t.end()).contains(&l.offset()))
        });
        if let Some(t) = set {
            let moved = labels
                .iter()
                .filter(|l| (t.at..=t.end()).contains(&l.offset()))
                .map(|l| {
                    let a = t.map(l.offset());
                    let b = t.map(l.offset() + l.len()).max(a);
                    LabeledSpan::new_with_span(l.label().map(String::from), (a, b - a))
                })
                .collect();
            return View {
                name: "--set".into(),
                text: t.shown(),
                first_line: 0,
                column_shift: Vec::new(),
                labels: moved,
            };
        }
        let in_set = |o: usize| out.sets.iter().any(|t| (t.at..=t.end()).contains(&o));
        // Labels in the model's text, each cut to a window's length on a long line.
        let mut kept: Vec<(Option<String>, usize, usize)> = Vec::new();
        for l in labels {
            let a = clamp(l.offset());
            if in_set(a) {
                continue;
            }
            let mut b = clamp(a + l.len()).max(a);
            let (ls, le) = (line_start(src, a), line_end(src, a));
            if le - ls > LONG_LINE {
                b = floor_boundary(src, b.min(a + WINDOW_SPAN).min(le)).max(a);
            }
            kept.push((l.label().map(String::from), a, b));
        }
        let (Some(lo), Some(hi)) = (
            kept.iter().map(|k| k.1).min(),
            kept.iter().map(|k| k.2).max(),
        ) else {
            return View {
                name: out.name.clone(),
                text: src.to_string(),
                first_line: 0,
                column_shift: Vec::new(),
                labels: Vec::new(),
            };
        };
        // One line of context either side, as miette shows.
        let mut begin = line_start(src, lo);
        if begin > 0 {
            begin = line_start(src, begin - 1);
        }
        let mut end = line_end(src, hi);
        if end < src.len() {
            end = line_end(src, end + 1);
        }
        let first_line = src.as_bytes()[..begin]
            .iter()
            .filter(|&&c| c == b'\n')
            .count();
        // The kept pieces: (offset in the source, offset in `text`, length).
        let mut pieces: Vec<(usize, usize, usize)> = Vec::new();
        let mut text = String::new();
        let mut column_shift = Vec::new();
        let mut ls = begin;
        let mut index = 0;
        while ls <= end {
            let le = line_end(src, ls);
            let (mut w0, mut w1) = (ls, le);
            if le - ls > LONG_LINE {
                let anchor = kept
                    .iter()
                    .map(|k| k.1)
                    .filter(|&a| (ls..=le).contains(&a))
                    .min()
                    .unwrap_or(ls);
                let far = kept
                    .iter()
                    .filter(|k| (ls..=le).contains(&k.1))
                    .map(|k| k.2)
                    .max()
                    .unwrap_or(ls)
                    .max(anchor);
                w0 = floor_boundary(src, anchor.saturating_sub(WINDOW_SIDE).max(ls));
                w1 = ceil_boundary(
                    src,
                    (far + WINDOW_SIDE)
                        .min(anchor + WINDOW_SPAN + WINDOW_SIDE)
                        .min(le),
                );
            }
            let prefix = if w0 > ls { CUT } else { "" };
            if w0 > ls {
                let dropped = src[ls..w0].chars().count() as isize;
                column_shift.push((index, dropped - prefix.len() as isize));
            }
            text.push_str(prefix);
            pieces.push((w0, text.len(), w1 - w0));
            text.push_str(&src[w0..w1]);
            if w1 < le {
                text.push_str(CUT);
            }
            if le < src.len() && le < end {
                text.push('\n');
            }
            ls = le + 1;
            index += 1;
        }
        let map = |o: usize| {
            pieces
                .iter()
                .find(|p| (p.0..=p.0 + p.2).contains(&o))
                .map(|p| p.1 + (o - p.0))
        };
        let moved = kept
            .iter()
            .filter_map(|(label, a, b)| {
                let ma = map(*a)?;
                let mb = map(*b).unwrap_or(ma).max(ma);
                Some(LabeledSpan::new_with_span(label.clone(), (ma, mb - ma)))
            })
            .collect();
        View {
            name: out.name.clone(),
            text,
            first_line,
            column_shift,
            labels: moved,
        }
    }
}

/// A span's contents read from a view, with the file's line (and column) numbers.
struct Placed<'a> {
    inner: Box<dyn SpanContents<'a> + 'a>,
    name: &'a str,
    line: usize,
    column: usize,
}

impl<'a> SpanContents<'a> for Placed<'a> {
    fn data(&self) -> &'a [u8] {
        self.inner.data()
    }
    fn span(&self) -> &SourceSpan {
        self.inner.span()
    }
    fn name(&self) -> Option<&str> {
        Some(self.name)
    }
    fn line(&self) -> usize {
        self.line
    }
    fn column(&self) -> usize {
        self.column
    }
    fn line_count(&self) -> usize {
        self.inner.line_count()
    }
}

impl SourceCode for View {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        before: usize,
        after: usize,
    ) -> Result<Box<dyn SpanContents<'a> + 'a>, MietteError> {
        let inner = self.text.read_span(span, before, after)?;
        let line = inner.line();
        let mut column = inner.column();
        if before == 0 {
            if let Some((_, shift)) = self.column_shift.iter().find(|(l, _)| *l == line) {
                column = (column as isize + shift).max(0) as usize;
            }
        }
        Ok(Box::new(Placed {
            line: line + self.first_line,
            column,
            name: &self.name,
            inner,
        }))
    }
}

pub fn render_all(out: &Outcome, style: &Style) -> String {
    render_items(out, &out.items, style)
}

pub fn render_items(out: &Outcome, items: &[Item], style: &Style) -> String {
    let mut s = String::new();
    // Errors first, then warnings, each in source order.
    let mut items: Vec<&Item> = items.iter().collect();
    items.sort_by_key(|i| {
        let start = i
            .report
            .labels()
            .and_then(|mut l| l.next())
            .map_or(0, |l| l.offset());
        (i.warning, start)
    });
    for i in items {
        s.push_str(&render_item(i, out, style));
    }
    s
}
