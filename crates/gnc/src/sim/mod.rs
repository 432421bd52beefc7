//! Closed-loop simulation: the block-diagram harness ([`harness`]), time-series logs and atomic
//! output files ([`output`]), campaign shards ([`shard`]).

pub mod harness;
pub mod output;
pub mod shard;
