//! Manifest bytes → entries: an error naming the manifest, or entries inside its folder that
//! name each recording once; never a panic (`cargo +nightly fuzz run manifest /tmp/manifest-new corpus/manifest`).
#![no_main]

use std::collections::HashSet;
use std::path::{Component, PathBuf};

use copre_detector::dataset::{MANIFEST_FILE, Manifest};
use libfuzzer_sys::fuzz_target;

thread_local! {
    static DIR: tempfile::TempDir = tempfile::tempdir().expect("a temporary folder");
}

fuzz_target!(|data: &[u8]| {
    DIR.with(|dir| {
        let path = dir.path().join(MANIFEST_FILE);
        std::fs::write(&path, data).expect("written");
        match Manifest::read(&path) {
            Ok(m) => {
                let mut seen = HashSet::new();
                for f in &m.files {
                    let rel = f.path.strip_prefix(dir.path()).expect("inside the folder");
                    let plain: PathBuf = rel
                        .components()
                        .filter_map(|c| match c {
                            Component::Normal(p) => Some(p),
                            Component::CurDir => None,
                            other => panic!("{other:?} in {}", rel.display()),
                        })
                        .collect();
                    assert!(!plain.as_os_str().is_empty());
                    assert!(seen.insert(plain), "{} twice", rel.display());
                }
            }
            Err(e) => assert!(e.to_string().contains(MANIFEST_FILE)),
        }
    });
});
