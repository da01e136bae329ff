#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod animation;
mod data;
mod error;
mod hops;
mod plot;
mod summary;
mod synthetic;

use std::path::{Path, PathBuf};

use hoppy_bag::BagReader;
use hoppy_description::{Actuator, HoppyModel};

pub use animation::{animation_html, frames, Frame};
pub use data::{decode, BagData, ContactSample, JointSamples, VoltageSample, JOINTS};
pub use error::{AnalysisError, Result};
pub use hops::{contact_events, hops, stance_intervals, Hop, CSV_HEADER};
pub use plot::{plot_experiments, plot_figure, polygon_vertices};
pub use summary::{laps, Lap, Stat, Summary};
pub use synthetic::SyntheticGait;

use error::output_err;

/// Where the analysis finds its inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisOptions {
    /// `sensor_msgs/JointState` topic. Default `/joint_states`.
    pub joint_states_topic: String,
    /// `hoppy_msgs/Contact` topic. Default `/contact`.
    pub contact_topic: String,
    /// `hoppy_msgs/MotorVoltage` topic. Default `/motor_voltage`.
    pub motor_voltage_topic: String,
    /// `hoppy_msgs/HopSummary` topic. Default `/hop_summary`.
    pub hop_summary_topic: String,
    /// `std_msgs/Float64` topic with the commanded horizontal stance force peak (N), if any.
    /// Default `/controller/fx_peak`.
    pub fx_command_topic: Option<String>,
    /// `custom_data` key with a constant commanded horizontal force peak (N), used when the
    /// topic is absent. Default `fx_peak_n`.
    pub fx_command_key: String,
    /// Animation frame period, s. Default 0.01 (100 frames per second).
    pub animation_period_s: f64,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            joint_states_topic: "/joint_states".into(),
            contact_topic: "/contact".into(),
            motor_voltage_topic: "/motor_voltage".into(),
            hop_summary_topic: "/hop_summary".into(),
            fx_command_topic: Some("/controller/fx_peak".into()),
            fx_command_key: "fx_peak_n".into(),
            animation_period_s: 0.01,
        }
    }
}

/// The analysis of one bag.
#[derive(Debug, Clone)]
pub struct Report {
    /// The bag analysed.
    pub bag: PathBuf,
    /// The decoded inputs.
    pub data: BagData,
    /// One entry per hop with a liftoff.
    pub hops: Vec<Hop>,
    /// Run-level numbers.
    pub summary: Summary,
}

/// Analyses a bag with the default options and the packaged robot model.
pub fn analyze(bag: impl AsRef<Path>) -> Result<Report> {
    analyze_with(bag, &AnalysisOptions::default(), &HoppyModel::packaged()?)
}

/// Analyses a bag.
pub fn analyze_with(
    bag: impl AsRef<Path>,
    options: &AnalysisOptions,
    model: &HoppyModel,
) -> Result<Report> {
    let path = bag.as_ref();
    let reader = BagReader::open(path)?;
    let data = BagData::read(&reader, options)?;
    Ok(Report::from_data(path, data, model))
}

impl Report {
    /// Builds the report from decoded data.
    pub fn from_data(bag: &Path, data: BagData, model: &HoppyModel) -> Self {
        let hops = hops::hops(&data, model);
        let mg = model.chain().total_mass() * model.gravity_vector().norm();
        let lowest = hops::lowest_hip_height(&data, model);
        let summary = Summary::new(&data, &hops, model.boom_radius(), mg, lowest);
        Self {
            bag: bag.to_owned(),
            data,
            hops,
            summary,
        }
    }

    /// The per-hop table as CSV text ([`CSV_HEADER`], then one row per hop).
    pub fn hops_csv(&self) -> String {
        let mut out = String::from(CSV_HEADER);
        out.push('\n');
        for h in &self.hops {
            out.push_str(&h.csv_row());
            out.push('\n');
        }
        out
    }

    /// The summary as JSON.
    pub fn summary_json(&self) -> String {
        // Non-finite numbers become null.
        serde_json::to_string_pretty(&self.summary)
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Hip and knee torques per joint sample: the reported effort, or the motor model's
    /// torque for the held voltage command where the bag has no effort.
    pub fn joint_torques(&self, model: &HoppyModel) -> Vec<[f64; 2]> {
        let j = &self.data.joints;
        let motors = [model.motor(Actuator::Hip), model.motor(Actuator::Knee)];
        (0..j.t.len())
            .map(|k| {
                let v = self.data.volts_at(j.t[k]);
                std::array::from_fn(|n| {
                    let tau = j.effort[k][2 + n];
                    if tau.is_finite() {
                        tau
                    } else {
                        motors[n].torque(v[n], j.dq[k][2 + n])
                    }
                })
            })
            .collect()
    }

    /// Writes `hops.csv`, `summary.txt`, `summary.json`, `figure.png`, `experiments.png` and
    /// `animation.html` into `dir` (created if missing); returns the paths written.
    pub fn write_all(
        &self,
        dir: impl AsRef<Path>,
        model: &HoppyModel,
        options: &AnalysisOptions,
    ) -> Result<Vec<PathBuf>> {
        let dir = dir.as_ref();
        std::fs::create_dir_all(dir).map_err(|e| output_err(dir)(e.to_string()))?;
        let write = |name: &str, text: String| -> Result<PathBuf> {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| output_err(&p)(e.to_string()))?;
            Ok(p)
        };
        let mut out = vec![
            write("hops.csv", self.hops_csv())?,
            write("summary.txt", self.summary.to_string())?,
            write("summary.json", self.summary_json())?,
        ];
        let fig = dir.join("figure.png");
        plot_figure(self, model, &fig)?;
        out.push(fig);
        let exp = dir.join("experiments.png");
        plot_experiments(&[self], &exp)?;
        out.push(exp);
        let frames = frames(&self.data, model, options.animation_period_s);
        let title = self
            .bag
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        out.push(write("animation.html", animation_html(&title, &frames))?);
        Ok(out)
    }
}
