//! The base station: merges UAV reports into the fleet's shared picture and
//! decides when to broadcast it.

use heapless::Vec;

use super::message::{Broadcast, KnownMine, Report, UavRecord};
use crate::step::events::EntitySet;
use crate::world::World;
use crate::{MAX_MINES, MAX_UAVS};

/// The base's knowledge and its broadcast schedule.
#[derive(Clone, Debug, PartialEq)]
pub struct Base<const UAVS: usize = MAX_UAVS, const MINES: usize = MAX_MINES> {
    uavs: Vec<UavRecord, UAVS>,
    num_targets: u8,
    targets_destroyed: EntitySet,
    mines: Vec<KnownMine, MINES>,
    period_steps: u32,
    /// News about a mine arrived in a step without a broadcast: send one next step.
    news_pending: bool,
}

impl<const UAVS: usize, const MINES: usize> Base<UAVS, MINES> {
    /// A base that has heard nothing, of no mission yet (a constant, for a
    /// [`crate::MissionSlot`]).
    pub(crate) const fn unset() -> Self {
        Self {
            uavs: Vec::new(),
            num_targets: 0,
            targets_destroyed: EntitySet::EMPTY,
            mines: Vec::new(),
            period_steps: 0,
            news_pending: false,
        }
    }

    /// The base of a freshly reset world: it knows the start positions and the
    /// targets, no mine. `period_steps` (>= 1) is the broadcast period K.
    pub fn new<const TARGETS: usize>(
        world: &World<UAVS, MINES, TARGETS>,
        period_steps: u32,
    ) -> Self {
        let uavs = UavRecord::all_of(world);
        let mines = world.mines().iter().map(|_| KnownMine::Unknown).collect();
        Self {
            uavs,
            num_targets: world.targets().len() as u8,
            targets_destroyed: EntitySet::EMPTY,
            mines,
            period_steps: period_steps.max(1),
            news_pending: false,
        }
    }

    /// Merges one report; returns whether it told the base something new about a mine.
    /// Reports older than what the base holds for that UAV do not overwrite it.
    pub fn receive(&mut self, report: &Report<MINES>) -> bool {
        if let Some(record) = self.uavs.get_mut(report.uav as usize)
            && report.step >= record.heard_step
        {
            *record = UavRecord {
                heard_step: report.step,
                status: report.status,
                energy_j: report.energy_j,
                position: report.position,
                velocity: report.velocity,
            };
        }
        self.targets_destroyed = self
            .targets_destroyed
            .union(report.targets_destroyed.below(self.num_targets as usize));
        let mut news = false;
        for s in &report.mines {
            if let Some(known) = self.mines.get_mut(s.index as usize) {
                let seen = if s.destroyed {
                    KnownMine::Destroyed(s.position)
                } else {
                    KnownMine::Found(s.position)
                };
                news |= known.upgrade(seen);
            }
        }
        news
    }

    /// Decides whether to broadcast after step `step`, given whether this step
    /// brought mine news. Periodic every K steps; otherwise in the step after news.
    pub fn should_broadcast(&mut self, step: u32, news: bool) -> bool {
        let due = step.is_multiple_of(self.period_steps) || self.news_pending;
        self.news_pending = news && !due;
        due
    }

    /// The shared picture, stamped with `step`.
    pub fn broadcast(&self, step: u32) -> Broadcast<UAVS, MINES> {
        Broadcast {
            step,
            uavs: self.uavs.clone(),
            num_targets: self.num_targets,
            targets_destroyed: self.targets_destroyed,
            mines: self.mines.clone(),
        }
    }

    /// Every UAV's last reported state.
    pub fn uavs(&self) -> &[UavRecord] {
        &self.uavs
    }

    /// What the base knows of each mine.
    pub fn mines(&self) -> &[KnownMine] {
        &self.mines
    }

    /// Targets known destroyed.
    pub fn targets_destroyed(&self) -> EntitySet {
        self.targets_destroyed
    }

    /// The broadcast period K, steps.
    pub fn period_steps(&self) -> u32 {
        self.period_steps
    }
}
