//! `hoppy analyze BAG`: per-hop CSV, summary, figures and an animation from a recorded bag.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use hoppy_analysis::AnalysisOptions;

/// Arguments of `hoppy analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The bag: a rosbag2 directory, its metadata.yaml, or one .mcap file.
    pub bag: PathBuf,
    /// Directory for hops.csv, summary.txt/json, figure.png, experiments.png, animation.html
    /// (default: `<bag>_analysis`).
    #[arg(short = 'o', long)]
    pub output: Option<PathBuf>,
}

/// `hoppy analyze`.
pub fn run(args: AnalyzeArgs) -> Result<()> {
    let options = AnalysisOptions::default();
    let model = crate::sim::load_model(None)?;
    let report = hoppy_analysis::analyze_with(&args.bag, &options, &model)
        .with_context(|| format!("analysing {}", args.bag.display()))?;
    let out = args.output.unwrap_or_else(|| {
        let mut name = args.bag.file_name().unwrap_or_default().to_os_string();
        name.push("_analysis");
        args.bag.with_file_name(name)
    });
    let written = report.write_all(&out, &model, &options)?;
    print!("{}", report.hops_csv());
    println!();
    println!("{}", report.summary);
    for p in written {
        eprintln!("hoppy analyze: wrote {}", p.display());
    }
    Ok(())
}
