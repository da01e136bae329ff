//! Where inside a step the right-hand side has a kink, from the stage evaluations.
//!
//! A clamp that engages or releases (a motor reaching its torque or voltage limit) makes the
//! dynamics continuous but not smooth. An adaptive Runge-Kutta step across such a kink has an
//! error of low order, so the usual rule (shrink by `err^(-1/5)`) rejects it again and again,
//! a little smaller each time. The stages of the rejected attempt already say where the kink
//! is: some clamp margin changes sign between two of them. Stepping onto that point gives one
//! smooth step before the kink and one after.

/// The clamp margins of the latest attempt's stages, with the step's start.
///
/// `M` margins per evaluation: continuous functions of time along the solution, positive or
/// negative, whose sign changes are the kinks (the caller's definition).
#[derive(Debug, Clone)]
pub struct KinkLog<const M: usize> {
    start: (f64, [f64; M]),
    // The latest stages in call order, which for Dormand-Prince is time order.
    stages: [(f64, [f64; M]); STAGES],
    len: usize,
}

const STAGES: usize = super::Dopri5::EVALS_PER_ATTEMPT;

impl<const M: usize> KinkLog<M> {
    /// A log for a step starting at `t0` with margins `margins` there.
    pub fn new(t0: f64, margins: [f64; M]) -> Self {
        Self {
            start: (t0, margins),
            stages: [(t0, margins); STAGES],
            len: 0,
        }
    }

    /// Records one stage evaluation.
    pub fn record(&mut self, t: f64, margins: [f64; M]) {
        self.stages[self.len % STAGES] = (t, margins);
        self.len += 1;
    }

    /// The estimated time of the first kink after the start, from the latest attempt: the
    /// first pair of evaluations (start, then stages by time) between which a margin changes
    /// sign, and there the zero of the line through the two values. `None` if no margin
    /// changes sign, or the log has fewer than one attempt's stages.
    pub fn first_kink(&self) -> Option<f64> {
        if self.len < STAGES {
            return None;
        }
        let mut prev = self.start;
        for k in 0..STAGES {
            let next = self.stages[(self.len + k) % STAGES];
            if next.0 > prev.0 {
                let mut first: Option<f64> = None;
                for (a, b) in prev.1.iter().zip(next.1.iter()) {
                    if (*a > 0.0) != (*b > 0.0) && a.is_finite() && b.is_finite() {
                        let tk = prev.0 + (next.0 - prev.0) * (a / (a - b));
                        first = Some(first.map_or(tk, |f| f.min(tk)));
                    }
                }
                if first.is_some() {
                    return first;
                }
            }
            prev = next;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attempt(log: &mut KinkLog<2>, t0: f64, h: f64, margin: impl Fn(f64) -> [f64; 2]) {
        for c in [0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0] {
            let t = t0 + c * h;
            log.record(t, margin(t));
        }
    }

    #[test]
    fn finds_a_linear_crossing_exactly() {
        let margin = |t: f64| [1.0, 0.35 - t];
        let mut log = KinkLog::new(0.0, margin(0.0));
        attempt(&mut log, 0.0, 1.0, margin);
        let tk = log.first_kink().expect("kink");
        assert!((tk - 0.35).abs() < 1e-12, "{tk}");
    }

    #[test]
    fn the_earliest_of_two_crossings_wins() {
        // One margin crosses at 0.9, the other at 0.5 and again at 0.85.
        let margin = |t: f64| [0.9 - t, (t - 0.5) * (t - 0.85)];
        let mut log = KinkLog::new(0.0, margin(0.0));
        attempt(&mut log, 0.0, 1.0, margin);
        let tk = log.first_kink().expect("kink");
        assert!(tk > 0.3 && tk < 0.8, "{tk}");
    }

    #[test]
    fn only_the_latest_attempt_counts() {
        let mut log = KinkLog::new(0.0, [1.0, 1.0]);
        // A long attempt that crossed at 0.6, then a shorter one that did not.
        attempt(&mut log, 0.0, 1.0, |t| [0.6 - t, 1.0]);
        attempt(&mut log, 0.0, 0.5, |t| [0.6 - t, 1.0]);
        assert_eq!(log.first_kink(), None);
        assert_eq!(KinkLog::new(0.0, [1.0]).first_kink(), None);
    }

    #[test]
    fn no_sign_change_no_kink() {
        let margin = |t: f64| [1.0 + t, 2.0 - t];
        let mut log = KinkLog::new(0.0, margin(0.0));
        attempt(&mut log, 0.0, 1.0, margin);
        assert_eq!(log.first_kink(), None);
        let nan = |_: f64| [f64::NAN, 1.0];
        let mut log = KinkLog::new(0.0, [1.0, 1.0]);
        attempt(&mut log, 0.0, 1.0, nan);
        assert_eq!(log.first_kink(), None);
    }
}
