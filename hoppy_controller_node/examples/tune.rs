//! Tuning aid: runs the hopping controller in the simulator (in process, no DDS) and prints
//! the controller's hops measured on the true state.
//!
//! `cargo run --release -p hoppy_controller_node --example tune -- [reference|physical]
//! [--speed V] [--time S] [--params FILE.yaml] [--no-gantry] [--no-velocity]
//! [--kick T:FX,FY,FZ:DUR] [--last N] [--delay PERIODS] [--stall T:DUR] [--late SHARE]
//! [--seed N]`

#[path = "../tests/common/mod.rs"]
mod common;

use hoppy_controller_node::HoppingParams;
use hoppy_sim_node::{FidelityMode, Kick};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut cfg = common::RunConfig::new(FidelityMode::Reference, 1.0);
    let mut speed = None;
    let mut last = 10;
    while let Some(a) = args.next() {
        match a.as_str() {
            "reference" => cfg.mode = FidelityMode::Reference,
            "physical" => cfg.mode = FidelityMode::Physical,
            "--speed" => speed = Some(args.next().ok_or("--speed V")?.parse()?),
            "--time" => cfg.duration = args.next().ok_or("--time S")?.parse()?,
            "--last" => last = args.next().ok_or("--last N")?.parse()?,
            "--params" => {
                let text = std::fs::read_to_string(args.next().ok_or("--params FILE")?)?;
                cfg.params = serde_yaml::from_str::<HoppingParams>(&text)?;
            }
            "--trace" => cfg.trace_every = args.next().ok_or("--trace N")?.parse()?,
            "--no-gantry" => cfg.gantry = false,
            "--no-velocity" => cfg.velocities = false,
            "--stall" => {
                let s = args.next().ok_or("--stall T:DUR")?;
                let (t, d) = s.split_once(':').ok_or("--stall T:DUR")?;
                cfg.stalls.push((t.parse()?, d.parse()?));
            }
            "--late" => cfg.late_share = args.next().ok_or("--late SHARE")?.parse()?,
            "--seed" => cfg.late_seed = args.next().ok_or("--seed N")?.parse()?,
            "--delay" => cfg.delay_periods = args.next().ok_or("--delay N")?.parse()?,
            "--kick" => {
                let s = args.next().ok_or("--kick T:FX,FY,FZ:DUR")?;
                let p: Vec<&str> = s.split(':').collect();
                let f: Vec<f64> = p[1].split(',').map(str::parse).collect::<Result<_, _>>()?;
                cfg.kicks.push(Kick {
                    t: p[0].parse()?,
                    duration: p.get(2).map_or(Ok(0.0), |d| d.parse())?,
                    force: [f[0], f[1], f[2]],
                });
            }
            "--change" => {
                let s = args.next().ok_or("--change T:V")?;
                let (t, v) = s.split_once(':').ok_or("--change T:V")?;
                cfg.speed_changes.push((t.parse()?, v.parse()?));
            }
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    if let Some(v) = speed {
        cfg.params.speed_command = v;
    }
    let wall = std::time::Instant::now();
    let r = common::simulate(&cfg);
    println!(" hop   t_end  period  stance  speed   apex  est    peak  imp_f  imp_z scale");
    for (i, h) in r.hops.iter().enumerate() {
        println!(
            "{:4} {:7.3} {:6.3} {:6.3} {:6.3} {:6.3} {:6.3} {:6.2} {:6.3} {:6.3} {:5.2}",
            i + 1,
            h.t_end,
            h.period,
            h.stance,
            h.speed,
            h.apex,
            h.estimate,
            h.peak,
            h.impulse_fwd,
            h.impulse_z,
            h.force_scale
        );
    }
    let v = cfg.params.speed_command;
    let mean = r.mean_speed_last(last);
    println!(
        "mode {:?} cmd {v} | {} hops in {:.2} s | mean of last {last}: {} ({}) | worst hop {:.3} | min hip {:.3} | err {:?} | rejected {} | wall {:.2} s",
        cfg.mode,
        r.hops.len(),
        r.t_end,
        mean.map_or("-".into(), |m| format!("{m:.3}")),
        mean.map_or("-".into(), |m| format!("{:+.1} %", 100.0 * (m - v) / v)),
        r.worst_hop_error_last(last, v),
        r.min_hip,
        r.error,
        r.rejected,
        wall.elapsed().as_secs_f64()
    );
    Ok(())
}
