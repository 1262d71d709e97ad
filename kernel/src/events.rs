//! What happened in one step, as sets of entity indices.

/// A set of entity indices below 32, as a bit mask.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct EntitySet(u32);

impl EntitySet {
    /// The empty set.
    pub const EMPTY: Self = Self(0);

    /// Adds index `i` (< 32).
    pub fn insert(&mut self, i: usize) {
        debug_assert!(i < 32);
        self.0 |= 1 << (i & 31);
    }

    /// Whether `i` is in the set.
    pub fn contains(&self, i: usize) -> bool {
        i < 32 && self.0 & (1 << i) != 0
    }

    /// Number of indices in the set.
    pub fn len(&self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }

    /// The raw bit mask: bit i set when index i is in the set.
    pub fn bits(&self) -> u32 {
        self.0
    }

    /// The set with these bits.
    pub fn from_bits(bits: u32) -> Self {
        Self(bits)
    }

    /// Indices in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        let bits = self.0;
        (0..32).filter(move |i| bits & (1 << i) != 0)
    }
}

/// Everything that changed in one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Events {
    /// Targets destroyed this step.
    pub targets_destroyed: EntitySet,
    /// Mines detected this step (hidden -> found).
    pub mines_found: EntitySet,
    /// Mines triggered this step (hidden or found -> destroyed).
    pub mines_destroyed: EntitySet,
    /// UAVs destroyed by a mine this step.
    pub uavs_destroyed: EntitySet,
    /// UAVs displaced by a UAV-UAV contact this step.
    pub uavs_pushed: EntitySet,
    /// UAV-UAV contacts this step, one per (displaced UAV, UAV it touched).
    pub contacts: u32,
    /// UAVs whose action had a NaN or infinite component (NaN is read as 0,
    /// an infinity as the bound of its sign).
    pub actions_sanitized: EntitySet,
}
