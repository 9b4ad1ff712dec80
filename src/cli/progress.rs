//! The command line's progress bar: one caller of the render loop's progress callback
//! ([`crate::integrator::render::RenderControl::progress`]), drawn on stderr with rate and ETA.

use std::cell::Cell;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::integrator::{Progress, StopCondition};

/// A bar that follows a render's [`Progress`] reports; hidden when not wanted.
pub struct RenderBar {
    bar: ProgressBar,
    shown: bool,
    started: Cell<bool>,
}

impl RenderBar {
    /// A bar on stderr, or a hidden one (`--quiet`).
    pub fn new(shown: bool) -> Self {
        Self { bar: ProgressBar::hidden(), shown, started: Cell::new(false) }
    }

    /// Follows one report: the first one sets the bar up (paths to trace, or the time limit in
    /// tenths of a second), the others move it.
    pub fn update(&self, p: &Progress) {
        if !self.shown {
            return;
        }
        if !self.started.replace(true) {
            self.start(p);
        }
        match p.stop {
            StopCondition::Spp(_) => self.bar.set_position(p.paths),
            StopCondition::TimeLimit { seconds, .. } => {
                self.bar.set_position((p.elapsed.as_secs_f64() * 10.0).min(seconds * 10.0) as u64);
                self.bar.set_message(format!("{} spp, {:.0} paths/s", p.spp, p.paths_per_second()));
            }
        }
    }

    fn start(&self, p: &Progress) {
        let (length, template) = match p.stop {
            StopCondition::Spp(_) => (
                p.paths_per_pass * p.end_pass.saturating_sub(p.first_pass) as u64,
                "{spinner} [{elapsed_precise}] {wide_bar} {human_pos}/{human_len} paths {per_sec} ETA {eta}",
            ),
            StopCondition::TimeLimit { seconds, .. } => {
                ((seconds * 10.0) as u64, "{spinner} [{elapsed_precise}] {wide_bar} {msg} ETA {eta}")
            }
        };
        self.bar.set_length(length);
        self.bar.set_style(ProgressStyle::with_template(template).expect("valid template"));
        self.bar.set_draw_target(ProgressDrawTarget::stderr());
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
