//! Scenario files as `gnc run FILE` reads them: any text must give a scenario or a
//! `LoadError` (file:line:column: message), never a panic — TOML syntax, types, unknown keys,
//! the spans of the error messages, and every kind's validation.
#![no_main]

use libfuzzer_sys::fuzz_target;

// The CLI's own parser, through its library target.
use gnc_cli::scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match scenario::parse("fuzz.toml", text) {
        Ok(s) => {
            // A valid scenario has a usable name (it names the output folder).
            assert!(!s.name.is_empty() && !s.name.contains('/') && !s.name.contains(".."));
        }
        Err(e) => {
            assert!(e.0.starts_with("fuzz.toml"), "{}", e.0);
        }
    }
});
