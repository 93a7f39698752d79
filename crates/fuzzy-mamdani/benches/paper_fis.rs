//! The paper's FIS (2 inputs x 2 ramps, 2 rules, exact centroid): one evaluation, and the
//! fuzzylite-compatible sampled centroid at 1000 and 100 samples for comparison.
//!
//! cargo bench -p fuzzy-mamdani --bench paper_fis

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use fuzzy_mamdani::{Defuzzifier, Engine, EngineDef, Integration};
use std::hint::black_box;

/// The peers' grid (31 x 26 points), cycled through so that every branch is exercised.
fn grid() -> Vec<[f64; 2]> {
    let mut g = Vec::new();
    for i in 0..31 {
        for j in 0..26 {
            g.push([0.01 * f64::from(i), 0.1 * f64::from(j)]);
        }
    }
    g
}

fn bench(c: &mut Criterion) {
    let points = grid();
    let mut group = c.benchmark_group("paper_fis");
    let variants: Vec<(String, EngineDef)> = {
        let mut v = vec![("exact_centroid".to_string(), EngineDef::paper())];
        let mut bis = EngineDef::paper();
        bis.outputs[0].defuzzifier = Defuzzifier::Bisector;
        v.push(("exact_bisector".into(), bis));
        for n in [1000usize, 100] {
            let mut d = EngineDef::paper();
            d.outputs[0].integration = Integration::Midpoint { resolution: n };
            v.push((format!("midpoint_{n}"), d));
        }
        v
    };
    for (name, def) in variants {
        let Ok(engine) = Engine::new(def) else { continue };
        let mut state = engine.state();
        let mut k = 0usize;
        group.bench_function(BenchmarkId::new("evaluate", &name), |b| {
            b.iter(|| {
                k = (k + 7) % points.len();
                let out = engine.evaluate(&mut state, black_box(&points[k]));
                black_box(out.map(|o| o[0]).unwrap_or(f64::NAN))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
