//! The mission's rules beyond the reference simulator: whether UAVs must come
//! home, whether they carry batteries, and what a mine's reach is. One switch
//! per rule, like [`Fidelity`](super::fidelity::Fidelity)'s.
//!
//! [`MissionRules::REFERENCE`] is the reference simulator's mission (no return,
//! free energy, spherical mine reach) and changes nothing in it;
//! [`MissionRules::PAPER_MISSION`] is the mission the paper describes, with a
//! threat that altitude does not escape.

/// Standard gravity, m/s^2, used by the battery's power model.
pub const GRAVITY_MPS2: f32 = 9.806_65;

/// When the mission is over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Homecoming {
    /// The episode ends when the last target falls, wherever the UAVs are (the reference).
    EndAtLastTarget,
    /// After the last target falls, the episode goes on until every live UAV
    /// has landed in the base box (mission complete), or the step limit (a
    /// dead fleet does not end it).
    ReturnToBase,
}

/// What reaches a UAV from a mine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ThreatModel {
    /// A sphere of `mine_radar_range_m` around the mine on the ground: a UAV
    /// body inside it is destroyed (the reference). A UAV above
    /// `radar + body radius` is safe from every mine.
    Sphere,
    /// A vertical cylinder of radius `mine_radar_range_m` over the mine, up to
    /// the ceiling, as an anti-aircraft site engages: a UAV body whose
    /// horizontal distance to the mine is within `radar + body radius` is
    /// destroyed at any altitude. The mine-proximity penalty then measures
    /// horizontal distance too. Detection stays a sphere.
    Cylinder,
}

/// A UAV's battery: a fixed energy budget drained by the power its rotors need.
///
/// Power is ideal-rotor momentum theory (Leishman, *Principles of Helicopter
/// Aerodynamics*, 2nd ed., 2006, ch. 2: induced power `P = T^(3/2) / sqrt(2 rho A)`):
/// the thrust holds the UAV against gravity and gives it the commanded
/// acceleration `a`, so `T = m |a + g z|`, and relative to hover
///
/// `P = hover_power_w * r * sqrt(r)`, with `r = |a + g z| / g`.
///
/// A hovering UAV draws `hover_power_w`; one commanding the paper's full
/// 50 m/s^2 sideways draws about 11.8 times that, one in free fall nothing.
/// Drag and forward-flight effects are left out (the kernel's UAVs have none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    /// Energy at take-off, joules.
    pub capacity_j: f32,
    /// Power drawn while hovering, watts.
    pub hover_power_w: f32,
}

impl Battery {
    /// The paper mission's battery: 150 W hover (a small quadrotor), 90 kJ
    /// (25 Wh): 10 minutes of hover, about 50 s at full acceleration.
    pub const SMALL_QUADROTOR: Self = Self {
        capacity_j: 90_000.0,
        hover_power_w: 150.0,
    };

    /// Power drawn while commanding acceleration `accel` (m/s^2), watts.
    pub fn power_w(&self, accel: glam::Vec3) -> f32 {
        let (x, y, z) = (accel.x, accel.y, accel.z + GRAVITY_MPS2);
        let r = libm::sqrtf(x * x + y * y + z * z) / GRAVITY_MPS2;
        self.hover_power_w * (r * libm::sqrtf(r))
    }
}

/// The set of mission rules.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionRules {
    /// Whether UAVs must return to the base.
    pub homecoming: Homecoming,
    /// The UAVs' battery, or `None` for free energy.
    pub battery: Option<Battery>,
    /// What a mine reaches.
    pub threat: ThreatModel,
}

impl MissionRules {
    /// The reference simulator's mission: no return, free energy, spherical reach.
    pub const REFERENCE: Self = Self {
        homecoming: Homecoming::EndAtLastTarget,
        battery: None,
        threat: ThreatModel::Sphere,
    };
    /// The paper's mission: return to base, batteries, and a cylindrical reach.
    pub const PAPER_MISSION: Self = Self {
        homecoming: Homecoming::ReturnToBase,
        battery: Some(Battery::SMALL_QUADROTOR),
        threat: ThreatModel::Cylinder,
    };

    /// Whether observations carry the mission block (base-relative position,
    /// energy, home flag per UAV, and the phase): with a return or a battery.
    pub const fn extends_observation(&self) -> bool {
        matches!(self.homecoming, Homecoming::ReturnToBase) || self.battery.is_some()
    }
}

impl Default for MissionRules {
    fn default() -> Self {
        Self::REFERENCE
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn hover_draws_hover_power_and_free_fall_nothing() {
        let b = Battery::SMALL_QUADROTOR;
        assert_eq!(b.power_w(Vec3::ZERO), 150.0);
        assert_eq!(b.power_w(Vec3::new(0.0, 0.0, -GRAVITY_MPS2)), 0.0);
        let sideways = b.power_w(Vec3::new(50.0, 0.0, 0.0)) / 150.0;
        assert!((sideways - 11.84).abs() < 0.01, "{sideways}");
        // Monotone in the thrust: climbing costs more than descending.
        assert!(b.power_w(Vec3::new(0.0, 0.0, 5.0)) > b.power_w(Vec3::new(0.0, 0.0, -5.0)));
    }

    #[test]
    fn only_return_or_battery_extend_the_observation() {
        assert!(!MissionRules::REFERENCE.extends_observation());
        assert!(MissionRules::PAPER_MISSION.extends_observation());
        let cylinder_only = MissionRules {
            threat: ThreatModel::Cylinder,
            ..MissionRules::REFERENCE
        };
        assert!(!cylinder_only.extends_observation());
    }
}
