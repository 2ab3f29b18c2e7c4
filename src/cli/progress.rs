//! A progress bar on stderr that appears only once a job has run for about
//! a second, and never with `--quiet`. indicatif draws only on a terminal
//! and ignores its write errors, so an unwritable stderr costs the bar, not
//! the job.

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

const SHOW_AFTER: Duration = Duration::from_secs(1);

pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    quiet: bool,
    shown: bool,
}

impl Progress {
    pub fn new(quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
        // A bad template would only lose the bar's looks, never the job.
        if let Ok(style) = ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({elapsed})") {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress { bar, start: Instant::now(), quiet, shown: false }
    }

    /// Starts a stage of `len` steps.
    pub fn stage(&mut self, name: &'static str, len: u64) {
        self.bar.set_message(name);
        self.bar.set_length(len);
        self.bar.set_position(0);
        self.reveal();
    }

    pub fn inc(&mut self, n: u64) {
        self.bar.inc(n);
        self.reveal();
    }

    fn reveal(&mut self) {
        if !self.quiet && !self.shown && self.start.elapsed() >= SHOW_AFTER {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
