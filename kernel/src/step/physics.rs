//! Motion of one UAV over one step: action clipping, velocity integration with
//! a per-axis speed box, trapezoidal position update, and the arena walls.
//!
//! Every operation is a single rounded f32 operation in a fixed order (no fused
//! multiply-add), which is what makes the reference replay bit-exact.

use glam::Vec3;

/// One component of a normalized action (nominally in [-1, 1]).
///
/// Implemented for `f32`, and for `f64` because the reference multiplies a
/// float64 action by the maximum acceleration in float64 and only then rounds
/// to f32: replaying float64 actions bit for bit needs the same order.
pub trait ActionComponent: Copy {
    /// Acceleration in m/s^2, `max_accel * self` clipped to `[-max_accel, max_accel]`,
    /// and whether `self` was non-finite. NaN reads as 0; an infinity as the bound
    /// of its sign.
    fn acceleration(self, max_accel: f32) -> (f32, bool);
}

impl ActionComponent for f32 {
    fn acceleration(self, max_accel: f32) -> (f32, bool) {
        if self.is_nan() {
            return (0.0, true);
        }
        (clip(max_accel * self, max_accel), self.is_infinite())
    }
}

impl ActionComponent for f64 {
    fn acceleration(self, max_accel: f32) -> (f32, bool) {
        if self.is_nan() {
            return (0.0, true);
        }
        let a = max_accel as f64 * self;
        let m = max_accel as f64;
        let clipped = if a < -m {
            -m
        } else if a > m {
            m
        } else {
            a
        };
        (clipped as f32, self.is_infinite())
    }
}

/// `x` clipped to `[-bound, bound]` (`bound` > 0, `x` not NaN).
fn clip(x: f32, bound: f32) -> f32 {
    if x < -bound {
        -bound
    } else if x > bound {
        bound
    } else {
        x
    }
}

/// The acceleration vector (m/s^2) of one UAV's action triple, and whether
/// any component was non-finite.
pub fn acceleration<A: ActionComponent>(action: &[A], max_accel: f32) -> (Vec3, bool) {
    let (x, bad_x) = action[0].acceleration(max_accel);
    let (y, bad_y) = action[1].acceleration(max_accel);
    let (z, bad_z) = action[2].acceleration(max_accel);
    (Vec3::new(x, y, z), bad_x | bad_y | bad_z)
}

/// The arena box and the dynamics limits that one integration step needs.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Lower corner of the arena, metres.
    pub lo: Vec3,
    /// Upper corner of the arena, metres.
    pub hi: Vec3,
    /// Speed bound per axis, m/s.
    pub max_speed: f32,
    /// Step duration, seconds.
    pub dt: f32,
}

/// One step of motion: `w = clip(v + a dt)`, `p' = p + (v + w)/2 dt`, then the
/// walls. Returns the new position (m) and velocity (m/s).
///
/// Walls: an axis strictly beyond the box is clamped to it and that velocity
/// component zeroed; the move already used the unzeroed velocity.
pub fn integrate(position: Vec3, velocity: Vec3, accel: Vec3, limits: &Limits) -> (Vec3, Vec3) {
    let v = velocity;
    let raw = v + accel * limits.dt;
    let mut w = Vec3::new(
        clip(raw.x, limits.max_speed),
        clip(raw.y, limits.max_speed),
        clip(raw.z, limits.max_speed),
    );
    let mut p = position + (v + w) * 0.5 * limits.dt;
    for axis in 0..3 {
        if p[axis] < limits.lo[axis] {
            p[axis] = limits.lo[axis];
            w[axis] = 0.0;
        } else if p[axis] > limits.hi[axis] {
            p[axis] = limits.hi[axis];
            w[axis] = 0.0;
        }
    }
    (p, w)
}

/// `p` clamped into the arena box, component by component (velocity untouched).
pub fn clamp_to_arena(p: Vec3, limits: &Limits) -> Vec3 {
    Vec3::new(
        p.x.max(limits.lo.x).min(limits.hi.x),
        p.y.max(limits.lo.y).min(limits.hi.y),
        p.z.max(limits.lo.z).min(limits.hi.z),
    )
}

/// panda3d's f32 normalization: `l2 = x^2 + (y^2 + z^2)`, `r = 1/sqrt(l2)`,
/// `v * r`; zero for the zero vector.
pub fn normalize_panda(v: Vec3) -> Vec3 {
    let l2 = v.x * v.x + (v.y * v.y + v.z * v.z);
    if l2 == 0.0 {
        return Vec3::ZERO;
    }
    let r = 1.0 / libm::sqrtf(l2);
    v * r
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: Limits = Limits {
        lo: Vec3::new(-50.0, -50.0, -25.0),
        hi: Vec3::new(50.0, 50.0, 25.0),
        max_speed: 9.0,
        dt: 1.0,
    };

    #[test]
    fn actions_are_clipped_and_sanitized() {
        assert_eq!(0.5f32.acceleration(5.0), (2.5, false));
        assert_eq!(3.0f32.acceleration(5.0), (5.0, false));
        assert_eq!(f32::NAN.acceleration(5.0), (0.0, true));
        assert_eq!(f32::NEG_INFINITY.acceleration(5.0), (-5.0, true));
        assert_eq!(f64::INFINITY.acceleration(5.0), (5.0, true));
        assert_eq!(1e300f64.acceleration(5.0), (5.0, false));
    }

    #[test]
    fn f64_actions_round_once() {
        // 5 * a rounded to f32 once, not a rounded to f32 then multiplied.
        let a = 0.884_693_323_142_023_8_f64;
        let (acc, _) = a.acceleration(5.0);
        assert_eq!(acc, (5.0 * a) as f32);
    }

    #[test]
    fn trapezoid_and_speed_box() {
        let (p, v) = integrate(
            Vec3::ZERO,
            Vec3::new(8.0, 0.0, 0.0),
            Vec3::new(5.0, -5.0, 0.0),
            &LIMITS,
        );
        assert_eq!(v, Vec3::new(9.0, -5.0, 0.0));
        assert_eq!(p, Vec3::new(8.5, -2.5, 0.0));
    }

    #[test]
    fn walls_clamp_and_zero_only_that_axis() {
        let (p, v) = integrate(
            Vec3::new(49.0, 0.0, 24.0),
            Vec3::new(9.0, 1.0, 0.0),
            Vec3::ZERO,
            &LIMITS,
        );
        assert_eq!(p, Vec3::new(50.0, 1.0, 24.0));
        assert_eq!(v, Vec3::new(0.0, 1.0, 0.0));
        // Landing exactly on the wall is not a hit.
        let (p, v) = integrate(
            Vec3::new(41.0, 0.0, 0.0),
            Vec3::new(9.0, 0.0, 0.0),
            Vec3::new(-2.0, 0.0, 0.0),
            &LIMITS,
        );
        assert_eq!((p.x, v.x), (49.0, 7.0));
        let (p, v) = integrate(
            Vec3::new(41.0, 0.0, 0.0),
            Vec3::new(9.0, 0.0, 0.0),
            Vec3::ZERO,
            &LIMITS,
        );
        assert_eq!((p.x, v.x), (50.0, 9.0));
    }

    #[test]
    fn panda_normalization() {
        assert_eq!(normalize_panda(Vec3::ZERO), Vec3::ZERO);
        assert_eq!(
            normalize_panda(Vec3::new(0.0, 3.0, 4.0)),
            Vec3::new(0.0, 0.6, 0.8)
        );
    }
}
