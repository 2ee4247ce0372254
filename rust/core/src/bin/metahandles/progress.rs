//! A spinner on stderr that shows the current stage of a long job (hidden when stderr is not a
//! terminal, as indicatif does by default).

use indicatif::{ProgressBar, ProgressStyle};
use metahandles::weights::Stage;
use std::time::Duration;

pub struct StageSpinner(ProgressBar);

impl StageSpinner {
    pub fn new(prefix: &str) -> Self {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {prefix}: {msg} [{elapsed_precise}]")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_prefix(prefix.to_string());
        bar.enable_steady_tick(Duration::from_millis(100));
        StageSpinner(bar)
    }

    pub fn stage(&self, stage: Stage) {
        self.0.set_message(stage.describe());
    }

    pub fn finish(&self) {
        self.0.finish_and_clear();
    }
}
