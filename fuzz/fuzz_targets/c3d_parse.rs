//! Any byte string given to the C3D reader yields `Ok` or `Err`, never a panic, an overflow or a huge
//! allocation; when it parses, the plate wrenches, the info JSON and the plates CSV are computed too
//! (`dynid::fuzzing::c3d`, which the corpus replay in `cargo test` runs too).
//! Run: `cargo +nightly fuzz run c3d_parse fuzz/corpus/c3d_parse -- -rss_limit_mb=512`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynid::fuzzing::c3d(data));
