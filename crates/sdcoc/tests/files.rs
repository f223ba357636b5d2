//! Solution files, NumPy export, checkpoints and warm starts.

#![allow(clippy::unwrap_used)]

use approx::assert_relative_eq;
use sdcoc::solver::{Config, NoObserver, Start, Termination, ValueIteration};
use sdcoc::test_problems::{RandomWalk, Synthetic};
use sdcoc::{Error, Solution};

fn synthetic_solution() -> (Synthetic, Solution) {
    let p = Synthetic::new([4, 3, 6], 3, 2, 3, 5).unwrap();
    let sol = ValueIteration::new(
        Config {
            delta: 0.9,
            ..Config::default()
        }
        .check()
        .unwrap(),
    )
    .run(&p, &p.grid().unwrap(), &p.chain().unwrap(), &mut NoObserver)
    .unwrap();
    (p, sol)
}

#[test]
fn save_load_roundtrip() {
    let (_, sol) = synthetic_solution();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sol.sdcoc");
    sol.save(&path).unwrap();
    let back = Solution::load(&path).unwrap();
    assert_eq!(back, sol);
    assert_eq!(back.crate_version, env!("CARGO_PKG_VERSION"));
}

#[test]
fn damaged_files_are_refused_by_name() {
    let (_, sol) = synthetic_solution();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("damaged.sdcoc");
    sol.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for cut in [0, 10, 30, bytes.len() / 2, bytes.len() - 1] {
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let e = Solution::load(&path).unwrap_err();
        assert!(matches!(e, Error::Format { .. }), "{e}");
        assert!(e.to_string().contains("damaged.sdcoc"), "{e}");
    }
    let mut altered = bytes.clone();
    let k = bytes.len() - 100;
    altered[k] = altered[k].wrapping_add(1);
    std::fs::write(&path, &altered).unwrap();
    let e = Solution::load(&path).unwrap_err().to_string();
    assert!(e.contains("checksum") && e.contains("damaged.sdcoc"), "{e}");
    let e = Solution::load(&dir.path().join("missing.sdcoc"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.sdcoc"), "{e}");
}

#[test]
fn npy_export_reads_back() {
    let (_, sol) = synthetic_solution();
    let dir = tempfile::tempdir().unwrap();
    sol.write_npy(dir.path()).unwrap();
    let v: ndarray::ArrayD<f64> = ndarray_npy::read_npy(dir.path().join("value.npy")).unwrap();
    assert_eq!(v.shape(), &[6, 4, 3, 6]);
    assert_relative_eq!(v[[2, 1, 0, 3]], sol.value_at(2, 18 + 3));
    let pol: ndarray::ArrayD<i64> = ndarray_npy::read_npy(dir.path().join("policy.npy")).unwrap();
    assert_eq!(pol.len(), sol.policy.len());
    let ax: ndarray::Array1<f64> = ndarray_npy::read_npy(dir.path().join("axis_2.npy")).unwrap();
    assert_eq!(ax.to_vec(), sol.grid.axes()[2].points().to_vec());
}

#[test]
fn checkpoint_and_resume_equal_uninterrupted() {
    let rw = RandomWalk::new(15).unwrap();
    let (grid, chain) = (rw.grid(), rw.chain());
    let full = ValueIteration::new(Config::default().check().unwrap())
        .run(&rw, &grid, &chain, &mut NoObserver)
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("run.ckpt");
    let partial = ValueIteration::new(
        Config {
            max_iterations: 100,
            checkpoint_every: 25,
            checkpoint_path: Some(ck.clone()),
            ..Config::default()
        }
        .check()
        .unwrap(),
    )
    .run(&rw, &grid, &chain, &mut NoObserver)
    .unwrap();
    assert_eq!(partial.termination, Termination::MaxIterations);
    let resumed = ValueIteration::new(Config::default().check().unwrap())
        .run_from(&rw, &grid, &chain, Start::Checkpoint(&ck), &mut NoObserver)
        .unwrap();
    assert_eq!(resumed.iterations, full.iterations);
    assert_eq!(resumed.residuals, full.residuals);
    assert_eq!(resumed.value, full.value);
    // a checkpoint of another delta is refused
    let e = ValueIteration::new(
        Config {
            delta: 0.9,
            ..Config::default()
        }
        .check()
        .unwrap(),
    )
    .run_from(&rw, &grid, &chain, Start::Checkpoint(&ck), &mut NoObserver)
    .unwrap_err();
    assert!(e.to_string().contains("delta"), "{e}");
    // a checkpoint of another problem is refused
    let other = RandomWalk::new(4).unwrap();
    let e = ValueIteration::new(Config::default().check().unwrap())
        .run_from(
            &other,
            &other.grid(),
            &other.chain(),
            Start::Checkpoint(&ck),
            &mut NoObserver,
        )
        .unwrap_err();
    assert!(e.to_string().contains("run.ckpt"), "{e}");
    // no temp files left
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn warm_start_over_delta() {
    let rw = RandomWalk::new(20).unwrap();
    let (grid, chain) = (rw.grid(), rw.chain());
    let run = |delta, start| {
        ValueIteration::new(
            Config {
                delta,
                ..Config::default()
            }
            .check()
            .unwrap(),
        )
        .run_from(&rw, &grid, &chain, start, &mut NoObserver)
        .unwrap()
    };
    let a = run(0.95, Start::Zero);
    let cold = run(0.97, Start::Zero);
    let warm = run(0.97, Start::Value(&a.value));
    assert!(warm.iterations < cold.iterations);
    for (x, y) in warm.value.iter().zip(&cold.value) {
        assert_relative_eq!(x, y, epsilon = 1e-8);
    }
    let bad = ValueIteration::new(Config::default().check().unwrap()).run_from(
        &rw,
        &grid,
        &chain,
        Start::Value(&[1.0]),
        &mut NoObserver,
    );
    assert!(bad.is_err());
}
