//! The engine's memo of its last evaluation of the dynamics (see [`Memo`]).

use hoppy_description::StepTerms;
use nalgebra::Vector3;

use crate::plant::{Command, Evaluation};
use crate::state::{Phase, StateVector};

/// The last evaluation of the dynamics at the end of an accepted step, with everything it
/// depends on. The same inputs again (the closed loop's sensor reading at the period's start)
/// return it; the same state under another command (the next period's first stage) reuses its
/// rigid-body terms. Either way the result is the same bits as evaluating afresh: only inputs
/// that are bit-identical match.
#[derive(Debug, Clone, Copy)]
pub(super) struct Memo {
    pub(super) y: StateVector,
    pub(super) foothold: Option<Vector3<f64>>,
    pub(super) terms: StepTerms,
    pub(super) cmd: Command,
    pub(super) ext: Vector3<f64>,
    pub(super) eval: Evaluation,
}

/// Equality of bit patterns: tells -0.0 from 0.0 (a result may depend on the sign of zero).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The same variant with bit-identical values.
fn same_command(a: &Command, b: &Command) -> bool {
    match (a, b) {
        (Command::Torque(x), Command::Torque(y)) | (Command::Voltage(x), Command::Voltage(y)) => {
            same_bits(x, y)
        }
        _ => false,
    }
}

/// Both in flight, or bit-identical footholds.
fn same_foothold(a: &Option<Vector3<f64>>, b: &Option<Vector3<f64>>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => same_bits(x.as_slice(), y.as_slice()),
        _ => false,
    }
}

/// What a [`Memo`] offers for a new evaluation.
pub(super) enum Reuse {
    /// The inputs are all the same: the evaluation itself.
    Evaluation(Evaluation),
    /// Same state and foothold, another command or external force: the rigid-body terms.
    Terms(StepTerms),
    /// A different state.
    Nothing,
}

impl Memo {
    /// The rigid-body terms, if `y` and the foothold are the memo's (bit for bit).
    pub(super) fn terms_for(&self, y: &StateVector, phase: &Phase) -> Option<StepTerms> {
        (same_bits(self.y.as_slice(), y.as_slice())
            && same_foothold(&self.foothold, &phase.foothold()))
        .then_some(self.terms)
    }

    /// What can be reused for an evaluation at `y` in `phase` under `cmd` and `ext`.
    pub(super) fn lookup(
        &self,
        y: &StateVector,
        phase: &Phase,
        cmd: &Command,
        ext: &Vector3<f64>,
    ) -> Reuse {
        match self.terms_for(y, phase) {
            None => Reuse::Nothing,
            Some(_)
                if same_command(&self.cmd, cmd)
                    && same_bits(self.ext.as_slice(), ext.as_slice()) =>
            {
                Reuse::Evaluation(self.eval)
            }
            Some(terms) => Reuse::Terms(terms),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_bit_identical_inputs_match() {
        assert!(same_bits(&[1.0, -2.5], &[1.0, -2.5]));
        assert!(!same_bits(&[0.0], &[-0.0]));
        assert!(!same_bits(&[f64::NAN], &[1.0]));
        assert!(!same_command(
            &Command::Torque([1.0, 2.0]),
            &Command::Voltage([1.0, 2.0])
        ));
        assert!(same_command(
            &Command::Voltage([1.0, 2.0]),
            &Command::Voltage([1.0, 2.0])
        ));
        assert!(!same_foothold(&None, &Some(Vector3::zeros())));
    }

    #[test]
    fn engine_evaluate_equals_a_fresh_evaluation_in_flight_and_stance() {
        use crate::{Engine, Scenario, SimParams};
        let model = std::sync::Arc::new(hoppy_description::HoppyModel::packaged().expect("model"));
        let mut engine =
            Engine::new(model, SimParams::default(), Scenario::default()).expect("engine");
        let mut state = engine.initial_state();
        let held = Command::Voltage([1.5, -2.0]);
        let other = Command::Voltage([-3.0, 4.0]);
        let mut seen_stance = false;
        for _ in 0..400 {
            engine
                .step_period(&mut state, held, 1e-3, &mut ())
                .expect("step");
            seen_stance |= state.phase.in_contact();
            let ext = Vector3::zeros();
            for cmd in [held, other] {
                let fresh = engine.plant().evaluate(&state.y, &state.phase, &cmd, &ext);
                let reused = engine.evaluate(&state.y, &state.phase, &cmd, &ext);
                assert!(
                    same_bits(fresh.dy.as_slice(), reused.dy.as_slice()),
                    "t = {}",
                    state.t
                );
                assert_eq!(fresh.grf, reused.grf);
                assert_eq!(fresh.liftoff_force, reused.liftoff_force);
            }
        }
        assert!(seen_stance, "the drop should reach the ground within 0.4 s");
    }
}
