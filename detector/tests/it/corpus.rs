//! The kept fuzz corpus of manifest findings (`fuzz/corpus/manifest/`, issue 15), replayed:
//! each `refused_*` manifest is an error naming it, each `accepted_*` one reads, none panics.

use std::path::Path;

use copre_detector::dataset::{MANIFEST_FILE, Manifest};

#[test]
fn the_kept_manifest_corpus_is_refused_or_accepted_as_named() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/manifest");
    let tmp = tempfile::tempdir().unwrap();
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        // Read as a folder's manifest.json, as copre reads it.
        let manifest = tmp.path().join(MANIFEST_FILE);
        std::fs::copy(&path, &manifest).unwrap();
        let result = Manifest::read(&manifest);
        if name.starts_with("refused_") {
            let e = result
                .err()
                .unwrap_or_else(|| panic!("{name} was accepted"));
            assert!(e.to_string().contains(MANIFEST_FILE), "{name}: {e}");
        } else {
            assert!(
                name.starts_with("accepted_"),
                "{name}: name it refused_ or accepted_"
            );
            let m = result.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(!m.files.is_empty(), "{name}");
        }
        seen += 1;
    }
    assert!(seen >= 10, "{seen} files in {}", dir.display());
}
