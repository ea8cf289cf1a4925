//! Progress of long sweeps, reported to a sink the caller owns: the command line's is a bar
//! on stderr (`Terminal`: shown only after a second, only when stderr is a terminal, and
//! erased when done, so reports and snapshots never see it); a library caller's default is
//! `Silent`, and a design study may count runs instead.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Where an analysis reports how far a long loop has come.
pub trait Sink: Send + Sync {
    /// A bar for a loop of `total` steps, labelled `label`.
    fn bar(&self, label: &'static str, total: usize) -> Box<dyn Bar>;
}

/// One loop's progress: `tick(done)` as it goes (cheap: called per step).
pub trait Bar {
    fn tick(&mut self, done: usize);
}

/// The terminal bar on stderr.
pub struct Terminal;

impl Sink for Terminal {
    fn bar(&self, label: &'static str, total: usize) -> Box<dyn Bar> {
        Box::new(Progress::new(label, total))
    }
}

/// Nothing shown.
pub struct Silent;

struct NoBar;

impl Bar for NoBar {
    fn tick(&mut self, _done: usize) {}
}

impl Sink for Silent {
    fn bar(&self, _label: &'static str, _total: usize) -> Box<dyn Bar> {
        Box::new(NoBar)
    }
}

impl Bar for Progress {
    fn tick(&mut self, done: usize) {
        Progress::tick(self, done)
    }
}

pub struct Progress {
    label: &'static str,
    total: usize,
    start: Instant,
    last: Option<Instant>,
    enabled: bool,
}

impl Progress {
    pub fn new(label: &'static str, total: usize) -> Progress {
        Progress {
            label,
            total,
            start: Instant::now(),
            last: None,
            enabled: std::io::stderr().is_terminal()
                && std::env::var_os("VIB_NO_PROGRESS").is_none(),
        }
    }

    pub fn tick(&mut self, done: usize) {
        if !self.enabled || self.start.elapsed() < Duration::from_secs(1) {
            return;
        }
        if self
            .last
            .is_some_and(|t| t.elapsed() < Duration::from_millis(100))
        {
            return;
        }
        self.last = Some(Instant::now());
        let width = 30;
        let filled = (done * width) / self.total.max(1);
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\r{} [{}{}] {done}/{}",
            self.label,
            "#".repeat(filled),
            " ".repeat(width - filled.min(width)),
            self.total
        );
        let _ = err.flush();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if self.last.is_some() {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[2K");
            let _ = err.flush();
        }
    }
}
