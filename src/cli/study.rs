//! `grainbox study DIR`: the table of a sweep directory beside the seed
//! study's numbers, `DIR/study.csv` and `DIR/study.html` (figures in
//! `DIR/plots_study/`). Exit codes: 0 written, 2 bad input (no sweep
//! directory, no finished point, an unreadable file).
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct StudyArgs {
    /// The sweep directory (made by `grainbox sweep`), e.g. runs/seed_study_quick.
    dir: PathBuf,
}

pub fn run_study(args: StudyArgs) -> ExitCode {
    match crate::sweep::study::write_study(&args.dir) {
        Ok(files) => {
            for n in &files.notes {
                eprintln!("note: {n}");
            }
            println!("table:  {}", files.csv.display());
            println!("report: {}", files.html.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
