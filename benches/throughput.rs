//! Planning in instances per second for a 10⁵-point design, then throughput in instance-steps
//! per second for 1 024 and 16 384 semi-active instances on the CPU reference and, where an
//! adapter opens, the GPU (`cargo bench --bench throughput`). One run each; figures in
//! benches/README.md.

use frictionmap::engine::gpu::{AdapterPreference, GpuContext};
use frictionmap::run::bench::{measure, semi_active_batch};
use frictionmap::run::Backend;

/// Planning: the instances of a 10⁵-point design over μ, b and the actuator volume (every one
/// distinct, so nothing is remembered from one to the next) given their steps and costed, the
/// way `simulate` plans a run, in instances planned per second.
fn plan() {
    let text = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 0.05
settle_time = 0.0
[parameters]
road_frequency = 20.0
[design]
method = "lhs"
samples = 100000
seed = 1
[space]
mu = { from = 0.05, to = 0.8 }
b = { from = 0.5, to = 5.0 }
actuator_volume = { from = 2e-5, to = 1e-3, scale = "log" }
"#;
    let scenario = frictionmap::scenario::Scenario::parse(text, "plan.toml").expect("scenario");
    let job = frictionmap::explore::space::simulate_job(&scenario, None).expect("job");
    let n = job.instances.len();
    let start = std::time::Instant::now();
    let (_, hash) = frictionmap::run::shard::work_and_hash(&job).expect("hash");
    let pass = start.elapsed().as_secs_f64();
    let plan = frictionmap::run::choose_step(&job, 1 << 14).expect("plan");
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "plan    {:>12.3e} instances/s  ({n} instances in {seconds:.2} s, {:.2} µs each: the pass over the run {pass:.2} s, its steps and cost {:.2} s; {} instance-steps, hash {hash})",
        n as f64 / seconds,
        1e6 * seconds / n as f64,
        seconds - pass,
        plan.cost.instance_steps
    );
}

fn main() {
    plan();
    let mut backends = vec![Backend::Cpu];
    match GpuContext::new(AdapterPreference::Any) {
        Ok(ctx) => backends.push(Backend::Gpu(Box::new(ctx))),
        Err(e) => eprintln!("no GPU adapter, CPU only: {e}"),
    }
    // Keep every configuration to a few seconds on a 2-core machine.
    for (n, duration) in [(1024usize, 0.5), (16384, 0.1)] {
        for backend in &backends {
            let batch = semi_active_batch(n, duration).expect("valid bench batch");
            let t = measure(batch, backend).expect("run");
            println!(
                "N = {:>7}  {:>12.3e} instance-steps/s  ({} instance-steps in {:.2} s on {})",
                t.instances,
                t.per_second(),
                t.instance_steps,
                t.seconds,
                t.backend
            );
        }
    }
}
