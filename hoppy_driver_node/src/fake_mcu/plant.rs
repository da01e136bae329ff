//! What the fake microcontroller measures: the [`Plant`] trait and a trivial plant for tests.

use hoppy_description::{Actuator, HoppyParams, Motor};
use std::f64::consts::TAU;

/// One sample of the fake microcontroller's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantReading {
    /// Encoder counts [hip, knee] since the plant's zero (the firmware subtracts its boot
    /// offset).
    pub counts: [i32; 2],
    /// Motor currents [hip, knee], A.
    pub currents_a: [f64; 2],
    /// Contact potentiometer, ADC counts (0..4095).
    pub contact_adc: u16,
    /// Foot switch.
    pub contact_switch: bool,
}

/// The physics behind the fake microcontroller (the simulator's physical mode plugs in here).
pub trait Plant: Send {
    /// Applies `volts` [hip, knee] for `dt_s` seconds and returns the new reading.
    fn step(&mut self, volts: [f64; 2], dt_s: f64) -> PlantReading;

    /// What the plant knows and the sensors do not (e.g. the boom's true speed), as JSON: for
    /// tests and the `plant` command of `hoppy fake-mcu`. Default: nothing (`null`).
    fn truth(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}

/// Two independent geared DC motors (the spec's motor model) driving a small inertia each
/// with a weak centering spring, quantised encoders, and a foot that touches down on a fixed
/// cycle. Enough to test the driver; not a robot.
#[derive(Debug, Clone)]
pub struct TrivialPlant {
    motors: [Motor; 2],
    counts_per_rev: [f64; 2],
    /// Joint angles [hip, knee] relative to the encoder zero, rad.
    pub q: [f64; 2],
    /// Joint speeds, rad/s.
    pub dq: [f64; 2],
    /// Link inertia added to the reflected rotor inertia, kg m^2.
    pub link_inertia: f64,
    /// Centering spring, N m/rad.
    pub spring: f64,
    /// Contact cycle period, s (0 disables contact).
    pub contact_period_s: f64,
    /// Stance part of the cycle, s.
    pub stance_s: f64,
    t_s: f64,
}

impl Default for TrivialPlant {
    fn default() -> Self {
        let p = HoppyParams::default();
        let hip = p.encoder(Actuator::Hip);
        let knee = p.encoder(Actuator::Knee);
        Self {
            motors: [p.motor(Actuator::Hip), p.motor(Actuator::Knee)],
            counts_per_rev: [hip.counts_per_joint_rev, knee.counts_per_joint_rev],
            q: [0.0; 2],
            dq: [0.0; 2],
            link_inertia: 0.002,
            spring: 0.5,
            contact_period_s: 0.6,
            stance_s: 0.25,
            t_s: 0.0,
        }
    }
}

impl Plant for TrivialPlant {
    fn step(&mut self, volts: [f64; 2], dt_s: f64) -> PlantReading {
        let mut currents = [0.0; 2];
        // Semi-implicit Euler in 10 sub-steps (stiff back-EMF damping at 1 kHz).
        let n = 10;
        let h = dt_s / f64::from(n);
        for _ in 0..n {
            for (j, m) in self.motors.iter().enumerate() {
                let inertia = m.reflected_inertia() + self.link_inertia;
                let tau = m.torque(volts[j], self.dq[j]) - self.spring * self.q[j];
                self.dq[j] += h * tau / inertia;
                self.q[j] += h * self.dq[j];
            }
        }
        for (j, c) in currents.iter_mut().enumerate() {
            *c = self.motors[j].current(volts[j], self.dq[j]);
        }
        self.t_s += dt_s;
        let stance =
            self.contact_period_s > 0.0 && (self.t_s % self.contact_period_s) < self.stance_s;
        let counts = [0, 1].map(|j| (self.q[j] / TAU * self.counts_per_rev[j]).floor() as i32);
        PlantReading {
            counts,
            currents_a: currents,
            contact_adc: if stance { 3000 } else { 400 },
            contact_switch: stance,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positive_volts_turn_the_joint_positive_and_draw_current() {
        let mut p = TrivialPlant::default();
        let mut r = PlantReading::default();
        for _ in 0..200 {
            r = p.step([6.0, -6.0], 1e-3);
        }
        assert!(p.q[0] > 0.0 && p.q[1] < 0.0);
        assert!(r.counts[0] > 0 && r.counts[1] < 0);
        assert!(r.currents_a[0] > 0.0 && r.currents_a[1] < 0.0);
    }

    #[test]
    fn contact_follows_the_cycle() {
        let mut p = TrivialPlant::default();
        let stance: Vec<bool> = (0..600)
            .map(|_| p.step([0.0; 2], 1e-3).contact_switch)
            .collect();
        let n = stance.iter().filter(|&&s| s).count();
        assert!((249..=251).contains(&n), "{n}");
    }
}
