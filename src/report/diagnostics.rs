//! Rendering diagnostics with miette. Under test (and with `NO_COLOR` or a pipe) the theme is
//! plain unicode with a fixed width, so snapshots do not churn across machines.

use crate::driver::{Item, Outcome};
use miette::{GraphicalReportHandler, GraphicalTheme, NamedSource};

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
    let src = NamedSource::new(out.name.clone(), out.source.clone());
    let mut s = String::new();
    let diag: &dyn miette::Diagnostic = item.report.as_ref();
    struct WithSource<'a> {
        inner: &'a dyn miette::Diagnostic,
        src: &'a NamedSource<String>,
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
        fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
            self.inner.labels()
        }
        fn source_code(&self) -> Option<&dyn miette::SourceCode> {
            Some(self.src)
        }
    }
    let w = WithSource {
        inner: diag,
        src: &src,
    };
    if handler.render_report(&mut s, &w).is_err() {
        s = format!("{}\n", item.report);
    }
    s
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
