//! `dynid::fuzzing::recording_csv`: any bytes yield the reader's Ok or Err, never a panic or a huge allocation.
//! Run: `cargo +nightly fuzz run recording_csv fuzz/corpus/recording_csv -- -rss_limit_mb=512 -max_len=65536` (docs/validation.md, "Fuzzing").
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynid::fuzzing::recording_csv(data));
