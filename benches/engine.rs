//! Criterion benchmark of the batch engine: the same semi-active batch on the CPU reference and
//! on the GPU (where an adapter opens), throughput in instance-steps (`cargo bench --bench engine`).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use frictionmap::engine::gpu::{AdapterPreference, GpuContext};
use frictionmap::run::bench::{semi_active_batch, DT};
use frictionmap::run::{run_batch, Backend};

fn engine(c: &mut Criterion) {
    let mut backends = vec![("cpu", Backend::Cpu)];
    match GpuContext::new(AdapterPreference::Any) {
        Ok(ctx) => {
            eprintln!("gpu adapter: {}", ctx.describe());
            backends.push(("gpu", Backend::Gpu(Box::new(ctx))));
        }
        Err(e) => eprintln!("no GPU adapter, CPU only: {e}"),
    }
    let mut group = c.benchmark_group("semi_active_quarter_car");
    group.sample_size(10);
    for n in [1024usize, 16384] {
        let steps = 200;
        let batch = semi_active_batch(n, steps as f64 * DT).expect("bench batch");
        group.throughput(Throughput::Elements(batch.instance_steps()));
        for (name, backend) in &backends {
            group.bench_function(format!("{name}/N={n}"), |b| {
                b.iter(|| run_batch(batch.clone(), backend, &|_| {}).expect("run"))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, engine);
criterion_main!(benches);
