//! Property tests over random states, for HOPPY and for a generic 3-joint chain with rotated
//! joint origins, a skew axis and a lumped fixed link: M symmetric positive definite,
//! dM/dt - 2C skew, RNEA consistent with CRBA, Jacobians and dJ dq equal finite differences,
//! energies consistent with M and G, energy of the unactuated undamped chain conserved by RK4.

use hoppy_description::{Chain, FrameId, HoppyModel, Q};
use nalgebra::{SMatrix, SVector, Vector3};
use proptest::prelude::*;

/// A 3-joint arm that exercises what HOPPY does not: rpy origins, a general axis, a continuous
/// joint, a massive link on a fixed joint (lumped) and a fixed tool frame.
const ARM: &str = r#"<robot name="arm">
  <link name="world"/>
  <joint name="j1" type="revolute">
    <origin xyz="0.1 -0.05 0.3" rpy="0.2 -0.1 0.4"/>
    <parent link="world"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="l1"><inertial><origin xyz="0.02 0.01 0.1" rpy="0.3 0 0.1"/><mass value="1.2"/>
    <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.018" iyz="0.0005" izz="0.006"/></inertial></link>
  <joint name="j2" type="continuous">
    <origin xyz="0 0.04 0.25" rpy="-0.5 0.2 0"/>
    <parent link="l1"/><child link="l2"/><axis xyz="0 0.6 0.8"/>
  </joint>
  <link name="l2"><inertial><origin xyz="0.15 0 0.01"/><mass value="0.8"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.009" iyz="0" izz="0.009"/></inertial></link>
  <joint name="motor_mount" type="fixed">
    <origin xyz="0.3 0 0" rpy="0 0.3 0"/><parent link="l2"/><child link="motor"/>
  </joint>
  <link name="motor"><inertial><origin xyz="0 0.02 0"/><mass value="0.5"/>
    <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/></inertial></link>
  <joint name="j3" type="revolute">
    <origin xyz="0.05 0 0" rpy="0 0 0.7"/>
    <parent link="motor"/><child link="l3"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="l3"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="tool_joint" type="fixed">
    <origin xyz="0 0.01 -0.2"/><parent link="l3"/><child link="tool"/>
  </joint>
  <link name="tool"/>
</robot>"#;

const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

fn arm() -> Chain<3> {
    Chain::<3>::from_urdf_str(ARM).unwrap()
}

fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.abs().max()
}

/// Every chain-level property at one state.
fn check_chain<const N: usize>(
    chain: &Chain<N>,
    tip: FrameId,
    q: SVector<f64, N>,
    dq: SVector<f64, N>,
    ddq: SVector<f64, N>,
) {
    let h = 1e-6;
    let kin = chain.kinematics(&q);
    let m = kin.mass_matrix();
    assert!(max_abs(&(m - m.transpose())) == 0.0, "M not symmetric");
    assert!(m.cholesky().is_some(), "M not positive definite: {m}");

    // RNEA vs CRBA: ID(q, dq, ddq) = M ddq + ID(q, dq, 0); gravity alone; C dq.
    let bias = kin.motion(&dq, None).inverse_dynamics(&G);
    let id = kin.motion(&dq, Some(&ddq)).inverse_dynamics(&G);
    assert!(
        max_abs(&(id - (m * ddq + bias))) < 1e-10,
        "RNEA != M ddq + bias"
    );
    let grav = kin.gravity(&G);
    let zero = SVector::<f64, N>::zeros();
    assert!(max_abs(&(grav - kin.motion(&zero, None).inverse_dynamics(&G))) < 1e-12);
    let c = kin.coriolis_matrix(&dq);
    assert!(max_abs(&(c * dq + grav - bias)) < 1e-10, "C dq + G != bias");

    // M(q) equals the Jacobian form sum_b m Jv^T Jv + Jw^T I Jw, computed here independently.
    let mut mj = SMatrix::<f64, N, N>::zeros();
    for b in 0..N {
        let body = chain.body_inertia(b).unwrap();
        let pose = kin.body_pose(b);
        let c_world = pose.apply(&body.com);
        let jv = kin.jacobian_of_world_point(Some(b), &c_world);
        let jw = kin.angular_jacobian(Some(b));
        let i_world = pose.rotation * body.inertia * pose.rotation.transpose();
        mj += jv.transpose() * jv * body.mass + jw.transpose() * i_world * jw;
    }
    assert!(max_abs(&(mj - m)) < 1e-12, "CRBA != Jacobian form");

    // dM/dq_k vs central differences, and dM/dt - 2C skew (dM/dt by differences along dq).
    let partials = kin.mass_matrix_partials();
    for k in 0..N {
        let mut e = SVector::<f64, N>::zeros();
        e[k] = h;
        let fd = (chain.kinematics(&(q + e)).mass_matrix()
            - chain.kinematics(&(q - e)).mass_matrix())
            / (2.0 * h);
        assert!(max_abs(&(fd - partials[k])) < 1e-7, "dM/dq{k}");
    }
    let m_dot = (chain.kinematics(&(q + dq * h)).mass_matrix()
        - chain.kinematics(&(q - dq * h)).mass_matrix())
        / (2.0 * h);
    let s = m_dot - c * 2.0;
    assert!(
        max_abs(&(s + s.transpose())) < 1e-7,
        "dM/dt - 2C not skew: {s}"
    );

    // Energies: KE = 1/2 dq^T M dq; G = dV/dq.
    let ke = kin.motion(&dq, None).kinetic_energy();
    assert!((ke - 0.5 * dq.dot(&(m * dq))).abs() < 1e-12, "KE");
    for k in 0..N {
        let mut e = SVector::<f64, N>::zeros();
        e[k] = h;
        let fd = (chain.kinematics(&(q + e)).potential_energy(&G)
            - chain.kinematics(&(q - e)).potential_energy(&G))
            / (2.0 * h);
        assert!((fd - grav[k]).abs() < 1e-7, "G[{k}] != dV/dq");
    }

    // Tip Jacobian, velocity, dJ/dt and dJ dq vs differences.
    let point = Vector3::new(0.01, -0.02, 0.03);
    let jac = kin.point_jacobian(tip, &point);
    for k in 0..N {
        let mut e = SVector::<f64, N>::zeros();
        e[k] = h;
        let fd = (chain.kinematics(&(q + e)).point_position(tip, &point)
            - chain.kinematics(&(q - e)).point_position(tip, &point))
            / (2.0 * h);
        assert!((fd - jac.column(k)).abs().max() < 1e-8, "J column {k}");
    }
    let motion = kin.motion(&dq, None);
    assert!((motion.point_velocity(tip, &point) - jac * dq).abs().max() < 1e-12);
    let j_dot_fd = (chain.kinematics(&(q + dq * h)).point_jacobian(tip, &point)
        - chain.kinematics(&(q - dq * h)).point_jacobian(tip, &point))
        / (2.0 * h);
    let j_dot = motion.point_jacobian_dot(tip, &point);
    assert!(max_abs(&(j_dot_fd - j_dot)) < 1e-7, "dJ/dt");
    let jdq = motion.point_acceleration(tip, &point);
    assert!(
        (jdq - j_dot * dq).abs().max() < 1e-10,
        "dJ dq != dJ/dt * dq"
    );
    // With ddq, the point acceleration is J ddq + dJ dq.
    let acc = kin.motion(&dq, Some(&ddq)).point_acceleration(tip, &point);
    assert!(
        (acc - (jac * ddq + jdq)).abs().max() < 1e-10,
        "point acceleration"
    );
}

/// One RK4 step of the unactuated, undamped chain `M ddq = -(C dq + G)`.
fn rk4<const N: usize>(
    chain: &Chain<N>,
    q: SVector<f64, N>,
    dq: SVector<f64, N>,
    dt: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let f = |q: SVector<f64, N>, dq: SVector<f64, N>| {
        let kin = chain.kinematics(&q);
        let m = kin.mass_matrix();
        let bias = kin.motion(&dq, None).inverse_dynamics(&G);
        let ddq = m.cholesky().unwrap().solve(&(-bias));
        (dq, ddq)
    };
    let (k1q, k1v) = f(q, dq);
    let (k2q, k2v) = f(q + k1q * (dt / 2.0), dq + k1v * (dt / 2.0));
    let (k3q, k3v) = f(q + k2q * (dt / 2.0), dq + k2v * (dt / 2.0));
    let (k4q, k4v) = f(q + k3q * dt, dq + k3v * dt);
    (
        q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0),
        dq + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0),
    )
}

fn energy<const N: usize>(chain: &Chain<N>, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> f64 {
    let kin = chain.kinematics(q);
    kin.motion(dq, None).kinetic_energy() + kin.potential_energy(&G)
}

/// Relative energy drift over `steps` RK4 steps.
fn energy_drift<const N: usize>(
    chain: &Chain<N>,
    q0: SVector<f64, N>,
    dq0: SVector<f64, N>,
) -> f64 {
    let (mut q, mut dq) = (q0, dq0);
    let e0 = energy(chain, &q, &dq);
    let scale = e0
        .abs()
        .max(chain.kinematics(&q).motion(&dq, None).kinetic_energy())
        .max(1e-3);
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        (q, dq) = rk4(chain, q, dq, 2.5e-4);
        worst = worst.max((energy(chain, &q, &dq) - e0).abs());
    }
    worst / scale
}

fn angle() -> impl Strategy<Value = f64> {
    -3.0..3.0f64
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn hoppy_chain_properties(
        q in prop::array::uniform4(angle()),
        dq in prop::array::uniform4(-5.0..5.0f64),
        ddq in prop::array::uniform4(-50.0..50.0f64),
    ) {
        let model = HoppyModel::packaged().unwrap();
        check_chain(model.chain(), model.toe_frame(), Q::from(q), Q::from(dq), Q::from(ddq));
    }

    #[test]
    fn generic_chain_properties(
        q in prop::array::uniform3(angle()),
        dq in prop::array::uniform3(-5.0..5.0f64),
        ddq in prop::array::uniform3(-50.0..50.0f64),
    ) {
        let chain = arm();
        let tip = chain.frame_id("tool").unwrap();
        check_chain(&chain, tip, q.into(), dq.into(), ddq.into());
    }

    #[test]
    fn hoppy_layer_matches_finite_differences(
        q in prop::array::uniform4(angle()),
        dq in prop::array::uniform4(-5.0..5.0f64),
        pf in (0.2..0.6f64, -0.6..0.6f64),
    ) {
        let model = HoppyModel::packaged().unwrap();
        let (q, dq) = (Q::from(q), Q::from(dq));
        let pf = Vector3::new(pf.0, pf.1, 0.0);
        let h = 1e-6;
        // foot in hip frame: 2x2 Jacobian w.r.t. (q3, q4), and independence of q1, q2.
        let jh = model.foot_jacobian_in_hip(&q);
        for (col, k) in [2usize, 3].iter().enumerate() {
            let mut e = Q::zeros();
            e[*k] = h;
            let fd = (model.foot_in_hip(&(q + e)) - model.foot_in_hip(&(q - e))) / (2.0 * h);
            prop_assert!((fd - jh.column(col)).abs().max() < 1e-8);
        }
        let mut moved = q;
        moved[0] += 0.7;
        moved[1] -= 0.2;
        prop_assert!((model.foot_in_hip(&moved) - model.foot_in_hip(&q)).abs().max() < 1e-14);
        // Contact Jacobian and dJhc dq by differences along the motion.
        let jhc = model.contact_jacobian(&q, &pf);
        let fd_dot = (model.contact_jacobian(&(q + dq * h), &pf)
            - model.contact_jacobian(&(q - dq * h), &pf)) / (2.0 * h);
        prop_assert!((fd_dot * dq - model.contact_jdot_dq(&q, &dq, &pf)).abs().max() < 1e-7);
        prop_assert!((fd_dot - model.contact_jacobian_dot(&q, &dq, &pf)).abs().max() < 1e-7);
        // The held rows are orthogonal to the radial direction of pf.
        let radial = Vector3::new(pf.x, pf.y, 0.0).normalize();
        let frame = hoppy_description::ContactFrame::at_touchdown(&pf);
        prop_assert!(frame.y.dot(&radial).abs() < 1e-15 && frame.z.dot(&radial).abs() < 1e-15);
        prop_assert!((jhc - frame.held_rows() * model.toe_jacobian(&q)).abs().max() == 0.0);
        // step_terms equals the individual calls bit for bit.
        let st = model.step_terms(&q, &dq, Some(&pf));
        prop_assert_eq!(st.mass_matrix, model.mass_matrix(&q));
        prop_assert_eq!(st.bias, model.bias(&q, &dq));
        prop_assert_eq!(st.toe_position, model.toe_position(&q));
        prop_assert_eq!(st.foot_in_hip, model.foot_in_hip_with_jacobian(&q));
        prop_assert_eq!(model.step_terms(&q, &dq, None).foot_in_hip, st.foot_in_hip);
        let ct = st.contact.unwrap();
        prop_assert_eq!(ct.jacobian, jhc);
        prop_assert_eq!(ct.jdot_dq, model.contact_jdot_dq(&q, &dq, &pf));
        prop_assert!(model.step_terms(&q, &dq, None).contact.is_none());
        // CoM = mass-weighted body CoMs, potential energy = M g z_com.
        let total = model.chain().total_mass();
        let pe = model.potential_energy(&q);
        prop_assert!((pe - total * 9.81 * model.com(&q).z).abs() < 1e-12);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn hoppy_energy_is_conserved(
        q in prop::array::uniform4(angle()),
        dq in prop::array::uniform4(-3.0..3.0f64),
    ) {
        let model = HoppyModel::packaged().unwrap();
        let drift = energy_drift(model.chain(), Q::from(q), Q::from(dq));
        prop_assert!(drift < 1e-8, "relative energy drift {drift:e}");
    }

    #[test]
    fn generic_chain_energy_is_conserved(
        q in prop::array::uniform3(angle()),
        dq in prop::array::uniform3(-3.0..3.0f64),
    ) {
        let drift = energy_drift(&arm(), q.into(), dq.into());
        prop_assert!(drift < 1e-8, "relative energy drift {drift:e}");
    }
}

#[test]
fn a_wrong_dynamics_drifts_energy() {
    // The conservation check has teeth: dropping the Coriolis term from the bias makes the
    // energy drift far beyond the tolerance used above.
    let chain = arm();
    let (mut q, mut dq) = (
        SVector::<f64, 3>::new(0.3, -1.0, 2.0),
        SVector::<f64, 3>::new(2.0, -3.0, 1.0),
    );
    let e0 = energy(&chain, &q, &dq);
    let dt = 2.5e-4;
    for _ in 0..2000 {
        let f = |q: SVector<f64, 3>, _dq: SVector<f64, 3>| {
            let kin = chain.kinematics(&q);
            kin.mass_matrix()
                .cholesky()
                .unwrap()
                .solve(&(-kin.gravity(&G)))
        };
        let a = f(q, dq);
        dq += a * dt;
        q += dq * dt;
    }
    assert!((energy(&chain, &q, &dq) - e0).abs() / e0.abs() > 1e-3);
}

#[test]
fn fixed_links_are_lumped_into_their_body() {
    // The arm's `motor` link (fixed to l2) moves l2's inertia exactly as a merged inertial would.
    let chain = arm();
    let l2 = chain.body_inertia(1).unwrap();
    assert!((l2.mass - 1.3).abs() < 1e-15);
    let motor_com_in_l2 = nalgebra::Rotation3::from_euler_angles(0.0, 0.3, 0.0)
        * Vector3::new(0.0, 0.02, 0.0)
        + Vector3::new(0.3, 0.0, 0.0);
    let want = (Vector3::new(0.15, 0.0, 0.01) * 0.8 + motor_com_in_l2 * 0.5) / 1.3;
    assert!((l2.com - want).abs().max() < 1e-15);
    // and the tool frame sits where the URDF puts it
    let kin = chain.kinematics(&SVector::<f64, 3>::zeros());
    let tool = kin.frame_pose(chain.frame_id("tool").unwrap());
    let l3 = kin.frame_pose(chain.frame_id("l3").unwrap());
    assert!(
        (tool.translation - l3.apply(&Vector3::new(0.0, 0.01, -0.2)))
            .abs()
            .max()
            < 1e-15
    );
}
