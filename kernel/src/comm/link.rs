//! Links between the UAVs and the base: perfect by default, or a seeded
//! lossy/delayed wrapper (in the spirit of smoltcp's fault injector).

use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro128PlusPlus;

use super::MAX_LINK_DELAY_STEPS;

/// What happens to one message offered to one receiver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// The message is lost.
    Dropped,
    /// The message arrives this many steps after it was sent (0: the same step).
    After(u32),
}

/// A one-way channel that decides the fate of each (message, receiver) pair.
pub trait Link {
    /// The fate of the next message offered to a receiver.
    fn offer(&mut self) -> Delivery;
    /// Puts the link back in its initial state (a new episode).
    fn reset(&mut self) {}
    /// Gives the link a new seed for its random stream, from the next
    /// [`Link::reset`] on (a no-op for links that draw nothing).
    fn reseed(&mut self, _seed: u64) {}
}

/// A link's model: how often a message is lost and how late the others arrive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkModel {
    /// Probability that a message (per receiver) is lost, in [0, 1].
    pub drop_probability: f32,
    /// Steps a delivered message takes, 0..=[`MAX_LINK_DELAY_STEPS`].
    pub delay_steps: u32,
}

impl LinkModel {
    /// Nothing lost, nothing late.
    pub const PERFECT: Self = Self {
        drop_probability: 0.0,
        delay_steps: 0,
    };

    /// The seeded link of this model. With [`LinkModel::PERFECT`] it delivers
    /// exactly what [`PerfectLink`] does.
    pub fn link(&self, seed: u64) -> Result<LossyLink, LinkError> {
        LossyLink::new(PerfectLink, self.drop_probability, self.delay_steps, seed)
    }
}

impl Default for LinkModel {
    fn default() -> Self {
        Self::PERFECT
    }
}

/// The two links of a mission: reports (UAVs to base) and broadcasts (base to UAVs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Links {
    /// The uplink's model.
    pub reports: LinkModel,
    /// The downlink's model.
    pub broadcasts: LinkModel,
}

impl Links {
    /// Both links perfect.
    pub const PERFECT: Self = Self {
        reports: LinkModel::PERFECT,
        broadcasts: LinkModel::PERFECT,
    };

    /// The seeds of the uplink's and the downlink's streams for the episode
    /// whose layout seed is `episode_seed` (a fixed mix, so that every episode
    /// loses other messages and an episode loses the same ones every time).
    pub fn seeds(episode_seed: u64) -> (u64, u64) {
        let mix = |salt: u64| {
            // splitmix64's finalizer.
            let mut z = episode_seed ^ salt;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        (mix(0x7570_6c69_6e6b), mix(0x646f_776e_6c69_6e6b)) // "uplink", "downlink"
    }
}

/// Delivers everything, at once.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PerfectLink;

impl Link for PerfectLink {
    fn offer(&mut self) -> Delivery {
        Delivery::After(0)
    }
}

/// Wraps a link: drops each message (per receiver) with a fixed probability
/// and adds a fixed delay. Seeded: the same seed loses the same messages.
#[derive(Clone, Debug)]
pub struct LossyLink<L: Link = PerfectLink> {
    inner: L,
    drop_probability: f32,
    delay_steps: u32,
    seed: u64,
    rng: Xoshiro128PlusPlus,
}

/// Parameters a [`LossyLink`] refuses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkError {
    /// The drop probability must be in [0, 1].
    DropProbability(f32),
    /// The delay exceeds [`MAX_LINK_DELAY_STEPS`].
    Delay(u32),
}

impl core::fmt::Display for LinkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::DropProbability(p) => write!(f, "drop probability must be in [0, 1], got {p}"),
            Self::Delay(d) => write!(
                f,
                "link delay of {d} steps exceeds the maximum of {MAX_LINK_DELAY_STEPS}"
            ),
        }
    }
}

impl core::error::Error for LinkError {}

impl<L: Link> LossyLink<L> {
    /// Wraps `inner`, dropping with `drop_probability` and delaying by `delay_steps`.
    pub fn new(
        inner: L,
        drop_probability: f32,
        delay_steps: u32,
        seed: u64,
    ) -> Result<Self, LinkError> {
        if !(0.0..=1.0).contains(&drop_probability) {
            return Err(LinkError::DropProbability(drop_probability));
        }
        if delay_steps > MAX_LINK_DELAY_STEPS {
            return Err(LinkError::Delay(delay_steps));
        }
        Ok(Self {
            inner,
            drop_probability,
            delay_steps,
            seed,
            rng: Xoshiro128PlusPlus::seed_from_u64(seed),
        })
    }
}

impl<L: Link> Link for LossyLink<L> {
    fn offer(&mut self) -> Delivery {
        // Draw first, so the loss pattern does not depend on the inner link.
        let u = (self.rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0);
        match self.inner.offer() {
            Delivery::Dropped => Delivery::Dropped,
            _ if u < self.drop_probability => Delivery::Dropped,
            Delivery::After(d) => Delivery::After((d + self.delay_steps).min(MAX_LINK_DELAY_STEPS)),
        }
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.rng = Xoshiro128PlusPlus::seed_from_u64(self.seed);
    }

    fn reseed(&mut self, seed: u64) {
        self.inner.reseed(seed);
        self.seed = seed;
        self.rng = Xoshiro128PlusPlus::seed_from_u64(seed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_losses() {
        let fates = |seed| {
            let mut l = LossyLink::new(PerfectLink, 0.3, 2, seed).unwrap();
            let mut out = [Delivery::Dropped; 64];
            for f in &mut out {
                *f = l.offer();
            }
            out
        };
        assert_eq!(fates(5), fates(5));
        assert_ne!(fates(5), fates(6));
        let dropped = fates(5).iter().filter(|f| **f == Delivery::Dropped).count();
        assert!((8..=32).contains(&dropped), "{dropped}");
        assert!(
            fates(5)
                .iter()
                .all(|f| *f == Delivery::Dropped || *f == Delivery::After(2))
        );
    }

    #[test]
    fn reset_replays_the_pattern_and_bad_parameters_are_refused() {
        let mut l = LossyLink::new(PerfectLink, 0.5, 0, 9).unwrap();
        let a: [Delivery; 16] = core::array::from_fn(|_| l.offer());
        l.reset();
        let b: [Delivery; 16] = core::array::from_fn(|_| l.offer());
        assert_eq!(a, b);
        assert_eq!(
            LossyLink::new(PerfectLink, 1.5, 0, 1).unwrap_err(),
            LinkError::DropProbability(1.5)
        );
        assert_eq!(
            LossyLink::new(PerfectLink, 0.1, 9, 1).unwrap_err(),
            LinkError::Delay(9)
        );
        let mut never = LossyLink::new(PerfectLink, 0.0, 0, 1).unwrap();
        assert!((0..100).all(|_| never.offer() == Delivery::After(0)));
        let mut always = LossyLink::new(PerfectLink, 1.0, 0, 1).unwrap();
        assert!((0..100).all(|_| always.offer() == Delivery::Dropped));
    }
}
