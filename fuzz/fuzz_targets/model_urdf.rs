//! Fuzzes the URDF loader (XML nesting check, tree building, locks, merging): no input may
//! panic or overflow the stack; a model it accepts is valid and within the joint limit.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(m) = fmc_model::RobotModel::from_urdf_str(text, None, None) {
        assert!(m.validate().is_ok());
        assert!(m.dof() >= 1 && m.dof() <= fmc_model::MAX_JOINTS);
    }
});
