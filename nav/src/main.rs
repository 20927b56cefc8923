//! `orthonav`: the navigator program. Parses the command line, loads the mission and config
//! (a bad argument or file is one line on stderr naming it, exit status 2), then runs the main
//! loop until the mission has landed and disarmed (0) or failed (1).

mod app;

use clap::Parser;

fn main() {
    let args = match app::cli::Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                std::process::exit(0);
            }
            // clap's message spans lines (the error, a tip, the usage); its first paragraph
            // names the argument(s), joined here into one line.
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let line = first.join(" ");
            eprintln!("orthonav: {}", line.trim_start_matches("error: "));
            std::process::exit(2);
        }
    };
    let setup = match app::cli::load(args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("orthonav: {e}");
            std::process::exit(2);
        }
    };
    std::process::exit(app::run::run(setup));
}
