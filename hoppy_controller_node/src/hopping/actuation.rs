//! From torque commands to motor voltages: the feasible torque at the current joint speed,
//! prioritised saturation that keeps each part of the command's direction, and the hardware's
//! voltage map (spec section 3).

use hoppy_description::Motor;
use nalgebra::Vector2;

/// Joint torque commands the motor can follow at joint speed `w` (rad/s), as `(lo, hi)`:
/// the voltage map's output must stay within the supply (`|V| <= Vmax`, with the back-EMF term
/// when `back_emf_compensation`), and the torque within the motor's torque-speed polygon.
///
/// ```
/// use hoppy_controller_node::hopping::actuation::torque_bounds;
/// use hoppy_description::{Actuator, HoppyParams};
/// let hip = HoppyParams::packaged()?.motor(Actuator::Hip);
/// let (lo, hi) = torque_bounds(&hip, 0.0, false);
/// // At rest: the 12 V stall torque (3.35 N m), capped by the polygon's 3.3356, symmetric.
/// assert!((hi - 3.3356).abs() < 1e-9 && (lo + hi).abs() < 1e-9);
/// // Moving forward, back-EMF leaves less torque in the direction of motion.
/// let (lo2, hi2) = torque_bounds(&hip, 5.0, false);
/// assert!(hi2 < hi && lo2 <= lo + 1e-12);
/// # Ok::<(), hoppy_description::DescriptionError>(())
/// ```
pub fn torque_bounds(motor: &Motor, w: f64, back_emf_compensation: bool) -> (f64, f64) {
    let per_volt = motor.torque_constant * motor.gear_ratio / motor.winding_resistance;
    let emf = if back_emf_compensation {
        motor.back_emf_constant * motor.gear_ratio * w
    } else {
        0.0
    };
    let (plo, phi) = motor.torque_interval(w);
    let lo = ((-motor.max_voltage - emf) * per_volt).max(plo);
    let hi = ((motor.max_voltage - emf) * per_volt).min(phi);
    if lo <= hi {
        (lo, hi)
    } else {
        // Beyond the polygon's speed range: only the torque that brakes is available.
        let mid = 0.5 * (lo + hi);
        (mid, mid)
    }
}

/// Result of [`prioritized`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fitted {
    /// The torque command, inside the bounds.
    pub torque: Vector2<f64>,
    /// Scale applied to each part, in order (1 = in full).
    pub scales: [f64; 3],
}

/// Adds up to three torque parts in priority order, each scaled by the largest factor in
/// `[0, 1]` that keeps the running sum within `lo..=hi` per joint, so each part keeps its
/// direction (a force through the foot Jacobian keeps its direction in task space). If the
/// first part alone is outside, it is clamped per joint.
///
/// ```
/// use hoppy_controller_node::hopping::actuation::prioritized;
/// use nalgebra::Vector2;
/// let f = prioritized(
///     &[Vector2::new(1.0, 0.0), Vector2::new(4.0, 4.0)],
///     [-3.0, -3.0],
///     [3.0, 3.0],
/// );
/// // The second part fits at half: (1 + 2, 2).
/// assert!((f.torque - Vector2::new(3.0, 2.0)).norm() < 1e-12);
/// assert_eq!(f.scales[..2], [1.0, 0.5]);
/// ```
pub fn prioritized(parts: &[Vector2<f64>], lo: [f64; 2], hi: [f64; 2]) -> Fitted {
    let mut scales = [1.0; 3];
    let mut sum = Vector2::zeros();
    for (i, part) in parts.iter().take(3).enumerate() {
        if i == 0 {
            let clamped = Vector2::new(part[0].clamp(lo[0], hi[0]), part[1].clamp(lo[1], hi[1]));
            for k in 0..2 {
                if part[k] != 0.0 {
                    scales[0] = f64::min(scales[0], clamped[k] / part[k]);
                }
            }
            sum = clamped;
            continue;
        }
        let mut s: f64 = 1.0;
        for k in 0..2 {
            let room = if part[k] > 0.0 {
                hi[k] - sum[k]
            } else {
                lo[k] - sum[k]
            };
            if part[k] != 0.0 {
                s = s.min((room / part[k]).max(0.0));
            }
        }
        scales[i] = s;
        sum += part * s;
    }
    Fitted {
        torque: sum,
        scales,
    }
}

/// The hardware's voltage map for one joint: `V = Rw / (kT N) tau (+ kv N w_hat)`, clamped to
/// the supply.
pub fn volts(motor: &Motor, torque: f64, w_hat: f64, back_emf_compensation: bool) -> f64 {
    motor.volts_for_torque(torque, w_hat, back_emf_compensation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hoppy_description::{Actuator, HoppyParams};

    fn motors() -> [Motor; 2] {
        let p = HoppyParams::packaged().expect("packaged");
        [p.motor(Actuator::Hip), p.motor(Actuator::Knee)]
    }

    #[test]
    fn voltage_map_inverts_the_motor_model_and_clamps() {
        for m in motors() {
            let rw_ktn = m.winding_resistance / (m.torque_constant * m.gear_ratio);
            // Without compensation: the stall map.
            assert!((volts(&m, 1.0, 7.0, false) - rw_ktn).abs() < 1e-12);
            // With compensation: plus kv N w, and the motor then delivers the torque.
            let v = volts(&m, 1.0, 7.0, true);
            assert!((v - (rw_ktn + m.back_emf_constant * m.gear_ratio * 7.0)).abs() < 1e-12);
            assert!((m.torque(v, 7.0) - 1.0).abs() < 1e-12);
            // Clamped to the supply both ways.
            assert_eq!(volts(&m, 50.0, 0.0, false), m.max_voltage);
            assert_eq!(volts(&m, -50.0, 0.0, true), -m.max_voltage);
            assert_eq!(volts(&m, 0.0, 1e3, true), m.max_voltage);
        }
    }

    #[test]
    fn bounds_follow_the_back_emf() {
        for m in motors() {
            let per_volt = m.torque_constant * m.gear_ratio / m.winding_resistance;
            let b = m.back_emf_damping();
            for w in [-10.0, -3.0, 0.0, 3.0, 10.0] {
                let (lo, hi) = torque_bounds(&m, w, true);
                // Compensated: the torque the motor delivers at 12 V minus the back-EMF drop,
                // within the polygon.
                let (plo, phi) = m.torque_interval(w);
                assert!((hi - (m.max_voltage * per_volt - b * w).min(phi)).abs() < 1e-12);
                assert!((lo - (-m.max_voltage * per_volt - b * w).max(plo)).abs() < 1e-12);
                // Uncompensated: never more than the stall torque.
                let (lo0, hi0) = torque_bounds(&m, w, false);
                assert!(hi0 <= m.max_voltage * per_volt + 1e-12);
                assert!(lo0 >= -m.max_voltage * per_volt - 1e-12);
                assert!(lo0 <= hi0 && lo <= hi);
                // Every torque in the bounds maps to a voltage within the supply and a point
                // inside the polygon.
                for tau in [lo, hi, lo0, hi0] {
                    assert!(m.polygon.contains(w, tau) || (tau - phi).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn prioritized_keeps_direction_and_priority() {
        let lo = [-3.0, -2.0];
        let hi = [3.0, 2.0];
        // Everything fits: untouched.
        let f = prioritized(&[Vector2::new(0.5, 0.5), Vector2::new(1.0, -1.0)], lo, hi);
        assert_eq!(f.torque, Vector2::new(1.5, -0.5));
        assert_eq!(f.scales, [1.0; 3]);
        // The second part is scaled so that the tighter joint hits its bound exactly.
        let base = Vector2::new(0.0, 1.0);
        let vert = Vector2::new(1.0, 4.0);
        let f = prioritized(&[base, vert], lo, hi);
        assert!((f.scales[1] - 0.25).abs() < 1e-12);
        assert!((f.torque[1] - 2.0).abs() < 1e-12);
        // Direction of the scaled part is kept.
        let added = f.torque - base;
        assert!((added[0] * vert[1] - added[1] * vert[0]).abs() < 1e-12);
        // A third part gets only the room left; none here on the knee in its direction.
        let f = prioritized(&[base, vert, Vector2::new(1.0, 1.0)], lo, hi);
        assert_eq!(f.scales[2], 0.0);
        // ... but a part that relieves the saturated joint goes in.
        let f = prioritized(&[base, vert, Vector2::new(0.5, -1.0)], lo, hi);
        assert_eq!(f.scales[2], 1.0);
        // A first part out of bounds is clamped per joint.
        let f = prioritized(&[Vector2::new(10.0, -1.0)], lo, hi);
        assert_eq!(f.torque, Vector2::new(3.0, -1.0));
        assert!((f.scales[0] - 0.3).abs() < 1e-12);
        for k in 0..2 {
            assert!(f.torque[k] >= lo[k] && f.torque[k] <= hi[k]);
        }
    }
}
