//! Tuning aid: how robust a parameter file is, in process (no DDS), both fidelity modes.
//!
//! `cargo run --release -p hoppy_controller_node --example check_params -- [FILE.yaml] [--speed V]
//! [--offset S]`
//!
//! `FILE.yaml` is a ROS 2 parameter file as the node takes it (`/**: ros__parameters: ...`;
//! default: none, the built-in defaults). Prints one line per case with the mean true forward
//! speed over the hops after the settling time, the lowest apex and hip heights, and whether
//! it is within 10 % of the command with the hip above 3 cm. The cases, at the top speed
//! (`--speed`, default 1.4): tracking at 0.6, 1.0 and the top speed; kicks at eight phases of
//! a hop (+-1.5 N s along the boom, a 25 N sideways and a 10 N downward push); the peak limit
//! 10 % lower and higher; the values rounded to three digits; no gantry encoders; no
//! measured velocities; a 0.1 s dropout of the command stream. `--offset` moves the kicks and
//! the dropout later by S seconds (other phases of the hop than a search scored on). The last
//! line counts the cases that failed.

#[path = "../tests/common/mod.rs"]
mod common;

use common::battery;
use hoppy_controller_node::HoppingParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut file = None;
    let mut top = 1.4;
    let mut offset = 0.0;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--speed" => top = args.next().ok_or("--speed needs V")?.parse()?,
            "--offset" => offset = args.next().ok_or("--offset needs S")?.parse()?,
            other if other.starts_with("--") => {
                return Err(format!("unknown argument {other}").into())
            }
            path => file = Some(path.to_string()),
        }
    }
    let mut params = HoppingParams::default();
    if let Some(path) = &file {
        let f = hoppy_ros::params_file::ParamsFile::load(std::path::Path::new(path))?;
        params = params.with_params_file(&f)?;
    }
    let cases = battery::cases(&params, top, offset);
    let results: Vec<battery::Outcome> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .chunks(cases.len().div_ceil(2))
            .map(|chunk| s.spawn(move || chunk.iter().map(battery::run).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("case thread"))
            .collect()
    });
    let failed = results.iter().filter(|o| !o.ok).count();
    for o in &results {
        println!("{}", o.line);
    }
    println!("{failed} of {} cases failed", results.len());
    Ok(())
}
