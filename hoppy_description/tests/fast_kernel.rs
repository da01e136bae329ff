//! The fast kernel ([`FastChain`]) against the generic [`Chain`] path at random states, for
//! HOPPY and for a generic 5-joint arm with rotated joint origins, a skew axis, a negative
//! axis, a massless body, a lumped fixed link and points on a middle body and on the root:
//! every quantity must agree to 1e-12 relative, the per-quantity methods must equal the
//! combined call bit for bit, and the HOPPY layer must agree with its generic reference.

use hoppy_description::fast::{BoomLeg, FastChain, FastTerms};
use hoppy_description::{Chain, FrameId, HoppyModel, PACKAGED_URDF, Q, TOE_LINK};
use nalgebra::{SMatrix, SVector, Vector3};
use proptest::prelude::*;

/// Exercises what HOPPY does not: rpy origins everywhere, a general axis, a `-y` axis, a
/// continuous joint, a massless body, a massive link on a fixed joint and a fixed tool frame.
const ARM: &str = r#"<robot name="arm5">
  <link name="base"/>
  <joint name="a1" type="revolute">
    <origin xyz="0.12 -0.04 0.31" rpy="0.25 -0.15 0.5"/>
    <parent link="base"/><child link="b1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="b1"><inertial><origin xyz="0.02 0.015 0.1" rpy="0.3 0 0.1"/><mass value="1.3"/>
    <inertia ixx="0.021" ixy="0.001" ixz="-0.002" iyy="0.017" iyz="0.0006" izz="0.007"/></inertial></link>
  <joint name="a2" type="continuous">
    <origin xyz="0 0.05 0.22" rpy="-0.45 0.2 0"/>
    <parent link="b1"/><child link="b2"/><axis xyz="0.3 0.6 0.8"/>
  </joint>
  <link name="b2"><inertial><origin xyz="0.14 0 0.012"/><mass value="0.7"/>
    <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.0085"/></inertial></link>
  <joint name="mount" type="fixed">
    <origin xyz="0.28 0 0" rpy="0 0.35 0"/><parent link="b2"/><child link="motor"/>
  </joint>
  <link name="motor"><inertial><origin xyz="0 0.02 0"/><mass value="0.45"/>
    <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/></inertial></link>
  <joint name="a3" type="revolute">
    <origin xyz="0.05 0 0" rpy="0 0 0.7"/>
    <parent link="motor"/><child link="b3"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="b3"/>
  <joint name="a4" type="revolute">
    <origin xyz="0 0.03 -0.12"/>
    <parent link="b3"/><child link="b4"/><axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="b4"><inertial><origin xyz="0 0 -0.09"/><mass value="0.35"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0011" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="a5" type="revolute">
    <origin xyz="0 0 -0.18" rpy="0.1 0 0"/>
    <parent link="b4"/><child link="b5"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="b5"><inertial><origin xyz="0.01 0 -0.05"/><mass value="0.2"/>
    <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.00005"/></inertial></link>
  <joint name="tool_joint" type="fixed">
    <origin xyz="0 0.01 -0.1" rpy="0.2 0.1 0"/><parent link="b5"/><child link="tool"/>
  </joint>
  <link name="tool"/>
</robot>"#;

const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// Relative tolerance of the fast kernel against the generic path.
const REL: f64 = 1e-12;

/// Largest relative error seen so far is printed by `cargo test -- --nocapture`.
fn rel_err<const R: usize, const C: usize>(
    fast: &SMatrix<f64, R, C>,
    generic: &SMatrix<f64, R, C>,
) -> f64 {
    let scale = generic.amax();
    let err = (fast - generic).amax();
    if err == 0.0 {
        0.0
    } else {
        err / scale
    }
}

fn assert_close<const R: usize, const C: usize>(
    what: &str,
    fast: &SMatrix<f64, R, C>,
    generic: &SMatrix<f64, R, C>,
) -> Result<(), TestCaseError> {
    let e = rel_err(fast, generic);
    prop_assert!(
        e <= REL,
        "{what}: relative error {e:e}\nfast    {fast}\ngeneric {generic}"
    );
    Ok(())
}

/// Kernel terms against the generic chain at one state, for the point `point` in `frame`.
fn check_terms<const N: usize>(
    t: &FastTerms<N>,
    chain: &Chain<N>,
    frame: FrameId,
    point: &Vector3<f64>,
    q: &SVector<f64, N>,
    dq: &SVector<f64, N>,
) -> Result<(), TestCaseError> {
    let kin = chain.kinematics(q);
    let motion = kin.motion(dq, None);
    assert_close("M", &t.mass_matrix, &kin.mass_matrix())?;
    assert_close("bias", &t.bias, &motion.inverse_dynamics(&G))?;
    assert_close(
        "point position",
        &t.point_position,
        &kin.point_position(frame, point),
    )?;
    assert_close(
        "point Jacobian",
        &t.point_jacobian,
        &kin.point_jacobian(frame, point),
    )?;
    assert_close(
        "point velocity",
        &t.point_velocity,
        &motion.point_velocity(frame, point),
    )?;
    assert_close(
        "point dJ dq",
        &t.point_jdot_dq,
        &motion.point_acceleration(frame, point),
    )?;
    prop_assert_eq!(t.mass_matrix, t.mass_matrix.transpose());
    Ok(())
}

/// Every fast quantity against the generic chain at one state, for the point `point` in
/// `frame`.
fn compare<const N: usize>(
    chain: &Chain<N>,
    frame: FrameId,
    point: &Vector3<f64>,
    q: &SVector<f64, N>,
    dq: &SVector<f64, N>,
) -> Result<(), TestCaseError> {
    let fast = FastChain::new(chain, &G, frame, point);
    let t = fast.terms(q, dq);
    check_terms(&t, chain, frame, point, q, dq)?;
    let kin = chain.kinematics(q);

    // Frames: every body pose, joint frame pose and axis.
    let frames = fast.frames(q);
    for i in 0..N {
        let (fb, gb) = (frames.body_pose(i), kin.body_pose(i));
        assert_close("body rotation", &fb.rotation, &gb.rotation)?;
        assert_close("body origin", &fb.translation, &gb.translation)?;
        let (fj, gj) = (frames.joint_frame_pose(i), kin.joint_frame_pose(i));
        assert_close("joint frame rotation", &fj.rotation, &gj.rotation)?;
        assert_close("joint axis", &frames.joint_axis(i), &kin.joint_axis(i))?;
    }

    // The per-quantity methods run the same code as `terms`: same bits.
    prop_assert_eq!(fast.mass_matrix(q), t.mass_matrix);
    prop_assert_eq!(fast.bias(q, dq), t.bias);
    prop_assert_eq!(fast.point_position(q), t.point_position);
    prop_assert_eq!(fast.point_jacobian(q), t.point_jacobian);
    prop_assert_eq!(
        fast.point_motion(q, dq),
        (t.point_velocity, t.point_jdot_dq)
    );
    prop_assert_eq!(frames.point(), t.point_position);
    Ok(())
}

fn arm() -> Chain<5> {
    Chain::<5>::from_urdf_str(ARM).unwrap()
}

fn angle() -> impl Strategy<Value = f64> {
    -3.2..3.2f64
}

fn rate() -> impl Strategy<Value = f64> {
    -8.0..8.0f64
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn hoppy_closed_form_matches_generic_chain(
        q in prop::array::uniform4(angle()),
        dq in prop::array::uniform4(rate()),
    ) {
        let (q, dq) = (Q::from(q), Q::from(dq));
        compare_boom_leg(&q, &dq, &Vector3::zeros())?;
        compare_boom_leg(&q, &dq, &Vector3::new(0.01, -0.02, 0.03))?;
    }

    #[test]
    fn hoppy_fast_kernel_matches_generic_chain(
        q in prop::array::uniform4(angle()),
        dq in prop::array::uniform4(rate()),
    ) {
        let model = HoppyModel::packaged().unwrap();
        let chain = model.chain();
        let (q, dq) = (Q::from(q), Q::from(dq));
        compare(chain, chain.frame_id(TOE_LINK).unwrap(), &Vector3::zeros(), &q, &dq)?;
        // A point off the toe origin, and one on a middle body (the boom).
        let off = Vector3::new(0.01, -0.02, 0.03);
        compare(chain, chain.frame_id(TOE_LINK).unwrap(), &off, &q, &dq)?;
        compare(chain, chain.frame_id("boom_link").unwrap(), &off, &q, &dq)?;
    }

    #[test]
    fn generic_arm_fast_kernel_matches_generic_chain(
        q in prop::array::uniform5(angle()),
        dq in prop::array::uniform5(rate()),
        point in prop::array::uniform3(-0.2..0.2f64),
    ) {
        let chain = arm();
        let (q, dq, point) = (SVector::from(q), SVector::from(dq), Vector3::from(point));
        for frame in ["tool", "b5", "motor", "b3", "b1", "base"] {
            compare(&chain, chain.frame_id(frame).unwrap(), &point, &q, &dq)?;
        }
    }

    #[test]
    fn hoppy_step_terms_match_the_generic_reference(
        q in prop::array::uniform4(angle()),
        dq in prop::array::uniform4(rate()),
        pf in (0.2..0.6f64, -0.6..0.6f64),
    ) {
        let model = HoppyModel::packaged().unwrap();
        let (q, dq) = (Q::from(q), Q::from(dq));
        let pf = Vector3::new(pf.0, pf.1, 0.0);
        let fast = model.step_terms(&q, &dq, Some(&pf));
        let generic = model.step_terms_generic(&q, &dq, Some(&pf));
        assert_close("M", &fast.mass_matrix, &generic.mass_matrix)?;
        assert_close("bias", &fast.bias, &generic.bias)?;
        assert_close("toe position", &fast.toe_position, &generic.toe_position)?;
        // Flight: the same M, bias and toe, no contact terms.
        let flight = model.step_terms(&q, &dq, None);
        prop_assert_eq!(flight.mass_matrix, fast.mass_matrix);
        prop_assert_eq!(flight.bias, fast.bias);
        prop_assert_eq!(flight.toe_position, fast.toe_position);
        prop_assert!(flight.contact.is_none());
        let (fc, gc) = (fast.contact.unwrap(), generic.contact.unwrap());
        assert_close("Jhc", &fc.jacobian, &gc.jacobian)?;
        assert_close("dJhc dq", &fc.jdot_dq, &gc.jdot_dq)?;
        // The hip-frame shortcuts (fast frames) against the generic kinematics.
        let kin = model.kinematics(&q);
        let hip = kin.joint_frame_pose(2);
        let toe = kin.frame_pose(model.toe_frame()).translation;
        let p = hip.rotation.transpose() * (toe - hip.translation);
        assert_close("foot in hip", &model.foot_in_hip(&q), &nalgebra::Vector2::new(p.y, p.z))?;
        assert_close("hip position", &model.hip_position(&q), &hip.translation)?;
        let jh = hip.rotation.transpose() * kin.point_jacobian(model.toe_frame(), &Vector3::zeros());
        let jh = nalgebra::Matrix2::new(jh[(1, 2)], jh[(1, 3)], jh[(2, 2)], jh[(2, 3)]);
        assert_close("foot Jacobian in hip", &model.foot_jacobian_in_hip(&q), &jh)?;
    }
}

#[test]
fn a_point_on_the_root_never_moves() {
    let chain = arm();
    let frame = chain.frame_id("base").unwrap();
    let point = Vector3::new(0.1, 0.2, 0.3);
    let fast = FastChain::new(&chain, &G, frame, &point);
    assert_eq!(fast.point_body(), None);
    let q = SVector::<f64, 5>::from([0.3, -1.0, 2.0, 0.5, -0.7]);
    let dq = SVector::<f64, 5>::from([1.0, 2.0, -3.0, 0.5, 4.0]);
    let t = fast.terms(&q, &dq);
    assert_eq!(t.point_position, point);
    assert_eq!(t.point_jacobian, SMatrix::<f64, 3, 5>::zeros());
    assert_eq!(t.point_velocity, Vector3::zeros());
    assert_eq!(t.point_jdot_dq, Vector3::zeros());
}

#[test]
fn gravity_is_the_kernels_own() {
    // The bias at rest is G(q) for the gravity given at construction, and scales with it.
    let model = HoppyModel::packaged().unwrap();
    let chain = model.chain();
    let toe = chain.frame_id(TOE_LINK).unwrap();
    let q = Q::new(0.2, 0.15, 0.9, -1.7);
    let earth = FastChain::new(chain, &G, toe, &Vector3::zeros());
    let moon = FastChain::new(chain, &(G / 6.0), toe, &Vector3::zeros());
    assert_eq!(earth.gravity(), G);
    let g_earth = earth.bias(&q, &Q::zeros());
    let g_moon = moon.bias(&q, &Q::zeros());
    let generic = chain.kinematics(&q).gravity(&G);
    assert!((g_earth - generic).amax() <= REL * generic.amax());
    assert!((g_earth / 6.0 - g_moon).amax() <= REL * generic.amax());
    assert!(generic.amax() > 0.1, "the test state must load the joints");
}

/// The closed form ([`BoomLeg`]) against the generic chain, for the toe and a point off it.
fn compare_boom_leg(q: &Q, dq: &Q, point: &Vector3<f64>) -> Result<(), TestCaseError> {
    let model = HoppyModel::packaged().unwrap();
    let chain = model.chain();
    let toe = chain.frame_id(TOE_LINK).unwrap();
    let fast = FastChain::new(chain, &G, toe, point);
    let closed = BoomLeg::from_chain(&fast).expect("HOPPY has the boom-leg shape");
    check_terms(&closed.terms(q, dq), chain, toe, point, q, dq)?;
    let kin = chain.kinematics(q);
    let hip = kin.joint_frame_pose(2);
    assert_close("hip", &closed.hip_position(q), &hip.translation)?;
    let (z, rate) = closed.hip_height_and_rate(q, dq);
    prop_assert!((z - hip.translation.z).abs() <= REL);
    let jh = kin.jacobian_of_world_point(Some(1), &hip.translation);
    prop_assert!((rate - (jh * dq).z).abs() <= REL * (1.0 + dq.amax()));
    let (p, j) = closed.foot_in_hip(q[2], q[3]);
    let local = hip.rotation.transpose() * (kin.point_position(toe, point) - hip.translation);
    assert_close("foot in hip", &p, &nalgebra::Vector2::new(local.y, local.z))?;
    let jl = hip.rotation.transpose() * kin.point_jacobian(toe, point);
    let jl = nalgebra::Matrix2::new(jl[(1, 2)], jl[(1, 3)], jl[(2, 2)], jl[(2, 3)]);
    assert_close("foot Jacobian in hip", &j, &jl)?;
    Ok(())
}

#[test]
fn closed_form_refuses_other_shapes() {
    let model = HoppyModel::packaged().unwrap();
    let chain = model.chain();
    let toe = chain.frame_id(TOE_LINK).unwrap();
    let on = |frame: &str, g: &Vector3<f64>| {
        BoomLeg::from_chain(&FastChain::new(
            chain,
            g,
            chain.frame_id(frame).unwrap(),
            &Vector3::zeros(),
        ))
    };
    assert!(on(TOE_LINK, &G).is_some());
    // The point on the boom, gravity off the yaw axis.
    assert!(on("boom_link", &G).is_none());
    assert!(on(TOE_LINK, &Vector3::new(0.5, 0.0, -9.8)).is_none());
    assert!(BoomLeg::from_chain(&FastChain::new(chain, &G, toe, &Vector3::zeros())).is_some());
    // A tilted hip joint origin.
    let hip_origin = r#"<origin xyz="0.556 0.048 0" rpy="0 0 0"/>"#;
    assert!(PACKAGED_URDF.contains(hip_origin));
    let tilted =
        PACKAGED_URDF.replace(hip_origin, r#"<origin xyz="0.556 0.048 0" rpy="0.1 0 0"/>"#);
    let tilted = Chain::<4>::from_urdf_str(&tilted).unwrap();
    let toe = tilted.frame_id(TOE_LINK).unwrap();
    assert!(BoomLeg::from_chain(&FastChain::new(&tilted, &G, toe, &Vector3::zeros())).is_none());
}

#[test]
fn closed_form_parts_are_its_terms_bit_for_bit() {
    let model = HoppyModel::packaged().unwrap();
    let chain = model.chain();
    let fast = FastChain::new(
        chain,
        &G,
        chain.frame_id(TOE_LINK).unwrap(),
        &Vector3::zeros(),
    );
    let closed = BoomLeg::from_chain(&fast).unwrap();
    for k in 0..50 {
        let x = k as f64 * 0.37;
        let q = Q::new(
            x.sin() * 3.0,
            (1.3 * x).cos(),
            1.0 + x.cos(),
            -1.5 + (0.7 * x).sin(),
        );
        let dq = Q::new(x.cos(), -x.sin(), 2.0 * x.cos(), 3.0);
        let t = closed.terms(&q, &dq);
        assert_eq!(closed.mass_matrix(&q), t.mass_matrix);
        assert_eq!(closed.point_position(&q), t.point_position);
        assert_eq!(closed.point_jacobian(&q), t.point_jacobian);
        // The model's per-quantity methods are the closed form's.
        assert!(model.uses_closed_form());
        assert_eq!(model.mass_matrix(&q), t.mass_matrix);
        assert_eq!(model.bias(&q, &dq), t.bias);
        assert_eq!(model.toe_position(&q), t.point_position);
        assert_eq!(model.toe_jacobian(&q), t.point_jacobian);
        assert_eq!(model.toe_velocity(&q, &dq), t.point_velocity);
        assert_eq!(model.toe_jdot_dq(&q, &dq), t.point_jdot_dq);
    }
}
