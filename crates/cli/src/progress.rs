//! A one-line progress display on stderr for long runs, shown only when stderr is a terminal
//! (nothing when piped or redirected, so logs and scripts see only the results).

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Redraws at most this often, so a fast loop does not spend its time on the terminal.
const REDRAW_EVERY: Duration = Duration::from_millis(100);

/// Width of the bar in characters.
const BAR_WIDTH: usize = 30;

/// A progress line: `label [#####.....] 12/40 detail`, or `label 1234 rows` when the total is
/// unknown (a streamed file).
pub struct Progress {
    label: String,
    total: Option<u64>,
    done: u64,
    detail: String,
    shown: bool,
    last_draw: Option<Instant>,
}

impl Progress {
    /// A progress line for `total` steps (`None`: unknown), drawn only on a terminal.
    pub fn new(label: &str, total: Option<u64>) -> Self {
        Self::with_terminal(label, total, std::io::stderr().is_terminal())
    }

    /// As [`Progress::new`], with whether to draw given (for tests).
    fn with_terminal(label: &str, total: Option<u64>, terminal: bool) -> Self {
        Self {
            label: label.to_owned(),
            total,
            done: 0,
            detail: String::new(),
            shown: terminal,
            last_draw: None,
        }
    }

    /// Sets the steps done and what is being done now, and redraws when due.
    pub fn set(&mut self, done: u64, detail: &str) {
        self.done = done;
        if detail != self.detail {
            detail.clone_into(&mut self.detail);
            self.last_draw = None;
        }
        if self.shown && self.last_draw.is_none_or(|t| t.elapsed() >= REDRAW_EVERY) {
            let line = self.line();
            let mut err = std::io::stderr().lock();
            // A failed write to the terminal only loses the progress display.
            let _ = write!(err, "\r\x1b[2K{line}");
            let _ = err.flush();
            self.last_draw = Some(Instant::now());
        }
    }

    /// The text of the line.
    fn line(&self) -> String {
        let mut line = match self.total {
            Some(total) if total > 0 => {
                let filled = (BAR_WIDTH as u64 * self.done.min(total) / total) as usize;
                format!(
                    "{} [{}{}] {}/{}",
                    self.label,
                    "#".repeat(filled),
                    ".".repeat(BAR_WIDTH - filled),
                    self.done,
                    total
                )
            }
            _ => format!("{} {}", self.label, self.done),
        };
        if !self.detail.is_empty() {
            line.push(' ');
            line.push_str(&self.detail);
        }
        line
    }

    /// Clears the line, leaving the terminal as it was.
    pub fn finish(&mut self) {
        if self.shown && self.last_draw.is_some() {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[2K");
            let _ = err.flush();
        }
        self.shown = false;
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_shows_the_share_done_and_the_detail() {
        let mut p = Progress::with_terminal("demo", Some(4), false);
        p.set(1, "identify us120 v13");
        assert_eq!(
            p.line(),
            format!(
                "demo [{}{}] 1/4 identify us120 v13",
                "#".repeat(7),
                ".".repeat(23)
            )
        );
        p.set(9, "");
        assert!(
            p.line()
                .starts_with(&format!("demo [{}] 9/4", "#".repeat(30)))
        );
        let mut rows = Progress::with_terminal("estimate", None, false);
        rows.set(1234, "rows, t = 24.7 s");
        assert_eq!(rows.line(), "estimate 1234 rows, t = 24.7 s");
    }
}
