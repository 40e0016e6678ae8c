//! URDF text → chain, with and without the physical checks: an error or a usable chain, never
//! a panic or an abort (`cargo +nightly fuzz run urdf /tmp/urdf-new corpus/urdf ../robot/models`).
#![no_main]

use copre_robot::{Chain, ChainOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for allow in [false, true] {
        let options = ChainOptions::default().with_allow_nonphysical(allow);
        if let Ok(chain) = Chain::from_urdf_str_with(&text, "fuzz.urdf", None, None, options) {
            // A URDF without a moving joint loads as a chain of 0 joints (by design).
            assert!(chain.dof() <= copre_robot::MAX_DOF);
            if !allow && chain.dof() > 0 {
                let m = chain.total_mass_kg();
                assert!(m.is_finite() && m > 0.0, "mass {m}");
            }
        }
    }
});
