//! The original simulator's own model at 20 states (tests/data/original_model_states.json, a
//! copy of ../shared/reference/original_model_states.json) and the spec's reference values:
//! our URDF-based model must reproduce every entry to 1e-9.

use std::f64::consts::PI;

use hoppy_description::{HoppyModel, JOINT_NAMES, Q};
use nalgebra::{DMatrix, Vector3};
use serde_json::Value;

const TOL: f64 = 1e-9;
const FIXTURE: &str = include_str!("data/original_model_states.json");

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = match v {
        Value::Array(a) if a.first().is_some_and(Value::is_array) => a
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect(),
        Value::Array(a) => a.iter().map(|x| vec![x.as_f64().unwrap()]).collect(),
        other => panic!("not a matrix: {other}"),
    };
    let (r, c) = (rows.len(), rows[0].len());
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

fn dyn_of<R: nalgebra::Dim, C: nalgebra::Dim, S>(m: &nalgebra::Matrix<f64, R, C, S>) -> DMatrix<f64>
where
    S: nalgebra::RawStorage<f64, R, C>,
{
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

fn check(state: usize, key: &str, ours: DMatrix<f64>, theirs: &Value, worst: &mut f64) {
    let theirs = matrix(theirs);
    assert_eq!(ours.shape(), theirs.shape(), "state {state} {key}: shape");
    let err = (&ours - &theirs).abs().max();
    *worst = worst.max(err);
    assert!(
        err <= TOL,
        "state {state} {key}: max error {err:e}\nours   {ours}\ntheirs {theirs}"
    );
}

#[test]
fn every_entry_of_the_original_model_states() {
    let model = HoppyModel::packaged().unwrap();
    let fixture: Value = serde_json::from_str(FIXTURE).unwrap();
    let states = fixture["states"].as_array().unwrap();
    assert_eq!(states.len(), 20);
    let mut worst = 0.0f64;
    let mut checked = 0;
    for (i, s) in states.iter().enumerate() {
        let v = |k: &str| matrix(&s[k]);
        let q = Q::from_column_slice(v("q").as_slice());
        let dq = Q::from_column_slice(v("dq").as_slice());
        let pf = Vector3::from_column_slice(v("pf").as_slice());
        let c = model.coriolis_matrix(&q, &dq);
        let entries: Vec<(&str, DMatrix<f64>)> = vec![
            ("M", dyn_of(&model.mass_matrix(&q))),
            ("C", dyn_of(&c)),
            ("Cdq", dyn_of(&(c * dq))),
            ("G", dyn_of(&model.gravity(&q))),
            ("Be", dyn_of(&model.actuation_matrix())),
            ("p_toe", dyn_of(&model.toe_position(&q))),
            ("J_toe", dyn_of(&model.toe_jacobian(&q))),
            ("p_hip", dyn_of(&model.hip_position(&q))),
            ("p_toe_HIP", dyn_of(&model.foot_in_hip(&q))),
            ("J_toe_HIP", dyn_of(&model.foot_jacobian_in_hip(&q))),
            ("Jhc", dyn_of(&model.contact_jacobian(&q, &pf))),
            ("dJhc", dyn_of(&model.contact_jacobian_dot(&q, &dq, &pf))),
            ("dJhc_dq", dyn_of(&model.contact_jdot_dq(&q, &dq, &pf))),
            ("CoM", dyn_of(&model.com(&q))),
        ];
        for (key, ours) in entries {
            check(i, key, ours, &s[key], &mut worst);
            checked += 1;
        }
        // The one-pass step terms agree with the individual calls, and bias = C dq + G.
        let st = model.step_terms(&q, &dq, Some(&pf));
        check(i, "step M", dyn_of(&st.mass_matrix), &s["M"], &mut worst);
        let bias: Vec<f64> = (0..4)
            .map(|k| s["Cdq"][k].as_f64().unwrap() + s["G"][k].as_f64().unwrap())
            .collect();
        check(
            i,
            "step bias",
            dyn_of(&st.bias),
            &serde_json::json!(bias),
            &mut worst,
        );
        let ct = st.contact.unwrap();
        check(i, "step Jhc", dyn_of(&ct.jacobian), &s["Jhc"], &mut worst);
        check(
            i,
            "step dJhc_dq",
            dyn_of(&ct.jdot_dq),
            &s["dJhc_dq"],
            &mut worst,
        );
        check(
            i,
            "step p_toe",
            dyn_of(&st.toe_position),
            &s["p_toe"],
            &mut worst,
        );
    }
    assert_eq!(checked, 20 * 14);
    eprintln!("worst error over all entries: {worst:e}");
}

#[test]
fn the_fixture_parameters_are_the_urdf_parameters() {
    // The fixture lists the original's parameters; our URDF must carry the same bodies.
    let fixture: Value = serde_json::from_str(FIXTURE).unwrap();
    let names: Vec<&str> = fixture["param_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let p = |n: &str| {
        let i = names.iter().position(|&x| x == n).unwrap();
        fixture["params"][i].as_f64().unwrap()
    };
    let model = HoppyModel::packaged().unwrap();
    assert_eq!(model.params().environment.gravity, p("g"));
    let l = p("LK").hypot(p("DK"));
    let offsets = [
        Vector3::new(0.0, 0.0, p("HB")),
        Vector3::new(p("LB"), p("DB"), 0.0),
        Vector3::new(0.0, 0.0, -p("LH")),
        Vector3::new(0.0, 0.0, -l),
    ];
    for (i, offset) in offsets.iter().enumerate() {
        let b = model.chain().body_inertia(i).unwrap();
        let k = i + 1;
        assert!((b.mass - p(&format!("M{k}"))).abs() < 1e-15, "mass {k}");
        let r = Vector3::new(
            p(&format!("rx{k}")),
            p(&format!("ry{k}")),
            p(&format!("rz{k}")),
        );
        assert!(
            (b.com - (offset + r)).abs().max() < 1e-15,
            "com {k}: {}",
            b.com
        );
        let j = |n: &str| p(&format!("J{n}{k}"));
        let want = nalgebra::Matrix3::new(
            j("xx"),
            j("xy"),
            j("xz"),
            j("xy"),
            j("yy"),
            j("yz"),
            j("xz"),
            j("yz"),
            j("zz"),
        );
        assert!((b.inertia - want).abs().max() < 1e-15, "inertia {k}");
    }
    assert_eq!(model.joint_names(), JOINT_NAMES);
}

#[test]
fn spec_reference_values() {
    // HOPPY_MODEL.md section 1, at q = (0, 0, pi/3, -pi/2), dq = (1, -0.5, 2, -3).
    let model = HoppyModel::packaged().unwrap();
    let q = Q::new(0.0, 0.0, PI / 3.0, -PI / 2.0);
    let dq = Q::new(1.0, -0.5, 2.0, -3.0);
    let toe = model.toe_position(&q);
    let want_toe = Vector3::new(0.556, 0.0496303870, 0.0073239131);
    assert!((toe - want_toe).abs().max() < 1e-9, "toe {toe}");
    let g = model.gravity(&q);
    let want_g = Q::new(0.0, -5.9581490076, 0.2411370227, 0.0133313722);
    assert!((g - want_g).abs().max() < 1e-9, "G {g}");
    let cdq = model.coriolis_matrix(&q, &dq) * dq;
    let want_cdq = Q::new(-0.0282398873, -0.0189610357, -0.0011841794, -0.0009172374);
    assert!((cdq - want_cdq).abs().max() < 1e-9, "C dq {cdq}");
    let bias = model.bias(&q, &dq);
    assert!(
        (bias - (want_cdq + want_g)).abs().max() < 1e-9,
        "bias {bias}"
    );
    // diag M to the digits given: 0.60446, 0.59796, 0.0035328, 0.00050686
    let m = model.mass_matrix(&q);
    let want_diag = [
        (0.60446, 1e-5),
        (0.59796, 1e-5),
        (0.0035328, 1e-7),
        (0.00050686, 1e-8),
    ];
    for (k, (want, half_ulp)) in want_diag.iter().enumerate() {
        assert!(
            (m[(k, k)] - want).abs() <= 0.5 * half_ulp * 1.0000001,
            "M[{k}{k}] = {} vs {want}",
            m[(k, k)]
        );
    }
}

#[test]
fn urdf_limits_match_params() {
    // URDF requires effort and velocity limits; for the actuated joints they are copies of the
    // YAML polygon (torque bound, no-load speed). This test keeps the two from diverging.
    let model = HoppyModel::packaged().unwrap();
    for act in hoppy_description::Actuator::ALL {
        let a = model.params().actuator(act);
        let i = model.chain().joint_index(&a.joint).unwrap();
        match model.chain().joint_kind(i).unwrap() {
            hoppy_description::urdf::MovingKind::Revolute {
                effort, velocity, ..
            } => {
                assert_eq!(effort, a.polygon.torque_bound, "{act:?} effort");
                assert!(
                    (velocity - a.polygon.no_load_speed()).abs() < 1e-14,
                    "{act:?} velocity"
                );
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn rotor_inertia_back_emf_spring_and_actuation() {
    let model = HoppyModel::packaged().unwrap();
    let mr = model.rotor_inertia();
    assert!((mr[(2, 2)] - 7e-6 * 26.9 * 26.9).abs() < 1e-15);
    assert!((mr[(3, 3)] - 7e-6 * 28.8 * 28.8).abs() < 1e-15);
    assert_eq!(mr[(0, 0)] + mr[(1, 1)], 0.0);
    let b = model.back_emf_damping();
    assert!((b[(3, 3)] - 0.0186 * 0.0135 * 28.8 * 28.8 / 1.3).abs() < 1e-15);
    let q = Q::new(0.4, 0.1, 1.0, -1.2);
    let tau = model.spring_torque(&q);
    assert_eq!(tau.fixed_rows::<3>(0).norm(), 0.0);
    assert!((tau[3] - 2.0 * (-0.0242 * -1.2 + 0.0108)).abs() < 1e-15);
    assert_eq!(model.actuated_joints(), [2, 3]);
    let u = nalgebra::Vector2::new(1.5, -0.5);
    assert_eq!(model.actuation_matrix() * u, Q::new(0.0, 0.0, 1.5, -0.5));
}
