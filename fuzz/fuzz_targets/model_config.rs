//! `config.json` bytes beside the shipped ARX NEXT model's weights → a model folder load: an
//! error, or a model that passed every load check; never a panic, an abort or an allocation
//! failure (`cargo +nightly fuzz run model_config /tmp/config-new ../models/arx-next`,
//! the last giving the shipped config as a seed).
#![no_main]

use copre_detector::ModelArtifact;
use copre_detector::artifact::{CONFIG_FILE, WEIGHTS_FILE};
use libfuzzer_sys::fuzz_target;

thread_local! {
    static DIR: tempfile::TempDir = {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arx-next");
        std::fs::copy(shipped.join(WEIGHTS_FILE), dir.path().join(WEIGHTS_FILE))
            .expect("the shipped weights");
        dir
    };
}

fuzz_target!(|data: &[u8]| {
    DIR.with(|dir| {
        std::fs::write(dir.path().join(CONFIG_FILE), data).expect("written");
        let _ = ModelArtifact::load(dir.path());
    });
});
