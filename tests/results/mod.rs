//! Machine-readable results of the measurement runs (the `#[ignore]`d tests that make the doc
//! tables): `write` puts them in `validation/results/NAME.json`, and
//! `python3 validation/stitch_docs.py` renders that file into the table between the
//! `<!-- results:NAME -->` markers of a `docs/validation/*.md` or `docs/performance/*.md` file,
//! so a doc table is never copied by hand from a printout.
//!
//! Test-summary tables (check | set-up | measured | tolerance), whose rows are measured and
//! asserted by several CI tests, are made by `row`: each test asserts its number against its
//! tolerance as always and, only when `FROZENFLUX_WRITE_RESULTS=1` is set (so a plain `cargo test`
//! writes nothing), writes its own row to `target/results-rows/TABLE/KEY.json` (one file per row:
//! tests run in parallel threads and in several test binaries). `python3 validation/test_tables.py
//! TABLE` clears that directory, runs the table's tests with the variable set, and merges the rows
//! in the order of `Table::rows` into `validation/results/TABLE.json` (refusing a missing row or
//! rows that disagree on the columns), then re-renders the docs.
#![allow(dead_code)] // each test crate uses a part

pub mod tables;

use serde_json::{json, Value};
use std::path::PathBuf;

/// One column: its heading and the Python format spec of its numbers (".3e", ".4f", "d", …;
/// empty for text).
pub struct Column(pub String, pub &'static str);

/// A column headed `name` with numbers in `format`.
pub fn col(name: impl Into<String>, format: &'static str) -> Column {
    Column(name.into(), format)
}

/// The environment variable that makes `row` write its file.
pub const WRITE_ENV: &str = "FROZENFLUX_WRITE_RESULTS";

/// A test-summary table filled by `row` from several tests: its name (`validation/results/NAME.json`),
/// columns (heading, Python format spec of plain numbers in the column), the keys of its rows in
/// table order (each written by one test), and the sentence under it.
pub struct Table {
    pub name: &'static str,
    pub columns: &'static [(&'static str, &'static str)],
    pub rows: &'static [&'static str],
    pub notes: &'static str,
}

/// A number with its own Python format spec (for a column mixing magnitudes).
pub fn num(value: f64, format: &str) -> Value {
    json!({"value": value, "format": format})
}

/// Several numbers in one cell, each through `format`, joined by `sep` (e.g. ", " or " / ").
pub fn nums(values: &[f64], format: &str, sep: &str) -> Value {
    json!({"values": values, "format": format, "sep": sep})
}

/// A sentence with measured numbers in it: each `{}` of `template` is the next of `values` through
/// the Python format spec `format` (rendered by stitch_docs.py; the numbers stay numbers in the JSON).
pub fn fill(template: &str, values: &[f64], format: &str) -> Value {
    assert_eq!(template.matches("{}").count(), values.len(), "results::fill: {template:?} for {} values", values.len());
    json!({"template": template, "values": values, "format": format})
}

/// Record the row `key` of `table` (its cells: strings, numbers, `num`, `nums`, `fill`) when
/// `FROZENFLUX_WRITE_RESULTS=1`; otherwise do nothing. Call it after the assertions, with the
/// measured values and the very constants the assertions use. Panics on an unknown key or a row of
/// the wrong width, whether writing or not, so CI checks that the rows fit their table.
pub fn row(table: &Table, key: &str, cells: Vec<Value>) {
    assert!(table.rows.contains(&key), "results {}: row key {key:?} is not in its Table::rows", table.name);
    assert_eq!(
        cells.len(),
        table.columns.len(),
        "results {}: row {key} has {} cells for {} columns",
        table.name,
        cells.len(),
        table.columns.len()
    );
    if std::env::var(WRITE_ENV).as_deref() != Ok("1") {
        return;
    }
    let (commit, date) = provenance();
    let v = json!({
        "table": table.name,
        "key": key,
        "rows": table.rows,
        "columns": table.columns.iter().map(|c| json!({"name": c.0, "format": c.1})).collect::<Vec<_>>(),
        "notes": table.notes,
        "row": cells,
        "commit": commit,
        "date": date,
        "test": std::env::args().next(),
    });
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/results-rows").join(table.name);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("creating {}: {e}", dir.display()));
    let path = dir.join(format!("{key}.json"));
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap() + "\n")
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
}

/// The commit (with "+dirty" when tracked files outside validation/results/ are modified) and the
/// UTC date, when known.
fn provenance() -> (Option<String>, Option<String>) {
    let run = |args: &[&str], prog: &str| {
        std::process::Command::new(prog)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = run(&["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"], "git");
    // the results files are outputs: rewriting them does not make the measured source dirty
    let status = [
        "-C",
        env!("CARGO_MANIFEST_DIR"),
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
        ".",
        ":!validation/results",
    ];
    let dirty = run(&status, "git").map(|s| !s.is_empty());
    let date = run(&["-u", "+%Y-%m-%d"], "date");
    (commit.map(|c| if dirty == Some(true) { format!("{c}+dirty") } else { c }), date)
}

/// Write `validation/results/{name}.json` with the command that reproduces it, the commit and
/// date it was measured at, the columns and the rows (numbers or strings, one per column).
/// Panics with the path on a write error or a row of the wrong width (a test helper).
pub fn write(name: &str, command: &str, columns: &[Column], rows: Vec<Vec<Value>>, notes: &str) -> PathBuf {
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(
            r.len(),
            columns.len(),
            "results {name}: row {k} has {} cells for {} columns",
            r.len(),
            columns.len()
        );
    }
    let (commit, date) = provenance();
    let v = json!({
        "command": command,
        "commit": commit,
        "date": date,
        "columns": columns.iter().map(|c| json!({"name": c.0, "format": c.1})).collect::<Vec<_>>(),
        "rows": rows,
        "notes": notes,
    });
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/results").join(format!("{name}.json"));
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap() + "\n")
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
    println!("wrote {}", path.display());
    path
}
