//! A battery of closed-loop cases that says how robust a parameter set is at a top speed:
//! tracking at 0.6, 1.0 and the top speed, then at the top speed the peak limit 10 % lower and
//! higher, the values rounded to three digits, no gantry encoders, no measured velocities
//! (the "core" cases, where a gait that is not on a cliff must keep tracking), and kicks at
//! eight phases of a hop and a 0.1 s dropout (the "disturbance" cases, to be recovered from).
//! Used by the `check_params` and `search` examples.

use hoppy_controller_node::hopping::LIMITS;
use hoppy_controller_node::HoppingParams;
use hoppy_sim_node::{FidelityMode, Kick};

use super::{simulate, RunConfig, RunReport, FLOOR, MIN_APEX};

const SETTLE: f64 = 5.0;
const DURATION: f64 = 12.0;

/// A variant of the top-speed run: its name and what it changes.
type Variant = (&'static str, fn(&mut RunConfig));

/// One case of the battery.
pub struct Case {
    pub name: String,
    pub cfg: RunConfig,
    /// The speed is judged over the hops after this time.
    pub after: f64,
    pub speed: f64,
    pub kind: Kind,
}

/// What a case is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Tracking a speed from rest.
    Tracking,
    /// A variant of the top-speed run that must keep tracking (not on a cliff).
    Variant,
    /// A disturbance to recover from (kick, dropout).
    Disturbance,
}

/// How a case went.
pub struct Outcome {
    /// Within 10 % of the command, still hopping, the hip above 3 cm.
    pub ok: bool,
    /// Relative speed error, 10 for a run that erred, fell or stopped hopping.
    pub error: f64,
    /// A line for people.
    pub line: String,
}

/// Runs a case.
pub fn run(case: &Case) -> Outcome {
    judge(case, &simulate(&case.cfg))
}

fn judge(case: &Case, r: &RunReport) -> Outcome {
    let (mean, n) = r.mean_speed_after(case.after);
    let apex = r.min_apex_after(case.after);
    let hopping = r.error.is_none() && n >= 8 && apex > MIN_APEX && r.min_hip > FLOOR;
    let error = if hopping {
        ((mean - case.speed) / case.speed).abs()
    } else {
        10.0
    };
    let ok = error < 0.10;
    let err = r.error.as_deref().unwrap_or("");
    Outcome {
        ok,
        error,
        line: format!(
            "{:<44} {:>6.3} m/s ({:+5.1} %) over {:>3} hops, apex >= {:.3} m, hip >= {:+.3} m {} {err}",
            case.name,
            mean,
            100.0 * (mean - case.speed) / case.speed,
            n,
            apex,
            r.min_hip,
            if ok { "ok" } else { "FAIL" },
        ),
    }
}

/// The parameters rounded to three significant digits.
pub fn rounded(params: &HoppingParams) -> HoppingParams {
    let mut p = params.clone();
    for l in LIMITS {
        if let Some(slot) = p.value_mut(l.name) {
            if *slot != 0.0 && slot.is_finite() {
                let digits = 3 - 1 - slot.abs().log10().floor() as i32;
                let scale = 10f64.powi(digits);
                *slot = (*slot * scale).round() / scale;
            }
        }
    }
    p
}

/// The battery for `params` at the top speed `top`; the kicks and the dropout start at
/// `5.0003 + offset` s and every 25 ms up to 0.175 s later (a search scores on offset 0; other
/// offsets check it on phases it never saw).
pub fn cases(params: &HoppingParams, top: f64, offset: f64) -> Vec<Case> {
    let mut out = Vec::new();
    for mode in [FidelityMode::Reference, FidelityMode::Physical] {
        let base = |v: f64| {
            let mut cfg = RunConfig::new(mode, v);
            cfg.params = params.clone();
            cfg.params.speed_command = v;
            cfg.duration = DURATION;
            cfg
        };
        for v in [0.6, 1.0, top] {
            out.push(Case {
                name: format!("{mode:?} {v} m/s"),
                cfg: base(v),
                after: SETTLE,
                speed: v,
                kind: Kind::Tracking,
            });
        }
        let kicks: [(&str, f64, [f64; 3]); 4] = [
            ("forward 1.5 N s", 0.0, [0.0, 1.5, 0.0]),
            ("backward 1.5 N s", 0.0, [0.0, -1.5, 0.0]),
            ("sideways 25 N", 0.0997, [-25.0, 0.0, 0.0]),
            ("downward 10 N", 0.0497, [0.0, 0.0, -10.0]),
        ];
        for (what, duration, force) in kicks {
            // Eight phases over 0.175 s: at least one hop of the gaits of interest.
            for phase in (0..8).map(|i| 0.025 * f64::from(i)) {
                let t = 5.0003 + offset + phase;
                let mut cfg = base(top);
                cfg.kicks = vec![Kick { t, duration, force }];
                out.push(Case {
                    name: format!("{mode:?} {top}: {what} at {t:.2} s"),
                    cfg,
                    after: t + 3.0,
                    speed: top,
                    kind: Kind::Disturbance,
                });
            }
        }
        // Variants that must keep tracking: not on a cliff of a parameter or a sensor.
        let variants: [Variant; 5] = [
            ("peak limit x0.9", |c| c.params.horizontal_peak_limit *= 0.9),
            ("peak limit x1.1", |c| c.params.horizontal_peak_limit *= 1.1),
            ("values to 3 digits", |c| c.params = rounded(&c.params)),
            ("no gantry encoders", |c| c.gantry = false),
            ("no measured velocities", |c| c.velocities = false),
        ];
        for (what, change) in variants {
            let mut cfg = base(top);
            change(&mut cfg);
            out.push(Case {
                name: format!("{mode:?} {top}: {what}"),
                cfg,
                after: SETTLE,
                speed: top,
                kind: Kind::Variant,
            });
        }
        let mut cfg = base(top);
        cfg.stalls = vec![(5.0003 + offset, 0.1)];
        out.push(Case {
            name: format!("{mode:?} {top}: 0.1 s dropout at {:.2} s", 5.0003 + offset),
            cfg,
            after: 8.0 + offset,
            speed: top,
            kind: Kind::Disturbance,
        });
    }
    out
}
