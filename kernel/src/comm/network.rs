//! The whole D-GLIDE communication schedule around a [`World`]: reports,
//! base, broadcasts and every UAV's local view.

use heapless::Vec;

use super::MAX_LINK_DELAY_STEPS;
use super::base::Base;
use super::link::{Delivery, Link, PerfectLink};
use super::message::{Broadcast, MineSighting, Report};
use super::view::LocalView;
use crate::observe::ObservationError;
use crate::step::events::EntitySet;
use crate::world::World;
use crate::{MAX_MINES, MAX_TARGETS, MAX_UAVS};

/// Reports of one UAV in flight: one a step, each at most the longest delay.
const REPORT_QUEUE: usize = MAX_LINK_DELAY_STEPS as usize + 1;
const BROADCAST_QUEUE: usize = (MAX_LINK_DELAY_STEPS as usize + 1) * MAX_LINK_DELAY_STEPS as usize;

/// Message counters of an episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommStats {
    /// Reports sent.
    pub reports_sent: u32,
    /// Reports that reached the base.
    pub reports_delivered: u32,
    /// Reports lost.
    pub reports_dropped: u32,
    /// Broadcasts sent.
    pub broadcasts_sent: u32,
    /// (broadcast, UAV) receptions.
    pub broadcasts_delivered: u32,
    /// (broadcast, UAV) losses.
    pub broadcasts_dropped: u32,
}

/// What the communication phase of one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepComms {
    /// Whether the base broadcast this step.
    pub broadcast: bool,
    /// UAVs that received a broadcast this step.
    pub received: EntitySet,
}

/// Base, links, in-flight messages and local views of one episode.
///
/// [`crate::Mission`] runs it after every world step and reset; nothing else
/// steps a network.
///
/// Its capacities are its world's (`UAVS`, `MINES`, `TARGETS`); it takes
/// most of a mission's memory, about `UAVS x (UAVS + MINES + TARGETS)` values.
#[derive(Clone, Debug)]
pub struct Network<
    Up: Link = PerfectLink,
    Down: Link = PerfectLink,
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
> {
    base: Base<UAVS, MINES>,
    views: Vec<LocalView<UAVS, MINES, TARGETS>, UAVS>,
    uplink: Up,
    downlink: Down,
    /// Each UAV's delayed reports, (due step, report), in the order sent.
    reports_in_flight: [Vec<(u32, Report<MINES>), REPORT_QUEUE>; UAVS],
    broadcasts_in_flight: Vec<(u32, EntitySet, Broadcast<UAVS, MINES>), BROADCAST_QUEUE>,
    stats: CommStats,
}

impl<Up: Link, Down: Link, const UAVS: usize, const MINES: usize, const TARGETS: usize>
    Network<Up, Down, UAVS, MINES, TARGETS>
{
    /// The fleet of a freshly reset world, with these links. The broadcast
    /// period is the scenario's `broadcast_period_steps`.
    #[inline(always)] // built in place inside a mission, not copied (about 200 KB at 32 of each)
    pub(crate) fn new(world: &World<UAVS, MINES, TARGETS>, uplink: Up, downlink: Down) -> Self {
        let mut fleet = Self {
            base: Base::new(world, 1),
            views: Vec::new(),
            uplink,
            downlink,
            reports_in_flight: [const { Vec::new() }; UAVS],
            broadcasts_in_flight: Vec::new(),
            stats: CommStats::default(),
        };
        fleet.reset(world);
        fleet
    }

    /// A network of no mission yet (a constant, for a [`crate::MissionSlot`]).
    pub(crate) const fn unset(uplink: Up, downlink: Down) -> Self {
        Self {
            base: Base::unset(),
            views: Vec::new(),
            uplink,
            downlink,
            reports_in_flight: [const { Vec::new() }; UAVS],
            broadcasts_in_flight: Vec::new(),
            stats: CommStats {
                reports_sent: 0,
                reports_delivered: 0,
                reports_dropped: 0,
                broadcasts_sent: 0,
                broadcasts_delivered: 0,
                broadcasts_dropped: 0,
            },
        }
    }

    /// Starts a new episode: everyone knows the start state and the targets.
    pub(crate) fn reset(&mut self, world: &World<UAVS, MINES, TARGETS>) {
        let k = world.scenario().broadcast_period_steps;
        self.base = Base::new(world, k);
        self.views.clear();
        for i in 0..world.uavs().len() {
            let _ = self.views.push(LocalView::new(world, i, k));
        }
        self.uplink.reset();
        self.downlink.reset();
        for queue in &mut self.reports_in_flight {
            queue.clear();
        }
        self.broadcasts_in_flight.clear();
        self.stats = CommStats::default();
    }

    /// The communication phase after a world step, in the order of
    /// docs/communication.md.
    /// New seeds for the two links' streams, from the next reset on.
    pub(crate) fn reseed_links(&mut self, uplink: u64, downlink: u64) {
        self.uplink.reseed(uplink);
        self.downlink.reseed(downlink);
    }

    pub(crate) fn after_step(&mut self, world: &World<UAVS, MINES, TARGETS>) -> StepComms {
        let now = world.steps();
        let mut news = self.send_reports(world);
        news |= self.deliver_due_reports(now);
        let mut comms = StepComms::default();
        if self.base.should_broadcast(now, news) {
            self.broadcast(now, &mut comms);
        }
        self.deliver_due_broadcasts(now, &mut comms);
        comms
    }

    /// Phase 1: own sensing, and the reports of every UAV live when the step
    /// began; true if a report delivered at once told the base something new.
    fn send_reports(&mut self, world: &World<UAVS, MINES, TARGETS>) -> bool {
        let now = world.steps();
        let mut news = false;
        for i in 0..self.views.len() {
            let was_live = self.views[i].own().is_flying();
            let mut report = make_report(world, i);
            self.views[i].sense(&report);
            // What the UAV sends: its sensing, with every target it knows
            // destroyed, so that the next report repeats what a lost one said.
            report.targets_destroyed = self.views[i].targets_destroyed();
            if !was_live {
                continue;
            }
            self.stats.reports_sent += 1;
            match self.uplink.offer() {
                Delivery::Dropped => self.stats.reports_dropped += 1,
                Delivery::After(0) => {
                    self.stats.reports_delivered += 1;
                    news |= self.base.receive(&report);
                }
                Delivery::After(d) => {
                    let due = now + d.min(MAX_LINK_DELAY_STEPS);
                    // Capacity covers every step of the longest delay.
                    let _ = self.reports_in_flight[i].push((due, report));
                }
            }
        }
        news
    }

    /// Phase 2: delayed reports due now, UAV by UAV, each UAV's in the order
    /// sent; true if one told the base something new. (What the base ends
    /// with does not depend on the order of the UAVs: a report updates its
    /// own UAV's record, and a mine's knowledge only rises in rank.)
    fn deliver_due_reports(&mut self, now: u32) -> bool {
        let mut news = false;
        for queue in &mut self.reports_in_flight {
            let mut i = 0;
            while i < queue.len() {
                if queue[i].0 <= now {
                    let (_, report) = queue.remove(i);
                    self.stats.reports_delivered += 1;
                    news |= self.base.receive(&report);
                } else {
                    i += 1;
                }
            }
        }
        news
    }

    /// Phase 3: the base's broadcast, received at once, queued, or lost, per UAV.
    fn broadcast(&mut self, now: u32, comms: &mut StepComms) {
        comms.broadcast = true;
        self.stats.broadcasts_sent += 1;
        let b = self.base.broadcast(now);
        let normalized = self.views.first().map(|v| v.normalize_records(&b));
        let mut delayed = [EntitySet::EMPTY; MAX_LINK_DELAY_STEPS as usize];
        for (j, view) in self.views.iter_mut().enumerate() {
            match self.downlink.offer() {
                Delivery::Dropped => self.stats.broadcasts_dropped += 1,
                Delivery::After(0) => {
                    if let Some(n) = &normalized {
                        view.receive_normalized(&b, n);
                    }
                    comms.received.insert(j);
                    self.stats.broadcasts_delivered += 1;
                }
                Delivery::After(d) => {
                    delayed[d.min(MAX_LINK_DELAY_STEPS) as usize - 1].insert(j);
                }
            }
        }
        for (d, receivers) in delayed.iter().enumerate() {
            if !receivers.is_empty() {
                let _ = self
                    .broadcasts_in_flight
                    .push((now + d as u32 + 1, *receivers, b.clone()));
            }
        }
    }

    /// Phase 4: delayed broadcasts due now.
    fn deliver_due_broadcasts(&mut self, now: u32, comms: &mut StepComms) {
        let mut i = 0;
        while i < self.broadcasts_in_flight.len() {
            if self.broadcasts_in_flight[i].0 <= now {
                let (_, receivers, b) = self.broadcasts_in_flight.remove(i);
                let Some(normalized) = self.views.first().map(|v| v.normalize_records(&b)) else {
                    continue;
                };
                for j in receivers.iter() {
                    if let Some(view) = self.views.get_mut(j) {
                        view.receive_normalized(&b, &normalized);
                        comms.received.insert(j);
                        self.stats.broadcasts_delivered += 1;
                    }
                }
            } else {
                i += 1;
            }
        }
    }

    /// UAV `i`'s local view.
    pub fn view(&self, i: usize) -> &LocalView<UAVS, MINES, TARGETS> {
        &self.views[i]
    }

    /// Every local view, in UAV order.
    pub fn views(&self) -> &[LocalView<UAVS, MINES, TARGETS>] {
        &self.views
    }

    /// The base station.
    pub fn base(&self) -> &Base<UAVS, MINES> {
        &self.base
    }

    /// Message counters of this episode.
    pub fn stats(&self) -> &CommStats {
        &self.stats
    }

    /// Writes UAV `i`'s local observation into `out`.
    pub fn write_local_observation(
        &self,
        i: usize,
        out: &mut [f32],
    ) -> Result<(), ObservationError> {
        self.views[i].write_observation(out)
    }
}

/// UAV `i`'s report after the world's last step: its state and what it
/// sensed ([`World::sensed_by`]: the mines in its sphere, the mine it
/// triggered, the targets it destroyed). The same bytes a UAV on board builds
/// from its own sensors; what goes to the base then carries every target the
/// UAV knows destroyed (the network's reports, `OnboardUav::sense`).
pub fn make_report<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    world: &World<UAVS, MINES, TARGETS>,
    i: usize,
) -> Report<MINES> {
    let u = world.uavs()[i];
    let sensed = world.sensed_by(i);
    let (seen, targets) = (sensed.mines, sensed.targets_destroyed);
    let mut mines = Vec::new();
    for k in 0..world.mines().len() {
        let triggered = sensed.mines_triggered.contains(k);
        if triggered || seen.contains(k) {
            let p = world.mines()[k].position;
            let _ = mines.push(MineSighting {
                index: k as u8,
                position: [p.x, p.y],
                destroyed: triggered,
            });
        }
    }
    Report {
        uav: i as u8,
        step: world.steps(),
        status: u.status,
        energy_j: u.energy_j,
        position: u.position,
        velocity: u.velocity,
        mines,
        targets_destroyed: targets,
    }
}
