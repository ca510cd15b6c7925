//! Every fuzz target's entry point on 1 MB inputs, timed (issue #19: no hang above 1 s for a 1 MB input). For
//! each target, from the largest hand-written input of its committed corpus (a valid file): its data lines repeated after the header to
//! 1 MiB, the whole file repeated to 1 MiB, the file padded with zero bytes to 1 MiB, and 1 MiB of random bytes.
//! `cargo run --release --example fuzz_1mb` prints the slowest of the four per target.

use dynid::fuzzing::TARGETS;
use std::time::Instant;

const SIZE: usize = 1 << 20;

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut random = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state as u8
    };
    let noise: Vec<u8> = (0..SIZE).map(|_| random()).collect();
    println!("{:<18} {:>10} {:>10} {:>10} {:>10}  largest seed", "target", "rows", "repeated", "padded", "random");
    for (name, entry) in TARGETS {
        let mut files: Vec<_> = std::fs::read_dir(root.join(name)).unwrap().map(|e| e.unwrap().path()).collect();
        // The hand-written seeds first (valid files; the minimised ones are named by their hash), largest first.
        let hashed = |p: &std::path::Path| {
            p.file_name().is_some_and(|n| n.len() == 40 && n.to_string_lossy().bytes().all(|b| b.is_ascii_hexdigit()))
        };
        files.sort_by_key(|p| (hashed(p), std::cmp::Reverse(std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))));
        let seed = std::fs::read(&files[0]).unwrap();
        let rows = {
            let split = seed.iter().position(|&b| b == b'\n').map_or(seed.len(), |i| i + 1);
            let (head, body) = seed.split_at(split);
            let mut v = head.to_vec();
            while !body.is_empty() && v.len() < SIZE {
                v.extend_from_slice(body);
            }
            v
        };
        let repeated: Vec<u8> = seed.iter().copied().cycle().take(SIZE.max(seed.len())).collect();
        let mut padded = seed.clone();
        padded.resize(SIZE.max(seed.len()), 0);
        let time = |data: &[u8]| {
            let t = Instant::now();
            entry(data);
            t.elapsed().as_secs_f64()
        };
        println!(
            "{name:<18} {:>9.3}s {:>9.3}s {:>9.3}s {:>9.3}s  {} ({} bytes)",
            time(&rows),
            time(&repeated),
            time(&padded),
            time(&noise),
            files[0].file_name().unwrap().to_string_lossy(),
            seed.len()
        );
    }
}
