//! `dynid::fuzzing::opensim_storage`: any bytes yield the reader's Ok or Err, never a panic or a huge allocation.
//! Run: `cargo +nightly fuzz run opensim_storage fuzz/corpus/opensim_storage -- -rss_limit_mb=512 -max_len=65536` (docs/validation.md, "Fuzzing").
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynid::fuzzing::opensim_storage(data));
