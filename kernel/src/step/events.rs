//! What happened in one step, as sets of entity indices.

use crate::MAX_ENTITIES;

/// A set of entity indices below [`MAX_ENTITIES`] (64), as a bit mask.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct EntitySet(u64);

impl EntitySet {
    /// The empty set.
    pub const EMPTY: Self = Self(0);

    /// Adds index `i` (< 64).
    pub fn insert(&mut self, i: usize) {
        debug_assert!(i < MAX_ENTITIES);
        self.0 |= 1 << (i % MAX_ENTITIES);
    }

    /// Whether `i` is in the set.
    pub fn contains(&self, i: usize) -> bool {
        i < MAX_ENTITIES && self.0 & (1 << i) != 0
    }

    /// Number of indices in the set.
    pub fn len(&self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }

    /// Every index in `self` or in `other`.
    pub fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }

    /// The indices below `n`.
    pub fn below(self, n: usize) -> Self {
        if n >= MAX_ENTITIES {
            self
        } else {
            Self(self.0 & ((1u64 << n) - 1))
        }
    }

    /// The raw bit mask: bit i set when index i is in the set.
    pub fn bits(&self) -> u64 {
        self.0
    }

    /// The set with these bits.
    pub fn from_bits(bits: u64) -> Self {
        Self(bits)
    }

    /// Indices in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + use<> {
        let mut bits = self.0;
        core::iter::from_fn(move || {
            if bits == 0 {
                return None;
            }
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            Some(i)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_operations() {
        let mut s = EntitySet::EMPTY;
        assert!(s.is_empty());
        for i in [31, 0, 5] {
            s.insert(i);
        }
        assert_eq!(s.iter().collect::<heapless::Vec<_, 4>>(), [0, 5, 31]);
        assert_eq!(s.len(), 3);
        assert!(s.contains(31) && !s.contains(4) && !s.contains(40));
        s.insert(63);
        assert_eq!(s.iter().last(), Some(63));
        assert_eq!(s.below(63).len(), 3);
        assert_eq!(s.below(64), s);
        assert!(!s.contains(64));
    }
}

/// What each UAV sensed in the last step, recorded by the step's sensing
/// phase so that nothing senses twice (the D-GLIDE views and reports read
/// it): kept in the world ([`crate::World::sensed_by`]) rather than in
/// [`Events`], so that a step's outcome stays small to return.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sensed {
    /// The targets destroyed this step that the UAV reached (a target two
    /// UAVs reach is in both sets).
    pub targets_destroyed: EntitySet,
    /// The mines not destroyed inside its detection sphere: the ones it
    /// found this step and the ones it sees again.
    pub mines: EntitySet,
    /// The mines it triggered this step (it was destroyed by them).
    pub mines_triggered: EntitySet,
}

impl Sensed {
    /// Nothing sensed.
    pub const NOTHING: Self = Self {
        targets_destroyed: EntitySet::EMPTY,
        mines: EntitySet::EMPTY,
        mines_triggered: EntitySet::EMPTY,
    };
}

/// Everything that changed in one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Events {
    /// Targets destroyed this step.
    pub targets_destroyed: EntitySet,
    /// Mines detected this step (hidden -> found).
    pub mines_found: EntitySet,
    /// Mines triggered this step (hidden or found -> destroyed).
    pub mines_triggered: EntitySet,
    /// UAVs destroyed this step: by a mine, or by an empty battery.
    pub uavs_destroyed: EntitySet,
    /// UAVs whose battery could not supply this step (a subset of `uavs_destroyed`).
    pub uavs_depleted: EntitySet,
    /// UAVs that landed in the base box this step.
    pub uavs_landed: EntitySet,
    /// UAVs displaced by a UAV-UAV contact this step.
    pub uavs_pushed: EntitySet,
    /// UAV-UAV contacts this step, one per (displaced UAV, UAV it touched).
    pub contacts: u32,
    /// UAVs whose action had a NaN or infinite component (NaN is read as 0,
    /// an infinity as the bound of its sign).
    pub actions_sanitized: EntitySet,
}
