//! Evaluates an engine on a CSV of inputs.
//!
//! ```text
//! cargo run --release -q -p fuzzy-mamdani --example eval -- ENGINE.toml INPUTS.csv
//! ```
//!
//! `INPUTS.csv` has a header naming the engine's input variables (every one, in any order)
//! and one row of numbers per evaluation; empty lines and lines starting with `#` are skipped.
//! The output, on stdout, repeats the input columns as given and adds one column per output
//! variable, printed with full f64 precision (shortest representation that round-trips).

use std::process::ExitCode;

use fuzzy_mamdani::Engine;

fn run(engine_path: &str, csv_path: &str) -> Result<String, String> {
    let text = std::fs::read_to_string(engine_path).map_err(|e| format!("{engine_path}: {e}"))?;
    let engine = Engine::from_toml_str(&text).map_err(|e| format!("{engine_path}: {e}"))?;
    let csv = std::fs::read_to_string(csv_path).map_err(|e| format!("{csv_path}: {e}"))?;
    let mut lines = csv
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines.next().ok_or_else(|| format!("{csv_path}: no header line"))?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    // For each column, the input it feeds.
    let mut slot = Vec::with_capacity(columns.len());
    for c in &columns {
        let i = engine.input_index(c).map_err(|_| {
            let names: Vec<&str> =
                engine.definition().inputs.iter().map(|v| v.name.as_str()).collect();
            format!(
                "{csv_path}: column `{c}` is not an input of the engine (inputs: {})",
                names.join(", ")
            )
        })?;
        if slot.contains(&i) {
            return Err(format!("{csv_path}: column `{c}` appears twice"));
        }
        slot.push(i);
    }
    for v in &engine.definition().inputs {
        if !columns.contains(&v.name.as_str()) {
            return Err(format!("{csv_path}: no column for input `{}`", v.name));
        }
    }
    let mut out = String::new();
    out.push_str(&columns.join(","));
    for v in &engine.definition().outputs {
        out.push(',');
        out.push_str(&v.name);
    }
    out.push('\n');
    let mut state = engine.state();
    let mut x = vec![0.0; engine.num_inputs()];
    for (n, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            return Err(format!(
                "{csv_path}:{}: expected {} fields, found {}",
                n + 1,
                columns.len(),
                fields.len()
            ));
        }
        for (f, &i) in fields.iter().zip(&slot) {
            x[i] = f.parse().map_err(|_| format!("{csv_path}:{}: `{f}` is not a number", n + 1))?;
        }
        let y =
            engine.evaluate(&mut state, &x).map_err(|e| format!("{csv_path}:{}: {e}", n + 1))?;
        out.push_str(&fields.join(","));
        for v in y {
            out.push_str(&format!(",{v}"));
        }
        out.push('\n');
    }
    Ok(out)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [engine, csv] = args.as_slice() else {
        eprintln!("usage: eval ENGINE.toml INPUTS.csv");
        return ExitCode::from(2);
    };
    match run(engine, csv) {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
