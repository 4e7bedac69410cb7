//! `ivntr`: check, compile and generate tasks for `.ivn` domain specs.

mod ablate;
mod baseline;
mod bench;
mod bench_training;
mod chart;
mod checkpoint;
mod cmd;
mod execute_cmd;
mod fail;
mod invent;
mod learning;
mod load;
mod output;
mod planning;
mod render;
mod run;
mod shard;
mod table;

use clap::{Parser, Subcommand, ValueEnum};
use std::process::ExitCode;

/// Learn neural predicates from demonstrations and plan bilevel.
///
/// SPEC is a path to an `.ivn` file or the name of a bundled domain (see `ivntr domains`).
/// Exit status: 0 success, 1 user error (with a diagnostic on stderr), 2 usage error.
#[derive(Parser, Debug)]
#[command(name = "ivntr", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check a spec: every error and warning, with codes and labels.
    Check(cmd::CheckCmd),
    /// Compile a spec to PDDL: the oracle domain and, with --tasks, one problem per task.
    Compile(cmd::CompileCmd),
    /// Generate tasks of a distribution as JSON (schema `ivntr.tasks/1`).
    ///
    /// These are the evaluation tasks of seed S (drawn with seed S + 10000): exactly the tasks
    /// `ivntr eval --dist D --seed S` evaluates, so a failure can be replayed with `ivntr plan`.
    Tasks(cmd::TasksCmd),
    /// Show the flat feature layout of each object type (what the learner sees).
    Layout(cmd::LayoutCmd),
    /// Plan tasks from a tasks file and print each plan and its outcome.
    Plan(planning::PlanCmd),
    /// Plan, execute and check the goal on N generated tasks; report the success rate.
    ///
    /// The tasks are those of `ivntr tasks SPEC --dist D --seed S` (drawn with seed S + 10000).
    Eval(planning::EvalCmd),
    /// Execute plans on the simulator, a fake robot or a Spot (through the bridge and the
    /// domain's robot file; dry run unless `--live`), closed loop (observe after every action,
    /// replan when the observed state diverges from the plan's) or open loop (`--open-loop`,
    /// the whole plan at once); report the goals reached.
    Execute(execute_cmd::ExecuteCmd),
    /// Oracle demonstrations on N train tasks (schema `ivntr.demos/2`).
    Demos(planning::DemosCmd),
    /// Invent neural predicates from demonstrations: write the candidate pool (pool.json +
    /// pool.safetensors) and report what each candidate matches among the oracle predicates.
    Invent(invent::InventCmd),
    /// Work with predicate pools: `ivntr pool merge` combines the shards of
    /// `ivntr invent --shard I/N` into one pool.
    Pool(shard::PoolCmd),
    /// Learn a model from demonstrations: invention, selection by the planning objective,
    /// operators and samplers; writes DIR/model.json, classifiers.safetensors,
    /// samplers.safetensors and domain.pddl. Plan with it: `ivntr eval --approach ivntr --model DIR`.
    Learn(learning::LearnCmd),
    /// Train a Table I baseline from demonstrations (`--approach gnn`, `transformer` or `fosae`:
    /// a network cloned from the demonstrated steps, DIR/policy.json and policy.safetensors,
    /// then `ivntr eval --approach gnn --policy DIR --model MODEL`; with `--model MODEL` the
    /// model's files go with it, and `ivntr eval --approach gnn --model DIR`; `--approach
    /// grammar`: a model directory learned from grammar predicates, `ivntr eval --approach
    /// grammar --model DIR`).
    Baseline(baseline::BaselineCmd),
    /// Export a learned model as PDDL: its domain and one problem per task, the init atoms
    /// given by the learned classifiers, for any PDDL planner.
    Export(learning::ExportCmd),
    /// The main job: per seed, oracle demonstrations, invention, selection, operators and
    /// samplers, then evaluation on both distributions; prints the Table I row beside the
    /// paper's and writes report.md and success.svg.
    Run(run::RunCmd),
    /// Table I from `ivntr run` directories (a column per domain): each approach's mean train /
    /// test success and drop beside the paper's row; with `--domains D,... -o DIR`, runs or
    /// reuses one cell per domain and seed first (`--jobs` lists them, `--collect DIR`
    /// assembles them).
    Table(table::TableCmd),
    /// Benchmark task planning: our A* + LM-cut against Fast Downward on Blocks of growing size.
    Bench(bench::BenchCmd),
    /// List the bundled domains.
    Domains,
}

/// Output formats of `compile`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum Emit {
    /// PDDL domain (and problems with --tasks).
    Pddl,
}

/// Task distributions.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum DistArg {
    /// The training distribution.
    Train,
    /// The larger held-out distribution.
    Test,
}

impl From<DistArg> for ivntr_compiler::ir::Dist {
    fn from(d: DistArg) -> Self {
        match d {
            DistArg::Train => ivntr_compiler::ir::Dist::Train,
            DistArg::Test => ivntr_compiler::ir::Dist::Test,
        }
    }
}

/// Evaluation of hostile specs may recurse deeply; give it room.
const MAIN_STACK_BYTES: usize = 256 << 20;

/// Whether a panic is `print!` finding stdout closed (`ivntr plan … | head -1`).
fn is_closed_stdout(message: &str) -> bool {
    message.contains("failed printing to stdout") && message.contains("Broken pipe")
}

/// The text of a panic payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

fn main() -> ExitCode {
    // candle asks for its thread count on every matmul and, without RAYON_NUM_THREADS, reads
    // /proc/cpuinfo each time to find it: a quarter of invention's time went there. ivntr
    // parallelises across networks on its own worker threads, so candle's kernels run on one
    // (which also keeps their float reductions in one order, whatever the machine).
    // SAFETY: no other thread exists yet to read the environment concurrently.
    unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    let cli = Cli::parse();
    output::install_signal_cleanup();
    // A reader that stops reading (`| head`) is not an error: `print!` panics on the closed
    // pipe, and that one panic ends the command quietly with status 0, as `cat` would. Every
    // other panic is reported as an internal error.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !is_closed_stdout(&panic_text(info.payload())) {
            default_hook(info);
        }
    }));
    let worker = std::thread::Builder::new()
        .name("ivntr".into())
        .stack_size(MAIN_STACK_BYTES)
        .spawn(move || run(cli));
    let result = match worker {
        Ok(h) => match h.join() {
            Ok(r) => r,
            Err(payload) if is_closed_stdout(&panic_text(payload.as_ref())) => {
                return ExitCode::SUCCESS;
            }
            Err(_) => Err(fail::Failure::user("internal error; please report it")),
        },
        Err(e) => Err(fail::Failure::user(format!("cannot start: {e}"))),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if f.rendered {
                eprintln!("{}", f.message.trim_end());
            } else {
                eprintln!("error: {}", f.message);
            }
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<(), fail::Failure> {
    match cli.command {
        Command::Check(c) => cmd::check(&c),
        Command::Compile(c) => cmd::compile_pddl(&c),
        Command::Tasks(c) => cmd::tasks(&c),
        Command::Layout(c) => cmd::layout(&c),
        Command::Plan(c) => planning::plan_cmd(&c),
        Command::Eval(c) => planning::eval_cmd(&c),
        Command::Execute(c) => execute_cmd::execute_cmd(&c),
        Command::Demos(c) => planning::demos_cmd(&c),
        Command::Invent(c) => invent::invent_cmd(&c),
        Command::Pool(c) => match &c.command {
            shard::PoolCommand::Merge(m) => shard::merge_cmd(m),
        },
        Command::Learn(c) => learning::learn_cmd(&c),
        Command::Baseline(c) => baseline::baseline_cmd(&c),
        Command::Table(c) => table::table_cmd(&c),
        Command::Export(c) => learning::export_cmd(&c),
        Command::Run(c) => run::run_cmd(&c),
        Command::Bench(c) if c.training => bench_training::bench_training(c.steps, c.repeats),
        Command::Bench(c) => bench::bench(&c),
        Command::Domains => {
            let width = ivntr_domains::BUNDLED.iter().map(|b| b.name.len()).max();
            for b in ivntr_domains::BUNDLED {
                println!("{:<w$} {}", b.name, b.summary, w = width.unwrap_or(0));
            }
            Ok(())
        }
    }
}
