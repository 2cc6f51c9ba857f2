//! `frictionmap plot`: a line chart of a table's columns, or a trace and its spectra.

/// `frictionmap plot`: the command line's options to the work and its report.
pub fn plot_command(args: super::args::PlotArgs) -> Result<(), crate::Error> {
    let super::args::PlotArgs {
        csv,
        x,
        y,
        out,
        log_x,
        log_y,
        trace,
        psd,
    } = args;
    if psd && !trace {
        return Err(crate::Error::input(
            "--psd draws the spectra of a trace: add --trace (and give the trace file written by simulate --trace)",
        ));
    }
    if trace {
        let signals: Vec<String> = y.split(',').map(|s| s.trim().to_string()).collect();
        let stems = crate::plot::plot_trace(&csv, &signals, out.as_deref(), psd)?;
        for stem in stems {
            if psd {
                crate::say!("wrote {0}.png, {0}.svg and {0}.csv", stem.display());
            } else {
                crate::say!("wrote {0}.png and {0}.svg", stem.display());
            }
        }
        return Ok(());
    }
    let x = x.expect("clap requires --x without --trace");
    let stem = crate::plot::plot_csv(&csv, &x, &y, out.as_deref(), log_x, log_y)?;
    crate::say!("wrote {0}.png and {0}.svg", stem.display());
    Ok(())
}
