//! Analyses built on runs and campaigns: the model-against-engine agreement ([`agreement`]),
//! the hover check ([`hover`]), the linear predictions of a run ([`prediction`]), the effects'
//! margins ([`margins`]) and the paper's claims ([`claims`]).

pub mod agreement;
pub mod claims;
pub mod diagnosis;
pub mod hover;
pub mod margins;
pub mod prediction;
