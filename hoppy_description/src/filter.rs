//! The filtered derivative `lambda s / (s + lambda)`: a joint-speed estimate from sampled
//! angles, shared by the hardware driver and the controller.

use serde::{Deserialize, Serialize};

use crate::error::DescriptionError;

/// How the continuous filter is turned into a difference equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Discretization {
    /// Bilinear (Tustin), `s = (2/T)(z - 1)/(z + 1)`:
    /// `y_k = ((2 - lambda T) y_{k-1} + 2 lambda (x_k - x_{k-1})) / (2 + lambda T)`.
    /// Stable for every `lambda T > 0`, exact gain at DC, half a sample less lag than
    /// backward Euler. The default.
    Tustin,
    /// Backward Euler, `s = (1 - z^-1)/T`:
    /// `y_k = (y_{k-1} + lambda (x_k - x_{k-1})) / (1 + lambda T)`.
    BackwardEuler,
}

/// Discrete `lambda s / (s + lambda)` with sample period `T`: feed one sample per period with
/// [`FilteredDerivative::update`], get the derivative estimate (input units per second).
///
/// The first sample only initialises the filter (output 0), so a non-zero start angle does
/// not produce a spike. The state is plain data (serializable) for replay.
///
/// # Examples
///
/// ```
/// use hoppy_description::filter::{Discretization, FilteredDerivative};
///
/// let mut f = FilteredDerivative::new(10.0, 0.001, Discretization::Tustin)?;
/// // A ramp of slope 2 rad/s: the estimate converges to 2.
/// let mut y = 0.0;
/// for k in 0..5000 {
///     y = f.update(2.0 * k as f64 * 0.001);
/// }
/// assert!((y - 2.0).abs() < 1e-9);
/// # Ok::<(), hoppy_description::DescriptionError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FilteredDerivative {
    cutoff: f64,
    sample_period: f64,
    discretization: Discretization,
    feedback: f64,
    gain: f64,
    prev_input: f64,
    output: f64,
    initialized: bool,
}

impl FilteredDerivative {
    /// A filter with cutoff `lambda` (rad/s) and sample period `T` (s), both positive.
    pub fn new(
        cutoff: f64,
        sample_period: f64,
        discretization: Discretization,
    ) -> Result<Self, DescriptionError> {
        for (field, value) in [("cutoff", cutoff), ("sample_period", sample_period)] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(DescriptionError::InvalidParam {
                    field: format!("speed_filter.{field}"),
                    value,
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(Self::new_validated(cutoff, sample_period, discretization))
    }

    /// Same as [`FilteredDerivative::new`] for arguments already checked positive.
    pub(crate) fn new_validated(
        cutoff: f64,
        sample_period: f64,
        discretization: Discretization,
    ) -> Self {
        let lt = cutoff * sample_period;
        let (feedback, gain) = match discretization {
            Discretization::Tustin => ((2.0 - lt) / (2.0 + lt), 2.0 * cutoff / (2.0 + lt)),
            Discretization::BackwardEuler => (1.0 / (1.0 + lt), cutoff / (1.0 + lt)),
        };
        Self {
            cutoff,
            sample_period,
            discretization,
            feedback,
            gain,
            prev_input: 0.0,
            output: 0.0,
            initialized: false,
        }
    }

    /// Cutoff lambda, rad/s.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// Sample period T, s.
    pub fn sample_period(&self) -> f64 {
        self.sample_period
    }

    /// The discretisation in use.
    pub fn discretization(&self) -> Discretization {
        self.discretization
    }

    /// Feeds the next sample and returns the new estimate. The first sample after creation or
    /// [`FilteredDerivative::reset`] returns 0.
    pub fn update(&mut self, input: f64) -> f64 {
        if !self.initialized {
            self.prev_input = input;
            self.output = 0.0;
            self.initialized = true;
            return 0.0;
        }
        self.output = self.feedback * self.output + self.gain * (input - self.prev_input);
        self.prev_input = input;
        self.output
    }

    /// The last estimate.
    pub fn value(&self) -> f64 {
        self.output
    }

    /// Forgets the history: the next sample initialises the filter again.
    pub fn reset(&mut self) {
        self.initialized = false;
        self.output = 0.0;
    }

    /// Starts from a known input and derivative (e.g. a simulator's initial state).
    pub fn reset_to(&mut self, input: f64, derivative: f64) {
        self.initialized = true;
        self.prev_input = input;
        self.output = derivative;
    }

    /// Gain and phase (rad) of the discrete filter at angular frequency `omega` (rad/s),
    /// from its transfer function evaluated at `z = exp(i omega T)`.
    pub fn frequency_response(&self, omega: f64) -> (f64, f64) {
        // H(z) = gain (1 - z^-1) / (1 - feedback z^-1)
        let (s, c) = (omega * self.sample_period).sin_cos();
        let (num_re, num_im) = (self.gain * (1.0 - c), self.gain * s);
        let (den_re, den_im) = (1.0 - self.feedback * c, self.feedback * s);
        let mag = (num_re.hypot(num_im)) / den_re.hypot(den_im);
        let phase = num_im.atan2(num_re) - den_im.atan2(den_re);
        (mag, phase)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steady-state gain and phase of the filter for a sine at `omega`, measured by running it
    /// and projecting the last whole periods onto sin/cos.
    fn measured_response(f: &mut FilteredDerivative, omega: f64) -> (f64, f64) {
        let t = f.sample_period();
        let n_settle = (20.0 / f.cutoff() / t) as usize; // 20 time constants
        let period = (std::f64::consts::TAU / omega / t).round() as usize;
        let n_meas = period * 10;
        let omega = std::f64::consts::TAU / (period as f64 * t); // exact whole periods
        let (mut s, mut c) = (0.0, 0.0);
        for k in 0..n_settle + n_meas {
            let tk = k as f64 * t;
            let y = f.update((omega * tk).sin());
            if k >= n_settle {
                s += y * (omega * tk).sin();
                c += y * (omega * tk).cos();
            }
        }
        let (a, b) = (2.0 * s / n_meas as f64, 2.0 * c / n_meas as f64);
        (a.hypot(b), b.atan2(a))
    }

    #[test]
    fn frequency_response_matches_the_transfer_function_and_the_continuous_filter() {
        let lambda = 10.0;
        for disc in [Discretization::Tustin, Discretization::BackwardEuler] {
            for omega in [2.0, 10.0, 50.0, 200.0] {
                let mut f = FilteredDerivative::new(lambda, 0.001, disc).unwrap();
                let (gain, phase) = measured_response(&mut f, omega);
                let (ref_gain, ref_phase) = f.frequency_response(omega);
                // simulation agrees with the discrete transfer function
                assert!(
                    (gain - ref_gain).abs() < 1e-3 * ref_gain,
                    "{disc:?} {omega}"
                );
                assert!((phase - ref_phase).abs() < 2e-3, "{disc:?} {omega}");
                // the discrete filter approximates lambda s / (s + lambda) well below Nyquist
                let cont_gain = lambda * omega / omega.hypot(lambda);
                let cont_phase = lambda.atan2(omega);
                let (g, p) = f.frequency_response(omega);
                // Tustin: relative error from frequency warping, (omega T)^2 / 12 at most;
                // backward Euler: an extra half-sample lag, omega T / 2 rad.
                let (gain_tol, phase_tol) = match disc {
                    Discretization::Tustin => (1e-3 * cont_gain, 5e-3 * cont_phase),
                    Discretization::BackwardEuler => (0.15 * cont_gain, 0.6 * omega * 0.001),
                };
                assert!(
                    (g - cont_gain).abs() < gain_tol,
                    "{disc:?} {omega}: {g} {cont_gain}"
                );
                assert!(
                    (p - cont_phase).abs() < phase_tol,
                    "{disc:?} {omega}: {p} {cont_phase}"
                );
            }
        }
        // Tustin is the closer one in phase at the cutoff.
        let tu = FilteredDerivative::new(lambda, 0.001, Discretization::Tustin).unwrap();
        let be = FilteredDerivative::new(lambda, 0.001, Discretization::BackwardEuler).unwrap();
        let want = lambda.atan2(lambda);
        assert!(
            (tu.frequency_response(lambda).1 - want).abs()
                < (be.frequency_response(lambda).1 - want).abs()
        );
    }

    #[test]
    fn first_sample_initialises_and_constants_give_zero() {
        let mut f = FilteredDerivative::new(10.0, 0.001, Discretization::Tustin).unwrap();
        assert_eq!(f.update(1.5), 0.0);
        for _ in 0..100 {
            assert_eq!(f.update(1.5), 0.0);
        }
        f.reset_to(0.0, 3.0);
        assert_eq!(f.value(), 3.0);
        f.reset();
        assert_eq!(f.update(-7.0), 0.0);
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        for (l, t) in [
            (0.0, 0.001),
            (10.0, 0.0),
            (f64::NAN, 0.001),
            (10.0, f64::INFINITY),
        ] {
            assert!(FilteredDerivative::new(l, t, Discretization::Tustin).is_err());
        }
    }
}
