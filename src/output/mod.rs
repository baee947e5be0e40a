//! What a run leaves behind: rerun recordings ([`rrd`], [`run_recording`]), CSV exports
//! ([`export`]) and the vehicle summary text ([`summary`]).

pub mod export;
pub mod rrd;
pub mod run_recording;
pub mod summary;
