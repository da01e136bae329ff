//! The flight swing trajectory: from the liftoff state to the Raibert placement, arriving with
//! the ground-speed-matching velocity at the predicted touchdown.

use nalgebra::Vector2;

/// A point of the swing trajectory (hip frame y, z; m, m/s, m/s^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingPoint {
    /// Foot position target.
    pub pos: Vector2<f64>,
    /// Foot velocity target.
    pub vel: Vector2<f64>,
    /// Foot acceleration target.
    pub acc: Vector2<f64>,
}

/// The swing trajectory at `t` seconds after liftoff: a cubic Hermite from the liftoff state
/// `(p0, v0)` to the touchdown state `(p1, v1)` over the predicted flight time `tf`, plus a
/// clearance bump `lift * 16 h^2 (1-h)^2` in z (`h = t / tf`). Past `tf` (a late touchdown) the
/// foot's velocity decays from `v1` with time constant `overrun`, so it settles smoothly at
/// `p1 + v1 overrun` (the velocity stays continuous: no jerk on the leg).
///
/// ```
/// use hoppy_controller_node::hopping::swing;
/// use nalgebra::Vector2;
/// let (p0, v0) = (Vector2::new(0.03, -0.19), Vector2::new(1.0, -0.2));
/// let (p1, v1) = (Vector2::new(-0.07, -0.18), Vector2::new(1.0, 0.4));
/// let a = swing(p0, v0, p1, v1, 0.12, 0.0, 0.03, 0.02);
/// assert!((a.pos - p0).norm() < 1e-12 && (a.vel - v0).norm() < 1e-12);
/// let b = swing(p0, v0, p1, v1, 0.12, 0.12, 0.03, 0.02);
/// assert!((b.pos - p1).norm() < 1e-12 && (b.vel - v1).norm() < 1e-12);
/// // Overrun: the velocity decays, the foot settles at p1 + v1 * overrun.
/// let c = swing(p0, v0, p1, v1, 0.12, 0.15, 0.03, 0.02);
/// assert!((c.vel - v1 * (-1.0f64).exp()).norm() < 1e-12);
/// let d = swing(p0, v0, p1, v1, 0.12, 1.0, 0.03, 0.02);
/// assert!((d.pos - (p1 + v1 * 0.03)).norm() < 1e-9 && d.vel.norm() < 1e-9);
/// ```
#[allow(clippy::too_many_arguments)]
pub fn swing(
    p0: Vector2<f64>,
    v0: Vector2<f64>,
    p1: Vector2<f64>,
    v1: Vector2<f64>,
    tf: f64,
    t: f64,
    overrun: f64,
    lift: f64,
) -> SwingPoint {
    if tf <= 0.0 || t >= tf {
        if overrun <= 0.0 {
            return SwingPoint {
                pos: p1,
                vel: Vector2::zeros(),
                acc: Vector2::zeros(),
            };
        }
        let decay = (-(t - tf).max(0.0) / overrun).exp();
        return SwingPoint {
            pos: p1 + v1 * (overrun * (1.0 - decay)),
            vel: v1 * decay,
            acc: v1 * (-decay / overrun),
        };
    }
    let h = (t / tf).max(0.0);
    let (h2, h3) = (h * h, h * h * h);
    let dp = p0 - p1;
    let pos = p0 * (2.0 * h3 - 3.0 * h2 + 1.0)
        + v0 * (tf * (h3 - 2.0 * h2 + h))
        + p1 * (-2.0 * h3 + 3.0 * h2)
        + v1 * (tf * (h3 - h2));
    let vel = dp * ((6.0 * h2 - 6.0 * h) / tf)
        + v0 * (3.0 * h2 - 4.0 * h + 1.0)
        + v1 * (3.0 * h2 - 2.0 * h);
    let acc = dp * ((12.0 * h - 6.0) / (tf * tf))
        + v0 * ((6.0 * h - 4.0) / tf)
        + v1 * ((6.0 * h - 2.0) / tf);
    let g = 1.0 - h;
    // Bump 16 h^2 g^2 and its time derivatives.
    let b = 16.0 * h2 * g * g;
    let db = 32.0 * h * g * (1.0 - 2.0 * h) / tf;
    let ddb = 32.0 * (1.0 - 6.0 * h + 6.0 * h2) / (tf * tf);
    SwingPoint {
        pos: pos + Vector2::new(0.0, lift * b),
        vel: vel + Vector2::new(0.0, lift * db),
        acc: acc + Vector2::new(0.0, lift * ddb),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_and_acceleration_are_the_derivatives() {
        let (p0, v0) = (Vector2::new(0.03, -0.19), Vector2::new(0.9, -0.3));
        let (p1, v1) = (Vector2::new(-0.07, -0.18), Vector2::new(1.1, 0.4));
        let (tf, lift) = (0.13, 0.015);
        let at = |t: f64| swing(p0, v0, p1, v1, tf, t, 0.03, lift);
        let h = 1e-6;
        // Inside the flight and in the overrun (the acceleration jumps at tf itself).
        for t in (1..20).chain(21..40).map(|k| tf * k as f64 / 20.0) {
            let num_v = (at(t + h).pos - at(t - h).pos) / (2.0 * h);
            let num_a = (at(t + h).vel - at(t - h).vel) / (2.0 * h);
            assert!((num_v - at(t).vel).norm() < 1e-6, "t {t}");
            assert!((num_a - at(t).acc).norm() < 1e-4, "t {t}");
        }
        // The velocity is continuous through the predicted touchdown.
        assert!((at(tf - h).vel - at(tf + h).vel).norm() < 1e-3);
        // The bump raises the middle and leaves the ends.
        let no_lift = swing(p0, v0, p1, v1, tf, tf / 2.0, 0.03, 0.0);
        assert!((at(tf / 2.0).pos[1] - no_lift.pos[1] - lift).abs() < 1e-12);
    }
}
