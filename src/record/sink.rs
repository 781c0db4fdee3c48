//! Where a pass's stretches go: the recorder, the DAQ kept in memory for
//! the detector, the truth kept for evaluation, or several of them.

use super::{RecordError, Recorder};
use crate::instrument::DaqSamples;
use crate::sim::truth::TraceBlock;

/// Where each stretch of a run goes: per rail (in the order of the setup)
/// its DAQ samples (at `rate`) and its truth.
pub trait Sink {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError>;
}

impl Sink for Recorder {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        Recorder::write(self, rails, rate)
    }
}

impl<S: Sink> Sink for Option<S> {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        self.as_mut().map_or(Ok(()), |s| s.write(rails, rate))
    }
}

impl<S: Sink> Sink for &mut S {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        (**self).write(rails, rate)
    }
}

impl<A: Sink, B: Sink> Sink for (A, B) {
    fn write(&mut self, rails: &[(DaqSamples, TraceBlock)], rate: f64) -> Result<(), RecordError> {
        self.0.write(rails, rate)?;
        self.1.write(rails, rate)
    }
}
