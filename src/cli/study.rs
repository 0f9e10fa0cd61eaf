//! `grainbox study DIR`: the table of a sweep directory beside the seed
//! study's numbers, `DIR/study.csv`, `DIR/study.md` and `DIR/study.html`
//! (figures in `DIR/plots_study/`). `--readme FILE` also rewrites the
//! marked table block of FILE from `DIR/study.csv` (DIR may then be a
//! folder with only a `study.csv`, such as scenes/study/results). Exit
//! codes: 0 written, 2 bad input (no sweep directory, no finished point,
//! an unreadable file, no block in FILE).
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct StudyArgs {
    /// The sweep directory (made by `grainbox sweep`), e.g. runs/seed_study_quick.
    dir: PathBuf,
    /// Also rewrite the study-table block of this Markdown file (e.g. README.md).
    #[arg(long, value_name = "FILE")]
    readme: Option<PathBuf>,
}

pub fn run_study(args: StudyArgs) -> ExitCode {
    let only_table = args.readme.is_some()
        && !args.dir.join("sweep.csv").is_file()
        && args.dir.join("study.csv").is_file();
    if !only_table {
        match crate::sweep::study::write_study(&args.dir) {
            Ok(files) => {
                for n in &files.notes {
                    eprintln!("note: {n}");
                }
                println!("table:  {}", files.csv.display());
                println!("report: {}", files.html.display());
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    if let Some(file) = &args.readme {
        let csv = args.dir.join("study.csv");
        if let Err(e) = crate::sweep::study_markdown::update_block(file, &csv) {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
        println!(
            "table block of {} rewritten from {}",
            file.display(),
            csv.display()
        );
    }
    ExitCode::SUCCESS
}
