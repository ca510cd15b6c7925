//! Peak memory of recognition over a large database file (issue: "peak RSS within 1.2× the file size").
//!
//! ```sh
//! cargo run --release --example db_rss -- build /tmp/big.db     # 100 motions × 1,000 repetitions × 6 × 512
//! cargo run --release --example db_rss -- query /tmp/big.db     # opens (checksum verified), recognises one query
//! ```
//!
//! The two steps run as separate processes so that the build's memory does not count in the query's peak. The
//! query step prints the file size, the peak resident set (VmHWM from /proc/self/status) and their ratio.

use dynid::compute::Backend;
use dynid::recognition::database::{Database, DatabaseBuilder, RepetitionMeta};
use dynid::recognition::preprocess::PreprocessOptions;
use dynid::recognition::recognize::{Query, RecognizeOptions, recognize};
use nalgebra::DMatrix;

const MOTIONS: usize = 100;
const REPS: usize = 1000;
const CHANNELS: usize = 6;
const LEN: usize = 512;

fn signal(motion: usize, rep: usize, c: usize, s: usize) -> f64 {
    let t = s as f64 / LEN as f64;
    ((motion + 1) as f64 * 3.0 * t + c as f64).sin() * (1.0 + 0.001 * rep as f64)
}

fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (mode, path) = match args.as_slice() {
        [_, m, p] => (m.as_str(), std::path::PathBuf::from(p)),
        _ => return Err("usage: db_rss build|query FILE".into()),
    };
    match mode {
        "build" => {
            let mut b = DatabaseBuilder::new(
                (0..CHANNELS).map(|c| format!("c{c}")).collect(),
                100.0,
                PreprocessOptions::default().to_json(),
            )?;
            for m in 0..MOTIONS {
                let id = b.add_motion("big", format!("M{m}"), LEN)?;
                let reference = DMatrix::from_fn(LEN, CHANNELS, |s, c| signal(m, 0, c, s));
                b.reference_recording(id, &reference, 100.0)?;
                let mut data = vec![0f32; CHANNELS * LEN];
                for r in 0..REPS {
                    for c in 0..CHANNELS {
                        for s in 0..LEN {
                            data[c * LEN + s] = signal(m, r, c, s) as f32;
                        }
                    }
                    b.add_repetition(id, RepetitionMeta::new("P", r as u32 + 1, "synthetic"), &data)?;
                }
            }
            b.write(&path)?;
            println!("wrote {} ({} bytes)", path.display(), std::fs::metadata(&path)?.len());
        }
        "query" => {
            let size = std::fs::metadata(&path)?.len();
            let started = std::time::Instant::now();
            let db = Database::open(&path)?;
            let opened = started.elapsed().as_secs_f64();
            let query = Query {
                source: "q".into(),
                data: DMatrix::from_fn(LEN, CHANNELS, |s, c| signal(42, 500, c, s)),
                sample_rate_hz: 100.0,
                exclude: None,
            };
            let started = std::time::Instant::now();
            let r = recognize(&db, &Backend::cpu(), &[query], None, &RecognizeOptions::default())?;
            let recognised = started.elapsed().as_secs_f64();
            let best = r[0].best().ok_or("no answer")?;
            let peak = peak_rss_bytes().ok_or("no /proc/self/status")?;
            println!(
                "file {:.1} MB, open + verify {opened:.2} s, recognise {recognised:.2} s ({}, {:.1} %), peak RSS {:.1} MB = {:.3} × the file",
                size as f64 / 1e6,
                best.name,
                best.criterion,
                peak as f64 / 1e6,
                peak as f64 / size as f64
            );
        }
        _ => return Err("usage: db_rss build|query FILE".into()),
    }
    Ok(())
}
