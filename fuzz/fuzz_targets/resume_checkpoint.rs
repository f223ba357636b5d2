// The body of the `checkpoint` fuzz target, shared with its corpus replay
// (crates/suav/tests/fuzz_corpus.rs), which both `include!` this file.

/// CRC-32 (IEEE), as `crc32fast::hash` computes it: the checksum an sdcoc container ends with.
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Writes `data` with its CRC-32 appended to `path` (so a fuzzer's mutations reach the reader
/// behind the checksum) and resumes a tiny synthetic problem from it by plain value iteration,
/// policy iteration and Gauss-Seidel at delta = 0.9, two iterations at most; returns how many
/// of the three resumed.
pub fn resume_checkpoint(data: &[u8], path: &std::path::Path) -> usize {
    use sdcoc::solver::{Config, Method, NoObserver, Start, ValueIteration};
    let mut bytes = data.to_vec();
    bytes.extend_from_slice(&crc32(data).to_le_bytes());
    let Ok(p) = sdcoc::test_problems::Synthetic::new([3, 4, 3], 2, 1, 2, 7) else {
        return 0;
    };
    let (Ok(g), Ok(c)) = (p.grid(), p.chain()) else {
        return 0;
    };
    if std::fs::write(path, &bytes).is_err() {
        return 0;
    }
    let mut resumed = 0;
    for method in [Method::Fast, Method::PolicyIteration, Method::GaussSeidel] {
        let cfg = Config {
            delta: 0.9,
            epsilon: 1e-6,
            method,
            max_iterations: 2,
            threads: Some(1),
            ..Config::default()
        };
        if let Ok(cfg) = cfg.check() {
            let r = ValueIteration::new(cfg).solve(
                &p,
                &g,
                &c,
                Start::Checkpoint(path),
                &mut NoObserver,
            );
            resumed += usize::from(r.is_ok());
        }
    }
    resumed
}
