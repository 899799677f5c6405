//! The probabilities of a product's transitions. A product has tens of transitions per
//! state but draws their probabilities from the MDP's few distinct values (a slip, a
//! drone's move and their products), so they are kept as 2-byte ids into a table of
//! the distinct values: a quarter of the memory of one `f64` each, and a quarter of
//! the bandwidth of every pass over the transitions (the bisimulation's signing, the
//! lift). Past 65,536 distinct values (noise sums, an explicit MDP with many weights)
//! the column turns into plain `f64`s; either way `get` gives the value stored,
//! bit for bit.

use crate::hash::FxMap;
use crate::limit::{Exceeded, reserve};

#[derive(Clone, Debug)]
pub enum Probs {
    /// `table[id[e] as usize]` is transition `e`'s probability; `index` finds a value's id.
    Indexed {
        table: Vec<f64>,
        index: FxMap<u64, u16>,
        id: Vec<u16>,
    },
    Plain(Vec<f64>),
}

impl Default for Probs {
    fn default() -> Self {
        Probs::Indexed { table: Vec::new(), index: FxMap::default(), id: Vec::new() }
    }
}

/// Equal when every transition has the same probability, whatever the storage.
impl PartialEq for Probs {
    fn eq(&self, other: &Probs) -> bool {
        self.len() == other.len() && (0..self.len()).all(|e| self.get(e).to_bits() == other.get(e).to_bits())
    }
}

impl Probs {
    /// Transition `e`'s probability.
    #[inline]
    pub fn get(&self, e: usize) -> f64 {
        match self {
            Probs::Indexed { table, id, .. } => table[id[e] as usize],
            Probs::Plain(p) => p[e],
        }
    }

    pub fn len(&self) -> usize {
        match self {
            Probs::Indexed { id, .. } => id.len(),
            Probs::Plain(p) => p.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The id `p` has in the table, added if it is new; `None` once the table is full
    /// (or the column is plain).
    pub fn id_of(&mut self, p: f64) -> Option<u16> {
        let Probs::Indexed { table, index, .. } = self else { return None };
        if let Some(&id) = index.get(&p.to_bits()) {
            return Some(id);
        }
        let id = u16::try_from(table.len()).ok()?;
        table.push(p);
        index.insert(p.to_bits(), id);
        Some(id)
    }

    /// Appends a transition of probability `p`, whose id [`Probs::id_of`] gave as `id`
    /// (the column may have turned plain since: then the value is stored).
    #[inline]
    pub fn push_known(&mut self, id: u16, p: f64) {
        match self {
            Probs::Indexed { id: ids, .. } => ids.push(id),
            Probs::Plain(v) => v.push(p),
        }
    }

    /// Appends a transition of probability `p`.
    pub fn push(&mut self, p: f64) {
        match self.id_of(p) {
            Some(id) => self.push_known(id, p),
            None => {
                self.make_plain();
                if let Probs::Plain(v) = self {
                    v.push(p);
                }
            }
        }
    }

    /// Turns the column into plain values (the table is full).
    fn make_plain(&mut self) {
        if let Probs::Indexed { table, id, .. } = self {
            let plain: Vec<f64> = id.iter().map(|&i| table[i as usize]).collect();
            *self = Probs::Plain(plain);
        }
    }

    pub fn truncate(&mut self, len: usize) {
        match self {
            Probs::Indexed { id, .. } => id.truncate(len),
            Probs::Plain(p) => p.truncate(len),
        }
    }

    /// Room for `more` transitions, reserved fallibly.
    pub fn reserve(&mut self, more: usize, what: &str) -> Result<(), Exceeded> {
        match self {
            Probs::Indexed { id, .. } => reserve(id, more, what),
            Probs::Plain(p) => reserve(p, more, what),
        }
    }

    /// Whether fewer than `slack` more transitions fit without growing.
    pub fn nearly_full(&self, slack: usize) -> bool {
        match self {
            Probs::Indexed { id, .. } => id.capacity() - id.len() < slack,
            Probs::Plain(p) => p.capacity() - p.len() < slack,
        }
    }

    pub fn shrink_to_fit(&mut self) {
        match self {
            Probs::Indexed { id, .. } => id.shrink_to_fit(),
            Probs::Plain(p) => p.shrink_to_fit(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values come back bit for bit, past the table's size too (the column turns plain
    /// and keeps every value pushed before).
    #[test]
    fn values_survive_the_table_filling_up() {
        let mut p = Probs::default();
        let value = |e: usize| if e.is_multiple_of(3) { 0.6 } else { 1.0 / (e as f64 + 1.0) };
        for e in 0..120_000 {
            p.push(value(e));
        }
        assert!(matches!(p, Probs::Plain(_)));
        assert!((0..120_000).all(|e| p.get(e).to_bits() == value(e).to_bits()));
        let mut q = Probs::default();
        (0..100).for_each(|e| q.push(value(e % 7)));
        assert!(matches!(q, Probs::Indexed { ref table, .. } if table.len() <= 7));
        assert_eq!((0..100).map(|e| q.get(e)).collect::<Vec<_>>(), (0..100).map(|e| value(e % 7)).collect::<Vec<_>>());
        // An id handed out before the column turned plain still stores its value.
        let mut r = Probs::default();
        let id = r.id_of(0.25).expect("room in the table");
        (0..120_000).for_each(|e| r.push(value(e)));
        r.push_known(id, 0.25);
        assert_eq!(r.get(120_000), 0.25);
    }
}
