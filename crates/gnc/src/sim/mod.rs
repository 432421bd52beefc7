//! Closed-loop simulation: the block-diagram harness ([`harness`]), time-series logs and atomic
//! output files ([`output`]).

pub mod harness;
pub mod output;
