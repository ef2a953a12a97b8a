//! Fuzzes the cell-file parser: no input may panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = fmc_cell::CellSpec::parse(text, std::path::Path::new("/nonexistent/cell.toml"));
});
