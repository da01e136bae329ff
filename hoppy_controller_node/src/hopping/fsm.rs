//! The contact finite-state machine: flight and stance from the foot switch and the stance
//! timer, with the guards that keep bounces and a foot resting on the ground from confusing
//! it.
//!
//! - Flight -> stance (touchdown): the switch closes, it has been seen open since the last
//!   liftoff (armed) and at least `min_flight_time` has passed since that liftoff; or the
//!   switch has stayed closed for `rearm_time` (re-arm: the leg rests on the ground).
//! - Stance -> flight (liftoff): the stance profile has run for `stance_time` (timer), or the
//!   switch opens at least `min_stance_time` after touchdown (sensed liftoff), or the leg has
//!   reached `max_leg_length` at least `min_stance_time` after touchdown (extension: pushing
//!   a straight leg further only props the robot up).

use serde::{Deserialize, Serialize};

use super::params::{seconds_to_ns, HoppingParams};

/// Contact phase as the controller sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlPhase {
    /// Not started, or stopped: zero volts.
    Idle,
    /// Foot in the air.
    Flight,
    /// Foot on the ground.
    Stance,
}

/// Why a stance ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LiftoffCause {
    /// The contact switch opened.
    Sensor,
    /// The stance profile ran its full duration.
    Timer,
    /// The leg reached its largest allowed length.
    Extension,
}

/// A phase change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "transition", rename_all = "snake_case")]
pub enum Transition {
    /// A stance begins.
    Touchdown {
        /// True when it began by re-arm (persistent contact), not by a fresh closing of the
        /// switch.
        rearm: bool,
    },
    /// A stance ended.
    Liftoff {
        /// Why.
        cause: LiftoffCause,
    },
}

/// The state machine. Plain data: it can be saved and restored for replay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactFsm {
    phase: ControlPhase,
    t_touchdown_ns: u64,
    t_liftoff_ns: Option<u64>,
    armed: bool,
    contact_since_ns: Option<u64>,
}

impl Default for ContactFsm {
    fn default() -> Self {
        Self::new()
    }
}

impl ContactFsm {
    /// An idle machine.
    pub fn new() -> Self {
        Self {
            phase: ControlPhase::Idle,
            t_touchdown_ns: 0,
            t_liftoff_ns: None,
            armed: true,
            contact_since_ns: None,
        }
    }

    /// The phase.
    pub fn phase(&self) -> ControlPhase {
        self.phase
    }

    /// Time of the touchdown that began the current (or last) stance (ns).
    pub fn t_touchdown_ns(&self) -> u64 {
        self.t_touchdown_ns
    }

    /// Time of the last liftoff (ns), if any.
    pub fn t_liftoff_ns(&self) -> Option<u64> {
        self.t_liftoff_ns
    }

    /// Starts in flight, armed (a first sample in contact is a touchdown).
    pub fn start(&mut self) {
        *self = Self {
            phase: ControlPhase::Flight,
            ..Self::new()
        };
    }

    /// Back to idle.
    pub fn stop(&mut self) {
        self.phase = ControlPhase::Idle;
    }

    /// Time in stance at `t_ns` (s); 0 outside stance.
    pub fn stance_elapsed(&self, t_ns: u64) -> f64 {
        match self.phase {
            ControlPhase::Stance => t_ns.saturating_sub(self.t_touchdown_ns) as f64 * 1e-9,
            _ => 0.0,
        }
    }

    /// Feeds one sample: the contact switch at `t_ns`, and whether the leg is at its largest
    /// allowed length. Returns the transition it causes.
    ///
    /// ```
    /// use hoppy_controller_node::hopping::{ContactFsm, ControlPhase, HoppingParams, Transition};
    /// let p = HoppingParams::default();
    /// let mut fsm = ContactFsm::new();
    /// fsm.start();
    /// assert_eq!(fsm.update(0, false, false, &p), None);
    /// assert_eq!(
    ///     fsm.update(1_000_000, true, false, &p),
    ///     Some(Transition::Touchdown { rearm: false })
    /// );
    /// assert_eq!(fsm.phase(), ControlPhase::Stance);
    /// ```
    pub fn update(
        &mut self,
        t_ns: u64,
        contact: bool,
        leg_extended: bool,
        p: &HoppingParams,
    ) -> Option<Transition> {
        match self.phase {
            ControlPhase::Idle => None,
            ControlPhase::Flight => {
                if !contact {
                    self.armed = true;
                    self.contact_since_ns = None;
                    return None;
                }
                let since = *self.contact_since_ns.get_or_insert(t_ns);
                let flight_ok = self
                    .t_liftoff_ns
                    .is_none_or(|lo| t_ns.saturating_sub(lo) >= seconds_to_ns(p.min_flight_time));
                let rearm = t_ns.saturating_sub(since) >= seconds_to_ns(p.rearm_time);
                if (self.armed && flight_ok) || rearm {
                    let by_rearm = !(self.armed && flight_ok);
                    self.phase = ControlPhase::Stance;
                    self.t_touchdown_ns = t_ns;
                    self.armed = false;
                    self.contact_since_ns = None;
                    Some(Transition::Touchdown { rearm: by_rearm })
                } else {
                    None
                }
            }
            ControlPhase::Stance => {
                let elapsed = t_ns.saturating_sub(self.t_touchdown_ns);
                let guard = elapsed >= seconds_to_ns(p.min_stance_time);
                let cause = if elapsed >= p.stance_time_ns() {
                    LiftoffCause::Timer
                } else if !contact && guard {
                    LiftoffCause::Sensor
                } else if leg_extended && guard {
                    LiftoffCause::Extension
                } else {
                    return None;
                };
                self.phase = ControlPhase::Flight;
                self.t_liftoff_ns = Some(t_ns);
                self.armed = !contact;
                self.contact_since_ns = contact.then_some(t_ns);
                Some(Transition::Liftoff { cause })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn params() -> HoppingParams {
        HoppingParams {
            stance_time: 0.15,
            min_stance_time: 0.03,
            min_flight_time: 0.02,
            rearm_time: 0.1,
            ..HoppingParams::default()
        }
    }

    /// Feeds `contact(t_ms)` from `from` to `to` ms (1 ms steps) and returns the transitions
    /// with their times (ms).
    fn run(
        fsm: &mut ContactFsm,
        p: &HoppingParams,
        from: u64,
        to: u64,
        contact: impl Fn(u64) -> bool,
    ) -> Vec<(u64, Transition)> {
        (from..to)
            .filter_map(|k| fsm.update(k * MS, contact(k), false, p).map(|t| (k, t)))
            .collect()
    }

    fn started() -> ContactFsm {
        let mut f = ContactFsm::new();
        f.start();
        f
    }

    #[test]
    fn idle_ignores_everything() {
        let mut f = ContactFsm::new();
        assert!(run(&mut f, &params(), 0, 500, |_| true).is_empty());
        assert_eq!(f.phase(), ControlPhase::Idle);
    }

    #[test]
    fn touchdown_then_sensed_liftoff() {
        let p = params();
        let mut f = started();
        let tr = run(&mut f, &p, 0, 300, |k| (50..130).contains(&k));
        assert_eq!(
            tr,
            vec![
                (50, Transition::Touchdown { rearm: false }),
                (
                    130,
                    Transition::Liftoff {
                        cause: LiftoffCause::Sensor
                    }
                ),
            ]
        );
        assert_eq!(f.t_touchdown_ns(), 50 * MS);
        assert_eq!(f.t_liftoff_ns(), Some(130 * MS));
        assert_eq!(f.phase(), ControlPhase::Flight);
    }

    #[test]
    fn timer_ends_a_stance_that_does_not_lift() {
        let p = params();
        let mut f = started();
        // Contact from 50 ms on, never released: timer at 50 + 150, then re-arm 100 ms after
        // the timer's liftoff.
        let tr = run(&mut f, &p, 0, 320, |k| k >= 50);
        assert_eq!(
            tr,
            vec![
                (50, Transition::Touchdown { rearm: false }),
                (
                    200,
                    Transition::Liftoff {
                        cause: LiftoffCause::Timer
                    }
                ),
                (300, Transition::Touchdown { rearm: true }),
            ]
        );
    }

    #[test]
    fn bounce_right_after_touchdown_is_ignored() {
        let p = params();
        let mut f = started();
        // Switch opens 5 ms after touchdown for 3 ms (< min_stance_time), then stays closed
        // until 120 ms.
        let tr = run(&mut f, &p, 0, 200, |k| {
            (50..120).contains(&k) && !(55..58).contains(&k)
        });
        assert_eq!(tr.len(), 2, "{tr:?}");
        assert_eq!(tr[1].0, 120);
    }

    #[test]
    fn touchdown_within_min_flight_time_waits() {
        let p = params();
        let mut f = started();
        // Stance 50..120 (sensed liftoff at 120), the foot grazes the ground at 130..: the new
        // touchdown is delayed until 120 + 20 ms.
        let tr = run(&mut f, &p, 0, 200, |k| (50..120).contains(&k) || k >= 130);
        assert_eq!(
            tr.last().copied(),
            Some((140, Transition::Touchdown { rearm: false }))
        );
        // A graze that ends before the guard does not start a stance at all.
        let mut f = started();
        let tr = run(&mut f, &p, 0, 200, |k| {
            (50..120).contains(&k) || (125..135).contains(&k)
        });
        assert_eq!(tr.len(), 2, "{tr:?}");
    }

    #[test]
    fn rearm_requires_persistent_contact() {
        let p = params();
        let mut f = started();
        // Timer liftoff at 200 with the foot down; contact lost briefly at 250 (that arms it),
        // then closed again at 260: a normal touchdown, not a re-arm.
        let tr = run(&mut f, &p, 0, 300, |k| k >= 50 && k != 250);
        assert_eq!(
            tr.last().copied(),
            Some((251, Transition::Touchdown { rearm: false }))
        );
    }

    #[test]
    fn full_extension_ends_the_stance_after_the_guard() {
        let p = params();
        let mut f = started();
        assert_eq!(
            f.update(0, true, false, &p),
            Some(Transition::Touchdown { rearm: false })
        );
        // Extended 10 ms in: inside the guard, ignored.
        assert_eq!(f.update(10 * MS, true, true, &p), None);
        assert_eq!(
            f.update(40 * MS, true, true, &p),
            Some(Transition::Liftoff {
                cause: LiftoffCause::Extension
            })
        );
        // In flight the extension flag means nothing; the foot is still down, so not armed:
        // only the re-arm starts the next stance.
        assert_eq!(f.update(41 * MS, true, true, &p), None);
        assert_eq!(
            f.update(140 * MS, true, false, &p),
            Some(Transition::Touchdown { rearm: true })
        );
    }

    #[test]
    fn stance_elapsed_counts_from_touchdown() {
        let p = params();
        let mut f = started();
        run(&mut f, &p, 0, 80, |k| k >= 50);
        assert!((f.stance_elapsed(80 * MS) - 0.030).abs() < 1e-12);
        f.stop();
        assert_eq!(f.stance_elapsed(80 * MS), 0.0);
        assert_eq!(f.phase(), ControlPhase::Idle);
    }
}
