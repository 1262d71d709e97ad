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
    /// The local view as sets of entities for the set body (code 3; D-GLIDE
    /// local views, body [`SET_BODY`](crate::format::SET_BODY) only): the
    /// UAV's own features, then each target, mine and teammate as one row of
    /// features seen from the UAV, with the arena scales of [`Egocentric`].
    /// See [`Entities`].
    Entities(Egocentric),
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
        let frame = self.frame(view);
        let s = frame.speed;
        let offset = |ex: f32, ey: f32| frame.offset(ex, ey);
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

/// A UAV's frame of flight, from its local view: its position, heading
/// and speed, as [`Egocentric`] defines them.
#[derive(Clone, Copy, Debug)]
struct Frame {
    x: f32,
    y: f32,
    hx: f32,
    hy: f32,
    speed: f32,
    x_scale: f32,
    y_scale: f32,
}

impl Frame {
    /// `(along, left, r)` of the point `(ex, ey)` (observation units).
    #[inline(always)]
    fn offset(&self, ex: f32, ey: f32) -> (f32, f32, f32) {
        let (dx, dy) = ((ex - self.x) * self.x_scale, (ey - self.y) * self.y_scale);
        let along = dx * self.hx + dy * self.hy;
        let left = dy * self.hx - dx * self.hy;
        (along, left, libm::sqrtf(dx * dx + dy * dy))
    }

    /// A horizontal vector `(vx, vy)` turned into the frame: `(along, left)`.
    #[inline(always)]
    fn turn(&self, vx: f32, vy: f32) -> (f32, f32) {
        (vx * self.hx + vy * self.hy, vy * self.hx - vx * self.hy)
    }
}

impl Egocentric {
    /// The frame of flight of the local view `view`.
    fn frame(&self, view: &[f32]) -> Frame {
        let (x, y, vx, vy) = (view[1], view[2], view[4], view[5]);
        let speed = libm::sqrtf(vx * vx + vy * vy);
        let (hx, hy) = if speed > SLOW {
            (vx / speed, vy / speed)
        } else {
            (1.0, 0.0)
        };
        Frame {
            x,
            y,
            hx,
            hy,
            speed,
            x_scale: self.x_scale,
            y_scale: self.y_scale,
        }
    }
}

/// The kinds of entity the set body pools, in the order of its encoders.
pub const ENTITY_KINDS: usize = 3;

/// A kind of entity in a local view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EntityKind {
    /// A target (encoder 0).
    Target = 0,
    /// A mine (encoder 1).
    Mine = 1,
    /// A teammate, as last heard (encoder 2).
    Teammate = 2,
}

impl EntityKind {
    /// Every kind, in encoder order.
    pub const ALL: [Self; ENTITY_KINDS] = [Self::Target, Self::Mine, Self::Teammate];
}

/// The most values one entity's row has.
pub const MAX_ENTITY_WIDTH: usize = 10;

/// The entities of a local view (`docs/policy-format.md`, "Input stages";
/// stage 3): what the set body reads. In the UAV's frame of flight
/// ([`Egocentric`]: heading `h`, speed `s`, an entity's `along`, `left` and
/// distance `r` in units of the larger half extent), with `near = 1 / (r + 0.1)`:
///
/// - **own** (`9` values, `15` with the mission block): the own state as in
///   the view (live, x, y, z, vx, vy, vz), the broadcast age, `s`; with the
///   mission block, its own entry (base-relative x, y, z, energy, landed)
///   and the phase;
/// - each **operational target**: `along, left, r, near`;
/// - each **found, live mine**: `along, left, r, near`;
/// - each **live teammate** as last heard: `along, left, r, near, z`, its
///   horizontal velocity turned into the frame (`along`, `left`), `vz`; with
///   the mission block, its energy and landed flag (`8` or `10` values).
///
/// Absent entities (destroyed targets, hidden or destroyed mines, dead
/// teammates) have no row. Every value is one fixed sequence of rounded f32
/// operations (libm's `sqrtf`, no fused multiply-add).
#[derive(Clone, Copy, Debug)]
pub struct Entities<'v> {
    view: &'v [f32],
    frame: Frame,
    targets: usize,
    mines: usize,
    uavs: usize,
    mission: bool,
}

impl<'v> Entities<'v> {
    /// The entities of `view`, a local view of `uavs` UAVs, `mines` mines and
    /// `targets` targets (with the mission block where `mission`), seen with
    /// the arena scales `scales`. `view` must be exactly that long.
    pub fn of(
        scales: &Egocentric,
        view: &'v [f32],
        uavs: usize,
        mines: usize,
        targets: usize,
        mission: bool,
    ) -> Self {
        Self {
            frame: scales.frame(view),
            view,
            targets,
            mines,
            uavs,
            mission,
        }
    }

    /// Values of the own features.
    pub const fn own_width(mission: bool) -> usize {
        if mission { 15 } else { 9 }
    }

    /// Values of one entity's row of `kind`.
    pub const fn width(kind: EntityKind, mission: bool) -> usize {
        match kind {
            EntityKind::Target | EntityKind::Mine => 4,
            EntityKind::Teammate => {
                if mission {
                    10
                } else {
                    8
                }
            }
        }
    }

    /// Slots of `kind` in a view of `uavs`, `mines`, `targets`.
    pub const fn slots(kind: EntityKind, uavs: usize, mines: usize, targets: usize) -> usize {
        match kind {
            EntityKind::Target => targets,
            EntityKind::Mine => mines,
            EntityKind::Teammate => uavs - 1,
        }
    }

    /// Writes the own features into `out` ([`Self::own_width`] long).
    pub fn write_own(&self, out: &mut [f32]) {
        let v = self.view;
        out[..7].copy_from_slice(&v[..7]);
        let age = 7 + 3 * self.targets + 3 * self.mines + 7 * (self.uavs - 1);
        out[7] = v[age];
        out[8] = self.frame.speed;
        if self.mission {
            let block = age + 1;
            out[9..14].copy_from_slice(&v[block..block + 5]);
            out[14] = v[block + 5 * self.uavs];
        }
    }

    /// Writes slot `j` of `kind` into `row` ([`Self::width`] long) and
    /// returns true where the entity is present; else leaves `row` as it
    /// was and returns false.
    pub fn write_row(&self, kind: EntityKind, j: usize, row: &mut [f32]) -> bool {
        let (v, f) = (self.view, &self.frame);
        let seen = |row: &mut [f32], ex: f32, ey: f32| {
            let (along, left, r) = f.offset(ex, ey);
            row[0] = along;
            row[1] = left;
            row[2] = r;
            row[3] = 1.0 / (r + 0.1);
        };
        match kind {
            EntityKind::Target => {
                let e = &v[7 + 3 * j..10 + 3 * j];
                if e[2] <= 0.5 {
                    return false;
                }
                seen(row, e[0], e[1]);
            }
            EntityKind::Mine => {
                let at = 7 + 3 * self.targets + 3 * j;
                let e = &v[at..at + 3];
                // Hidden: (-1, -1, 1); found: (x, y, 1); destroyed: flag 0.
                if e[2] <= 0.5 || (e[0] == -1.0 && e[1] == -1.0) {
                    return false;
                }
                seen(row, e[0], e[1]);
            }
            EntityKind::Teammate => {
                let at = 7 + 3 * self.targets + 3 * self.mines + 7 * j;
                let u = &v[at..at + 7];
                if u[0] <= 0.5 {
                    return false;
                }
                seen(row, u[1], u[2]);
                row[4] = u[3];
                let (va, vl) = f.turn(u[4], u[5]);
                row[5] = va;
                row[6] = vl;
                row[7] = u[6];
                if self.mission {
                    let age = 7 + 3 * self.targets + 3 * self.mines + 7 * (self.uavs - 1);
                    let entry = age + 1 + 5 * (j + 1);
                    row[8] = v[entry + 3];
                    row[9] = v[entry + 4];
                }
            }
        }
        true
    }

    /// Width of the table [`Self::write_table`] writes: the own features,
    /// then every slot of every kind as a presence flag and its row.
    pub const fn table_width(uavs: usize, mines: usize, targets: usize, mission: bool) -> usize {
        let mut w = Self::own_width(mission);
        let mut k = 0;
        while k < ENTITY_KINDS {
            let kind = EntityKind::ALL[k];
            w += Self::slots(kind, uavs, mines, targets) * (1 + Self::width(kind, mission));
            k += 1;
        }
        w
    }

    /// Writes the whole table into `out` ([`Self::table_width`] long): the
    /// own features, then per kind in encoder order, per slot in index
    /// order, 1 and the row where the entity is present, else zeros. The
    /// trainer's batches are these tables; the runtime streams the same rows
    /// ([`Self::write_row`]) without one.
    pub fn write_table(&self, out: &mut [f32]) {
        let own = Self::own_width(self.mission);
        self.write_own(&mut out[..own]);
        let mut at = own;
        for kind in EntityKind::ALL {
            let w = Self::width(kind, self.mission);
            for j in 0..Self::slots(kind, self.uavs, self.mines, self.targets) {
                let slot = &mut out[at..at + 1 + w];
                slot.fill(0.0);
                if self.write_row(kind, j, &mut slot[1..]) {
                    slot[0] = 1.0;
                }
                at += 1 + w;
            }
        }
    }
}

impl ActorInput {
    /// Its code in a version 3 file.
    pub const fn code(&self) -> u8 {
        match self {
            Self::Observation => 1,
            Self::Egocentric(_) => 2,
            Self::Entities(_) => 3,
        }
    }

    /// The name configs and reports use: `observation` or `egocentric`.
    pub const fn name(&self) -> &'static str {
        match self {
            Self::Observation => "observation",
            Self::Egocentric(_) => "egocentric",
            Self::Entities(_) => "entities",
        }
    }

    /// The f32 parameters a file stores for it, and how many.
    pub fn params(&self) -> ([f32; MAX_INPUT_PARAMS], usize) {
        match *self {
            Self::Observation => ([0.0; MAX_INPUT_PARAMS], 0),
            Self::Egocentric(e) | Self::Entities(e) => ([e.x_scale, e.y_scale], 2),
        }
    }

    /// The parameters a stage of code `code` stores.
    pub const fn param_count(code: u8) -> Option<usize> {
        match code {
            1 => Some(0),
            2 | 3 => Some(2),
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
        let scales = || Egocentric {
            x_scale: params[0],
            y_scale: params[1],
        };
        Some(match code {
            1 => Self::Observation,
            2 => Self::Egocentric(scales()),
            _ => Self::Entities(scales()),
        })
    }

    /// Values it adds after an observation of `targets` targets and `mines`
    /// mines (the entities stage replaces the observation: see [`Entities`]).
    pub const fn extra_width(&self, targets: usize, mines: usize) -> usize {
        match self {
            Self::Observation | Self::Entities(_) => 0,
            Self::Egocentric(_) => Egocentric::width(targets, mines),
        }
    }

    /// Whether it feeds the set body (the entities) rather than dense layers.
    pub const fn is_entities(&self) -> bool {
        matches!(self, Self::Entities(_))
    }

    /// Whether it can read observations of `layout`'s kind (the egocentric
    /// stage reads a D-GLIDE local view).
    pub const fn reads(&self, local_view: bool) -> bool {
        match self {
            Self::Observation => true,
            Self::Egocentric(_) | Self::Entities(_) => local_view,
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
