//! Throughput in instance-steps per second for 1 024 and 16 384 semi-active instances on the
//! CPU reference and, where an adapter opens, the GPU (`cargo bench --bench throughput`). One
//! run each; figures in benches/README.md.

use frictionmap::engine::gpu::{AdapterPreference, GpuContext};
use frictionmap::run::bench::{measure, semi_active_batch};
use frictionmap::run::Backend;

fn main() {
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
