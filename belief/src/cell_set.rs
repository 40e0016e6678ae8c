//! A set of cell indices as a bit set: constant-time membership and iteration in index order, so
//! every sum over cells runs in the same order on every run.

/// A set of flat cell indices of one grid.
#[derive(Clone, Debug)]
pub(crate) struct CellSet {
    words: Vec<u64>,
    len: usize,
}

impl CellSet {
    /// An empty set for a grid of `cells` cells.
    pub(crate) fn new(cells: usize) -> Self {
        Self {
            words: vec![0; cells.div_ceil(64)],
            len: 0,
        }
    }

    /// Whether `index` is in the set.
    pub(crate) fn contains(&self, index: usize) -> bool {
        self.words
            .get(index / 64)
            .is_some_and(|w| w & (1u64 << (index % 64)) != 0)
    }

    /// Adds `index`; returns whether it was new. Indices beyond the grid are ignored.
    pub(crate) fn insert(&mut self, index: usize) -> bool {
        let Some(w) = self.words.get_mut(index / 64) else {
            return false;
        };
        let bit = 1u64 << (index % 64);
        if *w & bit != 0 {
            return false;
        }
        *w |= bit;
        self.len += 1;
        true
    }

    /// Number of indices in the set.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The indices in increasing order.
    pub(crate) fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.words.iter().enumerate().flat_map(|(wi, &w)| {
            let mut bits = w;
            std::iter::from_fn(move || {
                if bits == 0 {
                    return None;
                }
                let b = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                Some(wi * 64 + b)
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iterates_in_order_without_duplicates() {
        let mut s = CellSet::new(300);
        for i in [299, 3, 64, 3, 0, 128, 63] {
            s.insert(i);
        }
        assert!(!s.insert(64));
        assert!(!s.insert(1000));
        assert_eq!(s.len(), 6);
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![0, 3, 63, 64, 128, 299]);
        assert!(s.contains(63) && !s.contains(62) && !s.contains(5000));
    }
}
