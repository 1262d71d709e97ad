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
    /// A UAV index outside the larger layout's fleet.
    NoSuchUav {
        /// The index asked for.
        uav: usize,
        /// The layout's UAVs.
        uavs: usize,
    },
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
            Self::NoSuchUav { uav, uavs } => {
                write!(
                    f,
                    "UAV {uav} of a layout of {uavs} UAVs (0 to {})",
                    uavs - 1
                )
            }
        }
    }
}

impl core::error::Error for PadError {}

/// The length of an observation of `c`, `core(c)` without the mission block
/// (which follows where `mission`).
fn dim(c: Counts, mission: bool, core: fn(usize, usize, usize) -> usize) -> usize {
    core(c.uavs, c.mines, c.targets)
        + if mission {
            mission_block_dim(c.uavs)
        } else {
            0
        }
}

/// Checks the counts, and that `from_len` and `to_len` are the lengths of
/// their observations.
fn check(
    from: Counts,
    to: Counts,
    (from_len, to_len): (usize, usize),
    mission: bool,
    core: fn(usize, usize, usize) -> usize,
) -> Result<(), PadError> {
    if from.uavs == 0 {
        return Err(PadError::NoUav);
    }
    if !from.fits(&to) {
        return Err(PadError::Shrinks { from, to });
    }
    for (c, got) in [(from, from_len), (to, to_len)] {
        let expected = dim(c, mission, core);
        if expected != got {
            return Err(PadError::Length(ObservationError { expected, got }));
        }
    }
    Ok(())
}

/// Checks the counts and that `len` is the length of a global observation of `to`.
pub(crate) fn check_global(
    from: Counts,
    to: Counts,
    len: usize,
    mission: bool,
) -> Result<(), PadError> {
    let from_len = dim(from, mission, global_obs_dim);
    check(from, to, (from_len, len), mission, global_obs_dim)
}

/// Checks the counts and that `len` is the length of a local view of `to`.
pub(crate) fn check_local(
    from: Counts,
    to: Counts,
    len: usize,
    mission: bool,
) -> Result<(), PadError> {
    let from_len = dim(from, mission, local_obs_dim);
    check(from, to, (from_len, len), mission, local_obs_dim)
}

/// The blocks of an observation in their order, each `(width, entries of
/// from, entries of to)`; at most 8 (a local view with its mission block).
struct Blocks {
    blocks: [(usize, usize, usize); 8],
    len: usize,
}

impl Blocks {
    fn new() -> Self {
        Self {
            blocks: [(0, 0, 0); 8],
            len: 0,
        }
    }

    fn push(mut self, width: usize, from: usize, to: usize) -> Self {
        self.blocks[self.len] = (width, from, to);
        self.len += 1;
        self
    }

    /// Spreads the observation of `from`, packed at the front of `buf`, into
    /// the layout of `to` filling `buf`: each block moves to its place, the
    /// entries it lacks zero. From the last block back, so that no block is
    /// overwritten before it has moved (every block moves towards the end).
    fn spread(&self, buf: &mut [f32]) {
        let (mut src, mut dst) = self.blocks[..self.len]
            .iter()
            .fold((0, 0), |(s, d), &(w, n, m)| (s + w * n, d + w * m));
        for &(w, n, m) in self.blocks[..self.len].iter().rev() {
            src -= w * n;
            dst -= w * m;
            buf.copy_within(src..src + w * n, dst);
            buf[dst + w * n..dst + w * m].fill(0.0);
        }
    }
}

fn global_blocks(from: Counts, to: Counts, mission: bool) -> Blocks {
    let b = Blocks::new()
        .push(PER_TARGET, from.targets, to.targets)
        .push(PER_MINE, from.mines, to.mines)
        .push(PER_UAV, from.uavs, to.uavs);
    if !mission {
        return b;
    }
    b.push(PER_UAV_MISSION, from.uavs, to.uavs).push(1, 1, 1) // the phase
}

fn local_blocks(from: Counts, to: Counts, mission: bool) -> Blocks {
    let b = Blocks::new()
        .push(PER_UAV, 1, 1)
        .push(PER_TARGET, from.targets, to.targets)
        .push(PER_MINE, from.mines, to.mines)
        .push(PER_UAV, from.uavs - 1, to.uavs - 1)
        .push(1, 1, 1); // the broadcast age
    if !mission {
        return b;
    }
    b.push(PER_UAV_MISSION, 1, 1)
        .push(PER_UAV_MISSION, from.uavs - 1, to.uavs - 1)
        .push(1, 1, 1) // the phase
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
    check(from, to, (obs.len(), out.len()), mission, global_obs_dim)?;
    out[..obs.len()].copy_from_slice(obs);
    global_blocks(from, to, mission).spread(out);
    Ok(())
}

/// `pad_global_observation` in place: `buf` is as long as an observation of
/// `to` and begins with the observation of `from`.
pub(crate) fn pad_global_observation_in_place(
    buf: &mut [f32],
    from: Counts,
    to: Counts,
    mission: bool,
) -> Result<(), PadError> {
    let from_len = dim(from, mission, global_obs_dim);
    check(from, to, (from_len, buf.len()), mission, global_obs_dim)?;
    global_blocks(from, to, mission).spread(buf);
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
    check(from, to, (obs.len(), out.len()), mission, local_obs_dim)?;
    out[..obs.len()].copy_from_slice(obs);
    local_blocks(from, to, mission).spread(out);
    Ok(())
}

/// `pad_local_observation` in place: `buf` is as long as a view of `to` and
/// begins with the view of `from`.
pub(crate) fn pad_local_observation_in_place(
    buf: &mut [f32],
    from: Counts,
    to: Counts,
    mission: bool,
) -> Result<(), PadError> {
    let from_len = dim(from, mission, local_obs_dim);
    check(from, to, (from_len, buf.len()), mission, local_obs_dim)?;
    local_blocks(from, to, mission).spread(buf);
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

    /// Copies `n` entries of `width` values from the front of `src` into the
    /// front of `dst`, zeros the rest of `dst`'s `m` entries; returns the
    /// rests: the padding written out block by block, front to back, as a
    /// reference independent of `Blocks::spread`.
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

    fn reference_global(obs: &[f32], from: Counts, to: Counts, mission: bool, out: &mut [f32]) {
        let (s, d) = part(obs, out, PER_TARGET, from.targets, to.targets);
        let (s, d) = part(s, d, PER_MINE, from.mines, to.mines);
        let (s, d) = part(s, d, PER_UAV, from.uavs, to.uavs);
        if mission {
            let (s, d) = part(s, d, PER_UAV_MISSION, from.uavs, to.uavs);
            d.copy_from_slice(s);
        }
    }

    fn reference_local(obs: &[f32], from: Counts, to: Counts, mission: bool, out: &mut [f32]) {
        let (s, d) = part(obs, out, PER_UAV, 1, 1);
        let (s, d) = part(s, d, PER_TARGET, from.targets, to.targets);
        let (s, d) = part(s, d, PER_MINE, from.mines, to.mines);
        let (s, d) = part(s, d, PER_UAV, from.uavs - 1, to.uavs - 1);
        let (s, d) = part(s, d, 1, 1, 1);
        if mission {
            let (s, d) = part(s, d, PER_UAV_MISSION, 1, 1);
            let (s, d) = part(s, d, PER_UAV_MISSION, from.uavs - 1, to.uavs - 1);
            d.copy_from_slice(s);
        }
    }

    /// The mission's padded writers (in place) give the block-by-block
    /// reference's bits, on every view, for fleets that grow in one count or
    /// all, zeros for the UAVs an episode lacks; and refuse, before writing,
    /// a smaller fleet, a wrong length and a UAV of no UAV of the layout.
    #[test]
    fn the_missions_padded_writers_are_the_pads() {
        let to = Counts {
            uavs: 5,
            mines: 4,
            targets: 6,
        };
        for preset in [Scenario::paper(), Scenario::paper_mission()] {
            for from in [
                FROM,
                to,
                Counts { uavs: 5, ..FROM },
                Counts { mines: 4, ..FROM },
            ] {
                let s = preset.with_counts(from.uavs, from.mines, from.targets);
                let mission = s.rules.extends_observation();
                let m: Mission = Mission::seeded(s, 7).unwrap();
                let block = |u| if mission { mission_block_dim(u) } else { 0 };
                let mut own = [0.0f32; 128];
                let own = &mut own[..m.world().global_obs_dim()];
                m.write_global_observation(own).unwrap();
                let (mut want, mut got) = ([0.0f32; 128], [7.0f32; 128]);
                let n = global_obs_dim(to.uavs, to.mines, to.targets) + block(to.uavs);
                reference_global(own, from, to, mission, &mut want[..n]);
                m.write_global_observation_padded(to, &mut got[..n])
                    .unwrap();
                assert_eq!(want[..n], got[..n], "{from:?}");
                let n = local_obs_dim(to.uavs, to.mines, to.targets) + block(to.uavs);
                for i in 0..to.uavs {
                    let mut got = [7.0f32; 128];
                    m.write_local_observation_padded(i, to, &mut got[..n])
                        .unwrap();
                    let mut want = [0.0f32; 128];
                    if i < from.uavs {
                        let mut own = [0.0f32; 128];
                        let own = &mut own[..m.view(i).obs_dim()];
                        m.write_local_observation(i, own).unwrap();
                        reference_local(own, from, to, mission, &mut want[..n]);
                    }
                    assert_eq!(want[..n], got[..n], "{from:?}, UAV {i}");
                }
                // A wrong length is refused, not written past or short.
                let err = m.write_local_observation_padded(to.uavs - 1, to, &mut got[..n - 1]);
                assert!(matches!(err, Err(PadError::Length(_))), "{err:?}");
                let err = m.write_global_observation_padded(to, &mut got[..3]);
                assert!(matches!(err, Err(PadError::Length(_))), "{err:?}");
                let err = m.write_local_observation_padded(to.uavs, to, &mut got[..n]);
                assert_eq!(
                    err,
                    Err(PadError::NoSuchUav {
                        uav: to.uavs,
                        uavs: to.uavs
                    })
                );
                // A smaller layout is named as such, whatever the length.
                let small = Counts { mines: 0, ..to };
                let err = m.write_global_observation_padded(small, &mut got[..3]);
                assert!(matches!(err, Err(PadError::Shrinks { .. })), "{err:?}");
                let err = m.write_local_observation_padded(0, small, &mut got[..3]);
                assert!(matches!(err, Err(PadError::Shrinks { .. })), "{err:?}");
            }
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
