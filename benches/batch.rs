//! Throughput of the default experiment through the batch runner at 1 and 2 threads.
//! Results and commands: BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use losloc::experiment::runner::{self, RunOptions};
use losloc::experiment::ExperimentSpec;
use losloc::summary::TrialRange;

const TRIALS: u64 = 8192;

fn batch(c: &mut Criterion) {
    let mut spec = ExperimentSpec::default_experiment();
    spec.trials = TRIALS;
    let mut g = c.benchmark_group("batch_default");
    g.throughput(Throughput::Elements(TRIALS));
    g.sample_size(10);
    for threads in [1usize, 2] {
        g.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| {
                let opts = RunOptions {
                    threads,
                    progress: None,
                    rows: None,
                    cancel: None,
                };
                runner::run(
                    &spec,
                    TrialRange {
                        start: 0,
                        end: TRIALS,
                    },
                    opts,
                )
                .expect("default experiment runs")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, batch);
criterion_main!(benches);
