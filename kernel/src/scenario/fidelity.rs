//! Where the reference simulator and the paper's model differ: one switch per difference.
//!
//! [`Fidelity::REFERENCE`] reproduces the reference code (GLIDE-UAV/GLIDE `UAV_sim`)
//! quirk for quirk; results in the paper's sense are produced under it.
//! [`Fidelity::CORRECTED`] is the model the paper's text describes.

/// How a UAV's destruction sphere is tested against a target box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetTest {
    /// panda3d's box-into-sphere test run in the box's scaled local frame: the
    /// vertical excess over the box is scaled by `footprint / height`, and a
    /// bounding-sphere cull caps the reach at
    /// `destruction_range + (sqrt(3)/2) * max(footprint, height)` from the centre.
    Anisotropic,
    /// True Euclidean sphere-box test: the closest point of the box is within
    /// the destruction range.
    Euclidean,
}

/// What a UAV-UAV contact does to the UAV whose hit query found it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactResponse {
    /// Move the UAV `contact_push_m` towards the arena origin, once per UAV touched
    /// (the reference's behaviour, whatever the other UAV's position).
    PushTowardsOrigin,
    /// Move the UAV `contact_push_m` directly away from each UAV touched
    /// (towards the origin if the two coincide), then clamp it to the arena.
    Separate,
}

/// Which mines count in the mine-proximity penalty.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MineProximity {
    /// Every mine, destroyed ones included (the reference's `isDestroyed` bug).
    AllMines,
    /// Only mines that are not destroyed.
    LiveMinesOnly,
}

/// What a scenario whose start grid puts a UAV outside the arena means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartSlots {
    /// Keep the slot where the grid puts it; the first step's wall rule clamps
    /// the UAV into the arena (the reference, with odd arena sizes: its floor
    /// halving can put a slot just past a wall).
    KeepOutside,
    /// Refuse the scenario (`ConfigError::StartSlotOutsideArena`).
    Refuse,
}

/// The set of switches that select reference quirks or the paper's model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fidelity {
    /// Target destruction test.
    pub target_test: TargetTest,
    /// UAV-UAV contact response.
    pub contact: ContactResponse,
    /// Mines counted by the proximity penalty.
    pub mine_proximity: MineProximity,
    /// Start slots outside the arena.
    pub start_slots: StartSlots,
}

impl Fidelity {
    /// The reference simulator exactly.
    pub const REFERENCE: Self = Self {
        target_test: TargetTest::Anisotropic,
        contact: ContactResponse::PushTowardsOrigin,
        mine_proximity: MineProximity::AllMines,
        start_slots: StartSlots::KeepOutside,
    };
    /// The model the paper describes.
    pub const CORRECTED: Self = Self {
        target_test: TargetTest::Euclidean,
        contact: ContactResponse::Separate,
        mine_proximity: MineProximity::LiveMinesOnly,
        start_slots: StartSlots::Refuse,
    };
}

impl Default for Fidelity {
    fn default() -> Self {
        Self::REFERENCE
    }
}
