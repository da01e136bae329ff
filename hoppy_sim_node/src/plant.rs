//! The continuous dynamics of each phase: actuators, spring, friction, flight and stance
//! (spec sections 2-4), evaluated for one state and one command.

use hoppy_description::{Actuator, HoppyModel, Motor, StepTerms};
use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::chol4::Chol4;
use crate::params::{FidelityMode, SimParams};
use crate::state::{Phase, StateVector};

/// A motor command for the two actuated joints (hip, knee).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Command {
    /// Joint torques after the gearbox (N m). In physical mode they are turned into volts by
    /// the stall voltage map `V = Rw / (kT N) tau` (no back-EMF compensation).
    Torque([f64; 2]),
    /// Motor voltages (V). In reference mode they are turned into the torque command
    /// `tau = kT N V / Rw` (back-EMF is the separate damping term there).
    Voltage([f64; 2]),
}

impl Command {
    /// Zero volts: what the robot does when commands stop.
    pub const ZERO: Command = Command::Voltage([0.0; 2]);

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        match self {
            Command::Torque(v) | Command::Voltage(v) => v.iter().all(|x| x.is_finite()),
        }
    }
}

/// What the actuators do for a command at the current joint speeds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActuatorOutput {
    /// Torque the actuator model applies at each joint (N m), before back-EMF damping in
    /// reference mode, including it in physical mode.
    pub torque: [f64; 2],
    /// The torque before saturation (reference mode; equals `torque` in physical mode).
    pub torque_unsaturated: [f64; 2],
    /// Motor voltage (V).
    pub volts: [f64; 2],
    /// Motor current (A).
    pub current: [f64; 2],
    /// Margins of the actuator clamps per joint (reference mode: the torque polygon's two,
    /// then 1; physical mode: voltage then current limit, both sides): the output is smooth
    /// in the state while none changes sign, so a sign change between two stage evaluations
    /// locates a kink for the integrator's step-size choice.
    #[serde(skip)]
    pub clamp_margins: [[f64; 4]; 2],
}

/// The clamp margins of both actuators, hip then knee (see
/// [`ActuatorOutput::clamp_margins`]).
pub type ClampMargins = [f64; 8];

impl ActuatorOutput {
    /// [`Self::clamp_margins`] as one array, hip then knee.
    pub fn margins(&self) -> ClampMargins {
        let [h, k] = self.clamp_margins;
        [h[0], h[1], h[2], h[3], k[0], k[1], k[2], k[3]]
    }
}

/// One evaluation of the dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// Time derivative of the integrated vector.
    pub dy: StateVector,
    /// Contact constraint force in the contact frame (y, z) in stance (N).
    pub grf: Option<Vector2<f64>>,
    /// Actuator output.
    pub actuators: ActuatorOutput,
    /// Toe position (world, m).
    pub toe: Vector3<f64>,
    /// Contact constraint Jacobian `Jhc` (2x4) in stance (as
    /// [`HoppyModel::contact_jacobian`], same bits).
    pub contact_jacobian: Option<Matrix2x4<f64>>,
    /// The normal force that decides liftoff (N), in stance: with the unsaturated command in
    /// reference mode (as the original's event function; a negative applied force also counts
    /// as liftoff there), the applied one in physical mode.
    pub liftoff_force: Option<f64>,
}

/// The dynamics of HOPPY for one mode: borrows the model, keeps nothing else.
#[derive(Debug, Clone, Copy)]
pub struct Plant<'a> {
    /// The robot model.
    pub model: &'a HoppyModel,
    /// Engine settings.
    pub params: &'a SimParams,
}

impl<'a> Plant<'a> {
    /// A plant over a model and settings.
    pub fn new(model: &'a HoppyModel, params: &'a SimParams) -> Self {
        Self { model, params }
    }

    /// Actuator torques, voltages and currents for `cmd` at joint speeds `w` (hip, knee).
    pub fn actuate(&self, cmd: &Command, w: [f64; 2]) -> ActuatorOutput {
        let mut out = ActuatorOutput::default();
        for (j, actuator) in Actuator::ALL.into_iter().enumerate() {
            let m = self.model.motor(actuator);
            match self.params.mode {
                FidelityMode::Reference => {
                    let raw = match cmd {
                        Command::Torque(t) => t[j],
                        Command::Voltage(v) => stall_torque(m, v[j]),
                    };
                    let (tau, [upper, lower]) = m.clamp_torque_with_margins(raw, w[j]);
                    out.clamp_margins[j] = [upper, lower, 1.0, 1.0];
                    out.torque_unsaturated[j] = raw;
                    out.torque[j] = tau;
                    // The electrical side implied by the reference model: the net motor torque
                    // is tau - B w, the voltage the one that gives tau at stall.
                    out.volts[j] = stall_voltage(m, tau);
                    out.current[j] = (tau - m.back_emf_damping() * w[j]) / torque_per_amp(m);
                }
                FidelityMode::Physical => {
                    let v = match cmd {
                        Command::Torque(t) => stall_voltage(m, t[j]),
                        Command::Voltage(v) => v[j],
                    };
                    let (i, margins) = m.current_with_margins(v, w[j]);
                    out.clamp_margins[j] = margins;
                    let v = v.clamp(-m.max_voltage, m.max_voltage);
                    out.volts[j] = v;
                    out.current[j] = i;
                    out.torque[j] = torque_per_amp(m) * i;
                    out.torque_unsaturated[j] = out.torque[j];
                }
            }
        }
        out
    }

    /// Friction torque at hip and knee (physical mode only), opposing motion.
    fn friction(&self, w: [f64; 2]) -> [f64; 2] {
        let f = &self.params.friction;
        if self.params.mode != FidelityMode::Physical || f.is_off() {
            return [0.0; 2];
        }
        [0, 1].map(|j| -(f.coulomb[j] * (w[j] / f.smoothing).tanh() + f.viscous[j] * w[j]))
    }

    /// The ground's force on the hip housing (physical mode, world frame, N): zero unless the
    /// housing is pressed into the floor (see [`crate::params::BodyContact`]).
    fn body_contact(&self, q: &Vector4<f64>, dq: &Vector4<f64>) -> Vector3<f64> {
        let bc = &self.params.body_contact;
        let clearance = match self.model.hip_clearance() {
            Some(c) if self.params.mode == FidelityMode::Physical && bc.stiffness > 0.0 => c,
            _ => return Vector3::zeros(),
        };
        let (z, vz) = self.model.hip_height_and_rate(q, dq);
        // The flat floor the toe lands on (scenario obstacles are not looked at).
        let depth = clearance - (z - self.model.params().contact.ground_height);
        if depth <= 0.0 {
            return Vector3::zeros();
        }
        let normal = (bc.stiffness * depth - bc.damping * vz).max(0.0);
        let v = self.model.hip_jacobian(q) * dq;
        let slide = (v.x * v.x + v.y * v.y + bc.smoothing * bc.smoothing).sqrt();
        let k = -bc.friction * normal / slide;
        Vector3::new(k * v.x, k * v.y, normal)
    }

    /// Back-EMF damping (reference mode only: in physical mode it is in the motor torque).
    fn back_emf(&self) -> [f64; 2] {
        match self.params.mode {
            FidelityMode::Reference => {
                Actuator::ALL.map(|a| self.model.motor(a).back_emf_damping())
            }
            FidelityMode::Physical => [0.0; 2],
        }
    }

    /// Generalized forces other than the contact: actuators, spring, back-EMF, friction and
    /// the external force on the hip; with the power of each for the energy accumulators.
    fn generalized_forces(
        &self,
        q: &Vector4<f64>,
        dq: &Vector4<f64>,
        act: &ActuatorOutput,
        ext: &Vector3<f64>,
    ) -> (Vector4<f64>, [f64; 6]) {
        let w = [dq[2], dq[3]];
        let b = self.back_emf();
        let fr = self.friction(w);
        let spring = self.model.spring_torque(q);
        let mut tau = spring;
        tau[2] += act.torque[0] - b[0] * w[0] + fr[0];
        tau[3] += act.torque[1] - b[1] * w[1] + fr[1];
        // Kicks and the body's ground contact: forces on the hip, counted as external work.
        let ext = ext + self.body_contact(q, dq);
        let mut kick_power = 0.0;
        if ext.iter().any(|f| *f != 0.0) {
            let jh = self.model.hip_jacobian(q);
            tau += jh.transpose() * ext;
            kick_power = ext.dot(&(jh * dq));
        }
        let power = [
            act.torque[0] * w[0] + act.torque[1] * w[1],
            b[0] * w[0] * w[0] + b[1] * w[1] * w[1],
            spring.dot(dq),
            -(fr[0] * w[0] + fr[1] * w[1]),
            act.volts[0] * act.current[0] + act.volts[1] * act.current[1],
            kick_power,
        ];
        (tau, power)
    }

    /// Mass matrix of the dynamics (rigid body plus reflected rotor inertia).
    fn inertia(&self, q: &Vector4<f64>) -> Matrix4<f64> {
        self.model.mass_matrix(q) + self.model.rotor_inertia()
    }

    /// The dynamics at `(t, y)` in `phase` under `cmd`, with an external hip force `ext`.
    pub fn evaluate(
        &self,
        y: &StateVector,
        phase: &Phase,
        cmd: &Command,
        ext: &Vector3<f64>,
    ) -> Evaluation {
        self.evaluate_with(&self.terms(y, phase), y, phase, cmd, ext)
    }

    /// The rigid-body terms of the dynamics at `y` in `phase` (they depend on neither the
    /// command nor the external force): the expensive part of [`Self::evaluate`].
    pub fn terms(&self, y: &StateVector, phase: &Phase) -> StepTerms {
        let q: Vector4<f64> = y.fixed_rows::<4>(0).into_owned();
        let dq: Vector4<f64> = y.fixed_rows::<4>(4).into_owned();
        self.model.step_terms(&q, &dq, phase.foothold().as_ref())
    }

    /// [`Self::evaluate`] with the rigid-body terms already known (from [`Self::terms`] at the
    /// same `y` and `phase`; the result is then the same bits).
    pub fn evaluate_with(
        &self,
        terms: &StepTerms,
        y: &StateVector,
        phase: &Phase,
        cmd: &Command,
        ext: &Vector3<f64>,
    ) -> Evaluation {
        let q: Vector4<f64> = y.fixed_rows::<4>(0).into_owned();
        let dq: Vector4<f64> = y.fixed_rows::<4>(4).into_owned();
        debug_assert_eq!(terms.contact.is_some(), phase.in_contact());
        let act = self.actuate(cmd, [dq[2], dq[3]]);
        let (tau, power) = self.generalized_forces(&q, &dq, &act, ext);
        let rhs = tau - terms.bias;
        let a = terms.mass_matrix + self.model.rotor_inertia();
        let (ddq, grf, liftoff_force) = match terms.contact {
            None => (solve_spd(&a, &rhs), None, None),
            Some(c) => {
                let solver = ConstrainedSolver::new(&a, &c.jacobian);
                let (ddq, f) = solver.solve(&rhs, &c.jdot_dq);
                let threshold = self.model.params().contact.liftoff_force;
                let lift = if self.params.mode == FidelityMode::Reference
                    && act.torque != act.torque_unsaturated
                {
                    // Only the actuated joints' torques differ.
                    let mut r2 = rhs;
                    r2[2] += act.torque_unsaturated[0] - act.torque[0];
                    r2[3] += act.torque_unsaturated[1] - act.torque[1];
                    let quirk = solver.solve(&r2, &c.jdot_dq).1[1];
                    // The original's rule, except that the ground never pulls: a negative
                    // applied normal force ends the stance too (the original's own controller
                    // never gets there; others can).
                    quirk.min(f[1] + threshold)
                } else {
                    f[1]
                };
                (ddq, Some(f), Some(lift))
            }
        };
        let mut dy = StateVector::zeros();
        dy.fixed_rows_mut::<4>(0).copy_from(&dq);
        dy.fixed_rows_mut::<4>(4).copy_from(&ddq);
        for (k, p) in power.iter().enumerate() {
            dy[8 + k] = *p;
        }
        Evaluation {
            dy,
            grf,
            actuators: act,
            toe: terms.toe_position,
            contact_jacobian: terms.contact.map(|c| c.jacobian),
            liftoff_force,
        }
    }

    /// Vertical acceleration of the toe if the leg were in flight at this state (m/s^2): a
    /// liftoff is consistent only if the free toe does not accelerate into the ground.
    pub fn free_toe_acceleration_z(
        &self,
        y: &StateVector,
        cmd: &Command,
        ext: &Vector3<f64>,
    ) -> f64 {
        let q: Vector4<f64> = y.fixed_rows::<4>(0).into_owned();
        let dq: Vector4<f64> = y.fixed_rows::<4>(4).into_owned();
        let ev = self.evaluate(y, &Phase::Flight, cmd, ext);
        let ddq: Vector4<f64> = ev.dy.fixed_rows::<4>(4).into_owned();
        (self.model.toe_jacobian(&q) * ddq + self.model.toe_jdot_dq(&q, &dq)).z
    }

    /// Inelastic impact at touchdown with foothold `pf` (spec section 4): returns the post-impact
    /// velocities and the impulse in the contact frame. Reference mode uses M without rotor
    /// inertia, as the original; physical mode includes it.
    pub fn impact(
        &self,
        q: &Vector4<f64>,
        dq: &Vector4<f64>,
        pf: &Vector3<f64>,
    ) -> (Vector4<f64>, Vector2<f64>) {
        let m = match self.params.mode {
            FidelityMode::Reference => self.model.mass_matrix(q),
            FidelityMode::Physical => self.inertia(q),
        };
        let jc = self.model.contact_jacobian(q, pf);
        // [M -J^T; J 0][dq+; P] = [M dq-; 0]  =>  dq+ = dq- + M^-1 J^T P, J dq+ = 0.
        let (dv, p) = solve_constrained(&m, &jc, &Vector4::zeros(), &(jc * dq));
        (dq + dv, p)
    }

    /// Velocity change produced by a generalized impulse `gen` (N m s), respecting the contact
    /// in stance.
    pub fn impulse_response(
        &self,
        q: &Vector4<f64>,
        gen: &Vector4<f64>,
        phase: &Phase,
    ) -> Vector4<f64> {
        let a = self.inertia(q);
        match phase.foothold() {
            None => solve_spd(&a, gen),
            Some(pf) => {
                let jc = self.model.contact_jacobian(q, &pf);
                solve_constrained(&a, &jc, gen, &Vector2::zeros()).0
            }
        }
    }

    /// The smallest correction (in the inertia metric) `dx` with `Jc dx = -residual`: used to
    /// project positions and velocities back onto the stance constraint.
    pub fn constraint_correction(
        &self,
        q: &Vector4<f64>,
        pf: &Vector3<f64>,
        residual: &Vector2<f64>,
    ) -> Vector4<f64> {
        let jc = self.model.contact_jacobian(q, pf);
        solve_constrained(&self.inertia(q), &jc, &Vector4::zeros(), residual).0
    }

    /// Kinetic energy including the rotors, plus gravity potential (J): the mechanical energy
    /// the energy accumulators account for.
    pub fn mechanical_energy(&self, q: &Vector4<f64>, dq: &Vector4<f64>) -> f64 {
        self.model.kinetic_energy(q, dq)
            + 0.5 * dq.dot(&(self.model.rotor_inertia() * dq))
            + self.model.potential_energy(q)
    }
}

/// Joint torque per ampere, `kT N` (N m/A).
fn torque_per_amp(m: &Motor) -> f64 {
    m.torque_constant * m.gear_ratio
}

/// Stall torque for a voltage, `kT N V / Rw`: the torque command a voltage stands for when
/// back-EMF is modelled separately (reference mode).
fn stall_torque(m: &Motor, volts: f64) -> f64 {
    torque_per_amp(m) * volts / m.winding_resistance
}

/// The voltage that gives `tau` at stall, `Rw tau / (kT N)` (not clamped).
fn stall_voltage(m: &Motor, tau: f64) -> f64 {
    m.winding_resistance * tau / torque_per_amp(m)
}

/// Solves `A x = b` for symmetric positive definite `A` (Cholesky), falling back to LU.
fn solve_spd(a: &Matrix4<f64>, b: &Vector4<f64>) -> Vector4<f64> {
    match Chol4::new(a) {
        Some(c) => c.solve(b),
        None => a.lu().solve(b).unwrap_or_else(|| Vector4::repeat(f64::NAN)),
    }
}

/// Solves `[A -J^T; J 0][x; f] = [r; -c]` by the Schur complement: `x = A^-1 (r + J^T f)`,
/// `f = -(J A^-1 J^T)^-1 (J A^-1 r + c)`; the factorisation is kept for several right-hand
/// sides. Singular systems give NaN, which the integrator rejects.
struct ConstrainedSolver {
    chol: Option<Chol4>,
    j: Matrix2x4<f64>,
    ainv_jt: nalgebra::Matrix4x2<f64>,
    s_inv: Option<Matrix2<f64>>,
}

impl ConstrainedSolver {
    fn new(a: &Matrix4<f64>, j: &Matrix2x4<f64>) -> Self {
        let chol = Chol4::new(a);
        let (ainv_jt, s_inv) = match &chol {
            Some(c) => {
                let row = |k: usize| j.row(k).transpose();
                let ainv_jt =
                    nalgebra::Matrix4x2::from_columns(&[c.solve(&row(0)), c.solve(&row(1))]);
                let s: Matrix2<f64> = j * ainv_jt;
                (ainv_jt, s.try_inverse())
            }
            None => (nalgebra::Matrix4x2::zeros(), None),
        };
        Self {
            chol,
            j: *j,
            ainv_jt,
            s_inv,
        }
    }

    fn solve(&self, r: &Vector4<f64>, c: &Vector2<f64>) -> (Vector4<f64>, Vector2<f64>) {
        match (&self.chol, &self.s_inv) {
            (Some(chol), Some(s_inv)) => {
                let ainv_r = chol.solve(r);
                let f = -(s_inv * (self.j * ainv_r + c));
                (ainv_r + self.ainv_jt * f, f)
            }
            _ => (Vector4::repeat(f64::NAN), Vector2::repeat(f64::NAN)),
        }
    }
}

fn solve_constrained(
    a: &Matrix4<f64>,
    j: &Matrix2x4<f64>,
    r: &Vector4<f64>,
    c: &Vector2<f64>,
) -> (Vector4<f64>, Vector2<f64>) {
    ConstrainedSolver::new(a, j).solve(r, c)
}
