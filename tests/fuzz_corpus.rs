//! The fuzz corpora replayed by plain `cargo test` (no nightly, no libFuzzer): every committed input of
//! `fuzz/corpus/<target>/` goes through the same entry point as its fuzz target (`dynid::fuzzing`), then 48
//! deterministic mutations of it (bytes flipped, cut, inserted, lines repeated or dropped), so that a regression
//! of a fixed finding — or a new panic near the seeds — fails CI without fuzzing. Every target has a corpus.

use dynid::fuzzing::TARGETS;
use std::path::Path;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut d = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        match rng.below(6) {
            0 if !d.is_empty() => {
                let i = rng.below(d.len());
                d[i] ^= 1 << rng.below(8);
            }
            1 => d.truncate(rng.below(d.len() + 1)),
            2 => {
                let i = rng.below(d.len() + 1);
                const ALPHABET: &[u8] = b"0123456789.,-e\n\tnan\"<>/=inf ";
                let junk: Vec<u8> = (0..1 + rng.below(8)).map(|_| ALPHABET[rng.below(ALPHABET.len())]).collect();
                d.splice(i..i, junk);
            }
            3 | 4 => {
                // Repeat or drop a whole line (text formats: rows, headers).
                let lines: Vec<&[u8]> = d.split(|&b| b == b'\n').collect();
                if lines.len() > 1 {
                    let k = rng.below(lines.len());
                    let mut out: Vec<&[u8]> = lines.clone();
                    if rng.below(2) == 0 {
                        out.insert(k, lines[k]);
                    } else {
                        out.remove(k);
                    }
                    d = out.join(&b'\n');
                }
            }
            _ if !d.is_empty() => {
                // A big number where a small one was.
                let i = rng.below(d.len());
                d.splice(i..i, *b"99999999999");
            }
            _ => {}
        }
    }
    d
}

#[test]
fn every_corpus_input_and_its_mutations_are_answered_without_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let mut total = 0;
    for (name, entry) in TARGETS {
        let dir = root.join(name);
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("fuzz target {name} has no corpus at {}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "fuzz target {name}: empty corpus");
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ name.len() as u64);
        for f in &files {
            let seed = std::fs::read(f).unwrap();
            entry(&seed);
            for _ in 0..48 {
                entry(&mutate(&seed, &mut rng));
            }
            total += 49;
        }
    }
    eprintln!("{total} inputs replayed over {} targets", TARGETS.len());
}
