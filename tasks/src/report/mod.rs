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

/// Writes `text` to `path` atomically: to a hidden temporary file beside it
/// (`.NAME.*.partial`, removed on an error or Ctrl-C), then renamed into place.
///
/// # Errors
/// I/O errors naming the file.
pub fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    use std::io::Write as _;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".partial")
        .tempfile_in(dir)
        .with_context(|| format!("writing {}", path.display()))?;
    let _staged = copre_robot::staging::Staged::new(tmp.path());
    tmp.write_all(text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    #[cfg(unix)]
    {
        // Temporary files are private (0600); a report or CSV is an ordinary file.
        use std::os::unix::fs::PermissionsExt;
        let _ = tmp
            .as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644));
    }
    tmp.persist(path)
        .with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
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
