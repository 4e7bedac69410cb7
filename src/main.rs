//! `ivntr`: check, compile and generate tasks for `.ivn` domain specs.

mod bench;
mod bench_training;
mod checkpoint;
mod cmd;
mod fail;
mod invent;
mod learning;
mod load;
mod output;
mod planning;
mod render;
mod run;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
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
    Check {
        /// Spec file or bundled domain name.
        spec: String,
        /// Print the result as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Also check the oracle against the dynamics: execute oracle plan steps and random
        /// applicable oracle operators, and list each operator whose add or delete effects or
        /// preconditions disagree with what its controller does (exit 1 when one does).
        #[arg(long)]
        dynamics: bool,
        /// With --dynamics: train and test tasks to draw (each).
        #[arg(long, default_value_t = 10, requires = "dynamics")]
        tasks: u64,
        /// With --dynamics: seed of the tasks, the planner and the random steps.
        #[arg(long, default_value_t = 0, requires = "dynamics")]
        seed: u64,
    },
    /// Compile a spec to PDDL: the oracle domain and, with --tasks, one problem per task.
    Compile {
        /// Spec file or bundled domain name.
        spec: String,
        /// What to emit.
        #[arg(long, value_enum, default_value_t = Emit::Pddl)]
        emit: Emit,
        /// Output directory (created if missing); without it the domain goes to stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// A tasks file (from `ivntr tasks`) to write problems for.
        #[arg(long)]
        tasks: Option<PathBuf>,
    },
    /// Generate tasks of a distribution as JSON (schema `ivntr.tasks/1`).
    ///
    /// These are the evaluation tasks of seed S (drawn with seed S + 10000): exactly the tasks
    /// `ivntr eval --dist D --seed S` evaluates, so a failure can be replayed with `ivntr plan`.
    Tasks {
        /// Spec file or bundled domain name.
        spec: String,
        /// Which distribution.
        #[arg(long, value_enum)]
        dist: DistArg,
        /// How many tasks.
        #[arg(short, default_value_t = 50)]
        n: u64,
        /// Seed of the draws; task i uses stream i of this seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Show the flat feature layout of each object type (what the learner sees).
    Layout {
        /// Spec file or bundled domain name.
        spec: String,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Plan tasks from a tasks file and print each plan and its outcome.
    Plan {
        /// Spec file or bundled domain name.
        spec: String,
        /// A tasks file (from `ivntr tasks`).
        #[arg(long)]
        tasks: PathBuf,
        /// Only this task (0-based).
        #[arg(long)]
        task: Option<usize>,
        /// Seed of tie-breaking and sampling.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
        /// Write a top view (SVG) of every executed state to this folder.
        #[arg(long)]
        render: Option<PathBuf>,
        #[command(flatten)]
        args: planning::PlanArgs,
    },
    /// Plan, execute and check the goal on N generated tasks; report the success rate.
    ///
    /// The tasks are those of `ivntr tasks SPEC --dist D --seed S` (drawn with seed S + 10000).
    Eval {
        /// Spec file or bundled domain name.
        spec: String,
        /// Which distribution.
        #[arg(long, value_enum)]
        dist: DistArg,
        /// How many tasks.
        #[arg(short, default_value_t = 50)]
        n: u64,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        args: planning::PlanArgs,
    },
    /// Oracle demonstrations on N train tasks (schema `ivntr.demos/1`).
    Demos {
        /// Spec file or bundled domain name.
        spec: String,
        /// How many train tasks.
        #[arg(short, default_value_t = 500)]
        n: u64,
        /// Seed of the train tasks.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        #[command(flatten)]
        args: planning::PlanArgs,
    },
    /// Invent neural predicates from demonstrations: write the candidate pool (pool.json +
    /// pool.safetensors) and report what each candidate matches among the oracle predicates.
    Invent {
        /// Spec file or bundled domain name.
        spec: String,
        /// A demonstrations file (from `ivntr demos`).
        #[arg(long)]
        demos: PathBuf,
        /// Output directory (created if missing).
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        args: invent::InventArgs,
    },
    /// Learn a model from demonstrations: invention, selection by the planning objective,
    /// operators and samplers; writes DIR/model.json, classifiers.safetensors,
    /// samplers.safetensors and domain.pddl. Plan with it: `ivntr eval --approach ivntr --model DIR`.
    Learn {
        /// Spec file or bundled domain name.
        spec: String,
        /// A demonstrations file (from `ivntr demos`).
        #[arg(long)]
        demos: PathBuf,
        /// Output directory (replaced atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// Skip invention: take the candidate pool of an earlier pool (`ivntr invent`) or
        /// model (`ivntr learn`) of this spec; selection, operators and samplers are learned
        /// anew from --demos.
        #[arg(long, value_name = "DIR")]
        reuse_pool: Option<PathBuf>,
        #[command(flatten)]
        args: invent::InventArgs,
    },
    /// Export a learned model as PDDL: its domain and one problem per task, the init atoms
    /// given by the learned classifiers, for any PDDL planner.
    Export {
        /// Spec file or bundled domain name.
        spec: String,
        /// The model directory (from `ivntr learn`).
        #[arg(long)]
        model: PathBuf,
        /// A tasks file (from `ivntr tasks`).
        #[arg(long)]
        tasks: PathBuf,
        /// Output directory (created if missing).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// The main job: per seed, oracle demonstrations, invention, selection, operators and
    /// samplers, then evaluation on both distributions; prints the Table I row beside the
    /// paper's and writes report.md and success.svg.
    Run {
        /// Spec file or bundled domain name.
        spec: String,
        #[command(flatten)]
        args: run::RunArgs,
    },
    /// Benchmark task planning: our A* + LM-cut against Fast Downward on Blocks of growing size.
    Bench {
        /// Numbers of blocks.
        #[arg(long, value_delimiter = ',', default_value = "6,10,15,20")]
        blocks: Vec<u64>,
        /// Problems per size.
        #[arg(long, default_value_t = 5)]
        problems: u64,
        /// Seconds per problem and planner.
        #[arg(long, default_value_t = 60.0)]
        timeout: f64,
        /// Seed of the problems.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Optimal (A* + LM-cut) or satisficing (GBFS + hFF) planners.
        #[arg(long, value_enum, default_value_t = bench::Config::Optimal)]
        config: bench::Config,
        /// Instead: classifier training throughput (samples per second of one step) per
        /// configuration, side by side.
        #[arg(long)]
        training: bool,
        /// With --training: steps per network.
        #[arg(long, default_value_t = 300)]
        steps: usize,
        /// With --training: runs per configuration (the median is shown).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
    },
    /// List the bundled domains.
    Domains,
}

/// Output formats of `compile`.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Emit {
    /// PDDL domain (and problems with --tasks).
    Pddl,
}

/// Task distributions.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum DistArg {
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
        Command::Check {
            spec,
            json,
            dynamics,
            tasks,
            seed,
        } => {
            let options = ivntr_planner::dynamics::Options {
                tasks,
                seed,
                ..Default::default()
            };
            cmd::check(&spec, json, dynamics.then_some(&options))
        }
        Command::Compile {
            spec,
            emit: Emit::Pddl,
            output,
            tasks,
        } => cmd::compile_pddl(&spec, output.as_deref(), tasks.as_deref()),
        Command::Tasks {
            spec,
            dist,
            n,
            seed,
            output,
        } => cmd::tasks(&spec, dist.into(), n, seed, output.as_deref()),
        Command::Layout { spec, json } => cmd::layout(&spec, json),
        Command::Plan {
            spec,
            tasks,
            task,
            seed,
            json,
            render,
            args,
        } => planning::plan_cmd(&spec, &tasks, task, &args, seed, json, render.as_deref()),
        Command::Eval {
            spec,
            dist,
            n,
            seed,
            json,
            args,
        } => planning::eval_cmd(&spec, dist.into(), n, seed, &args, json),
        Command::Demos {
            spec,
            n,
            seed,
            output,
            quiet,
            args,
        } => planning::demos_cmd(&spec, n, seed, &output, &args, quiet),
        Command::Invent {
            spec,
            demos,
            output,
            args,
        } => invent::invent_cmd(&spec, &demos, &output, &args),
        Command::Learn {
            spec,
            demos,
            output,
            reuse_pool,
            args,
        } => learning::learn_cmd(&spec, &demos, &output, reuse_pool.as_deref(), &args),
        Command::Export {
            spec,
            model,
            tasks,
            output,
        } => learning::export_cmd(&spec, &model, &tasks, &output),
        Command::Run { spec, args } => run::run_cmd(&spec, &args),
        Command::Bench {
            blocks,
            problems,
            timeout,
            seed,
            config,
            training,
            steps,
            repeats,
        } => {
            if training {
                bench_training::bench_training(steps, repeats)
            } else {
                bench::bench(&blocks, problems, timeout, seed, config)
            }
        }
        Command::Domains => {
            let width = ivntr_domains::BUNDLED.iter().map(|b| b.name.len()).max();
            for b in ivntr_domains::BUNDLED {
                println!("{:<w$} {}", b.name, b.summary, w = width.unwrap_or(0));
            }
            Ok(())
        }
    }
}
