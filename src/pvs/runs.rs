//! Sets as runs of consecutive ids, the form both the database file (varints) and a frame's
//! lookup (a dense union) read them in: the one run splitter, an arena of many sets' runs, and
//! the dense bitset a frame unions runs into.
//!
//! Why runs for the lookup: a frame unions the sets of 100–200 kept patches, and then lists the
//! union's ids. Over roaring bitmaps the listing alone cost as much as the union (the kitchen:
//! 146–258 µs per lookup, a third in roaring's iterator); a run fills whole words of a dense
//! bitset over the cluster table (2.5 KB for the kitchen's 19,896 clusters), and listing that is
//! a trailing-zero scan.

use roaring::RoaringBitmap;

/// `set`'s maximal runs of consecutive ids, as (first, last), ascending.
pub fn runs_of(set: &RoaringBitmap) -> impl Iterator<Item = (u32, u32)> + '_ {
    let mut ids = set.iter().peekable();
    std::iter::from_fn(move || {
        let first = ids.next()?;
        let mut last = first;
        while ids.next_if(|&id| last.checked_add(1) == Some(id)).is_some() {
            last += 1;
        }
        Some((first, last))
    })
}

/// Many sets' runs in one allocation: set k is `runs[ends[k - 1]..ends[k]]`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SetRuns {
    runs: Vec<(u32, u32)>,
    ends: Vec<u32>,
}

impl SetRuns {
    pub fn of<'a>(sets: impl IntoIterator<Item = &'a RoaringBitmap>) -> SetRuns {
        let mut all = SetRuns::default();
        for set in sets {
            all.runs.extend(runs_of(set));
            all.ends.push(all.runs.len() as u32);
        }
        all
    }

    pub fn len(&self) -> usize {
        self.ends.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// Set `k`'s runs.
    pub fn get(&self, k: usize) -> &[(u32, u32)] {
        let start = if k == 0 { 0 } else { self.ends[k - 1] as usize };
        &self.runs[start..self.ends[k] as usize]
    }

    /// Bytes the arena holds (what the runs cost a runtime in memory).
    pub fn heap_bytes(&self) -> usize {
        self.runs.len() * std::mem::size_of::<(u32, u32)>() + self.ends.len() * 4
    }
}

/// A dense set of ids below a fixed bound (a frame's union of cluster sets).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DenseIds {
    words: Vec<u64>,
    bound: u32,
}

impl DenseIds {
    /// The empty set of ids below `bound`.
    pub fn new(bound: u32) -> DenseIds {
        DenseIds { words: vec![0; (bound as usize).div_ceil(64)], bound }
    }

    /// Adds the ids `first..=last` that lie below the bound (a run past it is cut there: a
    /// database holds only ids its header's table has, checked at load).
    pub fn insert_run(&mut self, first: u32, last: u32) {
        if first >= self.bound || first > last {
            return;
        }
        let last = last.min(self.bound - 1);
        let (w0, w1) = ((first / 64) as usize, (last / 64) as usize);
        let lo = !0u64 << (first % 64);
        let hi = !0u64 >> (63 - last % 64);
        if w0 == w1 {
            self.words[w0] |= lo & hi;
        } else {
            self.words[w0] |= lo;
            self.words[w0 + 1..w1].fill(!0);
            self.words[w1] |= hi;
        }
    }

    /// The ids, ascending.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        self.words.iter().enumerate().flat_map(|(w, &word)| {
            let mut bits = word;
            std::iter::from_fn(move || {
                (bits != 0).then(|| {
                    let b = bits.trailing_zeros();
                    bits &= bits - 1;
                    w as u32 * 64 + b
                })
            })
        })
    }

    pub fn len(&self) -> u64 {
        self.words.iter().map(|w| w.count_ones() as u64).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn runs_of_splits_at_gaps_and_at_the_top_of_the_range() {
        let set: RoaringBitmap = [1, 2, 3, 7, 9, 10, u32::MAX - 1, u32::MAX].into_iter().collect();
        assert_eq!(runs_of(&set).collect::<Vec<_>>(), vec![(1, 3), (7, 7), (9, 10), (u32::MAX - 1, u32::MAX)]);
        assert_eq!(runs_of(&RoaringBitmap::new()).count(), 0);
    }

    proptest! {
        /// The dense union of sets' runs holds exactly the roaring union's ids below the bound,
        /// whatever the runs' alignment to words (runs within one word, across many, at the
        /// bound, past it).
        #[test]
        fn dense_union_of_runs_is_the_union(sets in prop::collection::vec(prop::collection::btree_set(0u32..700, 0..120), 1..6), bound in 1u32..700) {
            let sets: Vec<RoaringBitmap> = sets.iter().map(|s| s.iter().copied().collect()).collect();
            let runs = SetRuns::of(&sets);
            prop_assert_eq!(runs.len(), sets.len());
            let mut dense = DenseIds::new(bound);
            for k in 0..runs.len() {
                for &(first, last) in runs.get(k) {
                    dense.insert_run(first, last);
                }
            }
            let mut union = RoaringBitmap::new();
            for s in &sets {
                union |= s;
            }
            let expected: Vec<u32> = union.iter().filter(|&id| id < bound).collect();
            prop_assert_eq!(dense.iter().collect::<Vec<_>>(), expected.clone());
            prop_assert_eq!(dense.len(), expected.len() as u64);
            prop_assert_eq!(dense.is_empty(), expected.is_empty());
        }
    }

    #[test]
    fn a_run_fills_whole_words_and_cuts_at_the_bound() {
        let mut d = DenseIds::new(200);
        d.insert_run(60, 130);
        d.insert_run(190, u32::MAX);
        d.insert_run(300, 400);
        let expected: Vec<u32> = (60..=130).chain(190..200).collect();
        assert_eq!(d.iter().collect::<Vec<_>>(), expected);
    }
}
