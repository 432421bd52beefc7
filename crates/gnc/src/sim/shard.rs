//! Shards of a campaign: shard i of n holds the runs (or cases) k with k mod n = i, so a job
//! array splits a campaign without coordination and a merge puts the results back in k order.
//!
//! ```
//! use gnc::sim::shard::Shard;
//! let s = Shard::parse("1/3").unwrap();
//! assert_eq!(s.runs(8).collect::<Vec<_>>(), [1, 4, 7]);
//! assert!(Shard::parse("3/3").is_err());
//! ```

use serde::{Deserialize, Serialize};

/// Which slice of a campaign to run: the runs k with k mod `count` = `index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, 0-based (< count).
    pub index: usize,
    /// Number of shards (≥ 1).
    pub count: usize,
}

impl Shard {
    /// The whole campaign (shard 0 of 1).
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parse `i/n` (0 ≤ i < n).
    ///
    /// # Errors
    /// A message naming what is wrong.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard expects i/n with 0 <= i < n (e.g. 0/4), got `{s}`");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The run numbers of this shard in a campaign of `runs`.
    pub fn runs(self, runs: usize) -> impl Iterator<Item = usize> {
        (self.index..runs).step_by(self.count)
    }

    /// True when run (or case) `k` belongs to this shard.
    pub fn holds(self, k: usize) -> bool {
        k % self.count == self.index
    }
}
