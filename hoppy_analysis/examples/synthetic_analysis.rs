//! Writes a synthetic bag with a known gait and analyses it:
//! `cargo run -p hoppy_analysis --example synthetic_analysis -- OUT_DIR`
//! (OUT_DIR/bag is the bag, OUT_DIR/analysis the CSV, summary, plots and animation).

use hoppy_analysis::{analyze, AnalysisOptions, SyntheticGait};
use hoppy_description::HoppyModel;

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "synthetic_analysis".to_owned());
    let out = std::path::Path::new(&out);
    let run = || -> Result<(), hoppy_analysis::AnalysisError> {
        let model = HoppyModel::packaged()?;
        let bag = out.join("bag");
        if !bag.exists() {
            SyntheticGait::default().write_bag(&bag, &model)?;
        }
        let report = analyze(&bag)?;
        print!("{}", report.summary);
        for p in report.write_all(out.join("analysis"), &model, &AnalysisOptions::default())? {
            println!("wrote {}", p.display());
        }
        Ok(())
    };
    if let Err(e) = run() {
        eprintln!("synthetic_analysis: {e}");
        std::process::exit(1);
    }
}
