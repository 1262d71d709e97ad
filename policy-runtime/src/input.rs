//! How an actor's input is assembled from an observation: written once,
//! and used on board, in the trainer's rollouts and in its training batches
//! (`glide_learn::model`), so that what a policy learned from is what it
//! flies on.
//!
//! An input is the observation (normalized where the file says so), then
//! the features of the file's [`ActorInput`] stage, then, for the shared
//! actor, the one-hot UAV id ([`write_one_hot`]). This module reads no other
//! of the crate's: the policy format (`format.rs`) builds on it.

/// Most f32 parameters an input stage carries in a policy file.
pub const MAX_INPUT_PARAMS: usize = 2;

/// How an actor's input extends the observation: a policy file's input
/// stage (format version 3; versions 1 and 2 hold [`ActorInput::Observation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActorInput {
    /// The observation alone (code 1).
    Observation,
    /// The local view, then what it says of each target and mine seen from
    /// the UAV, turned into its direction of flight (code 2; D-GLIDE local
    /// views only): see [`Egocentric`].
    Egocentric(Egocentric),
}

/// The egocentric features of a local view (`docs/policy-format.md`,
/// "Input stages"): the view's own position `(x, y)` and horizontal velocity
/// `(vx, vy)` give the heading `h = (vx, vy) / s`, `s = |(vx, vy)|` (the
/// speed over the speed limit; `h = (1, 0)` where `s <= 1e-3`). Each entity's
/// offset `d = ((ex - x) x_scale, (ey - y) y_scale)` (the observation's
/// positions are over half the arena's length and breadth; the scales make
/// both axes one unit, so that turning is a rotation) is written as
/// `along = d . h`, `left = h x d`, and `r = |d|`:
///
/// - per target, in index order: `along`, `left`, `r` if operational, else 0, 0, 0;
/// - per mine, in index order: 1, `along`, `left`, `r` if found and not
///   destroyed, else 0, 0, 0, 0;
/// - the speed `s`.
///
/// `3T + 4M + 1` values, each one fixed sequence of rounded f32 operations
/// (libm's `sqrtf`, no fused multiply-add), so every target gives the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Egocentric {
    /// What a unit of the observation's x is in the features' unit: half
    /// the arena's length over the larger of its half length and half breadth.
    pub x_scale: f32,
    /// The same for y (half the breadth).
    pub y_scale: f32,
}

/// Below this speed (over the speed limit) the heading is the x axis.
const SLOW: f32 = 1e-3;

impl Egocentric {
    /// The scales of an arena `length_m` by `breadth_m`: the observation
    /// divides x by `floor(L/2)` and y by `floor(B/2)`
    /// (`docs/simulator.md`, "Global observation").
    pub fn for_arena(length_m: f32, breadth_m: f32) -> Self {
        let (hx, hy) = (libm::floorf(length_m / 2.0), libm::floorf(breadth_m / 2.0));
        let r = hx.max(hy);
        Self {
            x_scale: hx / r,
            y_scale: hy / r,
        }
    }

    /// Values it adds for `targets` targets and `mines` mines.
    pub const fn width(targets: usize, mines: usize) -> usize {
        3 * targets + 4 * mines + 1
    }

    /// Writes the features of `view` (a local view of `targets` targets and
    /// `mines` mines, unnormalized) into `out` (exactly [`Self::width`] long).
    pub fn write(&self, view: &[f32], targets: usize, mines: usize, out: &mut [f32]) {
        let (x, y, vx, vy) = (view[1], view[2], view[4], view[5]);
        let s = libm::sqrtf(vx * vx + vy * vy);
        let (hx, hy) = if s > SLOW {
            (vx / s, vy / s)
        } else {
            (1.0, 0.0)
        };
        let offset = |ex: f32, ey: f32| {
            let (dx, dy) = ((ex - x) * self.x_scale, (ey - y) * self.y_scale);
            let along = dx * hx + dy * hy;
            let left = dy * hx - dx * hy;
            (along, left, libm::sqrtf(dx * dx + dy * dy))
        };
        let mut at = 0;
        for j in 0..targets {
            let e = &view[7 + 3 * j..10 + 3 * j];
            let f = if e[2] > 0.5 {
                let (a, l, r) = offset(e[0], e[1]);
                [a, l, r]
            } else {
                [0.0; 3]
            };
            out[at..at + 3].copy_from_slice(&f);
            at += 3;
        }
        let mines_at = 7 + 3 * targets;
        for j in 0..mines {
            let e = &view[mines_at + 3 * j..mines_at + 3 * j + 3];
            // Hidden: (-1, -1, 1); found: (x, y, 1); destroyed: flag 0.
            let found = e[2] > 0.5 && !(e[0] == -1.0 && e[1] == -1.0);
            let f = if found {
                let (a, l, r) = offset(e[0], e[1]);
                [1.0, a, l, r]
            } else {
                [0.0; 4]
            };
            out[at..at + 4].copy_from_slice(&f);
            at += 4;
        }
        out[at] = s;
    }
}

impl ActorInput {
    /// Its code in a version 3 file.
    pub const fn code(&self) -> u8 {
        match self {
            Self::Observation => 1,
            Self::Egocentric(_) => 2,
        }
    }

    /// The name configs and reports use: `observation` or `egocentric`.
    pub const fn name(&self) -> &'static str {
        match self {
            Self::Observation => "observation",
            Self::Egocentric(_) => "egocentric",
        }
    }

    /// The f32 parameters a file stores for it, and how many.
    pub fn params(&self) -> ([f32; MAX_INPUT_PARAMS], usize) {
        match *self {
            Self::Observation => ([0.0; MAX_INPUT_PARAMS], 0),
            Self::Egocentric(e) => ([e.x_scale, e.y_scale], 2),
        }
    }

    /// The parameters a stage of code `code` stores.
    pub const fn param_count(code: u8) -> Option<usize> {
        match code {
            1 => Some(0),
            2 => Some(2),
            _ => None,
        }
    }

    /// The stage of `code` with `params` (as many as [`Self::param_count`]
    /// says; each finite and positive), or `None`.
    pub fn from_code(code: u8, params: &[f32]) -> Option<Self> {
        let count = Self::param_count(code)?;
        if params.len() != count || params.iter().any(|p| !(p.is_finite() && *p > 0.0)) {
            return None;
        }
        Some(match code {
            1 => Self::Observation,
            _ => Self::Egocentric(Egocentric {
                x_scale: params[0],
                y_scale: params[1],
            }),
        })
    }

    /// Values it adds after an observation of `targets` targets and `mines` mines.
    pub const fn extra_width(&self, targets: usize, mines: usize) -> usize {
        match self {
            Self::Observation => 0,
            Self::Egocentric(_) => Egocentric::width(targets, mines),
        }
    }

    /// Whether it can read observations of `layout`'s kind (the egocentric
    /// stage reads a D-GLIDE local view).
    pub const fn reads(&self, local_view: bool) -> bool {
        match self {
            Self::Observation => true,
            Self::Egocentric(_) => local_view,
        }
    }

    /// Writes everything of an actor's input after its first `obs.len()`
    /// values (the observation, which the caller has written, normalized or
    /// not, into `x[..obs.len()]`): this stage's features of `obs`, then for
    /// the shared actor (`agent: Some((uav, num_uavs))`) the one-hot id.
    /// `x` is exactly the input's width.
    pub fn write_rest(
        &self,
        obs: &[f32],
        targets: usize,
        mines: usize,
        agent: Option<(usize, usize)>,
        x: &mut [f32],
    ) {
        let d = obs.len();
        let e = self.extra_width(targets, mines);
        if let Self::Egocentric(ego) = self {
            ego.write(obs, targets, mines, &mut x[d..d + e]);
        }
        if let Some((uav, n)) = agent {
            write_one_hot(uav, &mut x[d + e..d + e + n]);
        }
    }
}

/// Writes the shared actor's UAV id for UAV `uav` into `out` (one value per
/// UAV): 1 at `uav`, 0 elsewhere. The one place the id is encoded: every
/// shared actor's input on board, in the rollouts and in the training batches
/// (through [`ActorInput::write_rest`]).
pub fn write_one_hot(uav: usize, out: &mut [f32]) {
    for (k, x) in out.iter_mut().enumerate() {
        *x = if k == uav { 1.0 } else { 0.0 };
    }
}
