//! Where a command may write. Writers replace their output atomically (a temporary sibling,
//! then a rename), so they must never be pointed at one of their own inputs, at something that
//! is not a regular file (a rename would replace a symlink, a FIFO or a device node with a
//! file), or, for a model folder, at a folder that holds anything but a model.
//!
//! Each check returns what is wrong in words (the caller names the flag and the exit code).

use std::path::{Path, PathBuf};

/// Whether `a` and `b` are the same file: the same (device, inode) on Unix when both exist,
/// else the same path once resolved.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    match (resolved(a), resolved(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// `path` with its folder resolved (the file itself need not exist).
fn resolved(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(std::fs::canonicalize(parent).ok()?.join(path.file_name()?))
}

/// Checks that a writer may replace `out` with a file: it does not exist, or it is a regular
/// file (not a symlink, folder, FIFO or device), and it is none of `inputs`.
///
/// # Errors
/// What is wrong, in words.
pub fn check_output_file(out: &Path, inputs: &[&Path]) -> Result<(), String> {
    if out.file_name().is_none() || out.as_os_str().to_string_lossy().ends_with('/') {
        return Err("names a folder, not a file".to_owned());
    }
    if let Ok(meta) = std::fs::symlink_metadata(out) {
        let kind = meta.file_type();
        if kind.is_symlink() {
            return Err(
                "is a symbolic link; copre replaces its outputs, so name the file itself"
                    .to_owned(),
            );
        }
        if kind.is_dir() {
            return Err("is a folder; name a file".to_owned());
        }
        if !kind.is_file() {
            return Err(
                "exists and is not a regular file (a FIFO, socket or device); copre replaces \
                 its outputs, so name a regular file"
                    .to_owned(),
            );
        }
    }
    if let Some(i) = inputs.iter().find(|i| same_file(out, i)) {
        return Err(format!(
            "is the same file as the input {}; writing it would destroy the input",
            i.display()
        ));
    }
    check_folder_exists(out)
}

/// Checks that the folder `out` would be written in exists and is a folder (metadata only: a
/// writer that creates its temporary file next learns the rest from that).
///
/// # Errors
/// What is wrong, in words.
pub fn check_folder_exists(out: &Path) -> Result<(), String> {
    let folder = folder_of(out);
    match std::fs::metadata(folder) {
        Err(_) => Err(format!(
            "the folder {} does not exist; create it first",
            folder.display()
        )),
        Ok(m) if !m.is_dir() => Err(format!("{} is not a folder", folder.display())),
        Ok(_) => Ok(()),
    }
}

/// The folder a file at `path` goes in (`.` for a bare name).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The writer's process id in a temporary file's name (`.NAME.pPID.RANDOM.partial`).
pub(crate) fn partial_pid(name: &str) -> Option<u32> {
    let (rest, _random) = name.strip_suffix(".partial")?.rsplit_once('.')?;
    rest.rsplit_once(".p")?.1.parse().ok()
}

/// Removes the temporary files (`.NAME.pPID.RANDOM.partial`) in `dir` whose writer's process
/// no longer runs: left by a writer killed with SIGKILL, which cannot clean up. Every writer
/// does this in its folder before it starts. Best effort.
pub(crate) fn remove_orphaned_partials(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with('.')
            && partial_pid(&name).is_some_and(crate::staging::process_is_gone)
            && entry.file_type().is_ok_and(|t| t.is_file())
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// A temporary file beside `path`, named `.NAME.pPID.RANDOM.partial` (the writer's process in
/// the name, so that a later writer can tell an orphan), readable as an ordinary file (0644);
/// the caller renames it into place when it is complete. Orphans of killed writers in the
/// folder are removed first ([`remove_orphaned_partials`]).
///
/// # Errors
/// The I/O error of creating it (the folder is [`folder_of`]`(path)`).
pub fn temp_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    remove_orphaned_partials(folder_of(path));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.p{}.", std::process::id());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".partial");
    #[cfg(unix)]
    {
        // Temporary files are private (0600) by default; an output is an ordinary file.
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    builder.tempfile_in(folder_of(path))
}

/// Checks that the folder `out` would be written in exists, is a folder and takes new files
/// (probed with a temporary file, removed at once), so that a command refuses an output it
/// cannot write before it does its work.
///
/// # Errors
/// What is wrong, in words.
pub fn check_folder_writable(out: &Path) -> Result<(), String> {
    check_folder_exists(out)?;
    check_dir_takes_files(folder_of(out))
}

/// Checks that the existing folder `folder` takes new files: a temporary file is created in
/// it and removed at once.
///
/// # Errors
/// What is wrong, in words.
pub fn check_dir_takes_files(folder: &Path) -> Result<(), String> {
    match tempfile::Builder::new()
        .prefix(".copre-write-check.")
        .tempfile_in(folder)
    {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => Err(format!(
            "the folder {} is not writable (permission denied)",
            folder.display()
        )),
        Err(e) => Err(format!(
            "cannot create a file in the folder {}: {}",
            folder.display(),
            e
        )),
    }
}

/// Checks that a writer may replace the folder `out` with a model folder: it does not exist,
/// or it is a folder holding nothing but `model_files` (an earlier model, which is replaced);
/// it is not the current folder or one above it; and it neither is nor holds any of `inputs`.
///
/// # Errors
/// What is wrong, in words.
pub fn check_model_dir(out: &Path, model_files: &[&str], inputs: &[&Path]) -> Result<(), String> {
    let Ok(meta) = std::fs::symlink_metadata(out) else {
        return Ok(());
    };
    if meta.file_type().is_symlink() {
        return Err("is a symbolic link; name the folder itself".to_owned());
    }
    if !meta.is_dir() {
        return Err("exists and is not a folder; name a new or empty folder".to_owned());
    }
    let here = std::fs::canonicalize(".").ok();
    let folder = std::fs::canonicalize(out).map_err(|e| e.to_string())?;
    if here.as_ref().is_some_and(|h| h.starts_with(&folder)) {
        return Err("is the current folder or one above it; name a new folder".to_owned());
    }
    for input in inputs {
        if let Ok(i) = std::fs::canonicalize(input)
            && i.starts_with(&folder)
        {
            return Err(format!(
                "holds the input {}; writing the model there would destroy it",
                input.display()
            ));
        }
    }
    let entries = std::fs::read_dir(out).map_err(|e| e.to_string())?;
    for entry in entries {
        let name = entry.map_err(|e| e.to_string())?.file_name();
        let name = name.to_string_lossy();
        if !model_files.contains(&name.as_ref()) {
            return Err(format!(
                "holds `{name}`, which is not a model's file; name a new or empty folder (a \
                 model folder is replaced whole)"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {

    /// Outside hostile pass (P21): `kill -9` during `tasks --rrd/--mcap` left the hidden
    /// temporary files until a later run wrote to the same path. Any writer in the folder now
    /// removes the orphans of writers that are gone, and leaves a live writer's alone.
    #[test]
    fn a_new_temporary_file_removes_the_orphans_of_killed_writers() {
        let dir = tempfile::tempdir().unwrap();
        let orphan = dir.path().join(".old.rrd.p2147483646.abc123.partial");
        let live = dir
            .path()
            .join(format!(".run.mcap.p{}.def456.partial", std::process::id()));
        let other = dir.path().join(".notes.partial");
        for p in [&orphan, &live, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        let tmp = temp_beside(&dir.path().join("new.rrd")).unwrap();
        assert!(tmp.path().exists());
        assert!(live.exists() && other.exists());
        assert!(
            !orphan.exists() || !cfg!(target_os = "linux"),
            "the orphan of a gone process is left"
        );
    }
    use super::*;

    #[test]
    fn an_input_a_link_or_a_folder_is_not_an_output_file() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let input = d.join("in.csv");
        std::fs::write(&input, "x").unwrap();
        assert!(check_output_file(&d.join("new.mcap"), &[&input]).is_ok());
        assert!(check_output_file(&d.join("other.csv"), &[&input]).is_ok());
        let err = check_output_file(&input, &[&input]).unwrap_err();
        assert!(err.contains("same file as the input"), "{err}");
        // The same file by another path.
        let other = d.join("sub/../in.csv");
        std::fs::create_dir(d.join("sub")).unwrap();
        assert!(check_output_file(&other, &[&input]).is_err());
        assert!(check_output_file(d, &[]).unwrap_err().contains("folder"));
        #[cfg(unix)]
        {
            let link = d.join("link.mcap");
            std::os::unix::fs::symlink(&input, &link).unwrap();
            assert!(
                check_output_file(&link, &[])
                    .unwrap_err()
                    .contains("symbolic link")
            );
            let hard = d.join("hard.csv");
            std::fs::hard_link(&input, &hard).unwrap();
            assert!(check_output_file(&hard, &[&input]).is_err());
        }
    }

    #[test]
    fn an_output_in_a_missing_folder_or_under_a_file_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let err = check_output_file(&d.join("nodir/x.csv"), &[]).unwrap_err();
        assert!(err.contains("does not exist"), "{err}");
        std::fs::write(d.join("file"), "x").unwrap();
        let err = check_output_file(&d.join("file/x.csv"), &[]).unwrap_err();
        assert!(err.contains("is not a folder"), "{err}");
        assert!(check_output_file(&d.join("x.csv"), &[]).is_ok());
        // The probe leaves nothing behind.
        assert_eq!(std::fs::read_dir(d).unwrap().count(), 1);
    }

    #[test]
    fn a_model_folder_replaces_only_a_model_or_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let files = ["config.json", "weights.safetensors"];
        assert!(check_model_dir(&d.join("new"), &files, &[]).is_ok());
        let model = d.join("model");
        std::fs::create_dir(&model).unwrap();
        std::fs::write(model.join("config.json"), "{}").unwrap();
        assert!(check_model_dir(&model, &files, &[]).is_ok());
        std::fs::write(model.join("notes.txt"), "mine").unwrap();
        let err = check_model_dir(&model, &files, &[]).unwrap_err();
        assert!(err.contains("notes.txt"), "{err}");
        let data = d.join("data");
        std::fs::create_dir(&data).unwrap();
        let rec = data.join("a.mcap");
        std::fs::write(&rec, "x").unwrap();
        let err = check_model_dir(&data, &files, &[&rec]).unwrap_err();
        assert!(err.contains("holds the input"), "{err}");
        let file = d.join("file");
        std::fs::write(&file, "x").unwrap();
        assert!(
            check_model_dir(&file, &files, &[])
                .unwrap_err()
                .contains("not a folder")
        );
        assert!(
            check_model_dir(Path::new("."), &files, &[])
                .unwrap_err()
                .contains("current folder")
        );
    }
}
