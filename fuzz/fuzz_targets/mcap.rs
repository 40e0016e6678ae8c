//! MCAP bytes → recording: an error naming the file, or samples at finite times at or after 0
//! with one value per joint; never a panic or an abort. Seed it with real recordings, e.g. a
//! `copre sim record --profile quick` folder: `cargo +nightly fuzz run mcap /tmp/mcap-new DIR`.
#![no_main]

use std::io::Write as _;

use copre_robot::recording::{read_ground_truth, read_recording, summarize};
use libfuzzer_sys::fuzz_target;

thread_local! {
    static DIR: tempfile::TempDir = tempfile::tempdir().expect("a temporary folder");
}

fuzz_target!(|data: &[u8]| {
    DIR.with(|dir| {
        let path = dir.path().join("fuzz.mcap");
        let mut f = std::fs::File::create(&path).expect("a temporary file");
        f.write_all(data).expect("written");
        drop(f);
        match read_recording(&path) {
            Ok(rec) => {
                let n = rec.meta.joint_names.len();
                for s in &rec.samples {
                    assert!(s.state.t_secs.is_finite() && s.state.t_secs >= 0.0);
                    assert_eq!(s.state.q_rad.len(), n);
                    assert_eq!(s.state.qd_rad_s.len(), n);
                    assert_eq!(s.state.tau_nm.len(), n);
                    assert_eq!(s.command.q_rad.len(), n);
                }
            }
            Err(e) => assert!(e.to_string().contains("fuzz.mcap")),
        }
        let _ = read_ground_truth(&path);
        let _ = summarize(&path);
    });
});
