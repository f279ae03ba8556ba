//! Progress bars (indicatif), one per phase of a stage, and an optional observer told the same
//! (the Python package's progress callback).

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Mutex;

use crate::dataset::Progress;

/// Progress bars, one per phase; hidden when stderr is not a terminal. An observer, if any, is
/// told everything the bars are.
pub(super) struct Bars<'a> {
    multi: MultiProgress,
    bars: Mutex<HashMap<String, ProgressBar>>,
    observer: Option<&'a dyn Progress>,
}

impl<'a> Bars<'a> {
    pub(super) fn new(observer: Option<&'a dyn Progress>) -> Bars<'a> {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        Bars {
            multi: MultiProgress::with_draw_target(target),
            bars: Mutex::new(HashMap::new()),
            observer,
        }
    }
}

impl Progress for Bars<'_> {
    fn begin(&self, phase: &str, total: u64) {
        if let Some(o) = self.observer {
            o.begin(phase, total);
        }
        let b = self.multi.add(ProgressBar::new(total));
        let style = ProgressStyle::with_template(
            "{prefix:>8} [{bar:36}] {pos}/{len} {elapsed_precise} ETA {eta}",
        )
        .map(|s| s.progress_chars("=> "));
        if let Ok(s) = style {
            b.set_style(s);
        }
        b.set_prefix(phase.to_string());
        self.bars
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(phase.to_string(), b);
    }
    fn advance(&self, phase: &str, n: u64) {
        if let Some(o) = self.observer {
            o.advance(phase, n);
        }
        if let Some(b) = self
            .bars
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(phase)
        {
            b.inc(n);
        }
    }
    fn note(&self, msg: &str) {
        if let Some(o) = self.observer {
            o.note(msg);
        }
        let _ = self.multi.println(format!("note: {msg}"));
        if self.multi.is_hidden() {
            eprintln!("note: {msg}");
        }
    }
    fn end(&self, phase: &str) {
        if let Some(o) = self.observer {
            o.end(phase);
        }
        if let Some(b) = self
            .bars
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .remove(phase)
        {
            b.finish_and_clear();
        }
    }
}
