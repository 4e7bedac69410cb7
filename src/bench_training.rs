//! `ivntr bench --training`: throughput of one classifier training step, per configuration,
//! measured side by side on the same Satellites data (medians of repeated runs).

use crate::fail::Failure;
use ivntr_compiler::ir::Dist;
use ivntr_compiler::taskgen;
use ivntr_learner::approach::median;
use ivntr_learner::classifier::Activation;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Labels, oracle_vector};
use ivntr_learner::search::{GroupData, SearchConfig};
use ivntr_learner::training::{Job, TrainConfig, train_parallel, train_stack};
use ivntr_learner::transitions::Transitions;
use ivntr_planner::demos::Demo;
use ivntr_planner::{OracleSampler, Outcome, Settings, SpecAbstraction, plan};
use std::time::Instant;

/// Runs the training benchmark.
pub fn bench_training(steps: usize, repeats: usize) -> Result<(), Failure> {
    let src = crate::load::source("satellites")?;
    let d = crate::load::domain_quiet_warnings(&src)?;
    let ops = SpecAbstraction::oracle_operators(&d);
    let mut demos = Vec::new();
    for task in
        taskgen::generate(&d, Dist::Train, 100, 0).map_err(|e| Failure::user(e.to_string()))?
    {
        let r = plan(
            &d,
            &mut SpecAbstraction::new(&d),
            &ops,
            &mut OracleSampler::new(&d),
            &task,
            &Settings::from_domain(&d, 0),
        )
        .map_err(|e| Failure::user(e.to_string()))?;
        if r.outcome == Outcome::Solved {
            demos.push(Demo {
                task,
                states: r.states,
                actions: r.actions,
            });
        }
    }
    let t = Transitions::from_demos(&demos, 0);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let k = 8;
    println!(
        "Training throughput: {k} networks × {steps} steps, Satellites ({} transitions), median of {repeats}",
        t.all.len()
    );
    println!(
        "{:<34} {:>7} {:>12} {:>14} {:>9}",
        "configuration", "hidden", "wall (s)", "samples/s", "ms/step"
    );
    let sat = d.type_id("satellite").unwrap_or(0);
    let obj = d.type_id("object").unwrap_or(0);
    for (label, group, pred, hidden) in [
        ("(satellite, object) Sees", vec![sat, obj], "Sees", 64),
        ("(satellite) IsCalibrated", vec![sat], "IsCalibrated", 32),
    ] {
        let group = Group {
            binding: vec![0; group.len()],
            types: group,
        };
        let data = GroupData::new(&d, &t, &group, &SearchConfig::default())
            .map_err(|e| Failure::user(format!("training data: {e}")))?;
        let p = d
            .pred_id(pred)
            .ok_or_else(|| Failure::user(format!("the Satellites spec has no `{pred}`")))?;
        let v = oracle_vector(&d, p);
        let jobs: Vec<Job> = (0..k as u64)
            .map(|seed| Job {
                train: Labels::new(&data.train, &v),
                val: Labels::new(&data.val, &v),
                seed,
            })
            .collect();
        println!("{label}:");
        let base = TrainConfig {
            hidden,
            steps,
            val_every: steps,
            ..TrainConfig::default()
        };
        let gelu = TrainConfig {
            activation: Activation::Gelu,
            ..base.clone()
        };
        let rows = (2 * base.batch_one + 2 * base.batch_zero) as f64;
        let configs: Vec<(String, &TrainConfig, usize)> = vec![
            ("candle, GELU, one per call".into(), &gelu, 0),
            ("candle, ReLU, one per call".into(), &base, 3),
            (format!("candle, ReLU, {k} stacked"), &base, 2),
            ("hand-written, ReLU, one per call".into(), &base, 0),
            (format!("hand-written, ReLU, {threads} threads"), &base, 1),
        ];
        for (name, cfg, mode) in configs {
            let mut walls = Vec::new();
            for _ in 0..repeats.max(1) {
                let start = Instant::now();
                let r = match mode {
                    0 => train_parallel(&data.train, &data.val, &data.normaliser, &jobs, cfg, 1),
                    1 => train_parallel(
                        &data.train,
                        &data.val,
                        &data.normaliser,
                        &jobs,
                        cfg,
                        threads,
                    ),
                    2 => train_stack(&data.train, &data.val, &data.normaliser, &jobs, cfg),
                    _ => jobs
                        .iter()
                        .map(|j| {
                            train_stack(
                                &data.train,
                                &data.val,
                                &data.normaliser,
                                std::slice::from_ref(j),
                                cfg,
                            )
                            .map(|mut v| v.remove(0))
                        })
                        .collect(),
                };
                r.map_err(|e| Failure::user(format!("training failed: {e}")))?;
                walls.push(start.elapsed().as_secs_f64());
            }
            let wall = median(walls);
            let samples = k as f64 * steps as f64 * rows;
            println!(
                "  {name:<32} {hidden:>7} {wall:>12.3} {:>14.0} {:>9.3}",
                samples / wall,
                1e3 * wall / (k * steps) as f64
            );
        }
    }
    println!("(samples = L_one and L_zero rows through forward and backward; ms/step per network)");
    bench_point_encoder(steps, repeats)
}

/// The point-cloud encoder on Engrave's (block) group: pretraining steps and the embedding
/// pass, in points per second.
fn bench_point_encoder(steps: usize, repeats: usize) -> Result<(), Failure> {
    use ivntr_learner::pairs::{Normaliser, Pairs};
    use ivntr_learner::pointnet::{PretrainConfig, pretrain, probe_heads};
    let src = crate::load::source("engrave")?;
    let d = crate::load::domain_quiet_warnings(&src)?;
    let demos = ivntr_planner::demos::oracle_demos(&d, 20, 0)
        .map_err(|e| Failure::user(e.to_string()))?
        .into_demos();
    let t = Transitions::from_demos(&demos, 0);
    let group = Group {
        types: vec![d.type_id("block").unwrap_or(0)],
        binding: vec![0],
    };
    let train = Pairs::build(&d, &group, &t, &t.train);
    let norm = Normaliser::fit(&train);
    let heads = probe_heads(&train, &ivntr_learner::search::allowed_rows(&d, &t, &group));
    let cfg = PretrainConfig {
        steps,
        ..PretrainConfig::default()
    };
    let shape = train.clouds;
    let heads_used = heads.iter().filter(|h| !h.one.is_empty()).count();
    let per_step =
        heads_used * (2 * cfg.batch_one + 2 * cfg.batch_zero) * shape.sets * shape.points;
    println!(
        "Point encoder: Engrave (block) group, {} pairs, {} heads, {} points a set, median of {repeats}",
        train.len(),
        heads_used,
        shape.points
    );
    println!("{:<34} {:>12} {:>14}", "stage", "wall (s)", "points/s");
    let mut walls = Vec::new();
    let mut encoder = None;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        encoder = Some(
            pretrain(&train, &norm, &heads, 0, &cfg)
                .map_err(|e| Failure::user(format!("training failed: {e}")))?,
        );
        walls.push(start.elapsed().as_secs_f64());
    }
    let wall = median(walls);
    println!(
        "  {:<32} {wall:>12.3} {:>14.0}",
        format!("pretraining, {steps} steps"),
        (per_step * steps) as f64 / wall
    );
    let encoder = encoder.expect("at least one repeat");
    let mut walls = Vec::new();
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        encoder
            .embed_pairs(&train)
            .map_err(|e| Failure::user(format!("embedding failed: {e}")))?;
        walls.push(start.elapsed().as_secs_f64());
    }
    let wall = median(walls);
    let points = 2 * train.len() * shape.sets * shape.points;
    println!(
        "  {:<32} {wall:>12.3} {:>14.0}",
        "embedding every pair",
        points as f64 / wall
    );
    println!("(pretraining: forward and backward through the point MLP; embedding: forward only)");
    Ok(())
}
