//! The benchmark's and ablations' engine and outputs: [`harness`] trains, calibrates and
//! evaluates; [`results`] is `results.json`; [`markdown`] writes `report.md` from it; [`plot`]
//! draws the PNG score plots.

pub mod font;
pub mod harness;
pub mod markdown;
pub mod plot;
pub mod results;

use std::path::Path;

use anyhow::Context as _;

use self::results::Results;

/// Writes `text` to `path` atomically (temporary file, then rename).
///
/// # Errors
/// I/O errors naming the file.
pub fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
}

/// Draws the plots into `out/plots/`, then writes `out/results.json` and `out/report.md`.
///
/// # Errors
/// I/O errors naming the file.
pub fn write_outputs(out: &Path, results: &mut Results) -> anyhow::Result<()> {
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;
    for m in &mut results.methods {
        if m.curves.is_empty() {
            continue;
        }
        let rel = format!("plots/{}.png", m.name);
        plot::draw_method(&out.join(&rel), &m.curves)?;
        m.plot = Some(rel);
    }
    let json = serde_json::to_string_pretty(results).context("serialising results.json")?;
    write_atomically(&out.join("results.json"), &(json + "\n"))?;
    write_atomically(&out.join("report.md"), &markdown::render(results))?;
    Ok(())
}
