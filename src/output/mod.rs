//! What a run leaves behind: rerun recordings ([`rrd`], [`run_recording`]), CSV exports
//! ([`export`]), the vehicle summary text ([`summary`]) and the check that an output
//! directory can be written ([`probe`]).

pub mod export;
pub mod probe;
pub mod rrd;
pub mod run_recording;
pub mod summary;
