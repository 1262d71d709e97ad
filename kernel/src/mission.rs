//! A mission: one world and its D-GLIDE communication, advanced together.
//!
//! The rule "after every world step, run the communication phase on its
//! events" lives here and nowhere else: the trainer, evaluation, the
//! simulator command, the firmware and the benches all step a [`Mission`].
//! C-GLIDE reads the world's global observation, D-GLIDE each UAV's local
//! view; both are always up to date, so one type serves both.

use crate::comm::{CommStats, LocalView, Network, StepComms};
use crate::comm::{Link, LinkError, Links, LossyLink, PerfectLink};
use crate::observe::ObservationError;
use crate::observe::pad::{self, Counts, PadError};
use crate::scenario::Scenario;
use crate::scenario::layout::{Layout, LayoutError};
use crate::step::physics::ActionComponent;
use crate::world::{StepError, StepOutcome, World, WorldError};
use crate::{MAX_MINES, MAX_TARGETS, MAX_UAVS};

/// What one mission step produced: the world's outcome and the communication's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionStep {
    /// Reward, terms, events and end of the world step.
    pub outcome: StepOutcome,
    /// The broadcast and receptions of the communication phase.
    pub comms: StepComms,
}

/// A world and its communication network (base, links, messages in flight,
/// every UAV's local view).
///
/// `UAVS`, `MINES` and `TARGETS` are its capacities (defaults 32 each, at
/// most 64): its memory grows with them, about `UAVS x (UAVS + MINES +
/// TARGETS)` values, and a scenario whose counts exceed them is refused
/// ([`ConfigError::OverCapacity`](crate::ConfigError::OverCapacity)). The
/// counts, not the capacities, decide every bit of an episode. Rust does not
/// infer a default const parameter, so a mission of the default capacities is
/// named: `let m: Mission = Mission::seeded(..)?`.
#[derive(Clone, Debug)]
pub struct Mission<
    Up: Link = PerfectLink,
    Down: Link = PerfectLink,
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
> {
    world: World<UAVS, MINES, TARGETS>,
    network: Network<Up, Down, UAVS, MINES, TARGETS>,
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize>
    Mission<PerfectLink, PerfectLink, UAVS, MINES, TARGETS>
{
    /// A mission of `scenario` on `layout`, with perfect links.
    #[inline(always)] // lets the ~200 KB network be built in place, not copied
    pub fn new(scenario: Scenario, layout: &Layout) -> Result<Self, WorldError> {
        Ok(Self::with_links(
            World::new(scenario, layout)?,
            PerfectLink,
            PerfectLink,
        ))
    }

    /// A mission of `scenario` on the layout drawn from `seed`, with perfect links.
    #[inline(always)] // lets the ~200 KB network be built in place, not copied
    pub fn seeded(scenario: Scenario, seed: u64) -> Result<Self, WorldError> {
        Ok(Self::with_links(
            World::seeded(scenario, seed)?,
            PerfectLink,
            PerfectLink,
        ))
    }
}

/// Room for one perfect-link [`Mission`] that can be a `static`: a firmware
/// keeps its mission there, built in place by [`MissionSlot::init`], instead
/// of on the stack, where building it and moving it into place took twice
/// its size. Its capacities are the mission's: a firmware flying 4/4/4 keeps
/// a `MissionSlot<4, 4, 4>` (10 KB on the Cortex-M4F; 225 KB at the default 32 of each).
///
/// ```ignore
/// static mut SLOT: MissionSlot<4, 4, 4> = MissionSlot::new();
/// let slot = unsafe { &mut *core::ptr::addr_of_mut!(SLOT) }; // once, in main
/// let mission = slot.init_seeded(Scenario::paper(), 7)?;
/// ```
#[derive(Clone, Debug)]
pub struct MissionSlot<
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
> {
    mission: Mission<PerfectLink, PerfectLink, UAVS, MINES, TARGETS>,
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize>
    MissionSlot<UAVS, MINES, TARGETS>
{
    /// An empty slot.
    pub const fn new() -> Self {
        Self {
            mission: Mission {
                world: World::unset(),
                network: Network::unset(PerfectLink, PerfectLink),
            },
        }
    }

    /// The slot's mission, made one of `scenario` on `layout`, in place (no
    /// mission-sized value on the stack). On error the slot keeps what it held.
    pub fn init(
        &mut self,
        scenario: Scenario,
        layout: &Layout,
    ) -> Result<&mut Mission<PerfectLink, PerfectLink, UAVS, MINES, TARGETS>, WorldError> {
        self.mission.world.reconfigure(scenario, layout)?;
        self.mission.network.reset(&self.mission.world);
        Ok(&mut self.mission)
    }

    /// [`MissionSlot::init`] on the layout drawn from `seed`.
    pub fn init_seeded(
        &mut self,
        scenario: Scenario,
        seed: u64,
    ) -> Result<&mut Mission<PerfectLink, PerfectLink, UAVS, MINES, TARGETS>, WorldError> {
        scenario.validate()?;
        scenario.check_capacity(UAVS, MINES, TARGETS)?;
        let layout = Layout::seeded(&scenario, seed)?;
        self.init(scenario, &layout)
    }
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize> Default
    for MissionSlot<UAVS, MINES, TARGETS>
{
    fn default() -> Self {
        Self::new()
    }
}

/// A mission whose links follow [`Links`] models (seeded drops and delays).
pub type LinkedMission<
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
> = Mission<LossyLink, LossyLink, UAVS, MINES, TARGETS>;

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize>
    Mission<LossyLink, LossyLink, UAVS, MINES, TARGETS>
{
    /// A mission of `scenario` over links of `links`, on the episode of
    /// `seed` ([`Mission::reset_episode`]).
    #[inline(always)] // lets the ~200 KB network be built in place, not copied
    pub fn with_link_models(
        scenario: Scenario,
        links: Links,
        seed: u64,
    ) -> Result<Self, MissionError> {
        let (up, down) = Links::seeds(seed);
        let uplink = links
            .reports
            .link(up)
            .map_err(|e| MissionError::Link("reports", e))?;
        let downlink = links
            .broadcasts
            .link(down)
            .map_err(|e| MissionError::Link("broadcasts", e))?;
        let world = World::seeded(scenario, seed).map_err(MissionError::World)?;
        Ok(Self::with_links(world, uplink, downlink))
    }
}

/// A mission that cannot be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissionError {
    /// The scenario or its layout.
    World(WorldError),
    /// A link model, named (`reports` or `broadcasts`).
    Link(&'static str, LinkError),
}

impl core::fmt::Display for MissionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::World(e) => e.fmt(f),
            Self::Link(which, e) => write!(f, "the {which} link: {e}"),
        }
    }
}

impl core::error::Error for MissionError {}

impl<Up: Link, Down: Link, const UAVS: usize, const MINES: usize, const TARGETS: usize>
    Mission<Up, Down, UAVS, MINES, TARGETS>
{
    /// Starts the episode of `seed`: the layout drawn from it, and link
    /// streams derived from it ([`Links::seeds`]), so that each episode loses
    /// its own messages. On error nothing changes.
    pub fn reset_episode(&mut self, seed: u64) -> Result<(), LayoutError> {
        self.world.reset_seeded(seed)?;
        let (up, down) = Links::seeds(seed);
        self.network.reseed_links(up, down);
        self.network.reset(&self.world);
        Ok(())
    }

    /// A mission around `world` (as it is now: the communication starts from
    /// its state), reports going over `uplink`, broadcasts over `downlink`.
    #[inline(always)] // lets the ~200 KB network be built in place, not copied
    pub fn with_links(world: World<UAVS, MINES, TARGETS>, uplink: Up, downlink: Down) -> Self {
        let network = Network::new(&world, uplink, downlink);
        Self { world, network }
    }

    /// Advances the world one step with `actions` (3 normalized accelerations
    /// per UAV), then the communication on what the step did.
    pub fn step<A: ActionComponent>(&mut self, actions: &[A]) -> Result<MissionStep, StepError> {
        let outcome = self.world.step(actions)?;
        let comms = self.network.after_step(&self.world);
        Ok(MissionStep { outcome, comms })
    }

    /// Starts a new episode on `layout` (links keep their seeds' streams
    /// reset). On error nothing changes.
    pub fn reset(&mut self, layout: &Layout) -> Result<(), LayoutError> {
        self.world.reset(layout)?;
        self.network.reset(&self.world);
        Ok(())
    }

    /// Starts a new episode on the layout drawn from `seed`. On error nothing changes.
    pub fn reset_seeded(&mut self, seed: u64) -> Result<(), LayoutError> {
        self.world.reset_seeded(seed)?;
        self.network.reset(&self.world);
        Ok(())
    }

    /// The world.
    pub fn world(&self) -> &World<UAVS, MINES, TARGETS> {
        &self.world
    }

    /// The communication network.
    pub fn network(&self) -> &Network<Up, Down, UAVS, MINES, TARGETS> {
        &self.network
    }

    /// UAV `i`'s local view.
    pub fn view(&self, i: usize) -> &LocalView<UAVS, MINES, TARGETS> {
        self.network.view(i)
    }

    /// Every local view, in UAV order.
    pub fn views(&self) -> &[LocalView<UAVS, MINES, TARGETS>] {
        self.network.views()
    }

    /// Message counters of this episode.
    pub fn comm_stats(&self) -> &CommStats {
        self.network.stats()
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.world.is_done()
    }

    /// Writes the global observation (C-GLIDE's, and the critic's) into `out`.
    pub fn write_global_observation(&self, out: &mut [f32]) -> Result<(), ObservationError> {
        self.world.write_global_observation(out)
    }

    /// Writes UAV `i`'s local view (D-GLIDE's observation) into `out`.
    pub fn write_local_observation(
        &self,
        i: usize,
        out: &mut [f32],
    ) -> Result<(), ObservationError> {
        self.network.write_local_observation(i, out)
    }

    /// Writes the global observation in the layout of a fleet of `to`, every
    /// entity this episode lacks as zeros (`observe::pad`): what one network
    /// reads on fleets of several sizes. `out` is as long as `to`'s; a `to`
    /// smaller than the episode's fleet, or another length, is refused before
    /// anything is written.
    pub fn write_global_observation_padded(
        &self,
        to: Counts,
        out: &mut [f32],
    ) -> Result<(), PadError> {
        let from = self.world.scenario().counts();
        let mission = self.world.scenario().rules.extends_observation();
        pad::check_global(from, to, out.len(), mission)?;
        let own = self.world.global_obs_dim();
        self.write_global_observation(&mut out[..own])
            .map_err(PadError::Length)?;
        if from != to {
            pad::pad_global_observation_in_place(out, from, to, mission)?;
        }
        Ok(())
    }

    /// Writes UAV `i`'s local view in the layout of a fleet of `to`
    /// (`write_global_observation_padded`); all zeros for a UAV `i` this
    /// episode lacks; `PadError::NoSuchUav` for an `i` of no UAV of `to`.
    pub fn write_local_observation_padded(
        &self,
        i: usize,
        to: Counts,
        out: &mut [f32],
    ) -> Result<(), PadError> {
        let from = self.world.scenario().counts();
        let mission = self.world.scenario().rules.extends_observation();
        pad::check_local(from, to, out.len(), mission)?;
        if i >= to.uavs {
            return Err(PadError::NoSuchUav {
                uav: i,
                uavs: to.uavs,
            });
        }
        if i >= from.uavs {
            out.fill(0.0);
            return Ok(());
        }
        let own = self.network.view(i).obs_dim();
        self.write_local_observation(i, &mut out[..own])
            .map_err(PadError::Length)?;
        if from != to {
            pad::pad_local_observation_in_place(out, from, to, mission)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Fnv1a;
    use crate::comm::LossyLink;
    use crate::observe::local_obs_dim;

    type Lossy = LossyLink<PerfectLink>;

    /// Deterministic actions in [-1, 1).
    fn action(step: u32, k: usize) -> f32 {
        ((step as usize * 37 + k * 11) % 41) as f32 / 20.5 - 1.0
    }

    /// Hashes every step's world state, reward, comms and local views.
    fn record(h: &mut Fnv1a, world: &World, net: &Network<Lossy, Lossy>, reward: f32) {
        world.hash_state(h);
        h.write_f32(reward);
        let n = world.uavs().len();
        let mut obs = [0.0f32; 128];
        let dim = local_obs_dim(n, world.mines().len(), world.targets().len());
        for i in 0..n {
            net.write_local_observation(i, &mut obs[..dim]).unwrap();
            obs[..dim].iter().for_each(|v| h.write_f32(*v));
        }
    }

    /// The acceptance test of the redesign: a D-GLIDE episode (lossy, delayed
    /// links, two episodes) through `Mission` equals the world and the network
    /// stepped by hand, bit for bit.
    #[test]
    fn a_mission_equals_the_world_and_network_stepped_by_hand() {
        let s = Scenario::paper();
        let link = || LossyLink::new(PerfectLink, 0.3, 2, 9).unwrap();
        let by_hand = {
            let mut world = World::seeded(s, 5).unwrap();
            let mut net = Network::new(&world, link(), link());
            let mut h = Fnv1a::new();
            for episode in 0..2 {
                if episode > 0 {
                    world.reset_seeded(6).unwrap();
                    net.reset(&world);
                }
                while !world.is_done() {
                    let a: [f32; 12] = core::array::from_fn(|k| action(world.steps(), k));
                    let out = world.step(&a).unwrap();
                    let comms = net.after_step(&world);
                    h.write(&[comms.broadcast as u8]);
                    h.write_u32(u32::try_from(comms.received.bits()).unwrap());
                    record(&mut h, &world, &net, out.reward);
                }
            }
            (h.finish(), *net.stats())
        };
        let through_mission = {
            let mut m = Mission::with_links(World::seeded(s, 5).unwrap(), link(), link());
            let mut h = Fnv1a::new();
            for episode in 0..2 {
                if episode > 0 {
                    m.reset_seeded(6).unwrap();
                }
                while !m.is_done() {
                    let a: [f32; 12] = core::array::from_fn(|k| action(m.world().steps(), k));
                    let step = m.step(&a).unwrap();
                    h.write(&[step.comms.broadcast as u8]);
                    h.write_u32(u32::try_from(step.comms.received.bits()).unwrap());
                    record(&mut h, m.world(), m.network(), step.outcome.reward);
                }
            }
            (h.finish(), *m.comm_stats())
        };
        assert_eq!(by_hand, through_mission);
        assert!(by_hand.1.reports_dropped > 0, "the links dropped something");
    }

    /// Runs episodes `seeds` through `m` (reset_episode each), hashing
    /// everything and counting the messages dropped.
    fn episodes<U: Link, D: Link>(m: &mut Mission<U, D>, seeds: &[u64]) -> (u64, u32) {
        let mut h = Fnv1a::new();
        let mut dropped = 0;
        let mut obs = [0.0f32; 128];
        for &seed in seeds {
            m.reset_episode(seed).unwrap();
            while !m.is_done() {
                let a: [f32; 12] = core::array::from_fn(|k| action(m.world().steps(), k));
                let out = m.step(&a).unwrap();
                h.write_f32(out.outcome.reward);
                m.world().hash_state(&mut h);
                let dim = m.view(0).obs_dim();
                for i in 0..4 {
                    m.write_local_observation(i, &mut obs[..dim]).unwrap();
                    obs[..dim].iter().for_each(|v| h.write_f32(*v));
                }
            }
            let st = m.comm_stats();
            dropped += st.reports_dropped + st.broadcasts_dropped;
        }
        (h.finish(), dropped)
    }

    /// Perfect link models fly exactly the perfect links' missions; lossy
    /// ones lose other messages in other episodes, the same ones in the same.
    #[test]
    fn link_models_reseed_per_episode() {
        // Five missions of about 200 KB each, unoptimized: a roomy stack.
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(link_models_reseed_per_episode_body)
            .unwrap()
            .join()
            .unwrap();
    }

    fn link_models_reseed_per_episode_body() {
        let s = Scenario::paper();
        let seeds = [5, 6, 7];
        let mut perfect = Mission::seeded(s, 5).unwrap();
        let mut modelled = LinkedMission::with_link_models(s, Links::PERFECT, 5).unwrap();
        assert_eq!(
            episodes(&mut perfect, &seeds),
            episodes(&mut modelled, &seeds)
        );
        assert_eq!(episodes(&mut modelled, &seeds).1, 0);

        let lossy = Links {
            reports: crate::comm::LinkModel {
                drop_probability: 0.3,
                delay_steps: 0,
            },
            broadcasts: crate::comm::LinkModel {
                drop_probability: 0.1,
                delay_steps: 2,
            },
        };
        let mut m = LinkedMission::with_link_models(s, lossy, 5).unwrap();
        let (a, dropped) = episodes(&mut m, &[5]);
        assert!(dropped > 0);
        assert_eq!(
            episodes(&mut m, &[5]),
            (a, dropped),
            "the same episode twice"
        );
        let mut other = LinkedMission::with_link_models(s, lossy, 5).unwrap();
        assert_eq!(episodes(&mut other, &[5]), (a, dropped), "a fresh mission");
        let (b, _) = episodes(&mut m, &[6]);
        let (b2, _) = episodes(&mut <Mission>::seeded(s, 6).unwrap(), &[6]);
        assert_ne!(b, b2, "losses change the episode");
        assert!(matches!(
            <LinkedMission>::with_link_models(
                s,
                Links {
                    reports: crate::comm::LinkModel {
                        drop_probability: 1.5,
                        delay_steps: 0
                    },
                    ..Links::PERFECT
                },
                1
            ),
            Err(MissionError::Link("reports", LinkError::DropProbability(_)))
        ));
    }

    /// A slot's mission is the mission `Mission::seeded` builds, bit for bit,
    /// for one scenario and then another; a bad scenario leaves it as it was.
    #[test]
    fn a_slot_builds_the_same_missions_in_place() {
        std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(|| {
                let mut slot = Box::new(MissionSlot::new());
                for (s, seed) in [
                    (Scenario::paper(), 5),
                    (Scenario::paper_mission().with_counts(4, 2, 5), 8),
                    (Scenario::reference(), 2),
                ] {
                    let mut fresh = Mission::seeded(s, seed).unwrap();
                    let m = slot.init_seeded(s, seed).unwrap();
                    // As built, before any reset:
                    assert_eq!(m.world().state_hash(), fresh.world().state_hash());
                    assert_eq!(m.world().geometry(), fresh.world().geometry());
                    assert_eq!(m.views(), fresh.views());
                    assert_eq!(m.network().base(), fresh.network().base());
                    let a = episodes(&mut fresh, &[seed]);
                    assert_eq!(episodes(m, &[seed]), a);
                }
                let mut bad = Scenario::paper();
                bad.max_speed_mps = -1.0;
                let before = slot.mission.world().state_hash();
                assert!(slot.init_seeded(bad, 1).is_err());
                assert_eq!(slot.mission.world().state_hash(), before);
                assert_eq!(slot.mission.world().scenario(), &Scenario::reference());
            })
            .unwrap()
            .join()
            .unwrap();
    }
}
