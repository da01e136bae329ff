//! Tuning aid: a (1+lambda) evolution strategy over the hopping controller's parameters, run
//! in process (no DDS) in both fidelity modes. Prints each improvement as YAML-ready values.
//!
//! `cargo run --release -p hoppy_controller_node --example search -- [--speeds 0.6,1.0,1.4]
//! [--time S] [--generations N] [--lambda N] [--sigma S] [--min-sigma S] [--seed N] [--params FILE.yaml]
//! [--only name,name,...] [--coordinate] [--robust | --battery]`
//!
//! Score of a parameter set: for every mode and commanded speed, the mean forward speed over
//! the hops after 5 s against the command (relative error), plus the worst single hop's
//! relative error over the last 10 hops (weighted 0.25); a run that ends in an error, falls
//! or brings the hip within 3 cm of the ground scores 10. The score is the worst case over modes and speeds (lower is better). With
//! `--robust`, the top speed must also survive a 10 % higher horizontal peak limit and forward
//! and backward kicks (1.5 N s at 4 s, back on speed after 7.5 s). With `--battery`, the score
//! is the `check_params` battery at the top speed (`tests/common/battery.rs`): the worst speed
//! error of its core cases (tracking, the peak limit +-10 %, rounded values, sensor variants)
//! with four times its excess over 7.5 % added (a margin inside the 10 % band), plus 0.01 for
//! each of its kicks and dropouts that is not recovered from.

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::{Arc, Mutex};

use common::battery::Kind;
use hoppy_controller_node::hopping::LIMITS;
use hoppy_controller_node::HoppingParams;
use hoppy_sim_node::sensors::SplitMix64;
use hoppy_sim_node::FidelityMode;

/// The parameters searched by default, with the scale of one unit step of the search.
const SEARCHED: &[(&str, f64)] = &[
    ("kp_flight", 200.0),
    ("kd_flight", 5.0),
    ("raibert_gain", 0.02),
    ("raibert_error_gain", 0.02),
    ("foot_height", 0.015),
    ("swing_lift", 0.005),
    ("retraction", 0.2),
    ("retraction_vertical", 0.2),
    ("retraction_overrun", 0.01),
    ("swing_feedforward", 0.2),
    ("stance_time", 0.015),
    ("vertical_peak", 15.0),
    ("vertical_profile[0]", 0.5),
    ("vertical_profile[1]", 0.5),
    ("vertical_profile[2]", 0.5),
    ("horizontal_profile[0]", 0.5),
    ("horizontal_profile[1]", 0.5),
    ("horizontal_profile[2]", 0.5),
    ("horizontal_peak_per_speed", 5.0),
    ("horizontal_peak_limit", 15.0),
    ("speed_gain", 2.0),
    ("kp_stance", 0.05),
    ("kd_stance", 0.03),
    ("q_stance[0]", 0.1),
    ("q_stance[1]", 0.1),
    ("max_leg_length", 0.005),
    ("blend_time", 0.005),
    ("liftoff_retraction", 0.01),
    ("foot_offset", 0.01),
    ("min_stance_time", 0.01),
    ("speed_reset_error", 0.1),
    ("speed_ramp", 0.3),
];

/// The hip came within 3 cm of the ground: the body would be on it (contact is at the toe
/// only in the simulator, so it would sink through and could get up again).
fn below(r: &common::RunReport) -> bool {
    r.min_hip < common::FLOOR
}

/// The score of `--battery`, with the tracking cases' errors.
fn battery_score(params: &HoppingParams, top: f64) -> (f64, Vec<f64>) {
    let mut core = 0.0f64;
    let mut missed = 0;
    let mut tracking = Vec::new();
    for case in common::battery::cases(params, top, 0.0) {
        let o = common::battery::run(&case);
        match case.kind {
            Kind::Disturbance => missed += usize::from(!o.ok),
            Kind::Tracking => {
                core = core.max(o.error);
                tracking.push(o.error);
            }
            Kind::Variant => core = core.max(o.error),
        }
        // Already worse than any useful set: skip the rest.
        if core >= 10.0 {
            break;
        }
    }
    // Tracking first, with a margin inside the 10 % band; then every disturbance recovered.
    (
        core + 4.0 * (core - 0.075).max(0.0) + 0.01 * missed as f64,
        tracking,
    )
}

fn score(params: &HoppingParams, speeds: &[f64], time: f64, robust: bool) -> (f64, Vec<f64>) {
    let mut worst = 0.0f64;
    let mut means = Vec::new();
    let top = speeds.iter().copied().fold(0.0, f64::max);
    for mode in [FidelityMode::Reference, FidelityMode::Physical] {
        for &v in speeds {
            let mut cfg = common::RunConfig::new(mode, v);
            cfg.params = params.clone();
            cfg.params.speed_command = v;
            cfg.duration = time;
            let r = common::simulate(&cfg);
            let (mean, n) = r.mean_speed_after(5.0);
            means.push(mean);
            let s = if r.error.is_some()
                || n < 5
                || r.min_apex_after(5.0) < common::MIN_APEX
                || below(&r)
            {
                10.0
            } else {
                ((mean - v) / v).abs() + 0.25 * r.worst_hop_error_last(10, v)
            };
            worst = worst.max(s);
            if !(robust && v == top) {
                continue;
            }
            // At the top speed the regulator runs at its peak limit: a gait that falls when
            // pushed a little harder (a 10 % higher limit), or kicked, sits on a cliff.
            let mut harder = cfg.clone();
            harder.params.horizontal_peak_limit *= 1.1;
            let r = common::simulate(&harder);
            let (mean, _) = r.mean_speed_after(5.0);
            let fell = r.error.is_some() || r.min_apex_after(5.0) < 0.15 || below(&r);
            worst = worst.max(if fell {
                10.0
            } else {
                2.0 * (0.85 - mean / v).max(0.0)
            });
            for impulse in [1.5, -1.5] {
                let mut kicked = cfg.clone();
                kicked.kicks = vec![hoppy_sim_node::Kick {
                    t: 4.0003,
                    duration: 0.0,
                    force: [0.0, impulse, 0.0],
                }];
                let r = common::simulate(&kicked);
                let (mean, n) = r.mean_speed_after(7.5);
                let s = if r.error.is_some() || n < 5 || r.min_apex_after(7.5) < 0.15 || below(&r) {
                    10.0
                } else {
                    ((mean - v) / v).abs()
                };
                worst = worst.max(s);
            }
        }
    }
    (worst, means)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut speeds = vec![0.6, 1.0, 1.4];
    let mut time = 12.0;
    let mut generations = 200;
    let mut lambda = 8;
    let mut sigma = 1.0;
    let mut min_sigma = 0.05;
    let mut seed = 1u64;
    let mut params = HoppingParams::default();
    let mut only: Option<Vec<String>> = None;
    let mut coordinate = false;
    let mut robust = false;
    let mut battery = false;
    while let Some(a) = args.next() {
        let mut next = |what: &str| args.next().ok_or(format!("{a} needs {what}"));
        match a.as_str() {
            "--speeds" => {
                speeds = next("V,V,..")?
                    .split(',')
                    .map(str::parse)
                    .collect::<Result<_, _>>()?
            }
            "--time" => time = next("S")?.parse()?,
            "--generations" => generations = next("N")?.parse()?,
            "--lambda" => lambda = next("N")?.parse()?,
            "--sigma" => sigma = next("S")?.parse()?,
            "--min-sigma" => min_sigma = next("S")?.parse()?,
            "--seed" => seed = next("N")?.parse()?,
            "--params" => {
                params = serde_yaml::from_str(&std::fs::read_to_string(next("FILE")?)?)?;
            }
            "--coordinate" => coordinate = true,
            "--robust" => robust = true,
            "--battery" => battery = true,
            "--only" => only = Some(next("names")?.split(',').map(String::from).collect()),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let searched: Vec<(&str, f64)> = SEARCHED
        .iter()
        .copied()
        .filter(|(n, _)| only.as_ref().is_none_or(|o| o.iter().any(|x| x == n)))
        .collect();
    let mut rng = SplitMix64::new(seed);
    let top = speeds.iter().copied().fold(0.0, f64::max);
    let evaluate = |p: &HoppingParams| {
        if battery {
            battery_score(p, top)
        } else {
            score(p, &speeds, time, robust)
        }
    };
    let (mut best, means) = evaluate(&params);
    println!("start score {best:.4} means {means:.3?}");
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    for g in 0..generations {
        let candidates: Vec<HoppingParams> = if coordinate {
            // One parameter at a time, both ways, at four step sizes: follows narrow ridges
            // that isotropic steps miss.
            let mut c = Vec::new();
            for (name, scale) in &searched {
                let l = LIMITS.iter().find(|l| l.name == *name).expect("known name");
                for step in [-2.0, -1.0, -0.5, -0.25, 0.25, 0.5, 1.0, 2.0] {
                    let mut p = params.clone();
                    let slot = p.value_mut(name).expect("known name");
                    *slot = (*slot + sigma * scale * step).clamp(l.min, l.max);
                    c.push(p);
                }
            }
            c
        } else {
            (0..lambda)
                .map(|_| {
                    let mut p = params.clone();
                    for (name, scale) in &searched {
                        let l = LIMITS.iter().find(|l| l.name == *name).expect("known name");
                        let slot = p.value_mut(name).expect("known name");
                        *slot = (*slot + sigma * scale * rng.normal()).clamp(l.min, l.max);
                    }
                    p
                })
                .collect()
        };
        let results = Arc::new(Mutex::new(Vec::new()));
        let work = Arc::new(Mutex::new(candidates.into_iter().enumerate()));
        std::thread::scope(|s| {
            for _ in 0..threads {
                let (work, results) = (work.clone(), results.clone());
                let evaluate = &evaluate;
                s.spawn(move || loop {
                    let Some((i, p)) = work.lock().expect("work").next() else {
                        break;
                    };
                    let r = evaluate(&p);
                    results.lock().expect("results").push((i, p, r));
                });
            }
        });
        let mut results = Arc::try_unwrap(results)
            .map_err(|_| "results still shared")?
            .into_inner()?;
        results.sort_by(|a, b| a.2 .0.total_cmp(&b.2 .0).then(a.0.cmp(&b.0)));
        let (_, p, (s, means)) = results.swap_remove(0);
        if s < best {
            best = s;
            params = p;
            if !coordinate {
                sigma *= 1.5;
            }
            println!("gen {g} score {best:.4} sigma {sigma:.3} means {means:.3?}");
            for (name, _) in &searched {
                println!("  {name}: {}", params.value(name).unwrap_or(f64::NAN));
            }
        } else {
            sigma = (sigma * 0.9).max(min_sigma);
        }
    }
    println!("final score {best:.4}");
    println!("{}", serde_yaml::to_string(&params)?);
    Ok(())
}
