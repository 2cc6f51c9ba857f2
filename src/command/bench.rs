//! `frictionmap bench`: throughput of the backends on the benchmark cases.

/// `frictionmap bench`: the command line's options to the work and its report.
pub fn bench_command(args: super::args::BenchArgs) -> Result<(), crate::Error> {
    use crate::command::args::{specialisation, BenchBackend};

    use crate::command::terminal::{self};

    use crate::run::bench::{open_gpu, run_bench, BenchCase, BenchPlan, BenchRow};
    use crate::run::Backend;

    let super::args::BenchArgs {
        cases,
        suite,
        json,
        mut sizes,
        large,
        steps,
        backends,
        workgroup_size,
        specialise,
    } = args;
    let cases = if suite {
        BenchCase::ALL.to_vec()
    } else {
        cases
            .iter()
            .map(|c| {
                BenchCase::from_name(c).ok_or_else(|| {
                    crate::Error::input(format!(
                        "--cases: unknown case `{c}`; expected any of {}",
                        BenchCase::ALL.map(|c| c.name()).join(", ")
                    ))
                })
            })
            .collect::<Result<_, _>>()?
    };
    if sizes.is_empty() {
        sizes = if suite {
            vec![1_000, 10_000, 100_000, 1_000_000]
        } else {
            vec![1024, 16384, 131072]
        };
    }
    if large {
        sizes.push(1 << 20);
    }
    let plan = BenchPlan {
        cases,
        sizes,
        steps,
        cpu: backends.contains(&BenchBackend::Cpu),
        gpu: backends.contains(&BenchBackend::Gpu),
        cpu_max_size: if suite { 100_000 } else { usize::MAX },
    };
    plan.check()?;
    let gpu = if plan.gpu {
        let mut g = open_gpu(workgroup_size)?;
        if let Backend::Gpu(ctx) = &mut g {
            ctx.specialisation = specialisation(specialise);
        }
        crate::say!("gpu adapter: {}", g.describe());
        Some(g)
    } else {
        None
    };
    let cpu_name = Backend::Cpu.describe();
    let gpu_name = gpu.as_ref().map(Backend::describe);
    let mut rows = Vec::new();
    terminal::check_stdout()?;
    if !json {
        terminal::print_stdout(format!("{}\n", terminal::BENCH_HEADER))?;
    }
    let mut printed: Result<(), crate::Error> = Ok(());
    run_bench(&plan, gpu.as_ref(), &mut |r: BenchRow| {
        if json {
            rows.push(terminal::bench_json(
                &r,
                &cpu_name,
                gpu_name.as_deref(),
                specialise.name(),
            ));
        } else if printed.is_ok() {
            printed = terminal::print_stdout(format!("{}\n", terminal::bench_row(&r)));
        }
    })?;
    printed?;
    if json {
        terminal::print_stdout(format!(
            "{}\n",
            serde_json::to_string_pretty(&rows).unwrap_or_default()
        ))?;
    }
    if let Some(Backend::Gpu(ctx)) = &gpu {
        let (n, secs) = ctx.compile_stats();
        crate::say!("compiled {n} GPU pipelines in {secs:.2} s (not in the rates above)");
    }
    Ok(())
}
