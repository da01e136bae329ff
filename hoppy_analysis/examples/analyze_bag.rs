//! Analyses a bag and writes the outputs: `analyze_bag BAG OUT_DIR` (prints the summary).
//! The `hoppy analyze` subcommand does the same; this example lets the Python tests run the
//! analysis on bags written by other tools.

use hoppy_analysis::{analyze_with, AnalysisOptions};
use hoppy_description::HoppyModel;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [bag, out] = args.as_slice() else {
        eprintln!("usage: analyze_bag BAG OUT_DIR");
        std::process::exit(2);
    };
    let run = || -> Result<(), hoppy_analysis::AnalysisError> {
        let model = HoppyModel::packaged()?;
        let options = AnalysisOptions::default();
        let report = analyze_with(bag, &options, &model)?;
        print!("{}", report.summary);
        report.write_all(out, &model, &options)?;
        Ok(())
    };
    if let Err(e) = run() {
        eprintln!("analyze_bag: {e}");
        std::process::exit(1);
    }
}
