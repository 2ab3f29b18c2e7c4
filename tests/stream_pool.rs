//! A stream runs its parallel work in the caller's rayon pool, and a
//! caller that is itself a worker of that pool does not block it (found by
//! review: a producer thread ran the chunks in the global pool while the
//! caller waited on a channel, so streams called from every worker of the
//! global pool hung, and an installed pool's thread count was ignored).
//! Its own binary: a regression hangs the global pool of this process.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::channel;
use std::time::Duration;

use rayon::prelude::*;
use splajn::batch::{Batch, Engine, FlatCurves, Spec, Specs, StreamOptions};
use splajn::io::encode::{self, Csv, Precision};
use splajn::{Plan, Spline};

/// Runs `f` on a thread, failing if it takes more than a minute.
fn within_a_minute(f: impl FnOnce() + Send + 'static) {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        f();
        let _ = tx.send(());
    });
    rx.recv_timeout(Duration::from_secs(60)).expect("the streams did not finish within a minute");
}

/// 1000 curves of 10 points in 3D, 16 samples a segment.
fn with_batch<R>(f: impl FnOnce(&Batch<'_>) -> R) -> R {
    let flat: Vec<f32> = (0..30_000).map(|i| (i as f32 * 0.37).sin()).collect();
    let counts = vec![10u32; 1000];
    let spec = Spec::new(Spline::CATMULL_ROM, Plan::uniform(16).unwrap());
    let source = FlatCurves::new(&flat, 3, &counts, Specs::One(&spec)).unwrap();
    f(&Batch::new(&source).unwrap())
}

/// Streams `batch` in small chunks (many waves), checking the pieces come
/// in order and cover every sample; returns the most threads `map` saw in
/// its pool.
fn stream(batch: &Batch<'_>) -> usize {
    let threads = AtomicUsize::new(0);
    let mut next = 0;
    let options = StreamOptions { chunk_samples: 1000, ..StreamOptions::DEFAULT };
    batch
        .stream(
            &Engine::Cpu,
            options,
            |p| {
                threads.fetch_max(rayon::current_num_threads(), Ordering::Relaxed);
                Ok::<_, ()>((p.first_sample, p.positions.len() as u64))
            },
            |(first, n)| {
                assert_eq!(first, next);
                next += n;
                Ok(())
            },
        )
        .unwrap();
    assert_eq!(next, batch.layout().samples);
    threads.into_inner()
}

fn write_csv(batch: &Batch<'_>) -> Vec<u8> {
    let csv = Csv { derivatives: false, second_derivatives: false, frames: false, widths: None, first_curve: 0, columns: 0, precision: Precision::F32 };
    let mut out = Vec::new();
    encode::write(batch, &Engine::Cpu, &csv, StreamOptions::DEFAULT, &mut out, &mut |_| {}).unwrap();
    out
}

#[test]
fn streams_on_every_worker_of_the_global_pool_finish() {
    within_a_minute(|| {
        with_batch(|batch| {
            let expected = write_csv(batch);
            rayon::broadcast(|_| {
                stream(batch);
                assert!(write_csv(batch) == expected);
            });
            (0..4 * rayon::current_num_threads()).into_par_iter().for_each(|_| {
                stream(batch);
            });
            rayon::join(|| stream(batch), || stream(batch));
        });
    });
}

#[test]
fn a_stream_runs_in_the_installed_pool() {
    within_a_minute(|| {
        with_batch(|batch| {
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                assert_eq!(pool.install(|| stream(batch)), threads);
                // The caller is the pool's only worker, or all are callers.
                assert_eq!(pool.install(|| rayon::scope(|_| stream(batch))), threads);
                pool.install(|| (0..8).into_par_iter().for_each(|_| assert_eq!(stream(batch), threads)));
            }
        });
    });
}
