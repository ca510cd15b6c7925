//! `dynid::fuzzing::external_loads`: any bytes yield the reader's Ok or Err, never a panic or a huge allocation.
//! Run: `cargo +nightly fuzz run external_loads fuzz/corpus/external_loads -- -rss_limit_mb=512 -max_len=65536` (docs/validation.md, "Fuzzing").
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynid::fuzzing::external_loads(data));
