//! What a running survey reports ([`Progress`]) and the reporter that says nothing ([`Quiet`]).

use super::*;

/// What a running survey reports. Called from the survey's thread, except
/// [`Progress::pulses_done`], which worker threads call.
pub trait Progress: Sync {
    /// A line of information (what was loaded, the scene's size …).
    fn info(&self, _text: &str) {}
    /// A warning (a position outside the model, unclassified elements …).
    fn warning(&self, _text: &str) {}
    /// A scan starts.
    fn scan_started(&self, _scan: &ScanStart) {}
    /// `n` more pulses of the current scan are done.
    fn pulses_done(&self, _n: u64) {}
    /// The current scan is done (its file is being completed).
    fn scan_finished(&self, _scan: &ScanSummary) {}
    /// A sink that receives the points of `station`'s scan file too: the same points in the
    /// same order (after any registration error), finished when the file is; `header` is the
    /// file's. For callers that keep the points in memory (the Python package).
    fn scan_tap(
        &self,
        _station: &sim::Station,
        _header: &io::SinkHeader,
    ) -> Option<Box<dyn io::PointSink>> {
        None
    }
    /// Set to stop the run: unfinished files are removed and the run returns
    /// [`sim::SimError::Interrupted`].
    fn cancel_flag(&self) -> &AtomicBool;
}

/// A [`Progress`] that reports nothing and is never cancelled.
#[derive(Default)]
pub struct Quiet(AtomicBool);

impl Progress for Quiet {
    fn cancel_flag(&self) -> &AtomicBool {
        &self.0
    }
}

/// A scan about to run, and where the survey stands.
#[derive(Clone, Debug)]
pub struct ScanStart<'a> {
    /// Station name.
    pub name: &'a str,
    /// 1-based number of this scan in the survey.
    pub number: usize,
    /// Scans in the survey.
    pub of: usize,
    /// Pulses of this scan.
    pub pulses: u64,
    /// Pulses of the scans already done.
    pub pulses_before: u64,
    /// Pulses of the whole survey.
    pub survey_pulses: u64,
}
