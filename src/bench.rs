//! `ivntr bench`: task-planning speed of our A* + LM-cut against Fast Downward's
//! `astar(lmcut())` on the same exported PDDL, Blocks problems of growing size.

use crate::fail::Failure;
use ivntr_compiler::ir::Counts;
use ivntr_compiler::{pddl, taskgen};
use ivntr_learner::approach::median;
use ivntr_planner::ground::AbstractTask;
use ivntr_planner::heuristic::HeuristicKind;
use ivntr_planner::search::{Algorithm, SkeletonSearch};
use ivntr_planner::{SpecAbstraction, fast_downward};
use std::path::Path;
use std::time::{Duration, Instant};

/// The options of `ivntr bench`.
#[derive(clap::Args, Debug)]
pub struct BenchCmd {
    /// Numbers of blocks.
    #[arg(long, value_delimiter = ',', default_value = "6,10,15,20")]
    pub blocks: Vec<u64>,
    /// Problems per size.
    #[arg(long, default_value_t = 5)]
    pub problems: u64,
    /// Seconds per problem and planner.
    #[arg(long, default_value_t = 60.0)]
    pub timeout: f64,
    /// Seed of the problems.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Optimal (A* + LM-cut) or satisficing (GBFS + hFF) planners.
    #[arg(long, value_enum, default_value_t = crate::bench::Config::Optimal)]
    pub config: crate::bench::Config,
    /// Instead: classifier training throughput (samples per second of one step) per
    /// configuration, side by side.
    #[arg(long)]
    pub training: bool,
    /// With --training: steps per network.
    #[arg(long, default_value_t = 300)]
    pub steps: usize,
    /// With --training: runs per configuration (the median is shown).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
}

struct Row {
    blocks: u64,
    ours: Vec<(f64, u64, usize)>,
    fd: Vec<Option<(f64, f64, u64, usize)>>,
}

/// Which pair of planners to compare.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Config {
    /// Our A* + LM-cut against FD's `astar(lmcut())`: optimal plans.
    Optimal,
    /// Our GBFS + hFF against FD's `eager_greedy([ff()])`: satisficing plans.
    Satisficing,
}

/// Runs the benchmark.
pub fn bench(cmd: &BenchCmd) -> Result<(), Failure> {
    let (sizes, per_size, timeout, seed, config) = (
        cmd.blocks.as_slice(),
        cmd.problems,
        cmd.timeout,
        cmd.seed,
        cmd.config,
    );
    if !(timeout > 0.0 && timeout <= 1e6) {
        return Err(Failure::user(
            "--timeout must be a positive number of seconds (at most 1e6)",
        ));
    }
    let (kind, algorithm, fd_search, label) = match config {
        Config::Optimal => (
            HeuristicKind::LmCut,
            Algorithm::Astar,
            "astar(lmcut())",
            "A* + LM-cut, first (optimal) plan",
        ),
        Config::Satisficing => (
            HeuristicKind::Hff,
            Algorithm::Gbfs,
            "eager_greedy([ff()])",
            "GBFS + hFF, first plan",
        ),
    };
    let b = ivntr_domains::find("blocks")
        .ok_or_else(|| Failure::user("the blocks domain is not bundled"))?;
    let domain = ivntr_compiler::compile(b.source, &ivntr_domains::natives())
        .domain
        .ok_or_else(|| Failure::user("blocks does not compile"))?;
    let fd = ivntr_planner::fast_downward::command().ok();
    if fd.is_none() {
        eprintln!(
            "note: Fast Downward not found ({}); reporting ours only",
            ivntr_planner::fast_downward::ENV
        );
    }
    let block = domain
        .type_id("block")
        .ok_or_else(|| Failure::user("no block type"))?;
    let robot = domain
        .type_id("robot")
        .ok_or_else(|| Failure::user("no robot type"))?;
    let ops = SpecAbstraction::oracle_operators(&domain);
    let dir = std::env::temp_dir().join(format!("ivntr-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)
        .map_err(|e| Failure::user(format!("cannot create {}: {e}", dir.display())))?;
    std::fs::write(dir.join("domain.pddl"), pddl::domain_pddl(&domain))
        .map_err(|e| Failure::user(e.to_string()))?;
    let mut rows = Vec::new();
    for &n in sizes {
        let counts = Counts(vec![(robot, 1, 1), (block, n, n)]);
        let mut row = Row {
            blocks: n,
            ours: Vec::new(),
            fd: Vec::new(),
        };
        for i in 0..per_size {
            let task = taskgen::generate_with_counts(&domain, &counts, seed, i)
                .map_err(|e| Failure::user(e.to_string()))?;
            let start = Instant::now();
            let abs = AbstractTask::new(
                &mut SpecAbstraction::new(&domain),
                &ops,
                &task.init,
                &task.goal,
            )
            .map_err(|e| Failure::user(e.to_string()))?;
            let mut search = SkeletonSearch::new(&abs, kind, algorithm, seed, 1, 10_000);
            let found = search.next_skeleton(Some(start + Duration::from_secs_f64(timeout)));
            let secs = start.elapsed().as_secs_f64();
            if let Ok(plan) = found {
                row.ours.push((secs, search.stats.expanded, plan.len()));
            }
            eprintln!(
                "  {n} blocks #{i}: ours {:.3} s, {} expanded{}",
                secs,
                search.stats.expanded,
                if row.ours.len() as u64 == i + 1 {
                    ""
                } else {
                    " (timeout)"
                }
            );
            let Some(fd) = &fd else { continue };
            let problem = dir.join(format!("p{n}-{i}.pddl"));
            std::fs::write(
                &problem,
                pddl::problem_pddl(&domain, &task, "p")
                    .map_err(|e| Failure::user(e.to_string()))?,
            )
            .map_err(|e| Failure::user(e.to_string()))?;
            let out = fast_downward::run(
                fd,
                &dir,
                Path::new("domain.pddl"),
                &problem,
                Path::new(&format!("plan{n}-{i}")),
                fd_search,
                Some(timeout),
            )
            .map_err(|e| Failure::user(e.to_string()))?;
            let r = out.log.contains("Solution found").then(|| {
                let search = out.number("Search time:").unwrap_or(f64::NAN);
                let expanded = out.number("Expanded ").unwrap_or(0.0) as u64;
                let len = out.number("Plan length:").unwrap_or(0.0) as usize;
                (out.seconds, search, expanded, len)
            });
            let wall = out.seconds;
            eprintln!(
                "  {n} blocks #{i}: FD {:.3} s wall{}",
                wall,
                r.map(|r| format!(", {:.3} s search", r.1))
                    .unwrap_or(" (no plan)".into())
            );
            row.fd.push(r);
        }
        rows.push(row);
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "Blocks, {label} (FD: `{fd_search}`), medians over the solved of {per_size} problems per size, timeout {timeout} s"
    );
    println!(
        "| blocks | solved ours / FD | ours s (ground+search) | ours expanded | ours nodes/s | FD search s | FD wall s | FD expanded | FD nodes/s | plan length ours / FD | FD search ÷ ours |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let ours_t = median(r.ours.iter().map(|x| x.0).collect());
        let ours_nps = median(r.ours.iter().map(|x| x.1 as f64 / x.0.max(1e-9)).collect());
        let fd_ok: Vec<_> = r.fd.iter().flatten().collect();
        let fd_search = median(fd_ok.iter().map(|x| x.1).collect());
        let fd_wall = median(fd_ok.iter().map(|x| x.0).collect());
        let fd_nps = median(fd_ok.iter().map(|x| x.2 as f64 / x.1.max(1e-9)).collect());
        let ours_exp = median(r.ours.iter().map(|x| x.1 as f64).collect());
        let fd_exp = median(fd_ok.iter().map(|x| x.2 as f64).collect());
        let ours_len = median(r.ours.iter().map(|x| x.2 as f64).collect());
        let fd_len = median(fd_ok.iter().map(|x| x.3 as f64).collect());
        println!(
            "| {} | {}/{} | {:.4} | {:.0} | {:.0} | {:.4} | {:.3} | {:.0} | {:.0} | {:.0} / {:.0} | {:.2} |",
            r.blocks,
            r.ours.len(),
            fd_ok.len(),
            ours_t,
            ours_exp,
            ours_nps,
            fd_search,
            fd_wall,
            fd_exp,
            fd_nps,
            ours_len,
            fd_len,
            fd_search / ours_t,
        );
    }
    Ok(())
}
