//! The `frictionmap` command line: parse the arguments, call the library, print what it returns
//! and map errors to exit codes (2 for bad input, 1 for run-time failures). Every error is
//! printed as one line that says what is wrong.

use clap::Parser;
use frictionmap::command;
use frictionmap::command::args::{Cli, Command};
use frictionmap::command::terminal::{self, written};
use frictionmap::Error;
use std::path::PathBuf;

fn main() {
    // Before anything can build rayon's pool (src/run/threads.rs says why).
    if let Err(e) = frictionmap::run::threads::check_environment() {
        frictionmap::say!("error: {}", e.message);
        std::process::exit(e.exit_code());
    }
    let code = {
        // Dropped (and removed) before the process exits.
        let _runtime_dir = runtime_dir();
        match Cli::try_parse() {
            Ok(cli) => {
                let result = run(cli);
                // The output locks go with the command (their files too).
                frictionmap::run::output::guard::release_all();
                match result {
                    Ok(()) => 0,
                    Err(e) => {
                        frictionmap::say!("error: {}", e.message);
                        e.exit_code()
                    }
                }
            }
            Err(e) if !e.use_stderr() => {
                // --help and --version: printed, or exit 1 where standard output is closed or
                // full (as for every command that prints).
                match terminal::print_stdout(e.render().to_string()) {
                    Ok(()) => 0,
                    Err(err) => {
                        frictionmap::say!("error: {}", err.message);
                        1
                    }
                }
            }
            Err(e)
                if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
            {
                frictionmap::say!(
                    "error: no command given; `frictionmap --help` lists them (simulate, map, sensitivity, plot, bench, params, …)"
                );
                2
            }
            Err(e) => {
                frictionmap::say!("{}", one_line(&e.render().to_string()));
                2
            }
        }
    };
    std::process::exit(code);
}

/// A clap error in one line: its message and details, without the usage block.
fn one_line(rendered: &str) -> String {
    rendered
        .lines()
        .take_while(|l| !l.starts_with("Usage:"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Mesa's Vulkan loader prints "error: XDG_RUNTIME_DIR is invalid or not set" when the variable
/// is missing or not an absolute folder; give the process a private one (mode 0700) before any
/// thread or GPU instance starts.
fn runtime_dir() -> Option<tempfile::TempDir> {
    let valid = std::env::var_os("XDG_RUNTIME_DIR")
        .map(PathBuf::from)
        .is_some_and(|d| d.is_absolute() && d.is_dir());
    if valid {
        return None;
    }
    let mut builder = tempfile::Builder::new();
    builder.prefix("frictionmap-runtime-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o700));
    }
    let dir = builder.tempdir().ok()?;
    // No other thread exists yet.
    std::env::set_var("XDG_RUNTIME_DIR", dir.path());
    // Removed at exit by the guard, or by the signal handler on SIGINT/SIGTERM/SIGHUP.
    frictionmap::run::output::file::remove_on_signal(dir.path());
    Some(dir)
}

fn run(cli: Cli) -> Result<(), Error> {
    command::launch::register_inputs(&cli.command, cli.force);
    let force = cli.force;
    match cli.command {
        Command::Params { markdown } => terminal::print_stdout(if markdown {
            frictionmap::params::table_markdown()
        } else {
            frictionmap::params::table_text()
        }),
        Command::Optimise(args) => command::optimise::optimise_command(args),
        Command::Rerun { meta, out } => {
            if !command::rerun::say_verdict(command::rerun::rerun(&meta, &out)?) {
                std::process::exit(1)
            }
            Ok(())
        }
        Command::Merge { inputs, out } => {
            let merged = command::merge::merge(&inputs, &out)?;
            frictionmap::say!(
                "merged {} shards, {} rows; wrote {}",
                merged.shards,
                merged.rows,
                written(&merged.written)
            );
            Ok(())
        }
        Command::Pareto(args) => command::pareto::pareto_command(args),
        Command::Metrics { markdown } => terminal::print_stdout(if markdown {
            command::docs::metrics_markdown()
        } else {
            command::docs::metrics_text()
        }),
        Command::Docs { readme } => {
            let text = frictionmap::error::read_input(&readme, "--readme", 16 << 20)?;
            let new = command::docs::regenerate_readme(&text).ok_or_else(|| {
                Error::input(format!(
                    "--readme {}: lacks the <!-- params:begin … --> / <!-- metrics:begin … --> markers",
                    readme.display()
                ))
            })?;
            // Rewriting the README in place is what this command is for.
            frictionmap::run::output::guard::adopt(&readme);
            frictionmap::run::output::write_atomically(&readme, new.as_bytes())?;
            frictionmap::say!("wrote {}", readme.display());
            // The model document beside it carries the same generated tables.
            let model = readme.with_file_name("docs").join("model.md");
            if model.is_file() {
                let text = frictionmap::error::read_input(&model, "docs/model.md", 16 << 20)?;
                if let Some(new) = command::docs::regenerate_readme(&text) {
                    frictionmap::run::output::guard::adopt(&model);
                    frictionmap::run::output::write_atomically(&model, new.as_bytes())?;
                    frictionmap::say!("wrote {}", model.display());
                }
            }
            Ok(())
        }
        Command::Bench(args) => command::bench::bench_command(args),
        Command::Simulate(args) => command::simulate::simulate_command(args, force),
        Command::Sensitivity(args) => command::explore::sensitivity_command(args),
        Command::Map(args) => command::explore::map_command(args),
        Command::Plot(args) => command::plot::plot_command(args),
    }
}
