//! Undo/redo of edits: snapshots of the whole settings (a few hundred bytes),
//! one per edit gesture (a node drag, a checkbox, an angle, Initialize, ...).

/// Most snapshots kept; the oldest are dropped beyond this.
pub const LIMIT: usize = 500;

/// Undo and redo stacks of snapshots of `T`.
#[derive(Debug, Clone)]
pub struct History<T> {
    undo: Vec<T>,
    redo: Vec<T>,
}

impl<T> Default for History<T> {
    fn default() -> Self {
        Self {
            undo: Vec::new(),
            redo: Vec::new(),
        }
    }
}

impl<T: Clone + PartialEq> History<T> {
    /// Records `before`, the state just before an edit; clears the redo stack.
    /// A snapshot equal to the last one is not recorded twice.
    pub fn record(&mut self, before: &T) {
        if self.undo.last() != Some(before) {
            self.undo.push(before.clone());
            if self.undo.len() > LIMIT {
                self.undo.remove(0);
            }
        }
        self.redo.clear();
    }

    /// Undoes the last edit: returns the state to restore, given the current one.
    pub fn undo(&mut self, current: &T) -> Option<T> {
        let prev = self.undo.pop()?;
        self.redo.push(current.clone());
        Some(prev)
    }

    /// Redoes the last undone edit.
    pub fn redo(&mut self, current: &T) -> Option<T> {
        let next = self.redo.pop()?;
        self.undo.push(current.clone());
        Some(next)
    }

    /// How many edits Undo can take back.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_redo_round_trip() {
        let mut h = History::default();
        let mut s = 1;
        h.record(&s);
        s = 2;
        h.record(&s);
        s = 3;
        s = h.undo(&s).unwrap();
        assert_eq!(s, 2);
        s = h.undo(&s).unwrap();
        assert_eq!(s, 1);
        assert!(h.undo(&s).is_none());
        s = h.redo(&s).unwrap();
        assert_eq!(s, 2);
        s = h.redo(&s).unwrap();
        assert_eq!(s, 3);
        assert!(!h.can_redo());
    }
}
