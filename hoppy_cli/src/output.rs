//! Hop table and run summary in the user's chosen format.

use std::io::Write;

use anyhow::Result;
use clap::ValueEnum;
use hoppy_sim_node::{HopRecord, SimState, HOP_COLUMNS};
use serde::Serialize;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned columns and a readable summary.
    Table,
    /// The hop table as CSV (header + one row per hop).
    Csv,
    /// One JSON object: `hops` and `summary`.
    Json,
}

/// The short summary printed under the hop table.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Completed hops (with liftoff).
    pub hops_completed: usize,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Mean forward speed over the run: gantry angle travelled times boom radius over time,
    /// positive forward as the controller's speed command (m/s). The hop table's speeds are
    /// `dq1 * R` as in the original simulator, negative forward.
    pub mean_speed_mps: f64,
    /// Steady forward speed: the boom arc from the liftoff of the middle completed hop to the
    /// last liftoff, over that time (m/s), positive forward; NaN (`null`) with fewer than four
    /// completed hops. It leaves out the start from rest, so it is the number to compare with
    /// the speed command.
    pub steady_speed_mps: f64,
    /// Mean stance duration over completed hops (s).
    pub mean_stance_s: f64,
    /// Mean apex hip height over hops 2.. (the first is the drop from the start) (m).
    pub mean_apex_hip_height_m: f64,
    /// Electrical energy drawn per completed hop (J).
    pub electrical_energy_per_hop_j: f64,
    /// Lowest height of the hip axis over the run (m). Reference mode has contact at the toe
    /// only, so a folded leg lets the hip sink through the floor (below 0) where the real
    /// robot's body would be lying on the ground: such a run is not physical from then on.
    /// Physical mode's body contact stops the hip housing at the floor.
    pub lowest_hip_height_m: f64,
    /// Wall-clock time (s).
    pub wall_time_s: f64,
    /// Simulated time over wall time.
    pub real_time_factor: f64,
    /// How the closed loop over DDS went (`hoppy run`; none for the in-process `hoppy sim`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<LoopHealth>,
}

/// The simulator's counters of a closed-loop run, from its `/diagnostics`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoopHealth {
    /// Stepping on the wall clock (else lockstep).
    pub realtime: bool,
    /// Steps simulated.
    pub steps: u64,
    /// Realtime: steps that ran on the previous command because their own came late.
    /// Lockstep: steps run at zero volts because no command came within the timeout.
    pub steps_without_their_command: u64,
    /// Realtime: steps at zero volts because the last command was older than the command
    /// timeout.
    pub steps_at_zero_volts: u64,
    /// Realtime: steps whose command deadline was moved because the simulator's CPU was
    /// taken from it while it waited (steal time on a VM, a stop): its controller on that CPU
    /// could not run either. Not counted as late when their command then came.
    pub steps_given_lost_cpu_time: u64,
    /// Realtime: how often the simulator fell far behind the wall clock and paused the world
    /// instead of catching up.
    pub slips: u64,
    /// Wall time given up by those slips (s).
    pub slipped_s: f64,
    /// Simulated time over wall time from the first command to the last step, as the
    /// simulator measures it (NaN if it reported none); the run's `real_time_factor` also
    /// counts start-up and discovery.
    pub loop_rate: f64,
    /// The CPU both nodes ran on (`hoppy run --cpu`), none when left to the kernel.
    pub cpu: Option<usize>,
    /// The nice value `hoppy run` gave both nodes (realtime), none when it set none.
    pub nice: Option<i32>,
}

impl LoopHealth {
    /// The summary line, in words.
    pub fn describe(&self) -> String {
        let mut placed = match self.cpu {
            Some(c) => format!(", both nodes on CPU {c}"),
            None => String::new(),
        };
        if let Some(n) = self.nice {
            let both = if self.cpu.is_some() {
                ""
            } else {
                ", both nodes"
            };
            placed.push_str(&format!("{both} at nice {n}"));
        }
        if self.realtime {
            let lost = match self.steps_given_lost_cpu_time {
                0 => String::new(),
                n => format!(", {n} given the wait time their CPU lost to the host"),
            };
            format!(
                "realtime loop: {} steps{placed}, {} on the previous command (theirs late), {} \
                 at zero volts (command timeout), fell behind and paused {}x ({:.3} s){lost}",
                self.steps,
                self.steps_without_their_command,
                self.steps_at_zero_volts,
                self.slips,
                self.slipped_s
            )
        } else {
            let rate = if self.loop_rate.is_finite() {
                format!(" at {:.1}x real time", self.loop_rate)
            } else {
                String::new()
            };
            format!(
                "lockstep loop: {} steps{rate}{placed}, {} at zero volts (no command within the \
                 timeout)",
                self.steps, self.steps_without_their_command
            )
        }
    }
}

/// Steady forward speed over the second half of a run's hops, from `(t, forward distance)` (s,
/// m) at each completed hop's liftoff, in order: NaN with fewer than four.
pub fn steady_speed(liftoffs: &[(f64, f64)]) -> f64 {
    if liftoffs.len() < 4 {
        return f64::NAN;
    }
    let (t0, d0) = liftoffs[(liftoffs.len() - 1) / 2];
    let (t1, d1) = liftoffs[liftoffs.len() - 1];
    (d1 - d0) / (t1 - t0)
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, c) = v.fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
    if c == 0 {
        f64::NAN
    } else {
        s / c as f64
    }
}

impl Summary {
    /// Summarises a hop table.
    pub fn from_table(
        hops: &[HopRecord],
        sim_time_s: f64,
        mean_speed_mps: f64,
        electrical_energy_per_hop_j: f64,
        wall_time_s: f64,
    ) -> Self {
        Self {
            hops_completed: hops.iter().filter(|h| h.liftoff_s.is_some()).count(),
            sim_time_s,
            mean_speed_mps,
            steady_speed_mps: f64::NAN,
            lowest_hip_height_m: f64::NAN,
            mean_stance_s: mean(hops.iter().filter_map(|h| h.stance_s)),
            mean_apex_hip_height_m: mean(hops.iter().skip(1).map(|h| h.apex_hip_height_m)),
            electrical_energy_per_hop_j,
            wall_time_s,
            real_time_factor: sim_time_s / wall_time_s.max(1e-9),
            closed_loop: None,
        }
    }

    /// Summarises a headless run from its final state.
    pub fn from_run(
        hops: &[HopRecord],
        final_state: &SimState,
        boom_radius: f64,
        wall_time_s: f64,
    ) -> Self {
        let done = hops.iter().filter(|h| h.liftoff_s.is_some()).count().max(1) as f64;
        let t = final_state.t.max(f64::MIN_POSITIVE);
        Self::from_table(
            hops,
            final_state.t,
            -final_state.q()[0] * boom_radius / t,
            final_state.energy().electrical / done,
            wall_time_s,
        )
    }
}

/// A warning for a run whose hip went below the floor (see [`Summary::lowest_hip_height_m`]).
pub fn below_floor_warning(summary: &Summary) -> Option<String> {
    let z = summary.lowest_hip_height_m;
    (z < 0.0).then(|| {
        format!(
            "hoppy: warning: the hip axis went {:.3} m below the floor (the robot fell; \
             reference mode has contact at the toe only, so what follows is not physical)",
            -z
        )
    })
}

/// Writes the hop table and summary.
pub fn write_hops(
    out: &mut dyn Write,
    format: Format,
    hops: &[HopRecord],
    summary: &Summary,
) -> Result<()> {
    match format {
        Format::Csv => {
            writeln!(out, "{}", HOP_COLUMNS.join(","))?;
            for h in hops {
                writeln!(out, "{}", h.csv_fields().join(","))?;
            }
        }
        Format::Json => {
            #[derive(Serialize)]
            struct Doc<'a> {
                columns: [&'static str; 8],
                hops: &'a [HopRecord],
                summary: &'a Summary,
            }
            serde_json::to_writer_pretty(
                &mut *out,
                &Doc {
                    columns: HOP_COLUMNS,
                    hops,
                    summary,
                },
            )?;
            writeln!(out)?;
        }
        Format::Table => {
            let widths = [4, 12, 12, 10, 18, 18, 20, 13];
            let header: Vec<String> = HOP_COLUMNS
                .iter()
                .zip(widths)
                .map(|(c, w)| format!("{c:>w$}"))
                .collect();
            writeln!(out, "{}", header.join(" "))?;
            for h in hops {
                let opt = |v: Option<f64>, p: usize| match v {
                    Some(x) => format!("{x:.p$}"),
                    None => "-".into(),
                };
                let cells = [
                    h.hop.to_string(),
                    format!("{:.4}", h.touchdown_s),
                    opt(h.liftoff_s, 4),
                    opt(h.stance_s, 4),
                    format!("{:.4}", h.apex_hip_height_m),
                    opt(h.liftoff_speed_mps, 3),
                    format!("{:.3}", h.touchdown_speed_mps),
                    format!("{:.1}", h.peak_grf_z_n),
                ];
                let row: Vec<String> = cells
                    .iter()
                    .zip(widths)
                    .map(|(c, w)| format!("{c:>w$}"))
                    .collect();
                writeln!(out, "{}", row.join(" "))?;
            }
            let s = summary;
            writeln!(out)?;
            writeln!(
                out,
                "{} hops in {:.3} s simulated ({:.3} s wall, {:.1}x real time)",
                s.hops_completed, s.sim_time_s, s.wall_time_s, s.real_time_factor
            )?;
            // A value the run has too few hops for is a dash, as in the table.
            let num = |v: f64| {
                if v.is_finite() {
                    format!("{v:8.3}")
                } else {
                    format!("{:>8}", "-")
                }
            };
            writeln!(out, "mean forward speed  {} m/s", num(s.mean_speed_mps))?;
            writeln!(
                out,
                "steady forward speed{} m/s (second half of the hops)",
                num(s.steady_speed_mps)
            )?;
            writeln!(out, "mean stance time    {} s", num(s.mean_stance_s))?;
            writeln!(
                out,
                "mean apex hip height{} m",
                num(s.mean_apex_hip_height_m)
            )?;
            writeln!(
                out,
                "energy per hop      {} J electrical",
                num(s.electrical_energy_per_hop_j)
            )?;
            writeln!(out, "lowest hip height   {} m", num(s.lowest_hip_height_m))?;
            if let Some(l) = &s.closed_loop {
                writeln!(out, "{}", l.describe())?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hoppy_sim_node::SimState;

    #[test]
    fn the_mean_speed_is_positive_when_hoppy_hops_forward() {
        // Forward is decreasing boom yaw: after 2 s at -0.5 rad on a 1.2 m boom, 0.3 m/s.
        let mut end = SimState::new([-0.5, 0.0, 1.0, -1.5], [0.0; 4]);
        end.t = 2.0;
        let s = Summary::from_run(&[], &end, 1.2, 1.0);
        assert!(
            (s.mean_speed_mps - 0.3).abs() < 1e-12,
            "{}",
            s.mean_speed_mps
        );
        let mut text = Vec::new();
        write_hops(&mut text, Format::Table, &[], &s).expect("write");
        let text = String::from_utf8(text).expect("utf8");
        assert!(text.contains("mean forward speed     0.300 m/s"), "{text}");
    }

    #[test]
    fn the_steady_speed_leaves_out_the_first_half_of_the_hops() {
        // Slow start, then 1.4 m/s from the third liftoff on: the steady speed sees only that.
        let lo = [
            (0.3, 0.05),
            (0.5, 0.15),
            (0.7, 0.4),
            (0.9, 0.68),
            (1.1, 0.96),
        ];
        assert!(
            (steady_speed(&lo) - 1.4).abs() < 1e-12,
            "{}",
            steady_speed(&lo)
        );
        // Four liftoffs: the last two of their three cycles.
        assert!((steady_speed(&lo[1..]) - 1.4).abs() < 1e-12);
        // A slow cycle in the second half counts.
        let slow_end = [lo[0], lo[1], lo[2], lo[3], (1.3, 1.0)];
        assert!((steady_speed(&slow_end) - 0.6 / 0.6).abs() < 1e-12);
        assert!(steady_speed(&lo[..3]).is_nan());
    }

    #[test]
    fn a_closed_loop_run_reports_its_loop_in_the_table_and_the_json() {
        let mut end = SimState::new([0.0; 4], [0.0; 4]);
        end.t = 2.0;
        let mut s = Summary::from_run(&[], &end, 1.2, 1.0);
        let table = |s: &Summary| {
            let mut text = Vec::new();
            write_hops(&mut text, Format::Table, &[], s).expect("write");
            String::from_utf8(text).expect("utf8")
        };
        // The in-process `hoppy sim` has no loop to report.
        assert!(!table(&s).contains("loop:"), "{}", table(&s));
        s.closed_loop = Some(LoopHealth {
            realtime: true,
            steps: 2000,
            steps_without_their_command: 37,
            steps_at_zero_volts: 4,
            steps_given_lost_cpu_time: 0,
            slips: 1,
            slipped_s: 0.3,
            loop_rate: 1.0,
            cpu: None,
            nice: None,
        });
        let text = table(&s);
        assert!(
            text.contains(
                "realtime loop: 2000 steps, 37 on the previous command (theirs late), 4 at zero \
                 volts (command timeout), fell behind and paused 1x (0.300 s)\n"
            ),
            "{text}"
        );
        if let Some(l) = s.closed_loop.as_mut() {
            l.steps_given_lost_cpu_time = 12;
        }
        assert!(
            table(&s)
                .contains("paused 1x (0.300 s), 12 given the wait time their CPU lost to the host"),
            "{}",
            table(&s)
        );
        if let Some(l) = s.closed_loop.as_mut() {
            (l.steps_given_lost_cpu_time, l.nice) = (0, Some(-20));
        }
        assert!(
            table(&s).contains("realtime loop: 2000 steps, both nodes at nice -20, 37 on"),
            "{}",
            table(&s)
        );
        let mut json = Vec::new();
        write_hops(&mut json, Format::Json, &[], &s).expect("write");
        let v: serde_json::Value = serde_json::from_slice(&json).expect("json");
        assert_eq!(v["summary"]["closed_loop"]["steps_at_zero_volts"], 4);
        assert_eq!(v["summary"]["closed_loop"]["nice"], -20);
        if let Some(l) = s.closed_loop.as_mut() {
            (l.realtime, l.nice) = (false, None);
        }
        assert!(
            table(&s).contains("lockstep loop: 2000 steps at 1.0x real time, 37 at zero volts"),
            "{}",
            table(&s)
        );
        if let Some(l) = s.closed_loop.as_mut() {
            (l.loop_rate, l.cpu) = (27.46, Some(1));
        }
        let text = table(&s);
        assert!(
            text.contains("lockstep loop: 2000 steps at 27.5x real time, both nodes on CPU 1,"),
            "{text}"
        );
        if let Some(l) = s.closed_loop.as_mut() {
            (l.realtime, l.nice) = (true, Some(-20));
        }
        assert!(
            table(&s).contains("realtime loop: 2000 steps, both nodes on CPU 1 at nice -20, 37"),
            "{}",
            table(&s)
        );
        let mut json = Vec::new();
        write_hops(&mut json, Format::Json, &[], &s).expect("write");
        let v: serde_json::Value = serde_json::from_slice(&json).expect("json");
        assert_eq!(v["summary"]["closed_loop"]["cpu"], 1);
        assert_eq!(v["summary"]["closed_loop"]["loop_rate"], 27.46);
    }
}
