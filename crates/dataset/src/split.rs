//! Splits by plant: each plant is in exactly one of train, val and test.

use crate::SplitFractions;
use serde::{Deserialize, Serialize};

/// A split of the data set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training.
    Train,
    /// Validation.
    Val,
    /// Test.
    Test,
}

impl Split {
    /// All splits, in order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];
    /// `train`, `val`, `test`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
    /// Position in [`Split::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// SplitMix64: the permutation of the plants depends on the seed only.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Plants per split: the fractions' shares rounded, every split with a positive fraction
/// getting at least one plant while there are enough, train taking the rest.
fn counts(n: usize, f: SplitFractions) -> [usize; 3] {
    let sum = f.train + f.val + f.test;
    let share = [f.train / sum, f.val / sum, f.test / sum];
    let mut c = [0usize; 3];
    for k in [1, 2] {
        c[k] = (share[k] * n as f64).round() as usize;
        if share[k] > 0.0 && c[k] == 0 && n > k {
            c[k] = 1;
        }
    }
    while c[1] + c[2] > n {
        let k = if c[1] >= c[2] { 1 } else { 2 };
        c[k] -= 1;
    }
    c[0] = n - c[1] - c[2];
    if share[0] == 0.0 && c[0] > 0 {
        let k = if share[2] > 0.0 { 2 } else { 1 };
        c[k] += c[0];
        c[0] = 0;
    }
    c
}

/// The split of each of `n` plants: a seeded permutation cut by the fractions.
pub fn assign_splits(n: usize, f: SplitFractions, seed: u64) -> Vec<Split> {
    let mut state = seed ^ 0x6269_6D32_7363_616E;
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (splitmix(&mut state) % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let c = counts(n, f);
    let mut out = vec![Split::Train; n];
    for (rank, &plant) in order.iter().enumerate() {
        out[plant] = if rank < c[0] {
            Split::Train
        } else if rank < c[0] + c[1] {
            Split::Val
        } else {
            Split::Test
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_plant_in_one_split_with_the_fractions() {
        let f = SplitFractions::default();
        for n in 1..40 {
            let s = assign_splits(n, f, 7);
            let k = |x| s.iter().filter(|&&y| y == x).count();
            assert_eq!(k(Split::Train) + k(Split::Val) + k(Split::Test), n);
            if n >= 3 {
                assert!(k(Split::Val) >= 1 && k(Split::Test) >= 1, "{n}: {s:?}");
            }
            assert!(k(Split::Train) >= 1);
            assert!((k(Split::Val) as f64 - 0.15 * n as f64).abs() <= 1.0);
        }
        assert_eq!(assign_splits(10, f, 3), assign_splits(10, f, 3));
        assert_ne!(assign_splits(10, f, 3), assign_splits(10, f, 4));
        let only_test = SplitFractions {
            train: 0.0,
            val: 0.0,
            test: 1.0,
        };
        assert!(assign_splits(4, only_test, 1)
            .iter()
            .all(|&s| s == Split::Test));
    }
}
