//! The kept fuzz corpus of URDF findings (`fuzz/corpus/urdf/`, issue 15), replayed: each
//! `refused_*` file is an error naming it, each `accepted_*` file loads, and none panics.

use std::path::Path;

use copre_robot::Chain;

#[test]
fn the_kept_urdf_corpus_is_refused_or_accepted_as_named() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/urdf");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let result = Chain::from_urdf_file(&path, None, None);
        if name.starts_with("refused_") {
            let e = result.err().unwrap_or_else(|| panic!("{name} loaded"));
            assert!(e.to_string().contains(&name), "{name}: {e}");
        } else {
            assert!(
                name.starts_with("accepted_"),
                "{name}: name it refused_ or accepted_"
            );
            result.unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        seen += 1;
    }
    assert!(seen >= 10, "{seen} files in {}", dir.display());
}
