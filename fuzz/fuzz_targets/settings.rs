//! The batch settings (sidecar and mapping file, TOML) on arbitrary text: parsing must return
//! settings or an error, never panic, and an error must be one line (it is printed as one).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

#[allow(dead_code)]
#[path = "../../bin/cli/settings.rs"]
mod settings;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/rec.toml");
    if let Err(e) = settings::parse_sidecar(path, text) {
        assert!(!format!("{e}").contains('\n'), "{e}");
    }
    if let Ok(m) = settings::Mapping::parse(path, text) {
        for f in ["fuzz/a.csv", "fuzz/line3/x/b.csv", "/abs/c.CSV", "d"] {
            let _ = m.matching(Path::new(f)).count();
        }
    }
});
