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
