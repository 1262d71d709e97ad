//! An observation of a smaller fleet written in the layout of a larger one:
//! what one network sees when it trains on fleets of many sizes (the
//! trainer's mixed fleets) or a fixed-size space holds any fleet (the Python
//! environments). Every entity the smaller fleet lacks is all zeros: a
//! destroyed target, a destroyed mine and a dead UAV at the origin, so a set
//! policy (`docs/policy-format.md`, "The set body") sees exactly the entities
//! it would see in the smaller layout, and gives the same action bits.

use core::fmt;

use super::{ObservationError, PER_MINE, PER_TARGET, PER_UAV, PER_UAV_MISSION};
use super::{global_obs_dim, local_obs_dim, mission_block_dim};

/// How many of each entity an observation describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Counts {
    /// UAVs (at least 1).
    pub uavs: usize,
    /// Mines.
    pub mines: usize,
    /// Targets.
    pub targets: usize,
}

impl Counts {
    /// Whether every count of `self` is at most `other`'s.
    pub const fn fits(&self, other: &Counts) -> bool {
        self.uavs <= other.uavs && self.mines <= other.mines && self.targets <= other.targets
    }
}

/// Why an observation cannot be padded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PadError {
    /// The larger layout has fewer of some entity than the observation.
    Shrinks {
        /// The observation's counts.
        from: Counts,
        /// The layout's.
        to: Counts,
    },
    /// The observation or the output has the wrong length for its counts.
    Length(ObservationError),
    /// An observation of no UAV (there is none).
    NoUav,
}

impl fmt::Display for PadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Shrinks { from, to } => write!(
                f,
                "an observation of {}/{}/{} (UAVs/mines/targets) does not fit a layout of {}/{}/{}",
                from.uavs, from.mines, from.targets, to.uavs, to.mines, to.targets
            ),
            Self::Length(e) => e.fmt(f),
            Self::NoUav => f.write_str("an observation of a fleet of no UAV"),
        }
    }
}

impl core::error::Error for PadError {}

/// Checks the counts and both lengths, `core(c)` the length of an observation
/// of `c` without the mission block (which follows where `mission`).
fn check(
    from: Counts,
    to: Counts,
    obs: &[f32],
    out: &[f32],
    mission: bool,
    core: fn(usize, usize, usize) -> usize,
) -> Result<(), PadError> {
    let dim = |c: Counts| {
        core(c.uavs, c.mines, c.targets)
            + if mission {
                mission_block_dim(c.uavs)
            } else {
                0
            }
    };
    if from.uavs == 0 {
        return Err(PadError::NoUav);
    }
    if !from.fits(&to) {
        return Err(PadError::Shrinks { from, to });
    }
    for (expected, got) in [(dim(from), obs.len()), (dim(to), out.len())] {
        if expected != got {
            return Err(PadError::Length(ObservationError { expected, got }));
        }
    }
    Ok(())
}

/// Copies `n` entries of `width` values from the front of `src` into the
/// front of `dst`, zeros the rest of `dst`'s `m` entries; returns the rests.
fn part<'a, 'b>(
    src: &'a [f32],
    dst: &'b mut [f32],
    width: usize,
    n: usize,
    m: usize,
) -> (&'a [f32], &'b mut [f32]) {
    let (s, src) = src.split_at(width * n);
    let (d, dst) = dst.split_at_mut(width * m);
    d[..s.len()].copy_from_slice(s);
    d[s.len()..].fill(0.0);
    (src, dst)
}

/// Writes the global observation `obs` of a fleet of `from` (with the mission
/// block when `mission`) into `out` in the layout of `to`.
pub fn pad_global_observation(
    obs: &[f32],
    from: Counts,
    to: Counts,
    mission: bool,
    out: &mut [f32],
) -> Result<(), PadError> {
    check(from, to, obs, out, mission, global_obs_dim)?;
    let (s, d) = part(obs, out, PER_TARGET, from.targets, to.targets);
    let (s, d) = part(s, d, PER_MINE, from.mines, to.mines);
    let (s, d) = part(s, d, PER_UAV, from.uavs, to.uavs);
    if mission {
        let (s, d) = part(s, d, PER_UAV_MISSION, from.uavs, to.uavs);
        d.copy_from_slice(s);
    }
    Ok(())
}

/// Writes a UAV's local observation `obs` of a fleet of `from` (with the
/// mission block when `mission`) into `out` in the layout of `to`: its own
/// entries where they were, the teammates it lacks as dead ones.
pub fn pad_local_observation(
    obs: &[f32],
    from: Counts,
    to: Counts,
    mission: bool,
    out: &mut [f32],
) -> Result<(), PadError> {
    check(from, to, obs, out, mission, local_obs_dim)?;
    let (s, d) = part(obs, out, PER_UAV, 1, 1);
    let (s, d) = part(s, d, PER_TARGET, from.targets, to.targets);
    let (s, d) = part(s, d, PER_MINE, from.mines, to.mines);
    let (s, d) = part(s, d, PER_UAV, from.uavs - 1, to.uavs - 1);
    let (s, d) = part(s, d, 1, 1, 1); // the broadcast age
    if mission {
        let (s, d) = part(s, d, PER_UAV_MISSION, 1, 1);
        let (s, d) = part(s, d, PER_UAV_MISSION, from.uavs - 1, to.uavs - 1);
        d.copy_from_slice(s);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Mission, Scenario};

    const FROM: Counts = Counts {
        uavs: 2,
        mines: 1,
        targets: 3,
    };
    const TO: Counts = Counts {
        uavs: 4,
        mines: 3,
        targets: 3,
    };

    /// A padded observation is the larger layout's with the missing
    /// entities zero: targets, then mines, then UAVs (and their mission
    /// entries), each kind's own values in place.
    #[test]
    fn missing_entities_are_zeros_in_their_places() {
        for preset in [Scenario::paper(), Scenario::paper_mission()] {
            let s = preset.with_counts(FROM.uavs, FROM.mines, FROM.targets);
            let mission = s.rules.extends_observation();
            let m: Mission = Mission::seeded(s, 3).unwrap();
            let mut g = [0.0f32; 64];
            let g = &mut g[..m.world().global_obs_dim()];
            m.write_global_observation(g).unwrap();
            let block = |u| if mission { mission_block_dim(u) } else { 0 };
            let mut out = [9.0f32; 128];
            let out = &mut out[..global_obs_dim(4, 3, 3) + block(4)];
            pad_global_observation(g, FROM, TO, mission, out).unwrap();
            assert_eq!(&out[..9], &g[..9], "targets");
            assert_eq!(&out[9..12], &g[9..12], "the mine");
            assert!(out[12..18].iter().all(|&x| x == 0.0), "the missing mines");
            assert_eq!(&out[18..32], &g[12..26], "the UAVs");
            assert!(out[32..46].iter().all(|&x| x == 0.0), "the missing UAVs");
            if mission {
                assert_eq!(&out[46..56], &g[26..36]);
                assert!(out[56..66].iter().all(|&x| x == 0.0));
                assert_eq!(out[66], g[36], "the phase");
            }

            let mut l = [0.0f32; 64];
            let l = &mut l[..m.view(1).obs_dim()];
            m.write_local_observation(1, l).unwrap();
            let mut out = [9.0f32; 128];
            let out = &mut out[..local_obs_dim(4, 3, 3) + block(4)];
            pad_local_observation(l, FROM, TO, mission, out).unwrap();
            assert_eq!(&out[..19], &l[..19], "own, targets, the mine");
            assert!(out[19..25].iter().all(|&x| x == 0.0));
            assert_eq!(&out[25..32], &l[19..26], "the teammate");
            assert!(out[32..46].iter().all(|&x| x == 0.0));
            assert_eq!(out[46], l[26], "the broadcast age");
            if mission {
                assert_eq!(&out[47..57], &l[27..37], "own and the teammate's entries");
                assert!(out[57..67].iter().all(|&x| x == 0.0));
                assert_eq!(out[67], l[37], "the phase");
            }
            // The same counts: a copy.
            let mut same = [0.0f32; 64];
            let same = &mut same[..l.len()];
            pad_local_observation(l, FROM, FROM, mission, same).unwrap();
            assert_eq!(same, l);
        }
    }

    #[test]
    fn shrinking_and_wrong_lengths_are_refused() {
        let obs = [0.0f32; 64];
        let mut out = [0.0f32; 128];
        assert_eq!(
            pad_global_observation(&obs[..20], TO, FROM, false, &mut out[..20]),
            Err(PadError::Shrinks { from: TO, to: FROM })
        );
        assert_eq!(
            pad_local_observation(&obs[..5], FROM, TO, false, &mut out[..46]),
            Err(PadError::Length(ObservationError {
                expected: local_obs_dim(2, 1, 3),
                got: 5
            }))
        );
        assert_eq!(
            pad_global_observation(&obs[..26], FROM, TO, false, &mut out[..5]),
            Err(PadError::Length(ObservationError {
                expected: global_obs_dim(4, 3, 3),
                got: 5
            }))
        );
    }
}
