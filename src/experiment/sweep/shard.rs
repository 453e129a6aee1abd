//! `--shard K/N`: run index i belongs to shard i mod N (0 ≤ K < N).
//!
//! Round robin rather than contiguous blocks: neighbouring indices differ in the fastest axes
//! (the controller, then the gains), slow axes such as the step size or the duration change
//! only between blocks, so a round-robin slice costs about 1/N of the whole whatever the spec.
//! K is 0-based, as Slurm's `SLURM_ARRAY_TASK_ID` for `--array=0-(N-1)` and Kubernetes'
//! `JOB_COMPLETION_INDEX`.

use anyhow::{ensure, Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// One slice of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// K, 0-based.
    pub index: usize,
    /// N ≥ 1.
    pub count: usize,
}

impl Shard {
    /// Whether run `i` is this shard's.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index
    }

    /// This shard's run indices of a sweep of `total` runs, ascending.
    pub fn indices(&self, total: usize) -> impl Iterator<Item = usize> {
        (self.index..total).step_by(self.count)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = anyhow::Error;

    /// `K/N`, e.g. `3/8`.
    fn from_str(s: &str) -> Result<Self> {
        let (k, n) = s.split_once('/').with_context(|| format!("--shard {s}: expected K/N, e.g. 0/4"))?;
        let index: usize = k.trim().parse().with_context(|| format!("--shard {s}: K is not a number"))?;
        let count: usize = n.trim().parse().with_context(|| format!("--shard {s}: N is not a number"))?;
        ensure!(count >= 1, "--shard {s}: N must be at least 1");
        ensure!(index < count, "--shard {s}: K must be in 0..N (0-based: 0/{count} .. {}/{count})", count - 1);
        Ok(Self { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_indices_evenly() {
        for total in [0usize, 1, 7, 8, 9, 100] {
            for count in 1..=6 {
                let mut seen = vec![0u32; total];
                let mut sizes = Vec::new();
                for index in 0..count {
                    let shard = Shard { index, count };
                    let mine: Vec<usize> = shard.indices(total).collect();
                    assert!(mine.windows(2).all(|w| w[0] < w[1]));
                    assert!(mine.iter().all(|&i| shard.contains(i)));
                    assert_eq!(mine.len(), (0..total).filter(|&i| shard.contains(i)).count());
                    for i in &mine {
                        seen[*i] += 1;
                    }
                    sizes.push(mine.len());
                }
                assert!(seen.iter().all(|&n| n == 1), "total {total}, count {count}: {seen:?}");
                let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(hi - lo <= 1, "total {total}, count {count}: {sizes:?}");
            }
        }
    }

    #[test]
    fn k_over_n_parses_and_bad_forms_are_refused() {
        assert_eq!("3/8".parse::<Shard>().unwrap(), Shard { index: 3, count: 8 });
        assert_eq!(Shard { index: 3, count: 8 }.to_string(), "3/8");
        for bad in ["8/8", "1/0", "3", "a/4", "-1/4", "1/4/2"] {
            let e = bad.parse::<Shard>().expect_err(bad).to_string();
            assert!(e.contains(&format!("--shard {bad}")), "{bad}: {e}");
        }
    }
}
