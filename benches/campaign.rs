//! Campaign throughput (issue 7 target): paper-case trials (20 s, UKF feedback, LQR-I) on one
//! and on two worker threads; at least 3 trials per second per core and 1.8× on 2 cores
//! (issue 14: 6 per second per core and 1.85×).
//! Criterion's throughput line gives trials per second.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use muav_validate::campaign::{run_campaign, CampaignSpec};
use muav_validate::experiment::load_experiment;
use std::path::Path;

const TRIALS: usize = 4;

fn campaign(c: &mut Criterion) {
    let mut exp =
        load_experiment(&Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/paper_case.toml"))
            .expect("paper case");
    // The paper case as a campaign without offsets: every trial flies the paper's 20 s with
    // the UKF in the loop, differing only in the sensor-noise seed.
    let table: toml::Table = toml::from_str(&format!(
        "samples = {TRIALS}\nbins = 1\ncontrollers = [\"lqr_i\"]\nfeedbacks = [\"estimate\"]\n"
    ))
    .expect("campaign table");
    exp.campaign = Some(table);
    let spec = CampaignSpec::from_experiment(&exp).expect("campaign");
    let mut group = c.benchmark_group("campaign paper-case trials (20 s, UKF feedback)");
    group.sample_size(10);
    group.throughput(Throughput::Elements(TRIALS as u64));
    for threads in [1usize, 2] {
        group.bench_function(format!("{TRIALS} trials on {threads} thread(s)"), |b| {
            b.iter(|| run_campaign(&exp, &spec, None, Some(threads), &|| {}).expect("trials"))
        });
    }
    group.finish();
}

criterion_group!(benches, campaign);
criterion_main!(benches);
