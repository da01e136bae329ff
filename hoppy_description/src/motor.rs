//! Brushed DC motor behind a gearbox, voltage driven (inductance neglected), and the
//! torque-speed polygons of the original simulator.

use serde::{Deserialize, Serialize};

/// `x` limited to `[lo, hi]`; NaN stays NaN and nothing panics (unlike `f64::clamp`).
#[inline]
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    if x > hi {
        hi
    } else if x < lo {
        lo
    } else {
        x
    }
}

/// One half-plane `speed_coeff * w + torque_coeff * tau <= bound` of a torque-speed polygon
/// (w: joint speed, rad/s; tau: joint torque, N m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HalfPlane {
    /// Coefficient of the joint speed, N m s / rad.
    pub speed_coeff: f64,
    /// Coefficient of the joint torque (dimensionless).
    pub torque_coeff: f64,
    /// Right-hand side, N m.
    pub bound: f64,
}

/// A convex feasible set of (joint speed, joint torque) pairs, `A [w; tau] <= b`.
///
/// # Examples
///
/// ```
/// use hoppy_description::motor::TorquePolygon;
///
/// // |tau| <= 4, |tau + 0.1 w| <= 3
/// let p = TorquePolygon::symmetric(4.0, 0.1, 3.0);
/// let (lo, hi) = p.torque_interval(10.0); // -4 <= tau <= 2
/// assert!((lo + 4.0).abs() < 1e-12 && (hi - 2.0).abs() < 1e-12);
/// assert_eq!(p.clamp_torque(3.5, 10.0), hi);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TorquePolygon {
    rows: Vec<HalfPlane>,
}

impl TorquePolygon {
    /// A polygon from explicit rows.
    pub fn from_rows(rows: Vec<HalfPlane>) -> Self {
        Self { rows }
    }

    /// The spec's symmetric polygon `|tau| <= torque_bound`,
    /// `|tau + back_emf_slope * w| <= back_emf_bound`, as four rows.
    pub fn symmetric(torque_bound: f64, back_emf_slope: f64, back_emf_bound: f64) -> Self {
        let row = |speed_coeff, torque_coeff, bound| HalfPlane {
            speed_coeff,
            torque_coeff,
            bound,
        };
        Self::from_rows(vec![
            row(0.0, 1.0, torque_bound),
            row(0.0, -1.0, torque_bound),
            row(back_emf_slope, 1.0, back_emf_bound),
            row(-back_emf_slope, -1.0, back_emf_bound),
        ])
    }

    /// The rows of `A [w; tau] <= b`.
    pub fn rows(&self) -> &[HalfPlane] {
        &self.rows
    }

    /// Whether `(speed, torque)` satisfies every row (up to `1e-12` N m).
    pub fn contains(&self, speed: f64, torque: f64) -> bool {
        self.rows
            .iter()
            .all(|r| r.speed_coeff * speed + r.torque_coeff * torque <= r.bound + 1e-12)
    }

    /// The interval `(lo, hi)` of torques allowed at joint speed `speed`.
    ///
    /// If no torque is feasible at that speed (beyond the polygon's speed range), the interval
    /// collapses to the point midway between the crossing bounds, the torque that violates
    /// the binding rows least. Rows without a torque term are ignored. NaN speed gives NaN.
    pub fn torque_interval(&self, speed: f64) -> (f64, f64) {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for r in &self.rows {
            if r.torque_coeff > 0.0 {
                hi = hi.min((r.bound - r.speed_coeff * speed) / r.torque_coeff);
            } else if r.torque_coeff < 0.0 {
                lo = lo.max((r.bound - r.speed_coeff * speed) / r.torque_coeff);
            }
        }
        if speed.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        if lo > hi {
            let mid = 0.5 * (lo + hi);
            (mid, mid)
        } else {
            (lo, hi)
        }
    }

    /// `torque` clamped into [`TorquePolygon::torque_interval`] at `speed`.
    pub fn clamp_torque(&self, torque: f64, speed: f64) -> f64 {
        self.clamp_torque_with_margins(torque, speed).0
    }

    /// [`Self::clamp_torque`] (same bits) with the clamp's margins `(hi - torque, torque - lo)`:
    /// continuous in `(torque, speed)`, one of them changes sign exactly where the clamp engages
    /// or releases, the kinks of the clamped torque that an integrator wants to step onto.
    pub fn clamp_torque_with_margins(&self, torque: f64, speed: f64) -> (f64, [f64; 2]) {
        let (lo, hi) = self.torque_interval(speed);
        (clamp(torque, lo, hi), [hi - torque, torque - lo])
    }
}

/// A voltage-driven brushed DC motor and its gear train, seen from the joint.
///
/// Inductance is neglected: `i = (V - kv N w) / Rw`, `tau = kT N i`, with the voltage clamped
/// to `+-max_voltage` and the current to `+-current_limit`. Note that [`Motor::torque`]
/// already contains the back-EMF damping `B_emf w` ([`Motor::back_emf_damping`]); a simulator
/// that applies `torque(V, w)` must not add `B_emf dq` again, one that applies a commanded
/// joint torque `u` (the spec's model) adds it separately.
///
/// # Examples
///
/// ```
/// use hoppy_description::{Actuator, HoppyParams};
///
/// let hip = HoppyParams::packaged()?.motor(Actuator::Hip);
/// // The voltage map inverts the motor model when not saturated.
/// let v = hip.volts_for_torque(1.0, 2.0, true);
/// assert!((hip.torque(v, 2.0) - 1.0).abs() < 1e-12);
/// // Voltage is clamped to the supply.
/// assert_eq!(hip.volts_for_torque(100.0, 0.0, false), hip.max_voltage);
/// # Ok::<(), hoppy_description::DescriptionError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Motor {
    /// Gear ratio N, motor turns per joint turn.
    pub gear_ratio: f64,
    /// Torque constant kT, N m / A.
    pub torque_constant: f64,
    /// Back-EMF constant kv, V s / rad.
    pub back_emf_constant: f64,
    /// Winding resistance Rw, ohm.
    pub winding_resistance: f64,
    /// Largest voltage magnitude Vmax (the supply), V.
    pub max_voltage: f64,
    /// Largest current magnitude (the driver's limit), A.
    pub current_limit: f64,
    /// Rotor inertia at the motor shaft, kg m^2.
    pub rotor_inertia: f64,
    /// Feasible (joint speed, joint torque) polygon of the original simulator.
    pub polygon: TorquePolygon,
}

impl Motor {
    /// Winding current, A, for a commanded voltage (clamped to `+-max_voltage`) at joint speed
    /// `joint_speed` (rad/s), clamped to `+-current_limit`.
    pub fn current(&self, volts: f64, joint_speed: f64) -> f64 {
        self.current_with_margins(volts, joint_speed).0
    }

    /// [`Self::current`] (same bits) with the margins of its two clamps,
    /// `(Vmax - V, V + Vmax, Imax - i, i + Imax)` for the commanded voltage `V` and the current
    /// `i` before its limit: one changes sign exactly where a clamp engages or releases.
    pub fn current_with_margins(&self, volts: f64, joint_speed: f64) -> (f64, [f64; 4]) {
        let v = clamp(volts, -self.max_voltage, self.max_voltage);
        let back_emf = self.back_emf_constant * self.gear_ratio * joint_speed;
        let i = (v - back_emf) / self.winding_resistance;
        (
            clamp(i, -self.current_limit, self.current_limit),
            [
                self.max_voltage - volts,
                volts + self.max_voltage,
                self.current_limit - i,
                i + self.current_limit,
            ],
        )
    }

    /// Joint torque, N m, for a commanded voltage at joint speed `joint_speed` (rad/s),
    /// `kT N i` with [`Motor::current`].
    pub fn torque(&self, volts: f64, joint_speed: f64) -> f64 {
        self.torque_constant * self.gear_ratio * self.current(volts, joint_speed)
    }

    /// Back-EMF damping at the joint, `kv kT N^2 / Rw`, N m s / rad.
    pub fn back_emf_damping(&self) -> f64 {
        self.back_emf_constant * self.torque_constant * self.gear_ratio * self.gear_ratio
            / self.winding_resistance
    }

    /// Rotor inertia reflected to the joint, `I_rotor N^2`, kg m^2.
    pub fn reflected_inertia(&self) -> f64 {
        self.rotor_inertia * self.gear_ratio * self.gear_ratio
    }

    /// The hardware's voltage map: `V = Rw / (kT N) tau + kv N speed_hat` (the back-EMF term
    /// only if `backemf_comp`), clamped to `+-max_voltage`.
    pub fn volts_for_torque(&self, torque: f64, speed_hat: f64, backemf_comp: bool) -> f64 {
        let mut v = self.winding_resistance / (self.torque_constant * self.gear_ratio) * torque;
        if backemf_comp {
            v += self.back_emf_constant * self.gear_ratio * speed_hat;
        }
        clamp(v, -self.max_voltage, self.max_voltage)
    }

    /// Torques allowed by the polygon at `joint_speed` (see [`TorquePolygon::torque_interval`]).
    pub fn torque_interval(&self, joint_speed: f64) -> (f64, f64) {
        self.polygon.torque_interval(joint_speed)
    }

    /// `torque` clamped to the polygon at `joint_speed`.
    pub fn clamp_torque(&self, torque: f64, joint_speed: f64) -> f64 {
        self.polygon.clamp_torque(torque, joint_speed)
    }

    /// [`Self::clamp_torque`] with the clamp's margins (see
    /// [`TorquePolygon::clamp_torque_with_margins`]).
    pub fn clamp_torque_with_margins(&self, torque: f64, joint_speed: f64) -> (f64, [f64; 2]) {
        self.polygon.clamp_torque_with_margins(torque, joint_speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Actuator, HoppyParams};

    fn hip() -> Motor {
        HoppyParams::packaged().unwrap().motor(Actuator::Hip)
    }

    #[test]
    fn current_follows_ohms_law_with_back_emf_and_limits() {
        let m = hip();
        let n = m.gear_ratio;
        assert!((m.current(6.0, 0.0) - 6.0 / 1.3).abs() < 1e-12);
        // back-EMF at 10 rad/s joint speed
        let want = (6.0 - 0.0186 * n * 10.0) / 1.3;
        assert!((m.current(6.0, 10.0) - want).abs() < 1e-12);
        // voltage clamp: 20 V acts as 12 V
        assert_eq!(m.current(20.0, 0.0), m.current(12.0, 0.0));
        assert_eq!(m.current(-20.0, 0.0), m.current(-12.0, 0.0));
        // current clamp: driving against a fast reverse motion
        assert_eq!(m.current(12.0, -60.0), m.current_limit);
        assert!(m.current(12.0, -30.0) < m.current_limit);
        assert!(m.current(f64::NAN, 0.0).is_nan());
    }

    #[test]
    fn a_margin_is_negative_exactly_when_its_clamp_acts() {
        let m = hip();
        for w in [-60.0, -30.0, -5.0, 0.0, 5.0, 30.0, 60.0] {
            for v in [-20.0, -12.0, -6.0, 0.0, 6.0, 11.9, 12.1, 20.0] {
                let (i, [v_hi, v_lo, i_hi, i_lo]) = m.current_with_margins(v, w);
                assert_eq!(i, m.current(v, w));
                let vc = v.clamp(-m.max_voltage, m.max_voltage);
                assert_eq!(v_hi < 0.0 || v_lo < 0.0, vc != v, "V {v}");
                let free = (vc - m.back_emf_constant * m.gear_ratio * w) / m.winding_resistance;
                assert_eq!(i_hi < 0.0 || i_lo < 0.0, i != free, "V {v}, w {w}");
            }
            for tau in [-5.0, -3.0, -1.0, 0.0, 1.0, 3.0, 5.0] {
                let (clamped, [hi, lo]) = m.clamp_torque_with_margins(tau, w);
                assert_eq!(clamped, m.clamp_torque(tau, w));
                assert_eq!(hi < 0.0 || lo < 0.0, clamped != tau, "tau {tau}, w {w}");
            }
        }
    }

    #[test]
    fn torque_contains_the_back_emf_damping() {
        let m = hip();
        let b = m.back_emf_damping();
        assert!((b - 0.0186 * 0.0135 * 26.9 * 26.9 / 1.3).abs() < 1e-15);
        for w in [-5.0, -1.0, 0.5, 3.0] {
            let d = m.torque(4.0, w) - m.torque(4.0, 0.0);
            assert!((d + b * w).abs() < 1e-12, "w = {w}");
        }
        assert!((m.reflected_inertia() - 7e-6 * 26.9 * 26.9).abs() < 1e-15);
    }

    #[test]
    fn voltage_map_inverts_the_motor_and_clamps() {
        let m = hip();
        for (tau, w) in [(0.5, 0.0), (-1.2, 3.0), (2.0, -4.0)] {
            let v = m.volts_for_torque(tau, w, true);
            assert!((m.torque(v, w) - tau).abs() < 1e-12);
            // without compensation the torque at speed w falls short by B_emf w
            let v0 = m.volts_for_torque(tau, w, false);
            assert!((m.torque(v0, w) - (tau - m.back_emf_damping() * w)).abs() < 1e-12);
        }
        assert_eq!(m.volts_for_torque(50.0, 0.0, false), 12.0);
        assert_eq!(m.volts_for_torque(-50.0, 0.0, true), -12.0);
    }

    #[test]
    fn packaged_polygons() {
        let p = HoppyParams::packaged().unwrap();
        let hip = p.motor(Actuator::Hip);
        let knee = p.motor(Actuator::Knee);
        // At rest the back-EMF rows bind: |tau| <= 3.3356 (hip), 3.5712 (knee).
        assert_eq!(hip.torque_interval(0.0), (-3.3356, 3.3356));
        assert_eq!(knee.torque_interval(0.0), (-3.5712, 3.5712));
        // At 10 rad/s: tau <= 3.3356 - 1.391, tau >= -4.3578 (the pure torque row).
        let (lo, hi) = hip.torque_interval(10.0);
        assert!((hi - (3.3356 - 1.391)).abs() < 1e-12);
        assert_eq!(lo, -4.3578);
        assert!((hip.clamp_torque(3.0, 10.0) - hi).abs() < 1e-15);
        assert_eq!(hip.clamp_torque(-1.0, 10.0), -1.0);
        // The pure torque rows are the 12 A the original's polygons assume.
        for m in [&hip, &knee] {
            let bound = m.polygon.rows()[0].bound;
            assert!((bound / (m.torque_constant * m.gear_ratio) - 12.0).abs() < 1e-9);
        }
        // Beyond the speed range the interval collapses to a point between the bounds.
        let (lo, hi) = hip.torque_interval(100.0);
        assert_eq!(lo, hi);
        assert!((lo - 0.5 * (-4.3578 + 3.3356 - 13.91)).abs() < 1e-12);
    }

    #[test]
    fn clamped_torque_is_always_feasible() {
        let m = hip();
        for i in 0..200 {
            let w = -50.0 + 0.5 * i as f64;
            for tau in [-10.0, -3.0, 0.0, 2.5, 10.0] {
                let c = m.clamp_torque(tau, w);
                let (lo, hi) = m.torque_interval(w);
                if lo < hi {
                    assert!(m.polygon.contains(w, c), "w {w} tau {tau} -> {c}");
                    if m.polygon.contains(w, tau) {
                        assert_eq!(c, tau);
                    }
                }
            }
        }
    }
}
