//! Machine-readable results of the measurement runs (the `#[ignore]`d tests that make the doc
//! tables): `write` puts them in `validation/results/NAME.json`, and
//! `python3 validation/stitch_docs.py` renders that file into the table between the
//! `<!-- results:NAME -->` markers of a `docs/validation/*.md` or `docs/performance/*.md` file,
//! so a doc table is never copied by hand from a printout.
#![allow(dead_code)] // each test crate uses a part

use serde_json::{json, Value};
use std::path::PathBuf;

/// One column: its heading and the Python format spec of its numbers (".3e", ".4f", "d", …;
/// empty for text).
pub struct Column(pub String, pub &'static str);

/// A column headed `name` with numbers in `format`.
pub fn col(name: impl Into<String>, format: &'static str) -> Column {
    Column(name.into(), format)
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
    let run = |args: &[&str], prog: &str| {
        std::process::Command::new(prog)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = run(&["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"], "git");
    let dirty = run(&["-C", env!("CARGO_MANIFEST_DIR"), "status", "--porcelain", "--untracked-files=no"], "git")
        .map(|s| !s.is_empty());
    let date = run(&["-u", "+%Y-%m-%d"], "date");
    let v = json!({
        "command": command,
        "commit": commit.map(|c| if dirty == Some(true) { format!("{c}+dirty") } else { c }),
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
