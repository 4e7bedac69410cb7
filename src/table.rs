//! `ivntr table`: Table I from run directories — one column per domain (its `ivntr run`
//! directory), one row per approach that any of them ran (ours) with the paper's row beside
//! it, each cell the mean train / test success over the run's finished seeds.

use crate::fail::Failure;
use crate::run::{RunFile, SCHEMA, SeedRow, baseline_means, means};
use std::fmt::Write as _;
use std::path::PathBuf;

/// The options of `ivntr table`.
#[derive(clap::Args, Debug)]
pub struct TableCmd {
    /// `ivntr run` output directories, one per domain, in the order of the columns.
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
}

/// One domain's column: its name, seeds, and per approach (ours) the mean train and test %.
struct Column {
    domain: String,
    seeds: Vec<u64>,
    ours: Vec<(String, f64, f64)>,
}

fn column(dir: &std::path::Path) -> Result<Column, Failure> {
    let path = dir.join("run.json");
    let bytes = crate::load::read_bounded(&path, crate::load::MAX_DATA_BYTES)?;
    let file: RunFile = serde_json::from_slice(&bytes)
        .map_err(|e| Failure::user(format!("`{}`: {e}", path.display())))?;
    if file.schema != SCHEMA {
        return Err(Failure::user(format!(
            "`{}` is not an `{SCHEMA}` run (it says `{}`)",
            path.display(),
            file.schema
        )));
    }
    let rows: Vec<&SeedRow> = file.seeds.iter().collect();
    if rows.is_empty() {
        return Err(Failure::user(format!(
            "`{}` has no finished seed",
            path.display()
        )));
    }
    let (train, test) = means(&rows);
    let mut ours = vec![("ivntr".to_string(), train, test)];
    ours.extend(baseline_means(&rows));
    Ok(Column {
        domain: file.domain.clone(),
        seeds: file.seeds.iter().map(|r| r.seed).collect(),
        ours,
    })
}

/// The paper's name of an approach, and its Table I figures for `domain`.
fn paper(domain: &str, approach: &str) -> (&'static str, Option<(f64, f64)>) {
    let name = ivntr_domains::paper_method_name(approach).unwrap_or("?");
    let figures = match approach {
        "ivntr" => ivntr_domains::table_i(domain).map(|r| (r.train, r.test)),
        other => ivntr_domains::table_i_baseline(domain, other).map(|r| (r.train, r.test)),
    };
    (name, figures)
}

/// The table as markdown.
fn render(columns: &[Column]) -> String {
    let mut approaches: Vec<String> = Vec::new();
    for c in columns {
        for (a, _, _) in &c.ours {
            if !approaches.contains(a) {
                approaches.push(a.clone());
            }
        }
    }
    let mut s = String::from("| approach |");
    for c in columns {
        let _ = write!(s, " {} |", c.domain);
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(columns.len()));
    s.push('\n');
    let cell = |v: Option<(f64, f64)>| match v {
        Some((a, b)) => format!(" {a:.1} / {b:.1} |"),
        None => " — |".into(),
    };
    for a in &approaches {
        let _ = write!(s, "| {a} (ours) |");
        for c in columns {
            let v = c
                .ours
                .iter()
                .find(|(n, _, _)| n == a)
                .map(|(_, x, y)| (*x, *y));
            s.push_str(&cell(v));
        }
        s.push('\n');
        let name = paper("", a).0;
        let _ = write!(s, "| {name} (paper, Table I) |");
        for c in columns {
            s.push_str(&cell(paper(&c.domain, a).1));
        }
        s.push('\n');
    }
    s.push_str("\nCells: mean train / test success, %, over each run's finished seeds (");
    let seeds: Vec<String> = columns
        .iter()
        .map(|c| {
            let list: Vec<String> = c.seeds.iter().map(|x| x.to_string()).collect();
            format!("{}: {}", c.domain, list.join(", "))
        })
        .collect();
    s.push_str(&seeds.join("; "));
    s.push_str(").\n");
    s
}

/// `ivntr table`
pub fn table_cmd(cmd: &TableCmd) -> Result<(), Failure> {
    let columns = cmd
        .runs
        .iter()
        .map(|d| column(d))
        .collect::<Result<Vec<_>, _>>()?;
    print!("{}", render(&columns));
    Ok(())
}
