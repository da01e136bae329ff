//! Foot contact from the analog potentiometer (hysteresis + debouncing) or the switch bit.

use super::params::{ms_to_ns, ContactParams, ContactSource};
use serde::Serialize;

/// A contact transition on this sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ContactEvent {
    /// No change.
    None,
    /// First sample in contact.
    Touchdown,
    /// First sample out of contact.
    Liftoff,
}

/// Debounced contact state machine, one update per sensor sample.
#[derive(Debug, Clone)]
pub struct ContactDetector {
    params: ContactParams,
    in_contact: bool,
    candidate_since_ns: Option<u64>,
    hop_index: u32,
}

impl ContactDetector {
    /// Starts out of contact.
    pub fn new(params: ContactParams) -> Self {
        Self {
            params,
            in_contact: false,
            candidate_since_ns: None,
            hop_index: 0,
        }
    }

    /// Feeds one sample taken at `t_ns` (microcontroller time); returns the transition.
    ///
    /// # Examples
    /// ```
    /// # use hoppy_driver_node::core::{ContactDetector, ContactEvent, ContactParams};
    /// let mut c = ContactDetector::new(ContactParams { debounce_ms: 0.0, ..Default::default() });
    /// assert_eq!(c.update(2500, false, 0), ContactEvent::Touchdown);
    /// assert_eq!(c.update(1900, false, 1_000_000), ContactEvent::None); // hysteresis band
    /// assert!(c.in_contact());
    /// assert_eq!(c.update(1700, false, 2_000_000), ContactEvent::Liftoff);
    /// ```
    pub fn update(&mut self, adc: u16, switch: bool, t_ns: u64) -> ContactEvent {
        let wanted = match self.params.source {
            ContactSource::Switch => switch,
            ContactSource::Analog => {
                if adc >= self.params.threshold_on {
                    true
                } else if adc <= self.params.threshold_off {
                    false
                } else {
                    self.in_contact
                }
            }
        };
        if wanted == self.in_contact {
            self.candidate_since_ns = None;
            return ContactEvent::None;
        }
        let since = *self.candidate_since_ns.get_or_insert(t_ns);
        if t_ns.saturating_sub(since) < ms_to_ns(self.params.debounce_ms) {
            return ContactEvent::None;
        }
        self.candidate_since_ns = None;
        self.in_contact = wanted;
        if wanted {
            self.hop_index += 1;
            ContactEvent::Touchdown
        } else {
            ContactEvent::Liftoff
        }
    }

    /// The debounced state.
    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// Touchdowns so far.
    pub fn hop_index(&self) -> u32 {
        self.hop_index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn debounce_rejects_short_spikes() {
        let mut c = ContactDetector::new(ContactParams {
            debounce_ms: 2.0,
            ..Default::default()
        });
        // A 1 ms spike above the threshold is ignored.
        assert_eq!(c.update(3000, false, 0), ContactEvent::None);
        assert_eq!(c.update(3000, false, MS), ContactEvent::None);
        assert_eq!(c.update(100, false, 2 * MS), ContactEvent::None);
        assert!(!c.in_contact());
        // A held press is reported once it lasted 2 ms.
        assert_eq!(c.update(3000, false, 10 * MS), ContactEvent::None);
        assert_eq!(c.update(3000, false, 11 * MS), ContactEvent::None);
        assert_eq!(c.update(3000, false, 12 * MS), ContactEvent::Touchdown);
        assert_eq!(c.hop_index(), 1);
        assert_eq!(c.update(3000, false, 13 * MS), ContactEvent::None);
    }

    #[test]
    fn hysteresis_band_keeps_state() {
        let mut c = ContactDetector::new(ContactParams {
            debounce_ms: 0.0,
            ..Default::default()
        });
        for (i, v) in [1900u16, 1999, 1801].iter().enumerate() {
            assert_eq!(c.update(*v, false, i as u64 * MS), ContactEvent::None);
            assert!(!c.in_contact());
        }
        assert_eq!(c.update(2000, false, 5 * MS), ContactEvent::Touchdown);
        for (i, v) in [1999u16, 1801, 1900].iter().enumerate() {
            assert_eq!(c.update(*v, false, (6 + i as u64) * MS), ContactEvent::None);
            assert!(c.in_contact());
        }
        assert_eq!(c.update(1800, false, 10 * MS), ContactEvent::Liftoff);
    }

    #[test]
    fn switch_source_ignores_analog() {
        let mut c = ContactDetector::new(ContactParams {
            source: ContactSource::Switch,
            debounce_ms: 1.0,
            ..Default::default()
        });
        assert_eq!(c.update(4095, false, 0), ContactEvent::None);
        assert_eq!(c.update(0, true, MS), ContactEvent::None);
        assert_eq!(c.update(0, true, 2 * MS), ContactEvent::Touchdown);
        assert_eq!(c.update(4095, false, 3 * MS), ContactEvent::None);
        assert_eq!(c.update(4095, false, 4 * MS), ContactEvent::Liftoff);
    }
}
