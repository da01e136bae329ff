//! Prints the model's terms at a set of states, for external checks (Pinocchio test peer).
//!
//! ```sh
//! cargo run -p hoppy_description --example dump_model -- --json [STATES.json]
//! ```
//!
//! `STATES.json` has `{"states": [{"q": [..4], "dq": [..4], "pf": [..3]}, ...]}` (extra keys
//! are ignored); it defaults to the crate's copy of the original simulator's reference states.
//! Without `--json` a short human-readable summary of the first state is printed instead.

use std::process::ExitCode;

use hoppy_description::{HoppyModel, Q};
use nalgebra::{Dim, Matrix, RawStorage, Vector3};
use serde_json::{json, Value};

const DEFAULT_STATES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/original_model_states.json"
);

/// Row-major nested list (a column vector becomes a flat list).
fn rows<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>) -> Value {
    if m.ncols() == 1 {
        json!((0..m.nrows()).map(|i| m[(i, 0)]).collect::<Vec<_>>())
    } else {
        json!((0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())
            .collect::<Vec<_>>())
    }
}

fn vector(v: &Value, key: &str, n: usize) -> Result<Vec<f64>, String> {
    let a = v[key]
        .as_array()
        .ok_or_else(|| format!("state has no array `{key}`"))?;
    let x: Option<Vec<f64>> = a.iter().map(Value::as_f64).collect();
    match x {
        Some(x) if x.len() == n => Ok(x),
        _ => Err(format!("`{key}` must be {n} numbers")),
    }
}

fn dump(model: &HoppyModel, state: &Value) -> Result<Value, String> {
    let q = Q::from_column_slice(&vector(state, "q", 4)?);
    let dq = Q::from_column_slice(&vector(state, "dq", 4)?);
    let pf = Vector3::from_column_slice(&vector(state, "pf", 3)?);
    let c = model.coriolis_matrix(&q, &dq);
    let st = model.step_terms(&q, &dq, Some(&pf));
    let contact = st.contact.ok_or("no contact terms")?;
    Ok(json!({
        "q": rows(&q), "dq": rows(&dq), "pf": rows(&pf),
        "M": rows(&st.mass_matrix),
        "C": rows(&c),
        "Cdq": rows(&(c * dq)),
        "G": rows(&model.gravity(&q)),
        "bias": rows(&st.bias),
        "p_toe": rows(&st.toe_position),
        "v_toe": rows(&model.toe_velocity(&q, &dq)),
        "J_toe": rows(&model.toe_jacobian(&q)),
        "dJ_toe_dq": rows(&model.toe_jdot_dq(&q, &dq)),
        "p_hip": rows(&model.hip_position(&q)),
        "p_toe_HIP": rows(&model.foot_in_hip(&q)),
        "J_toe_HIP": rows(&model.foot_jacobian_in_hip(&q)),
        "Jhc": rows(&contact.jacobian),
        "dJhc": rows(&model.contact_jacobian_dot(&q, &dq, &pf)),
        "dJhc_dq": rows(&contact.jdot_dq),
        "CoM": rows(&model.com(&q)),
        "kinetic_energy": model.kinetic_energy(&q, &dq),
        "potential_energy": model.potential_energy(&q),
    }))
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let as_json = args.iter().any(|a| a == "--json");
    let path = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .map_or(DEFAULT_STATES, String::as_str);
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let input: Value = serde_json::from_str(&text).map_err(|e| format!("{path}: {e}"))?;
    let states = input["states"]
        .as_array()
        .ok_or_else(|| format!("{path}: no `states` array"))?;
    let model = HoppyModel::packaged().map_err(|e| e.to_string())?;
    let out: Result<Vec<Value>, String> = states.iter().map(|s| dump(&model, s)).collect();
    let out = out?;
    if as_json {
        let doc = json!({
            "joint_names": model.joint_names(),
            "total_mass": model.chain().total_mass(),
            "gravity": rows(&model.gravity_vector()),
            "states": out,
        });
        println!("{doc}");
    } else if let Some(first) = out.first() {
        println!(
            "HOPPY model, {} states from {path}; first state:",
            out.len()
        );
        for key in ["q", "dq", "M", "bias", "p_toe", "Jhc", "dJhc_dq", "CoM"] {
            println!("  {key:8} {}", first[key]);
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dump_model: {e}");
            ExitCode::FAILURE
        }
    }
}
