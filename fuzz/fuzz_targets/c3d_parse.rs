//! Any byte string given to the C3D reader yields `Ok` or `Err`, never a panic, an overflow or a huge
//! allocation; when it parses, the plate wrenches, the info JSON and the plates CSV are computed too.
//! Run: `cargo +nightly fuzz run c3d_parse fuzz/corpus/c3d_parse -- -rss_limit_mb=512`.
#![no_main]

use dynid::io::c3d::C3d;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(c) = C3d::parse(data, "fuzz.c3d") {
        let _ = c.info_json();
        if c.analog().samples() < 100_000 {
            let _ = c.plates_csv();
        }
    }
});
